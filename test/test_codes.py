"""The code table: every answer's code has one text, and every path writes it the same way."""

import math

from grasp_quality import evaluate, evaluate_batch
from grasp_quality.core import kernels
from grasp_quality.core.codes import (Code, describe, fields_mask, is_refusal, status_text,
                                      summary_text, TEXTS)
from grasp_quality.core.decisions import CODE_TABLES, decision_code, decision_codes
from grasp_quality.core.fig2 import FIG2_OUTWARD, FIG2_POINTS
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest


def test_every_code_has_a_text_and_a_group():
    assert set(TEXTS) == set(Code)
    for code, (template, detail) in TEXTS.items():
        assert 100 <= code < 500 and template, code
        # A template that names its detail says what the detail holds.
        assert ('{detail}' not in template) or detail, code


@given(st.sampled_from(list(Code)), st.integers(-2 ** 31, 2 ** 31 - 1),
       st.floats(allow_nan=True, allow_infinity=True), st.integers(0, 10 ** 6),
       st.integers(0, 256))
@settings(max_examples=400, deadline=None)
def test_every_template_renders_for_any_detail(code, detail, value, n_contacts, cone_edges):
    text = describe(code, detail, value, n_contacts, cone_edges)
    assert text and '{' not in text
    if '{detail}' in TEXTS[code][0]:
        assert str(detail) in text


def test_texts_name_what_their_numbers_are():
    assert describe(Code.FIELDS_MISSING, fields_mask(['x', 'normal_z'])) == (
        "missing required fields 'x', 'normal_z'")
    assert describe(Code.GRASP_ID_DATATYPE, 7).startswith(
        "field 'grasp_id' has datatype FLOAT32 (7)")
    assert describe(Code.FIELD_DATATYPE, 6) == "field 'grasp_id' is not FLOAT32 or FLOAT64"
    assert describe(Code.TOO_MANY_LP_COLUMNS, 4096, n_contacts=17, cone_edges=256) == (
        'grasp has 17 contacts x 256 cone edges = 4352 wrenches, more than '
        'max_lp_columns = 4096')
    assert describe(Code.EXACT_CLOSURE, 48, 0.01) == (
        'strictly positive null vector, N t* = 0.48')
    assert describe(0) == ''
    assert describe(999, 3) == 'unknown code 999 (detail 3)'


def test_status_texts_start_with_the_verdict():
    assert status_text(0, 'p3', 0.1234567, False, Code.P3_SPANS, 3) == (
        'force closure (p3, Q_P3=0.1235)')
    assert status_text(1, 'p3', math.inf, True, Code.P3_ONE_SIDED, 2).startswith(
        'not force closure (marginal): LP (11) feasible, rank(M) = 2')
    assert status_text(2, 'p3', math.nan, False, Code.NORMAL_ZERO, 1) == (
        'invalid input: normal of contact 1 is zero')
    assert status_text(2, 'p3', math.nan, False, Code.TOO_MANY_CONTACTS, 64, 65) == (
        'refused: grasp has 65 contacts, more than max_contacts_per_grasp = 64')
    assert is_refusal(Code.NODE_BUSY) and not is_refusal(Code.NORMAL_ZERO)


@given(st.sampled_from(sorted(CODE_TABLES)),
       st.lists(st.sampled_from([kernels.NOT_CLOSURE, kernels.CLOSURE, kernels.LP_INFEASIBLE,
                                 kernels.RANK_DEFICIENT, kernels.ONE_SIDED,
                                 kernels.IN_SUBSPACE, kernels.TOO_FEW,
                                 kernels.EQUILIBRIUM]), min_size=1, max_size=20),
       st.integers(0, 6), st.integers(1, 3000))
@settings(max_examples=200, deadline=None)
def test_one_grasp_and_batch_decisions_agree(method, outcomes, detail, wrenches):
    outcome = np.array(outcomes, dtype=np.int64)
    codes, details = decision_codes(method, outcome, np.full(outcome.size, detail), wrenches)
    for k, value in enumerate(outcomes):
        assert decision_code(method, value, detail, wrenches) == (codes[k], details[k])


@pytest.mark.parametrize('engine', ['fast', 'reference'])
def test_both_engines_give_one_code_for_one_decision(engine):
    points = np.stack([FIG2_POINTS] * 3)
    normals = np.stack([FIG2_OUTWARD, FIG2_OUTWARD, FIG2_OUTWARD])
    normals[1, 2] = 0.0
    friction = np.array([0.5, 0.5, 0.3])
    methods = 'p3,p4,exact,ray_shooting,epsilon'
    batch = evaluate_batch(points, normals, friction, method=methods, engine=engine)
    assert batch.code.tolist()[1] == Code.NORMAL_ZERO and batch.detail[1] == 2
    assert batch.errors[1] == 'normal of contact 2 is zero'
    alone = evaluate(FIG2_POINTS, FIG2_OUTWARD, 0.5, method=methods, engine=engine)
    assert batch[0].codes == alone.codes and batch[0].details == alone.details
    assert batch[0].reasons == alone.reasons
    assert alone.codes == {'p3': Code.P3_SPANS, 'p4': Code.P4_CLOSURE,
                           'exact': Code.EXACT_CLOSURE, 'ray_shooting': Code.RAY_CLOSURE,
                           'epsilon': Code.EPSILON_CLOSURE}
    assert alone.details['exact'] == 48        # N, the primitive wrenches: 4 contacts x 12
    assert batch.reasons['exact'][0] == alone.reasons['exact']


def test_the_summary_sentence_counts_each_kind_once():
    assert summary_text(1, 1, 0) == '1 grasp: 1 force closure, 0 not force closure, 0 invalid'
    assert summary_text(5, 2, 1, marginal=2) == (
        '5 grasps: 2 force closure, 2 not force closure, 1 invalid (2 marginal)')

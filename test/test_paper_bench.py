"""Run the reduced paper benchmark and check its report, raw numbers and hand grasps."""

import csv
import json
import math

from grasp_quality.bench import paper
from grasp_quality.bench.barrett import BarrettHand, generate_grasps
from grasp_quality.bench.objects import (Box, Cylinder, paper_objects, ProfilePiece,
                                         SurfaceOfRevolution)
from grasp_quality.bench.paper_report import PAPER, SECTIONS
from grasp_quality.core.results import METHODS
import numpy as np
import pytest


@pytest.fixture(scope='module')
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp('paper')
    report = paper.run(out, quick=True, progress=lambda text: None)
    return out, report


def test_report_has_every_section_in_order(quick_report):
    out, _ = quick_report
    text = (out / 'paper.md').read_text()
    positions = [text.find(heading + '\n') for heading in SECTIONS]
    assert all(p >= 0 for p in positions), [h for h, p in zip(SECTIONS, positions)
                                            if p < 0]
    assert positions == sorted(positions)
    assert 'Reduced run' in text
    for name in ('sphere', 'cube', 'cylinder', 'glass', 'flask', 'lamp'):
        assert f'| {name} |' in text
    for figure in ('fig2a_mu05.png', 'fig2b_mu03.png', 'fig3_qp3_epsilon.png',
                   'fig5_best_grasps.png'):
        assert f']({figure})' in text
        assert (out / figure).stat().st_size > 1000


def test_raw_numbers_exist_and_parse(quick_report):
    out, report = quick_report
    loaded = json.loads((out / 'paper.json').read_text())
    assert loaded['parameters']['quick'] is True
    for key in ('fig2', 'fig3', 'table1', 'agreement', 'fig5', 'claims', 'environment'):
        assert key in loaded
    tables = {}
    for name in ('fig2.csv', 'table1.csv', 'agreement.csv', 'grasps.csv'):
        with (out / name).open() as handle:
            tables[name] = list(csv.DictReader(handle))
        assert tables[name], name
    assert len(tables['table1.csv']) == 6 * 5
    assert {r['method'] for r in tables['fig2.csv']} == {'p3', 'p4', 'ray_shooting'}
    grasps = sum(r['grasps'] for r in loaded['table1']) + loaded['fig3']['grasps']
    assert len(tables['grasps.csv']) == grasps
    for row in loaded['table1']:
        assert row['paper_grasps'] == PAPER['table1'][row['object']][0]
        for engine in ('reference', 'fast'):
            for method in METHODS:
                assert row['seconds'][engine][method] > 0.0
    assert loaded['fig3']['paper_seconds'] == {
        'p3': 0.735, 'ray_shooting': 0.858, 'epsilon': 94.141}


def test_agreement_numbers_are_consistent(quick_report):
    _, report = quick_report
    rows = report['agreement']
    data_sets = {r['data_set'] for r in rows}
    assert len(data_sets) == 2 + 1 + 6
    for row in rows:
        disagree = row['grasps'] - row['agree']
        assert disagree == row['false_positive'] + row['false_negative'] + \
            row['marginal_disagree']
        # Non-marginal grasps: every method decides as the exact test does.
        assert row['false_positive'] == 0, row
        assert row['false_negative'] == 0, row
        assert row['engine_mismatch'] == 0, row
        assert row['force_closure'] <= row['grasps']
        if row['marginal_disagree'] == 0:
            assert row['agree'] == row['grasps']
            assert row['force_closure'] == row['exact_force_closure']
        if row['method'] == 'exact':
            assert row['agree'] == row['grasps']
    assert report['disagreements'] == []


def test_fig2_example_verdicts(quick_report):
    _, report = quick_report
    for row in report['fig2']['rows']:
        if row['m'] >= 8:
            assert row['force_closure'] == (row['mu'] == 0.5), row


def test_table1_and_fig5(quick_report):
    _, report = quick_report
    assert [r['object'] for r in report['table1']] == [
        'sphere', 'cube', 'cylinder', 'glass', 'flask', 'lamp']
    for row in report['table1']:
        assert row['grasps'] > 0
    for row in report['fig5']['objects']:
        for best in row['best']:
            assert math.isfinite(best['q_p3']) and best['epsilon'] > 0.0
    claims = [c['claim'] for c in report['claims']]
    assert any('ray shooting' in c for c in claims)
    assert any('epsilon > 0.1' in c for c in claims)


@pytest.mark.parametrize('surface', paper_objects(), ids=lambda s: s.name)
def test_hand_grasps_lie_on_the_surface(surface):
    grasps = generate_grasps(surface, postures=6, seed=3, backoffs=1)
    assert grasps, 'no grasp with three contacts'
    for grasp in grasps:
        assert grasp.n_contacts >= 3
        assert len(grasp.links) == grasp.n_contacts
        assert np.abs(surface.implicit(grasp.points)).max() < 1e-6
        assert np.allclose(np.linalg.norm(grasp.normals, axis=1), 1.0)
        # Outward: a step along the normal leaves the solid, a step against it enters.
        assert (surface.implicit(grasp.points + 1e-5 * grasp.normals) > 0).all()
        assert (surface.implicit(grasp.points - 1e-5 * grasp.normals) < 0).all()
        assert (np.degrees(grasp.joints[:, 0]) <= 144.0 + 1e-9).all()
        polylines = grasp.finger_polylines(BarrettHand())
        # No finger passes through the object beyond the bisection's tolerance.
        assert surface.implicit(polylines).min() > -1e-9


def test_hand_grasps_are_deterministic():
    surface = paper_objects()[1]
    first = generate_grasps(surface, postures=4, seed=11, backoffs=1)
    second = generate_grasps(surface, postures=4, seed=11, backoffs=1)
    assert len(first) == len(second)
    for a, b in zip(first, second):
        assert np.array_equal(a.points, b.points) and a.links == b.links


def test_marched_ray_casting_matches_the_analytic_cylinder():
    rng = np.random.default_rng(5)
    origins = rng.normal(size=(2000, 3))
    origins *= 0.3 / np.linalg.norm(origins, axis=1, keepdims=True)
    directions = -origins + rng.normal(scale=0.05, size=origins.shape)
    analytic = Cylinder(0.035, 0.12).intersect(origins, directions)
    marched = SurfaceOfRevolution([ProfilePiece(0.0, 0.12, 'line', 0.035, 0.035)],
                                  'cylinder', '').intersect(origins, directions)
    both = analytic.hit & marched.hit
    # Only grazing rays (a chord shorter than the marching step) may be missed.
    assert (analytic.hit != marched.hit).sum() <= 5
    assert np.abs(analytic.t[both] - marched.t[both]).max() < 1e-9
    assert np.abs(analytic.normals[both] - marched.normals[both]).max() < 1e-6


def test_rays_starting_inside_hit_at_zero_and_misses_are_reported():
    box = Box((0.1, 0.1, 0.1))
    hits = box.intersect([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [0.5, 0.0, 0.0]],
                         [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]],
                         t_max=[1.0, 1.0, 0.3])
    assert hits.hit.tolist() == [True, False, False]
    assert hits.t[0] == 0.0 and math.isinf(hits.t[1])
    hits = box.intersect([[0.5, 0.0, 0.0]], [[-2.0, 0.0, 0.0]])
    assert hits.t[0] == pytest.approx(0.4)
    assert hits.normals[0].tolist() == [1.0, 0.0, 0.0]

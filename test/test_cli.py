"""Tests of ``grasp-quality evaluate``: examples, the --json document, overrides, errors."""

import io
import json
import math
import os
from pathlib import Path
import subprocess
import sys

from grasp_quality import cli
from grasp_quality.cli import progress as cli_progress
from grasp_quality.cli.demo import cli_command
from grasp_quality.cli.label import LabelProgress
from grasp_quality.cli.progress import Progress
from grasp_quality.core.codes import Code
from grasp_quality.core.results import GraspResult, METHODS
from grasp_quality.files.contact_file import load_contact_file
from grasp_quality.files.report import format_table, result_to_dict, results_document, to_json
import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
EXAMPLES_DIR = REPO_ROOT / 'msg_examples'
EXAMPLES = sorted(EXAMPLES_DIR.glob('*.yaml'))
FIG2_MU05 = EXAMPLES_DIR / 'fig2_mu05.yaml'
FIG2_MU03 = EXAMPLES_DIR / 'fig2_mu03.yaml'
PLANAR = EXAMPLES_DIR / 'planar.yaml'
INVALID = EXAMPLES_DIR / 'invalid.yaml'

#: The keys of a result entry, in the order the --json document lists them.
RESULT_KEYS = ['id', 'status', 'code', 'detail', 'error', 'force_closure', 'quality',
               'verdicts', 'q_p3', 'q_p4', 'margin', 'z_star', 'epsilon', 'marginal']
VALUE_KEYS = ['q_p3', 'q_p4', 'margin', 'z_star', 'epsilon']
EXPECT_KEYS = {'status', 'force_closure', 'error_contains', 'marginal'}


def run(capsys, *argv):
    """Run the command line in-process; return (exit status, stdout, stderr)."""
    status = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def strict_json(text):
    """Parse JSON, failing on NaN / Infinity tokens (not strict JSON)."""
    def reject(token):
        raise AssertionError(f'non-strict JSON token {token}')
    return json.loads(text, parse_constant=reject)


def evaluate_json(capsys, *argv):
    """Run ``evaluate ... --json`` on one file and return the parsed document."""
    status, out, err = run(capsys, 'evaluate', *argv, '--json')
    assert status == 0, err
    assert out.endswith('\n') and out.count('\n') == 1  # one document, one line
    return strict_json(out)


def check_expectation(expect, entry, label):
    """Check one result entry of the --json document against an ``expect:`` block."""
    assert expect is not None, f'{label}: every example grasp needs an expect: block'
    assert set(expect) <= EXPECT_KEYS, f'{label}: unknown expect keys {set(expect)}'
    assert entry['status'] == expect['status'], f'{label}: {entry}'
    if 'force_closure' in expect:
        assert entry['force_closure'] is expect['force_closure'], f'{label}: {entry}'
        # Every method computed agrees with the expectation (and so with 'exact').
        assert entry['verdicts'] == dict.fromkeys(METHODS, expect['force_closure']), label
    if 'error_contains' in expect:
        assert expect['error_contains'] in entry['error'], f'{label}: {entry}'
    if 'marginal' in expect:
        assert entry['marginal'] is expect['marginal'], label


# --------------------------------------------------------------------------- msg_examples

def test_every_required_example_exists():
    names = {path.name for path in EXAMPLES}
    assert {'fig2_mu05.yaml', 'fig2_mu03.yaml', 'planar.yaml', 'frictionless.yaml',
            'degenerate.yaml', 'invalid.yaml'} <= names


@pytest.mark.parametrize('path', EXAMPLES, ids=lambda path: path.name)
def test_example_gives_its_expected_outcome(path, capsys):
    grasps = load_contact_file(path).grasps
    assert grasps
    status, out, err = run(capsys, 'evaluate', path, '--method', 'all', '--json')
    assert status == 0 and err == ''
    document = strict_json(out)
    assert [entry['id'] for entry in document['results']] == [g.id for g in grasps]
    for grasp, entry in zip(grasps, document['results']):
        check_expectation(grasp.expect, entry, f'{path.name} {grasp.id}')
    # Each method alone gives the same verdict.
    for method in METHODS:
        single = evaluate_json(capsys, path, '--method', method)
        for grasp, entry in zip(grasps, single['results']):
            assert entry['status'] == grasp.expect['status']
            if 'force_closure' in grasp.expect:
                assert entry['force_closure'] is grasp.expect['force_closure'], (
                    f'{path.name} {grasp.id} {method}')
                assert list(entry['verdicts']) == [method]


def test_examples_table_through_the_console_script(capsys):
    status, out, err = run(capsys, 'evaluate', *EXAMPLES)
    assert status == 0 and err == ''
    for path in EXAMPLES:
        assert f'{path}: friction ' in out


# --------------------------------------------------------------------------- subprocess

def _env():
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(filter(None, [str(REPO_ROOT), env.get('PYTHONPATH')]))
    return env


def test_subprocess_json():
    done = subprocess.run(
        cli_command() + ['evaluate', 'msg_examples/fig2_mu05.yaml', '--method', 'all', '--json'],
        cwd=REPO_ROOT, env=_env(), capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    document = strict_json(done.stdout)
    assert document['parameters'] == {'friction': 0.5, 'cone_edges': 12, 'normals': 'inward',
                                      'methods': list(METHODS)}
    assert document['results'][0]['force_closure'] is True


def test_subprocess_module_and_exit_status(tmp_path):
    command = [sys.executable, '-m', 'grasp_quality.cli', 'evaluate']
    done = subprocess.run(command + [str(INVALID)], cwd=REPO_ROOT, env=_env(),
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert 'zero_normal' in done.stdout and 'invalid' in done.stdout
    bad = tmp_path / 'bad.yaml'
    bad.write_text('contacts: [{normal: [1, 0, 0]}]\n')
    done = subprocess.run(command + [str(bad)], cwd=REPO_ROOT, env=_env(),
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stdout == ''
    assert f"{bad}: line 1: contacts[0]: missing 'point'" in done.stderr


# --------------------------------------------------------------------------- the --json document

def test_json_document_schema(capsys):
    document = evaluate_json(capsys, FIG2_MU05, '--method', 'all')
    assert list(document) == ['parameters', 'results']
    parameters = document['parameters']
    assert list(parameters) == ['friction', 'cone_edges', 'normals', 'methods']
    assert parameters == {'friction': 0.5, 'cone_edges': 12, 'normals': 'inward',
                          'methods': ['p3', 'p4', 'exact', 'ray_shooting', 'epsilon']}
    (entry,) = document['results']
    assert list(entry) == RESULT_KEYS
    assert entry['id'] == 'fig2'
    assert entry['status'] == 'ok' and entry['error'] is None
    assert entry['code'] == Code.P3_SPANS and entry['detail'] == 2     # rank(M) = 2
    assert entry['force_closure'] is True
    assert list(entry['verdicts']) == list(METHODS)
    assert all(v is True for v in entry['verdicts'].values())
    for key in VALUE_KEYS:
        assert isinstance(entry[key], float) and math.isfinite(entry[key]), key
    assert entry['quality'] == entry['q_p3']
    assert entry['margin'] > 0 and entry['z_star'] < 1 and entry['epsilon'] > 0
    assert entry['q_p4'] > 0
    assert entry['marginal'] is False


def test_json_not_force_closure_nulls(capsys):
    (entry,) = evaluate_json(capsys, FIG2_MU03, '--method', 'all')['results']
    assert list(entry) == RESULT_KEYS
    assert entry['status'] == 'ok' and entry['force_closure'] is False
    assert entry['quality'] is None
    assert entry['q_p3'] is None and entry['q_p4'] is None
    assert isinstance(entry['margin'], float) and entry['margin'] < 0  # reported anyway
    assert isinstance(entry['z_star'], float) and entry['z_star'] > 1  # reported anyway
    assert entry['epsilon'] == 0.0
    assert entry['verdicts'] == dict.fromkeys(METHODS, False)


def test_json_invalid_grasps(capsys):
    document = evaluate_json(capsys, INVALID, '--method', 'all')
    entries = {entry['id']: entry for entry in document['results']}
    for grasp_id in ('zero_normal', 'nan_point', 'negative_friction'):
        entry = entries[grasp_id]
        assert list(entry) == RESULT_KEYS
        assert entry['status'] == 'invalid'
        assert isinstance(entry['error'], str) and entry['error']
        assert entry['force_closure'] is None and entry['quality'] is None
        assert entry['verdicts'] == {}
        assert all(entry[key] is None for key in VALUE_KEYS)
        assert entry['marginal'] is False
    assert entries['fig2_valid']['status'] == 'ok'
    assert entries['fig2_valid']['force_closure'] is True


def test_json_default_method_is_p3(capsys):
    document = evaluate_json(capsys, FIG2_MU05)
    assert document['parameters']['methods'] == ['p3']
    (entry,) = document['results']
    assert entry['verdicts'] == {'p3': True}
    assert entry['quality'] == entry['q_p3'] > 0
    assert all(entry[key] is None for key in ('q_p4', 'margin', 'z_star', 'epsilon'))


def test_json_primary_method_first(capsys):
    document = evaluate_json(capsys, FIG2_MU05, '--method', 'exact,p3')
    assert document['parameters']['methods'] == ['exact', 'p3']
    (entry,) = document['results']
    assert list(entry['verdicts']) == ['exact', 'p3']
    assert entry['quality'] == entry['margin'] > 0
    assert entry['q_p4'] is None and entry['epsilon'] is None
    (entry,) = evaluate_json(capsys, FIG2_MU03, '--method', 'epsilon')['results']
    assert entry['quality'] is None and entry['epsilon'] == 0.0
    (entry,) = evaluate_json(capsys, FIG2_MU03, '--method', 'exact')['results']
    assert entry['quality'] is None and entry['margin'] < 0  # null quality when not FC


def test_json_non_finite_values_are_null():
    result = GraspResult(method='exact', force_closure=False, quality=-math.inf,
                         verdicts={'exact': False, 'ray_shooting': False, 'p3': False},
                         q_p3=math.inf, margin=-math.inf, z_star=math.inf)
    entry = result_to_dict(3, result)
    assert list(entry) == RESULT_KEYS
    assert entry['quality'] is None and entry['q_p3'] is None
    assert entry['margin'] is None and entry['z_star'] is None
    assert entry['q_p4'] is None and entry['epsilon'] is None  # not computed
    document = results_document([(3, result)], math.nan, 12, 'outward', ['exact'])
    assert document['parameters']['friction'] is None
    strict_json(to_json(document))
    with pytest.raises(ValueError):
        to_json({'x': math.nan})  # the serialiser itself refuses non-strict JSON


def test_json_ids_keep_their_type(tmp_path, capsys):
    path = tmp_path / 'ids.yaml'
    path.write_text('grasps:\n'
                    '  - {id: 7, contacts: [{point: [1, 0, 0], normal: [1, 0, 0]}]}\n'
                    "  - {id: '7b', contacts: [{point: [1, 0, 0], normal: [1, 0, 0]}]}\n"
                    '  - {contacts: [{point: [1, 0, 0], normal: [1, 0, 0]}]}\n')
    document = evaluate_json(capsys, path)
    assert [entry['id'] for entry in document['results']] == [7, '7b', 2]
    assert [entry['force_closure'] for entry in document['results']] == [False] * 3


def test_json_input_file_with_nan(tmp_path, capsys):
    path = tmp_path / 'grasps.json'
    path.write_text('{"normals": "inward", "contacts": [{"point": [NaN, 0, 0], '
                    '"normal": [1, 0, 0]}]}')
    document = evaluate_json(capsys, path)
    (entry,) = document['results']
    assert entry['status'] == 'invalid' and 'NaN' in entry['error']
    assert document['parameters']['normals'] == 'inward'


# --------------------------------------------------------------------------- overrides

def test_friction_flag_overrides_the_file(capsys):
    document = evaluate_json(capsys, FIG2_MU05, '--friction', '0.3')
    assert document['parameters']['friction'] == 0.3
    assert document['results'][0]['force_closure'] is False
    document = evaluate_json(capsys, FIG2_MU03, '--friction', '0.5', '--method', 'all')
    assert document['results'][0]['verdicts'] == dict.fromkeys(METHODS, True)


def test_friction_flag_overrides_per_grasp_friction(capsys):
    entries = evaluate_json(capsys, PLANAR)['results']
    assert {e['id']: e['force_closure'] for e in entries} == {
        'disc_three_fingers': True, 'pinch_antipodal': True, 'pinch_offset_mu03': False,
        'pinch_offset_mu06': True}
    document = evaluate_json(capsys, PLANAR, '--friction', '0')
    assert document['parameters']['friction'] == 0.0
    assert all(e['force_closure'] is False for e in document['results'])
    document = evaluate_json(capsys, PLANAR, '--friction', '0.6')
    assert all(e['force_closure'] is True for e in document['results'])


def test_per_grasp_friction_overrides_the_file(tmp_path, capsys):
    contacts = FIG2_MU05.read_text().split('contacts:\n', 1)[1]
    path = tmp_path / 'override.yaml'
    path.write_text('friction: 0.3\nnormals: inward\ngrasps:\n'
                    '  - id: file\n    contacts:\n' + contacts
                    + '  - id: own\n    friction: 0.5\n    contacts:\n' + contacts)
    document = evaluate_json(capsys, path)
    assert document['parameters']['friction'] == 0.3
    assert [e['force_closure'] for e in document['results']] == [False, True]


def test_cone_edges_flag_overrides_the_file(tmp_path, capsys):
    path = tmp_path / 'edges.yaml'
    path.write_text(FIG2_MU05.read_text().replace('cone_edges: 12', 'cone_edges: 8'))
    assert evaluate_json(capsys, path)['parameters']['cone_edges'] == 8
    for edges in (4, 20):
        document = evaluate_json(capsys, path, '--cone-edges', edges, '--method', 'all')
        assert document['parameters']['cone_edges'] == edges
        assert document['results'][0]['verdicts'] == dict.fromkeys(METHODS, True)
    coarse = evaluate_json(capsys, path, '--cone-edges', '4')['results'][0]['q_p3']
    fine = evaluate_json(capsys, path, '--cone-edges', '20')['results'][0]['q_p3']
    assert coarse != fine  # the flag reached the core


# --------------------------------------------------------------------------- bad arguments

@pytest.mark.parametrize('argv, message', [
    (['evaluate', FIG2_MU05, '--method', 'p5'], "unknown method 'p5'"),
    (['evaluate', FIG2_MU05, '--method', 'p3,bogus'], "unknown method 'bogus'"),
    (['evaluate', FIG2_MU05, '--method', ''], '--method'),
    (['evaluate', FIG2_MU05, '--friction', '-0.1'], 'must be a finite number >= 0'),
    (['evaluate', FIG2_MU05, '--friction', 'nan'], 'must be a finite number >= 0'),
    (['evaluate', FIG2_MU05, '--friction', 'abc'], "expected a number, got 'abc'"),
    (['evaluate', FIG2_MU05, '--cone-edges', '2'], 'must be at least 3'),
    (['evaluate', FIG2_MU05, '--cone-edges', '4.5'], "expected an integer, got '4.5'"),
    (['evaluate', FIG2_MU05, '--frobnicate'], 'unrecognized arguments'),
    (['evaluate'], 'FILE'),
    (['frobnicate'], 'invalid choice'),
    ([], 'usage:'),
])
def test_bad_arguments_exit_2(argv, message, capsys):
    status, out, err = run(capsys, *argv)
    assert status == 2
    assert out == ''
    assert message in err


def test_help(capsys):
    status, out, _ = run(capsys, 'evaluate', '--help')
    assert status == 0
    assert '--friction overrides everything' in out
    assert 'one per line' in out
    assert 'Wilson 95 % interval' in out and '%%' not in out and 'issue' not in out
    status, out, _ = run(capsys, '--help')
    assert status == 0 and 'evaluate' in out


# --------------------------------------------------------------------------- malformed files

MALFORMED = [
    ('syntax.yaml', 'grasps:\n  - contacts: [{point: [1, 0, 0], normal: [1, 0, 0]}\n',
     ['syntax.yaml: line 3, column 1: YAML syntax error']),
    ('missing_point.yaml', 'grasps:\n  - contacts:\n      - {normal: [1, 0, 0]}\n',
     ["missing_point.yaml: line 3: grasps[0].contacts[0]: missing 'point'"]),
    ('wrong_type.yaml', 'grasps:\n  - contacts:\n      - {point: [1, 0, 0], normal: up}\n',
     ['wrong_type.yaml: line 3: grasps[0].contacts[0].normal: expected a list of 2 or 3 '
      "numbers, got 'up'"]),
    ('not_a_number.yaml', 'contacts:\n  - {point: [1, 0, z], normal: [1, 0, 0]}\n',
     ["contacts[0].point[2]: expected a number, got 'z'"]),
    ('unknown_key.yaml', 'frcition: 0.5\ncontacts:\n  - {point: [1, 0, 0], normal: [1, 0, 0]}\n',
     ["unknown_key.yaml: line 1: frcition: unknown key 'frcition'",
      "(did you mean 'friction'?)"]),
    ('empty.yaml', '', ['empty.yaml: the file is empty']),
    ('list.yaml', '- {point: [1, 0, 0], normal: [1, 0, 0]}\n',
     ["list.yaml: the top level must be a mapping containing 'grasps' or 'contacts'"]),
    ('neither.yaml', 'friction: 0.5\n',
     ["neither.yaml: the top level must contain 'grasps' or 'contacts'"]),
    ('syntax.json', '{"contacts": [\n', ['syntax.json: line 2, column 1: JSON syntax error']),
    ('wrong_type.json', '{"contacts": [{"point": "origin", "normal": [1, 0, 0]}]}',
     ["wrong_type.json: contacts[0].point: expected a list of 2 or 3 numbers, got 'origin'"]),
]


@pytest.mark.parametrize('name, text, messages', MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_file_exits_2_with_location(name, text, messages, tmp_path, capsys):
    path = tmp_path / name
    path.write_text(text)
    status, out, err = run(capsys, 'evaluate', path)
    assert status == 2
    assert out == ''
    assert err.startswith(f'grasp-quality evaluate: {path}: ')
    for message in messages:
        assert message in err


def test_missing_file_exits_2(tmp_path, capsys):
    status, out, err = run(capsys, 'evaluate', tmp_path / 'nowhere.yaml', '--json')
    assert status == 2 and out == ''
    assert f'{tmp_path / "nowhere.yaml"}: cannot read file: no such file' in err


def test_one_malformed_file_stops_everything(tmp_path, capsys):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('grasps: [{contacts: [{point: [1, 0, 0]}]}]\n')
    status, out, err = run(capsys, 'evaluate', FIG2_MU05, bad, tmp_path / 'missing.yaml')
    assert status == 2
    assert out == ''  # nothing is evaluated
    assert str(bad) in err and 'missing.yaml' in err  # every problem is reported
    assert err.count('\n') == 2


# --------------------------------------------------------------------------- several files, table

def test_several_files_json_lines(capsys):
    status, out, err = run(capsys, 'evaluate', FIG2_MU05, FIG2_MU03, PLANAR, '--json')
    assert status == 0 and err == ''
    lines = out.splitlines()
    assert len(lines) == 3
    documents = [strict_json(line) for line in lines]
    assert [d['parameters']['friction'] for d in documents] == [0.5, 0.3, 0.5]
    assert [d['results'][0]['force_closure'] for d in documents] == [True, False, True]
    assert len(documents[2]['results']) == 4


def test_several_files_table_has_a_heading_per_file(capsys):
    status, out, err = run(capsys, 'evaluate', FIG2_MU05, FIG2_MU03)
    assert status == 0 and err == ''
    lines = out.splitlines()
    heading_05 = f'{FIG2_MU05}: friction 0.5, cone_edges 12, normals inward, methods p3'
    heading_03 = f'{FIG2_MU03}: friction 0.3, cone_edges 12, normals inward, methods p3'
    assert lines[0] == heading_05
    assert heading_03 in lines
    assert lines.index(heading_03) > lines.index(heading_05) + 2
    assert lines[lines.index(heading_03) - 1] == ''  # a blank line between files


def test_table_is_readable(capsys):
    status, out, err = run(capsys, 'evaluate', INVALID, '--method', 'all')
    assert status == 0 and err == ''
    lines = out.splitlines()
    header = lines[1]
    assert header.split() == ['id', 'status', 'FC', 'quality', 'q_p3', 'q_p4', 'margin',
                              'z*', 'ε', 'marginal', 'reason']
    rows = {line.split()[0]: line for line in lines[2:6]}
    assert set(rows) == {'zero_normal', 'nan_point', 'negative_friction', 'fig2_valid'}
    status_column = header.index('status')
    for line in rows.values():
        assert line[status_column - 1] == ' ' and line[status_column] in 'oi'  # aligned
    assert rows['zero_normal'].split()[1:3] == ['invalid', '—']
    assert 'zero' in rows['zero_normal']
    assert 'NaN' in rows['nan_point']
    valid = rows['fig2_valid'].split()
    assert valid[1:3] == ['ok', 'yes']
    assert float(valid[3]) == pytest.approx(float(valid[4]))  # quality = q_p3 (primary p3)
    assert lines[6] == '4 grasps: 1 force closure, 0 not force closure, 3 invalid'
    assert len(lines) == 7


def test_table_not_force_closure_and_ascii():
    result = GraspResult(method='p3', force_closure=False, quality=math.inf,
                         verdicts={'p3': False, 'exact': False},
                         codes={'p3': Code.P3_NOT_INSIDE, 'exact': Code.NO_NULL_VECTOR},
                         details={'p3': 1, 'exact': 0}, q_p3=math.inf, margin=-math.inf)
    assert len(result.reasons['p3']) > 100
    text = format_table([('g', result)])
    row = text.splitlines()[1].split()
    assert row[:10] == ['g', 'ok', 'no', '—', 'inf', '—', '-inf', '—', '—', 'no']
    assert text.splitlines()[1].endswith('…')
    assert len(text.splitlines()[1]) < 140  # the reason is cut
    assert format_table([('g', result)], ascii_only=True).isascii()


# --------------------------------------------------------------------------- progress

def test_progress_on_stderr_when_slow(tmp_path, capsys, monkeypatch):
    path = tmp_path / 'many.yaml'
    grasp = '  - contacts: [{point: [1, 0], normal: [1, 0]}, {point: [-1, 0], normal: [-1, 0]}]\n'
    path.write_text('grasps:\n' + grasp * 40)
    monkeypatch.setattr(cli_progress, 'DELAY_S', 0.0)
    status, out, err = run(capsys, 'evaluate', path, '--json')
    assert status == 0
    assert f'{path}: evaluated 40/40 grasps\n' in err  # not a TTY: whole lines
    assert '\r' not in err
    assert len(strict_json(out)['results']) == 40


class Terminal(io.StringIO):
    """A text stream that says it is a terminal."""

    def isatty(self):
        return True


def test_progress_on_a_terminal_rewrites_one_line():
    stream = Terminal()
    progress = Progress('f.yaml', stream, delay_s=0.0, interval_s=0.0)
    for done in (10, 20, 30):
        progress(done, 30)
    progress.finish()
    text = stream.getvalue()
    assert text.startswith('\rf.yaml: evaluated 10/30 grasps')
    assert text.count('\r') == 3 and text.endswith('evaluated 30/30 grasps\n')


def test_progress_in_a_log_writes_the_last_count_and_skips_between():
    stream = io.StringIO()
    progress = Progress('f.yaml', stream, delay_s=0.0, interval_s=3600.0)
    for done in (10, 20, 30):
        progress(done, 30)
    progress.finish()
    assert stream.getvalue() == ('f.yaml: evaluated 10/30 grasps\n'
                                 'f.yaml: evaluated 30/30 grasps\n')


def test_progress_is_silent_before_its_delay():
    stream = Terminal()
    progress = Progress('f.yaml', stream, delay_s=3600.0)
    progress(30, 30)
    progress.finish()
    assert stream.getvalue() == ''


def test_label_progress_in_a_log_writes_whole_lines_first_and_last():
    stream = io.StringIO()
    progress = LabelProgress(stream)
    for done in (0, 10, 20, 30):      # well inside the log's interval: only the ends show
        progress(done, 30)
    progress.finish()
    lines = stream.getvalue().split('\n')
    assert len(lines) == 3 and lines[2] == ''
    assert lines[0].startswith('label: 0/30 grasps   0.0% 0 grasps/s --:-- left')
    assert lines[1].startswith('label: 30/30 grasps 100.0% ')
    assert '\r' not in stream.getvalue() and '[' not in stream.getvalue()


def test_label_progress_on_a_terminal_draws_a_bar_in_place():
    stream = Terminal()
    progress = LabelProgress(stream)
    progress(0, 30)
    progress(30, 30)
    progress.finish()
    text = stream.getvalue()
    assert text.startswith('\r[' + '.' * LabelProgress.WIDTH + '] label: 0/30 grasps')
    assert '\r[' + '#' * LabelProgress.WIDTH + '] label: 30/30 grasps 100.0%' in text
    assert text.count('\r') == 2 and text.endswith('\n')


def test_no_progress_when_fast(capsys):
    status, _, err = run(capsys, 'evaluate', PLANAR, '--method', 'all')
    assert status == 0 and err == ''

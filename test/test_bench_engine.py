"""The engine benchmark runs and reports every figure (no timing is asserted)."""

import json
import os

from grasp_quality.bench import engine
from grasp_quality.dataset.cluster import THREAD_VARIABLES
import pytest

ORIGINAL_ENVIRONMENT = dict(os.environ)


@pytest.mark.slow
def test_quick_benchmark_writes_every_figure(tmp_path):
    report = engine.run(tmp_path, quick=True, progress=lambda text: None)
    data = json.loads((tmp_path / 'bench.json').read_text())
    assert data['figures'] == pytest.approx(report['figures'])
    for key, _, _, _ in engine.TARGETS:
        assert key in data['figures']
    for method in ('p3', 'p4', 'exact', 'ray_shooting'):
        row = data['engine'][method]
        assert row['fast']['grasps_per_s'] > 0 and row['reference']['grasps_per_s'] > 0
        assert row['verdict_mismatches'] == 0 and row['compared'] > 0
    assert data['memory']['grasps'] == 50_000 and data['memory']['peak_rss_mb'] > 0
    assert [row['m'] for row in data['growth']['m']] == [4, 8, 12, 16, 24, 32, 48, 64]
    assert [row['n'] for row in data['growth']['n']] == [3, 4, 6, 8, 12, 16, 20]
    assert all(row['epsilon_us'] > 0 for key in 'mn' for row in data['growth'][key])
    for key, cone_edges, compared in (('m12', 12, 100), ('m24', 24, 10)):
        row = data['epsilon'][key]
        assert row['cone_edges'] == cone_edges and row['compared'] == compared
        assert row['fast']['grasps_per_s'] > 0 and row['qhull']['grasps_per_s'] > 0
        assert row['mismatches'] == 0 and 0 < row['force_closure'] < compared
        assert 0 <= row['fallbacks'] <= row['fallback_of']
    figures = data['figures']
    assert figures['epsilon_mismatches'] == 0
    assert figures['epsilon_grasps_per_s'] > 0 and figures['epsilon_speedup_m24'] > 0
    assert 0.0 <= figures['epsilon_fallback_share'] <= 1.0
    assert figures['p3_end_grasps_per_s'] == data['p3_again']['end']['grasps_per_s'] > 0
    assert data['p3_again']['the planner measures']['grasps_per_s'] > 0
    text = (tmp_path / 'bench.md').read_text()
    assert '## Targets' in text and '| `evaluate_batch` p3 |' in text
    assert '| `evaluate_batch` p3 again, at the end of the run' in text
    assert ', before the planner measures ' in text
    assert '| `evaluate_batch` epsilon, m = 24 |' in text and '| epsilon_speedup >= 20' in text


def test_threads_are_pinned(monkeypatch):
    for variable in THREAD_VARIABLES:
        monkeypatch.setenv(variable, '4')       # recorded, so the undo restores the original
        monkeypatch.delenv(variable)
    assert engine.pin_threads(monkeypatch.setenv) is True
    assert all(os.environ[variable] == '1' for variable in THREAD_VARIABLES)
    assert engine.pin_threads(monkeypatch.setenv) is False


def test_pinned_threads_do_not_outlive_their_test():
    # Runs after test_threads_are_pinned: monkeypatch has restored what the process had.
    assert all(os.environ.get(variable) == ORIGINAL_ENVIRONMENT.get(variable)
               for variable in THREAD_VARIABLES)

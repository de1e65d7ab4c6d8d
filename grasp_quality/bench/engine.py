"""
Benchmark the batched engine against the straightforward scipy implementation.

``grasp-quality bench [--out DIR] [--quick]`` measures, in one run on one core
(``OMP_NUM_THREADS=1`` and friends are set before numpy loads), each figure beside its
reference measured in the same run:

* ``evaluate_batch`` throughput for p3, p4, exact and ray_shooting on 100,000 random
  spheroid grasps (4 contacts, m = 12, mu = 0.4), against the per-grasp scipy path
  (``engine='reference'``) on a sample;
* ``evaluate`` latency for one grasp (median of many calls), fast against reference;
* whether the verdicts agree with the reference on every non-marginal grasp of the sample;
* Ferrari-Canny epsilon on the same grasps (:func:`measure_epsilon`): throughput, against
  qhull per grasp (the reference function, as the engine ran it before it had a kernel) at
  m = 12 and m = 24, agreement with qhull and how often the kernel leaves a grasp to it;
* peak resident memory of a 1,000,000-grasp batch (in a fresh subprocess);
* how the cost grows with the cone edges m (4 to 64) and the contacts n (3 to 20);
* optionally the node (``--node``): client round trip against an empty Trigger round
  trip, and throughput for 1,000-grasp messages (from :mod:`.roundtrip`).

It writes ``bench.json`` (every number and the environment; ``figures`` holds the ones the
targets are stated in, :func:`summary_figures`), ``bench.md`` (a table of medians and
ratios, and each target) and ``growth_m.png`` / ``growth_n.png`` to ``--out`` (default
``bench-out/``); the presentation is :mod:`.engine_report`.  Benchmarks are not tests:
nothing here asserts a time.
"""

import json
import os
from pathlib import Path
import platform
import resource
import subprocess
import sys
import time
from typing import Any, Callable, Dict, List, Optional, Sequence

from .engine_report import markdown, plot_growth
from .machine import cpu_name
from .strict_json import to_strict_json
from .timing import latency, rate
from ..dataset.cluster import THREAD_VARIABLES


#: The engine's targets: (figure key, comparison, threshold, unit).
TARGETS = [
    ('p3_grasps_per_s', '>=', 150_000, 'grasps/s'),
    ('p3_speedup', '>=', 700, 'x reference'),
    ('exact_grasps_per_s', '>=', 50_000, 'grasps/s'),
    ('ray_shooting_grasps_per_s', '>=', 50_000, 'grasps/s'),
    ('p4_grasps_per_s', '>=', 25_000, 'grasps/s'),
    ('single_p3_median_us', '<=', 30, 'us'),
    ('single_p3_speedup', '>=', 100, 'x reference (one grasp, median)'),
    ('million_peak_rss_mb', '<', 2048, 'MB'),
    ('verdict_mismatches', '==', 0, 'grasps'),
    ('epsilon_speedup', '>=', 20, 'x qhull per grasp (m = 12)'),
    ('epsilon_speedup_m24', '>=', 100, 'x qhull per grasp (m = 24)'),
    ('epsilon_mismatches', '==', 0, 'grasps (against qhull)'),
]
#: The planner measures' targets, as shares of the same run's p3 rate.
MEASURE_TARGETS = [
    ('robust_p3_per_p3', '>=', 1 / 25,
     'x p3_grasps_per_s (1/25; 100 samples, p3 + exact margin)'),
    ('min_friction_per_p3', '>=', 1 / 10, 'x p3_grasps_per_s (1/10)'),
]
#: The node's targets, measured with ``--node``; rates as shares of the same run's p3 rate.
NODE_TARGETS = [
    ('node_recording_per_p3', '>=', 0.6,
     'x p3_grasps_per_s (1,000-grasp messages from another process, recording on)'),
    ('recording_cost', '<=', 0.05, '(1 - recording on / off)'),
    ('node_roundtrip_ratio', '<=', 1.5, 'x empty Trigger (one grasp, median)'),
    ('client_batch_per_p3', '>=', 0.6,
     'x p3_grasps_per_s (10,000-grasp queries into a BatchResult; Fast DDS with '
     'fastdds_localhost.xml)'),
    ('answer_bytes_per_grasp', '<=', 160, 'bytes (10,000-grasp answer)'),
]


def pin_threads(setenv: Callable[[str, str], None] = os.environ.__setitem__) -> bool:
    """
    Set every thread-count variable to 1; return True when the process must re-execute.

    The variables only take effect before numpy and its BLAS load, so the command line
    re-runs itself once with them set.  ``setenv(name, value)`` sets one (a test passes
    ``monkeypatch.setenv``, which undoes it).
    """
    missing = [v for v in THREAD_VARIABLES if os.environ.get(v) != '1']
    for variable in THREAD_VARIABLES:
        setenv(variable, '1')
    return bool(missing)


def measure_engine(batch: int, sample: int, repeats: int, seed: int,
                   progress: Callable[[str], None]) -> Dict[str, Any]:
    """
    Measure batched throughput and single-grasp latency against the reference.

    Returns
    -------
    dict
        Per method: fast and reference rates, speed-up, verdict mismatches.

    """
    import numpy as np

    from ..core import evaluate, evaluate_batch
    from ..core.random_grasps import spheroid_grasps

    rng = np.random.default_rng(seed)
    points, normals = spheroid_grasps(rng, batch)
    evaluate_batch(points[:64], normals[:64], friction=0.4, method='p3,p4,exact,ray_shooting')
    results: Dict[str, Any] = {}
    for method in ('p3', 'p4', 'exact', 'ray_shooting'):
        progress(f'{method}: fast engine, {batch:,} grasps')
        fast = rate(lambda: evaluate_batch(points, normals, friction=0.4, method=method),
                    batch, repeats)
        progress(f'{method}: scipy reference, {sample:,} grasps')
        reference = rate(lambda: evaluate_batch(points[:sample], normals[:sample],
                                                friction=0.4, method=method,
                                                engine='reference'), sample, 1)
        fast_sample = evaluate_batch(points[:sample], normals[:sample], friction=0.4,
                                     method=(method, 'exact'))
        reference_sample = evaluate_batch(points[:sample], normals[:sample], friction=0.4,
                                          method=(method, 'exact'), engine='reference')
        decided = ~reference_sample.marginal
        mismatches = int((fast_sample.force_closure[decided]
                          != reference_sample.force_closure[decided]).sum())
        results[method] = {
            'fast': fast, 'reference': reference,
            'speedup': fast['grasps_per_s'] / reference['grasps_per_s'],
            'verdict_mismatches': mismatches, 'compared': int(decided.sum()),
            'marginal': int((~decided).sum()),
            'force_closure': int(fast_sample.force_closure.sum())}
    progress('single-grasp latency')
    evaluate(points[0], normals[0], friction=0.4)
    calls = min(batch, 3000)
    results['single_p3'] = {
        'fast': latency(lambda i: evaluate(points[i], normals[i], friction=0.4), calls),
        'reference': latency(lambda i: evaluate(points[i], normals[i], friction=0.4,
                                                engine='reference'), min(calls, 300))}
    results['single_p3']['speedup'] = (results['single_p3']['reference']['median_us']
                                       / results['single_p3']['fast']['median_us'])
    return results


def measure_p3_again(batch: int, repeats: int, seed: int) -> Dict[str, float]:
    """
    Measure ``p3_grasps_per_s`` once more: before a later section, and at the end of the run.

    The figures ``*_per_p3`` divide rates taken minutes apart by the p3 rate taken at the
    start; this host's speed moves within a run, and these p3 rates show by how much, next
    to the rates they are compared with.
    """
    import numpy as np

    from ..core import evaluate_batch
    from ..core.random_grasps import spheroid_grasps

    points, normals = spheroid_grasps(np.random.default_rng(seed), batch)
    return rate(lambda: evaluate_batch(points, normals, friction=0.4, method='p3'), batch,
                repeats)


def _qhull_epsilon(points, normals, friction: float, cone_edges: int):
    """Run the reference epsilon (qhull) grasp by grasp; return (seconds, outcomes)."""
    from ..core import make_grasp, primitive_wrenches
    from ..core.epsilon import epsilon

    start = time.perf_counter()
    outcomes = [epsilon(primitive_wrenches(make_grasp(p, n, friction, cone_edges)))
                for p, n in zip(points, normals)]
    return time.perf_counter() - start, outcomes


def _fallbacks(points, normals, friction: float, cone_edges: int) -> int:
    """Count the grasps the compiled epsilon leaves to qhull (valid, one cone layout)."""
    import numpy as np

    from ..core import batched
    from ..core.kernels import NEEDS_REFERENCE

    friction_array = np.full(points.shape[:2], float(friction))
    origin = np.zeros(points.shape[2])
    _, unit, radius = batched.prepare_group(points, normals, friction_array, cone_edges, -1.0,
                                            origin, 0.0)
    code, _, _, _ = batched.run_group('epsilon', points, unit, friction_array, cone_edges,
                                      origin, radius)
    return int((code == NEEDS_REFERENCE).sum())


def measure_epsilon(batch: int, compared: int, sample_m24: int, repeats: int, seed: int,
                    progress: Callable[[str], None]) -> Dict[str, Any]:
    """
    Measure epsilon's kernel against qhull per grasp, on Fig. 3's grasps (mu = 0.4).

    Parameters
    ----------
    batch : int
        Grasps of the throughput run (m = 12).
    compared : int
        Grasps evaluated both ways at m = 12: agreement, and qhull's rate.
    sample_m24 : int
        Grasps evaluated both ways at m = 24 (qhull costs ~8x more there).
    repeats : int
        Repeats of the throughput run (median).
    seed : int
        Seed of the grasps (those of :func:`measure_engine`).
    progress : callable(str)
        Receives a line per step.

    Returns
    -------
    dict
        ``fast`` (rate), ``qhull`` (rate on ``compared`` grasps), ``speedup``, per m the
        rates and speed-up, ``mismatches`` (verdict, code, marginal flag or value beyond
        1e-9 relative), ``fallbacks`` (grasps left to qhull in the throughput run).

    """
    import numpy as np

    from ..core import evaluate_batch
    from ..core.random_grasps import spheroid_grasps

    points, normals = spheroid_grasps(np.random.default_rng(seed), batch)
    result: Dict[str, Any] = {'friction': 0.4}
    for cone_edges, sample in ((12, compared), (24, sample_m24)):
        evaluate_batch(points[:64], normals[:64], friction=0.4, cone_edges=cone_edges,
                       method='epsilon')
        count = batch if cone_edges == 12 else max(sample, min(batch, 20 * sample))
        progress(f'epsilon m = {cone_edges}: fast engine, {count:,} grasps')
        fast = rate(lambda: evaluate_batch(points[:count], normals[:count], friction=0.4,
                                           cone_edges=cone_edges, method='epsilon'),
                    count, repeats)
        progress(f'epsilon m = {cone_edges}: qhull, {sample:,} grasps')
        seconds, outcomes = _qhull_epsilon(points[:sample], normals[:sample], 0.4, cone_edges)
        qhull = {'median_s': seconds, 'grasps_per_s': sample / seconds, 'grasps': sample,
                 'repeats': 1}
        ours = evaluate_batch(points[:sample], normals[:sample], friction=0.4,
                              cone_edges=cone_edges, method='epsilon')
        mismatches = 0
        for index, outcome in enumerate(outcomes):
            value = float(ours.epsilon[index])
            mismatches += (bool(ours.force_closure[index]) != outcome.force_closure
                           or int(ours.codes['epsilon'][index]) != outcome.code
                           or bool(ours.marginal[index]) != outcome.marginal
                           or abs(value - outcome.value) > 1e-9 * abs(outcome.value))
        result[f'm{cone_edges}'] = {
            'cone_edges': cone_edges, 'fast': fast, 'qhull': qhull,
            'speedup': fast['grasps_per_s'] / qhull['grasps_per_s'],
            'compared': sample, 'mismatches': mismatches,
            'force_closure': int(ours.force_closure.sum()),
            'fallbacks': _fallbacks(points[:count], normals[:count], 0.4, cone_edges),
            'fallback_of': count}
    return result


def measure_growth(counts: Sequence[int], edges: Sequence[int], grasps: int, sample: int,
                   seed: int, progress: Callable[[str], None]) -> Dict[str, List[Dict]]:
    """
    Measure per-grasp p3 cost against m (n = 4) and against n (m = 12), fast and reference.

    Epsilon's kernel is timed on the first eighth of the same grasps, for the node's cost
    model of a query (its ratio to p3).

    Returns
    -------
    dict
        ``{'m': [...], 'n': [...]}``, each row with the fast and reference microseconds of
        p3 and the fast microseconds of epsilon.

    """
    import numpy as np

    from ..core import evaluate_batch
    from ..core.random_grasps import spheroid_grasps

    def row(count: int, cone_edges: int) -> Dict[str, float]:
        points, normals = spheroid_grasps(np.random.default_rng(seed), grasps, count)
        evaluate_batch(points[:8], normals[:8], friction=0.4, cone_edges=cone_edges)
        fast = rate(lambda: evaluate_batch(points, normals, friction=0.4,
                                           cone_edges=cone_edges), grasps, 3)
        reference = rate(lambda: evaluate_batch(points[:sample], normals[:sample],
                                                friction=0.4, cone_edges=cone_edges,
                                                engine='reference'), sample, 1)
        few = max(1, grasps // 8)
        evaluate_batch(points[:8], normals[:8], friction=0.4, cone_edges=cone_edges,
                       method='epsilon')
        epsilon = rate(lambda: evaluate_batch(points[:few], normals[:few], friction=0.4,
                                              cone_edges=cone_edges, method='epsilon'),
                       few, 3)
        return {'n': count, 'm': cone_edges, 'fast_us': 1e6 / fast['grasps_per_s'],
                'reference_us': 1e6 / reference['grasps_per_s'],
                'epsilon_us': 1e6 / epsilon['grasps_per_s']}

    growth: Dict[str, List[Dict]] = {'m': [], 'n': []}
    for cone_edges in edges:
        progress(f'growth: m = {cone_edges}')
        growth['m'].append(row(4, cone_edges))
    for count in counts:
        progress(f'growth: n = {count}')
        growth['n'].append(row(count, 12))
    return growth


def measure_peak_memory(batch: int) -> Dict[str, float]:
    """Evaluate a ``batch``-grasp p3 batch in a fresh process and report its peak RSS."""
    code = (
        'import resource, sys, time, numpy as np\n'
        'from grasp_quality import evaluate_batch\n'
        'from grasp_quality.core.random_grasps import spheroid_grasps\n'
        f'points, normals = spheroid_grasps(np.random.default_rng(1), {batch})\n'
        'before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n'
        'start = time.perf_counter()\n'
        'result = evaluate_batch(points, normals, friction=0.4)\n'
        'elapsed = time.perf_counter() - start\n'
        'peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n'
        'print(before / 1024, peak / 1024, elapsed, int(result.force_closure.sum()))\n')
    output = subprocess.run([sys.executable, '-c', code], check=True, capture_output=True,
                            text=True, env=os.environ).stdout.split()
    before, peak, elapsed, closure = (float(v) for v in output)
    return {'grasps': batch, 'rss_before_mb': before, 'peak_rss_mb': peak,
            'seconds': elapsed, 'grasps_per_s': batch / elapsed,
            'force_closure': int(closure)}


def summary_figures(report: Dict[str, Any]) -> Dict[str, float]:
    """Extract the figures the targets are stated in."""
    engine = report['engine']
    figures = {f'{m}_grasps_per_s': engine[m]['fast']['grasps_per_s']
               for m in ('p3', 'p4', 'exact', 'ray_shooting')}
    figures['p3_speedup'] = engine['p3']['speedup']
    if 'p3_again' in report:
        figures['p3_end_grasps_per_s'] = report['p3_again']['end']['grasps_per_s']
    figures['single_p3_median_us'] = engine['single_p3']['fast']['median_us']
    figures['single_p3_speedup'] = engine['single_p3']['speedup']
    figures['million_peak_rss_mb'] = report['memory']['peak_rss_mb']
    figures['verdict_mismatches'] = sum(engine[m]['verdict_mismatches']
                                        for m in ('p3', 'p4', 'exact', 'ray_shooting'))
    epsilon = report['epsilon']
    figures['epsilon_grasps_per_s'] = epsilon['m12']['fast']['grasps_per_s']
    figures['epsilon_speedup'] = epsilon['m12']['speedup']
    figures['epsilon_speedup_m24'] = epsilon['m24']['speedup']
    figures['epsilon_mismatches'] = epsilon['m12']['mismatches'] + epsilon['m24']['mismatches']
    figures['epsilon_fallback_share'] = (epsilon['m12']['fallbacks']
                                         / epsilon['m12']['fallback_of'])
    if 'label' in report:           # grasp-quality label on 1 and 2 workers
        from .label import label_figures
        figures.update(label_figures(report['label']))
    if 'measures' in report:        # the planner measures beside their references
        from .robustness import speed_figures
        figures.update(speed_figures(report['measures']))
        for name in ('robust_p3', 'min_friction'):
            figures[f'{name}_per_p3'] = (figures[f'{name}_grasps_per_s']
                                         / figures['p3_grasps_per_s'])
    node = report.get('node', {})
    p3 = figures['p3_grasps_per_s']
    if 'recording' in node:
        throughput = node['recording']['throughput']
        on = throughput['with_recording']['burst_grasps_per_second_median']
        off = throughput['without_recording']['burst_grasps_per_second_median']
        figures['node_recording_grasps_per_s'] = on
        figures['node_recording_per_p3'] = on / p3
        figures['recording_cost'] = 1.0 - on / off
    if 'roundtrip' in node:
        figures['node_roundtrip_ratio'] = node['roundtrip']['roundtrip']['ratio_median']
        if 'client_batch' in node['roundtrip']:
            batch_rate = node['roundtrip']['client_batch']['grasps_per_second']
            figures['client_batch_grasps_per_s'] = batch_rate
            figures['client_batch_per_p3'] = batch_rate / p3
        largest = max(node['roundtrip']['throughput'], key=lambda row: row['grasps_per_message'])
        figures['answer_bytes_per_grasp'] = largest['answer_bytes_per_grasp']
    return figures


def run(out: Path, quick: bool = False, node: bool = False, seed: int = 2008,
        progress: Optional[Callable[[str], None]] = None,
        label: bool = False) -> Dict[str, Any]:
    """
    Run every measurement and write bench.json, bench.md and the growth plots.

    Parameters
    ----------
    out : pathlib.Path
        Output directory (created).
    quick : bool
        Smaller batches and samples (a smoke run, not for reporting).
    node : bool
        Also measure the ROS node (starts it in subprocesses).
    seed : int
        Seed of the random grasps.
    progress : callable(str), optional
        Receives a line per step.
    label : bool
        Also measure ``grasp-quality label`` (:mod:`.label`, 5,000,000 grasps).

    Returns
    -------
    dict
        The report written to bench.json.

    """
    progress = progress or (lambda text: print(text, file=sys.stderr, flush=True))
    out.mkdir(parents=True, exist_ok=True)
    batch, sample, memory_batch = ((5_000, 100, 50_000) if quick
                                   else (100_000, 500, 1_000_000))
    started = time.perf_counter()
    report: Dict[str, Any] = {
        'parameters': {'batch': batch, 'reference_sample': sample, 'seed': seed,
                       'contacts': 4, 'cone_edges': 12, 'friction': 0.4, 'quick': quick},
        'environment': {'cpu': cpu_name(),
                        'python': platform.python_version(),
                        'threads': {v: os.environ.get(v) for v in THREAD_VARIABLES}},
    }
    report['engine'] = measure_engine(batch, sample, 1 if quick else 3, seed, progress)
    report['epsilon'] = measure_epsilon(batch, 100 if quick else 2000, 10 if quick else 40,
                                        1 if quick else 3, seed, progress)
    progress(f'peak memory of a {memory_batch:,}-grasp batch (subprocess)')
    report['memory'] = measure_peak_memory(memory_batch)
    report['growth'] = measure_growth(
        (3, 4, 6, 8, 12, 16, 20), (4, 8, 12, 16, 24, 32, 48, 64),
        500 if quick else 4000, 20 if quick else 60, seed, progress)
    again = report['p3_again'] = {}

    def p3_again(before: str) -> None:
        progress(f'p3 again, {batch:,} grasps, before {before}: how far the host has moved')
        again[before] = measure_p3_again(batch, 1 if quick else 3, seed)

    from . import robustness        # imports numpy: only once the threads are pinned
    p3_again('the planner measures')
    report['measures'] = robustness.measure_speed(quick, seed, progress)
    if node:
        p3_again('the node')
        report['node'] = _measure_node(progress)
    from . import label as label_bench
    if label:
        p3_again('label')
        report['label'] = label_bench.measure_label(
            50_000 if quick else label_bench.GRASPS, progress=progress)
    p3_again('end')
    report['plots'] = plot_growth(report['growth'], out)
    report['figures'] = summary_figures(report)
    report['seconds'] = time.perf_counter() - started
    report['self_peak_rss_mb'] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    (out / 'bench.json').write_text(to_strict_json(report, indent=2))
    (out / 'bench.md').write_text(markdown(report, TARGETS + MEASURE_TARGETS
                                           + robustness.SPEED_TARGETS
                                           + NODE_TARGETS + label_bench.LABEL_TARGETS))
    return report


def _measure_node(progress: Callable[[str], None]) -> Dict[str, Any]:
    """Measure the node: :mod:`.roundtrip` and :mod:`.recording_overhead`, in subprocesses."""
    from . import recording_overhead, roundtrip
    result: Dict[str, Any] = {'rows': []}
    progress('node: round trip against an empty Trigger, throughput by message size')
    path = Path(os.environ.get('TMPDIR', '/tmp')) / f'gq-roundtrip-{os.getpid()}.json'
    status = roundtrip.main(['--out', str(path)])
    if status != 0 or not path.exists():
        result['error'] = f'roundtrip exited {status}'
    else:
        result['roundtrip'] = json.loads(path.read_text())
        rt = result['roundtrip']['roundtrip']
        rounds = ', '.join(f'{r:.2f}' for r in rt.get('round_ratios_median', ()))
        result['rows'].append(
            f"| node, one grasp, client round trip (median, interleaved; {rt.get('rounds', 1)} "
            f"rounds, each {rounds}) | {rt['evaluate']['median_us']:,.0f} us | empty Trigger "
            f"{rt['trigger']['median_us']:,.0f} us | {rt['ratio_median']:.2f}x |")
    progress('node: 1,000-grasp messages with and without recording, and a SIGKILL')
    path = path.with_name(f'gq-recording-{os.getpid()}.json')
    recording = recording_overhead.run(path, rounds=4, progress=progress)
    result['recording'] = recording
    off = recording['throughput']['without_recording']['burst_grasps_per_second_median']
    on = recording['throughput']['with_recording']['burst_grasps_per_second_median']
    result['rows'].append(
        f'| node, 1,000-grasp messages from another process, recording on | {on:,.0f} '
        f'grasps/s | recording off {off:,.0f} grasps/s | {on / off:.2f}x |')
    return result

"""
Reproduce the paper's experiments (Fig. 2, Fig. 3, Table I, Fig. 5) and report them honestly.

``grasp-quality bench paper [--out DIR] [--quick]`` (or ``python -m
grasp_quality.bench.paper``) runs, deterministically (fixed seeds), on one thread:

* **Fig. 2**: run time against the cone sides m = 4..40 for the paper's 4-contact example
  (CONVENTIONS.md) at mu = 0.5 (force closure) and mu = 0.3 (not), for Alg. 1 (p3), Alg. 2
  (p4) and ray shooting, on the per-grasp path (``engine='reference'``: one scipy
  ``linprog`` per LP) and on the batched engine (one ``evaluate`` call, and amortised over
  a batch of copies);
* **Fig. 3**: 1,000 random 4-contact grasps on the spheroid (2, 1, 1), mu = 0.4, m = 12:
  epsilon against Q_P3 for the force-closure grasps with Spearman's rank correlation, and
  the total time of Alg. 1, ray shooting and the convex hull beside the paper's;
* **Table I**: grasps on six objects (:mod:`.objects`) made by the Barrett-like hand of
  :mod:`.barrett` from 200 random starting postures each, mu = 1.0, m = 12, timed;
* **Agreement**: for every data set, how many grasps each method calls force closure, and
  its agreement with the exact test;
* **Fig. 5**: epsilon of the best grasps by Q_P3 on each object, and a picture of the best.

It writes ``paper.md``, ``paper.json``, CSV files of the raw numbers and PNG figures to the
output directory (default ``docs/results/``).  ``quick=True`` runs a reduced version of
every section (a smoke test; its numbers are not for reporting).
"""

import csv
import json
import math
import os
from pathlib import Path
import platform
import sys
import time
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from .engine import pin_threads, THREAD_VARIABLES

#: Seed of every random draw of the benchmark.
SEED = 2008

#: Headings of paper.md, in order (the tests check that each is present).
SECTIONS = (
    '## Summary',
    '## Set-up',
    '## Fig. 2: run time against the number of cone sides',
    '## Fig. 3: Q_P3 against epsilon on 1,000 spheroid grasps',
    '## Table I: grasps made by a Barrett-like hand on six objects',
    '## Agreement with the exact test',
    '## Fig. 5: good grasps',
    '## The hand model and the objects',
    '## Where our results differ from the paper, and why',
    '## Files',
)

#: The paper's own numbers (Pentium-M 1.7 GHz laptop, Linux).
PAPER = {
    'fig3_seconds': {'p3': 0.735, 'ray_shooting': 0.858, 'epsilon': 94.141},
    'table1': {
        'sphere': (209, 0.179, 0.244, 32.879),
        'cube': (347, 0.263, 0.360, 29.740),
        'cylinder': (409, 0.327, 0.407, 38.169),
        'glass': (533, 0.485, 0.608, 67.604),
        'flask': (565, 0.470, 0.609, 66.287),
        'lamp': (578, 0.534, 0.677, 68.296),
    },
    'fig5': [(0.875, 0.604), (0.741, 0.492), (1.960, 0.302), (1.430, 0.347),
             (1.120, 0.379), (1.724, 0.308)],
}

METHODS = ('p3', 'p4', 'exact', 'ray_shooting', 'epsilon')
LABELS = {'p3': 'Alg. 1 (CA, Q_P3)', 'p4': 'Alg. 2 (Q_P4)', 'exact': 'exact LP',
          'ray_shooting': 'ray shooting (RS)', 'epsilon': 'convex hull (CH, epsilon)'}
ENGINE_NAMES = {'reference': 'per-grasp path', 'fast': 'batched engine'}

Progress = Callable[[str], None]


def _settings(quick: bool) -> Dict[str, Any]:
    """Sizes of every experiment, full or reduced."""
    if quick:
        return {'fig2_m': [4, 12, 20], 'fig2_reference_calls': 3, 'fig2_single_calls': 20,
                'fig2_batch': 50, 'fig2_batch_repeats': 1, 'fig3_grasps': 60,
                'postures': 8, 'backoffs': 1, 'repeats_fast': 1, 'repeats_reference': 1,
                'best_grasps': 2}
    return {'fig2_m': list(range(4, 41, 2)), 'fig2_reference_calls': 25,
            'fig2_single_calls': 200, 'fig2_batch': 1000, 'fig2_batch_repeats': 5,
            'fig3_grasps': 1000, 'postures': 200, 'backoffs': 2, 'repeats_fast': 5,
            'repeats_reference': 3, 'best_grasps': 5}


def _median(values: Sequence[float]) -> float:
    return float(np.median(np.asarray(values, dtype=np.float64)))


def _cpu_name() -> str:
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _environment() -> Dict[str, Any]:
    import numba
    import scipy
    return {'cpu': _cpu_name(), 'cores': os.cpu_count(), 'python': platform.python_version(),
            'numpy': np.__version__, 'scipy': scipy.__version__, 'numba': numba.__version__,
            'platform': platform.platform(),
            'threads': {v: os.environ.get(v) for v in THREAD_VARIABLES}}


# --------------------------------------------------------------------------- evaluation

def _evaluate_set(points, normals, friction: float, normal_direction: str,
                  repeats: Dict[str, Dict[str, int]], progress: Progress, label: str
                  ) -> Dict[str, Any]:
    """
    Evaluate a data set with every method on both engines, timing each call.

    Returns
    -------
    dict
        ``seconds[engine][method]`` (median of the repeats), ``runs`` (every repeat),
        ``verdicts[engine][method]`` and ``values[method]`` (batched engine) as arrays,
        ``marginal`` (any method, any engine).

    """
    from ..core import evaluate_batch
    from ..core.results import VALUE_FIELDS

    count = len(points)
    seconds: Dict[str, Dict[str, float]] = {}
    runs: Dict[str, Dict[str, List[float]]] = {}
    verdicts: Dict[str, Dict[str, np.ndarray]] = {}
    values: Dict[str, np.ndarray] = {}
    reasons: Dict[str, List[str]] = {}
    marginal = np.zeros(count, dtype=bool)
    for engine in ('fast', 'reference'):
        seconds[engine], runs[engine], verdicts[engine] = {}, {}, {}
        for method in METHODS:
            progress(f'{label}: {method}, {ENGINE_NAMES[engine]}, {count} grasps')
            if engine == 'fast' and method != 'epsilon':
                evaluate_batch(points[:4], normals[:4], friction, 12, method,
                               normal_direction)
            times = []
            for _ in range(max(1, repeats[engine][method])):
                start = time.perf_counter()
                result = evaluate_batch(points, normals, friction, 12, method,
                                        normal_direction, engine=engine)
                times.append(time.perf_counter() - start)
            seconds[engine][method] = _median(times)
            runs[engine][method] = times
            verdicts[engine][method] = result.force_closure.copy()
            marginal |= result.marginal
            if engine == 'fast':
                values[method] = getattr(result, VALUE_FIELDS[method]).copy()
                reasons[method] = list(result.reasons[method])
    return {'grasps': count, 'seconds': seconds, 'runs': runs, 'verdicts': verdicts,
            'values': values, 'reasons': reasons, 'marginal': marginal}


def _repeats(settings: Dict[str, Any]) -> Dict[str, Dict[str, int]]:
    """Repeats per engine and method: the headline methods more, epsilon once."""
    fast = {m: settings['repeats_fast'] for m in METHODS}
    reference = dict.fromkeys(METHODS, 1)
    for method in ('p3', 'ray_shooting'):
        reference[method] = settings['repeats_reference']
    fast['epsilon'] = 1
    return {'fast': fast, 'reference': reference}


def agreement(name: str, data: Dict[str, Any]) -> List[Dict[str, Any]]:
    """
    Compare every method's verdicts with the exact test's on one data set.

    Parameters
    ----------
    name : str
        Data set name.
    data : dict
        From the evaluation: ``verdicts[engine][method]`` (B,) bool arrays and
        ``marginal`` (B,).

    Returns
    -------
    list of dict
        One row per method: grasps, force_closure (count), agree, false_positive and
        false_negative (non-marginal grasps), marginal_disagree, marginal (count) and
        engine_mismatch (non-marginal grasps where the two engines disagree).

    """
    fast = data['verdicts']['fast']
    reference = data['verdicts']['reference']
    marginal = np.asarray(data['marginal'], dtype=bool)
    exact = fast['exact']
    rows = []
    for method in METHODS:
        verdict = fast[method]
        wrong = verdict != exact
        rows.append({
            'data_set': name, 'method': method, 'grasps': int(verdict.size),
            'force_closure': int(verdict.sum()), 'exact_force_closure': int(exact.sum()),
            'agree': int((~wrong).sum()),
            'false_positive': int((verdict & ~exact & ~marginal).sum()),
            'false_negative': int((~verdict & exact & ~marginal).sum()),
            'marginal_disagree': int((wrong & marginal).sum()),
            'marginal': int(marginal.sum()),
            'engine_mismatch': int(((verdict != reference[method]) & ~marginal).sum()),
        })
    return rows


def disagreements(name: str, data: Dict[str, Any]) -> List[Dict[str, Any]]:
    """
    List the non-marginal grasps where a method's verdict differs from the exact test's.

    Returns
    -------
    list of dict
        data_set, index, method, its verdict, its reason and the exact test's reason.

    """
    fast = data['verdicts']['fast']
    marginal = np.asarray(data['marginal'], dtype=bool)
    rows = []
    for method in METHODS:
        for index in np.flatnonzero((fast[method] != fast['exact']) & ~marginal).tolist():
            rows.append({'data_set': name, 'index': index, 'method': method,
                         'force_closure': bool(fast[method][index]),
                         'reason': data['reasons'][method][index],
                         'exact_reason': data['reasons']['exact'][index]})
    return rows


# --------------------------------------------------------------------------- Fig. 2

def measure_fig2(settings: Dict[str, Any], progress: Progress) -> Dict[str, Any]:
    """
    Time Alg. 1, Alg. 2 and ray shooting on the paper's Fig. 2 grasp against m.

    Returns
    -------
    dict
        ``rows``: one per (mu, m, method) with the per-grasp path median (us), the batched
        engine's single-call median and its amortised per-grasp time in a batch; the
        verdicts; ``sets``: the per-case data for the agreement table.

    """
    from ..core import evaluate, evaluate_batch
    from ..core.fig2 import FIG2_INWARD, FIG2_POINTS

    rows = []
    sets = {}
    for friction in (0.5, 0.3):
        progress(f'Fig. 2: mu = {friction}')
        per_m = {e: {m: [] for m in METHODS} for e in ('fast', 'reference')}
        reasons: Dict[str, List[str]] = {m: [] for m in METHODS}
        marginal = []
        for cone_edges in settings['fig2_m']:
            flags = False
            for engine in ('fast', 'reference'):
                result = evaluate(FIG2_POINTS, FIG2_INWARD, friction, cone_edges,
                                  'exact,p3,p4,ray_shooting,epsilon', 'inward', engine=engine)
                flags |= result.marginal
                for method in METHODS:
                    per_m[engine][method].append(result.verdicts[method])
                    if engine == 'fast':
                        reasons[method].append(result.reasons[method])
            marginal.append(flags)
            batch = settings['fig2_batch']
            points = np.ascontiguousarray(np.broadcast_to(FIG2_POINTS, (batch, 4, 3)))
            normals = np.ascontiguousarray(np.broadcast_to(FIG2_INWARD, (batch, 4, 3)))
            for method in ('p3', 'p4', 'ray_shooting'):
                samples = {}
                for engine, calls in (('reference', settings['fig2_reference_calls']),
                                      ('fast', settings['fig2_single_calls'])):
                    evaluate(FIG2_POINTS, FIG2_INWARD, friction, cone_edges, method,
                             'inward', engine=engine)
                    times = []
                    for _ in range(calls):
                        start = time.perf_counter()
                        result = evaluate(FIG2_POINTS, FIG2_INWARD, friction, cone_edges,
                                          method, 'inward', engine=engine)
                        times.append(time.perf_counter() - start)
                    samples[engine] = times
                evaluate_batch(points[:2], normals[:2], friction, cone_edges, method, 'inward')
                batch_times = []
                for _ in range(settings['fig2_batch_repeats']):
                    start = time.perf_counter()
                    evaluate_batch(points, normals, friction, cone_edges, method, 'inward')
                    batch_times.append((time.perf_counter() - start) / batch)
                rows.append({
                    'mu': friction, 'm': cone_edges, 'method': method,
                    'force_closure': bool(result.force_closure),
                    'reference_us': _median(samples['reference']) * 1e6,
                    'reference_calls': len(samples['reference']),
                    'single_fast_us': _median(samples['fast']) * 1e6,
                    'single_fast_calls': len(samples['fast']),
                    'batched_us': _median(batch_times) * 1e6, 'batch': batch,
                    'batch_repeats': len(batch_times)})
        sets[f'Fig. 2 example, mu = {friction}'] = {
            'verdicts': {e: {m: np.array(v) for m, v in per_m[e].items()}
                         for e in per_m},
            'reasons': reasons, 'marginal': np.array(marginal)}
    return {'rows': rows, 'sets': sets, 'm': list(settings['fig2_m'])}


# --------------------------------------------------------------------------- Fig. 3

def measure_fig3(settings: Dict[str, Any], progress: Progress) -> Dict[str, Any]:
    """
    Evaluate the paper's Fig. 3 data set (random spheroid grasps) with every method.

    Returns
    -------
    dict
        Timings per engine and method, Spearman's rho of (Q_P3, epsilon) over the
        force-closure grasps, and the evaluation data.

    """
    from scipy.stats import spearmanr

    from ..core.random_grasps import spheroid_grasps

    points, normals = spheroid_grasps(np.random.default_rng(SEED), settings['fig3_grasps'])
    data = _evaluate_set(points, normals, 0.4, 'outward', _repeats(settings), progress,
                         'Fig. 3')
    closure = data['verdicts']['fast']['exact']
    q_p3 = data['values']['p3'][closure]
    eps = data['values']['epsilon'][closure]
    rho, p_value = (spearmanr(q_p3, eps) if closure.sum() >= 3 else (math.nan, math.nan))
    return {'data': data, 'spearman_rho': float(rho), 'spearman_p': float(p_value),
            'force_closure': int(closure.sum())}


# --------------------------------------------------------------------------- Table I

def measure_table1(settings: Dict[str, Any], progress: Progress) -> Dict[str, Any]:
    """
    Generate hand grasps on the six objects and evaluate them with every method.

    Returns
    -------
    dict
        Per object: the surface, its grasps, the evaluation data, generation time and
        Spearman's rho over its force-closure grasps.

    """
    from scipy.stats import spearmanr

    from .barrett import BarrettHand, generate_grasps, grasp_arrays
    from .objects import paper_objects

    hand = BarrettHand()
    objects = []
    for index, surface in enumerate(paper_objects()):
        progress(f'Table I: {surface.name}: {settings["postures"]} postures')
        start = time.perf_counter()
        grasps = generate_grasps(surface, settings['postures'], seed=SEED + 1 + index,
                                 hand=hand, backoffs=settings['backoffs'])
        generation = time.perf_counter() - start
        points, normals = grasp_arrays(grasps)
        data = _evaluate_set(points, normals, 1.0, 'outward', _repeats(settings), progress,
                             f'Table I, {surface.name}')
        closure = data['verdicts']['fast']['exact']
        rho = (float(spearmanr(data['values']['p3'][closure],
                               data['values']['epsilon'][closure])[0])
               if closure.sum() >= 3 else math.nan)
        objects.append({'surface': surface, 'grasps': grasps, 'data': data,
                        'generation_s': generation, 'spearman_rho': rho})
    return {'hand': hand, 'objects': objects}


def good_grasps(table1: Dict[str, Any], best: int) -> List[Dict[str, Any]]:
    """
    Pick the best grasps by Q_P3 on each object and check epsilon > 0.1 (Fig. 5).

    Returns
    -------
    list of dict
        Per object: the best ``best`` grasps (rank, index, q_p3, epsilon, contacts, links)
        and the share of force-closure grasps with epsilon > 0.1.

    """
    rows = []
    for item in table1['objects']:
        data = item['data']
        q_p3 = data['values']['p3']
        eps = data['values']['epsilon']
        closure = data['verdicts']['fast']['exact']
        order = [int(i) for i in np.argsort(q_p3, kind='stable') if np.isfinite(q_p3[i])]
        picked = []
        for rank, index in enumerate(order[:best]):
            grasp = item['grasps'][index]
            picked.append({'rank': rank + 1, 'index': index, 'q_p3': float(q_p3[index]),
                           'epsilon': float(eps[index]), 'n': grasp.n_contacts,
                           'links': list(grasp.links), 'posture': grasp.posture,
                           'iteration': grasp.iteration})
        rows.append({'object': item['surface'].name, 'best': picked,
                     'force_closure': int(closure.sum()),
                     'epsilon_above_0_1': int((eps[closure] > 0.1).sum()),
                     'best_above_0_1': bool(picked) and picked[0]['epsilon'] > 0.1,
                     'all_best_above_0_1': bool(picked) and all(p['epsilon'] > 0.1
                                                                for p in picked)})
    return rows


# --------------------------------------------------------------------------- plots

def _pyplot():
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    return plt


def plot_fig2(fig2: Dict[str, Any], out: Path) -> List[str]:
    """Plot run time against m, one PNG per case (per-grasp path and batched engine)."""
    plt = _pyplot()
    if plt is None:
        return []
    written = []
    styles = {'p3': ('o', 'C0'), 'p4': ('s', 'C1'), 'ray_shooting': ('^', 'C2')}
    for friction, tag, title in ((0.5, 'fig2a_mu05', '(a) force closure, mu = 0.5'),
                                 (0.3, 'fig2b_mu03', '(b) not force closure, mu = 0.3')):
        figure, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8))
        for method, (marker, colour) in styles.items():
            rows = [r for r in fig2['rows'] if r['mu'] == friction and r['method'] == method]
            m = [r['m'] for r in rows]
            left.plot(m, [r['reference_us'] / 1e3 for r in rows], marker=marker,
                      color=colour, label=LABELS[method])
            right.plot(m, [r['batched_us'] for r in rows], marker=marker, color=colour,
                       label=f'{LABELS[method]}, in a batch')
            right.plot(m, [r['single_fast_us'] for r in rows], marker=marker, color=colour,
                       linestyle='--', markerfacecolor='none',
                       label=f'{LABELS[method]}, one call')
        left.set_title('per-grasp path (scipy linprog per LP)', fontsize=9)
        left.set_ylabel('time per grasp [ms]')
        right.set_title('batched engine (compiled simplex)', fontsize=9)
        right.set_ylabel('time per grasp [us]')
        right.set_yscale('log')
        for axes in (left, right):
            axes.set_xlabel('cone sides m')
            axes.grid(True, which='both', alpha=0.3)
        left.legend(fontsize=7)
        right.legend(fontsize=6, ncol=2)
        figure.suptitle(f'Fig. 2 {title}: 4-contact example of Liu [13]', fontsize=10)
        figure.tight_layout()
        path = out / f'{tag}.png'
        figure.savefig(path, dpi=90)
        plt.close(figure)
        written.append(path.name)
    return written


def plot_fig3(fig3: Dict[str, Any], out: Path) -> List[str]:
    """Scatter epsilon against Q_P3 for the force-closure grasps of Fig. 3."""
    plt = _pyplot()
    if plt is None:
        return []
    data = fig3['data']
    closure = data['verdicts']['fast']['exact']
    figure, axes = plt.subplots(figsize=(5.5, 4))
    axes.scatter(data['values']['p3'][closure], data['values']['epsilon'][closure], s=8,
                 alpha=0.6)
    axes.set_xscale('log')
    axes.set_xlabel('Q_P3 (Alg. 1; lower is better)')
    axes.set_ylabel('epsilon (largest L1 ball, qhull)')
    axes.set_title(f"{int(closure.sum())} force-closure grasps of {data['grasps']}; "
                   f"Spearman rho = {fig3['spearman_rho']:.3f}", fontsize=9)
    axes.grid(True, which='both', alpha=0.3)
    figure.tight_layout()
    path = out / 'fig3_qp3_epsilon.png'
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return [path.name]


def _cone_lines(point: np.ndarray, normal: np.ndarray, friction: float, edges: int,
                length: float) -> List[np.ndarray]:
    """Edges and rim of a friction cone drawn outside the object (apex at the contact)."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, normal)
    x /= np.linalg.norm(x)
    y = np.cross(normal, x)
    angle = 2.0 * math.pi * np.arange(edges + 1) / edges
    rim = point + length * (normal + friction * (np.cos(angle)[:, None] * x
                                                 + np.sin(angle)[:, None] * y)) / math.hypot(
        1.0, friction)
    return [np.stack([point, r]) for r in rim[:-1]] + [rim]


def plot_fig5(table1: Dict[str, Any], good: List[Dict[str, Any]], out: Path) -> List[str]:
    """Draw the best grasp (by Q_P3) on each object: object, hand, contacts, normals, cones."""
    plt = _pyplot()
    if plt is None:
        return []
    figure = plt.figure(figsize=(12, 7.6))
    hand = table1['hand']
    for panel, (item, row) in enumerate(zip(table1['objects'], good)):
        axes = figure.add_subplot(2, 3, panel + 1, projection='3d')
        surface = item['surface']
        for line in surface.wireframe():
            axes.plot(line[:, 0], line[:, 1], line[:, 2], color='0.6', linewidth=0.5)
        extent = [surface.bounding_radius]
        if row['best']:
            best = row['best'][0]
            grasp = item['grasps'][best['index']]
            size = 0.3 * surface.bounding_radius
            for finger in grasp.finger_polylines(hand):
                axes.plot(finger[:, 0], finger[:, 1], finger[:, 2], color='C0', linewidth=2)
                extent.append(float(np.abs(finger).max()))
            frame = grasp.palm_frame
            angle = np.linspace(0.0, 2.0 * math.pi, 41)
            rim = grasp.palm_centre + hand.palm_radius * (
                np.cos(angle)[:, None] * frame[0] + np.sin(angle)[:, None] * frame[1])
            axes.plot(rim[:, 0], rim[:, 1], rim[:, 2], color='C0', linewidth=1)
            extent.append(float(np.abs(rim).max()))
            for point, normal in zip(grasp.points, grasp.normals):
                for line in _cone_lines(point, normal, 1.0, 12, size):
                    axes.plot(line[:, 0], line[:, 1], line[:, 2], color='C1', linewidth=0.6)
                tip = point + size * 1.3 * normal
                axes.plot([point[0], tip[0]], [point[1], tip[1]], [point[2], tip[2]],
                          color='C3', linewidth=1.2)
            axes.scatter(grasp.points[:, 0], grasp.points[:, 1], grasp.points[:, 2],
                         color='C3', s=18, depthshade=False)
            title = (f"{surface.name}: n = {best['n']}, Q_P3 = {best['q_p3']:.3f}, "
                     f"eps = {best['epsilon']:.3f}")
        else:
            title = f'{surface.name}: no force-closure grasp'
        half = 1.05 * max(extent)
        axes.set_xlim(-half, half)
        axes.set_ylim(-half, half)
        axes.set_zlim(-half, half)
        axes.set_box_aspect((1, 1, 1))
        axes.set_title(title, fontsize=8)
        axes.tick_params(labelsize=5)
    figure.suptitle('Fig. 5: best grasp by Q_P3 on each object (mu = 1.0, m = 12): hand '
                    '(blue), contacts and outward normals (red), friction cones (orange)',
                    fontsize=9)
    figure.tight_layout()
    path = out / 'fig5_best_grasps.png'
    figure.savefig(path, dpi=80)
    plt.close(figure)
    return [path.name]


# --------------------------------------------------------------------------- report

def _seconds_table(data: Dict[str, Any]) -> Dict[str, Dict[str, float]]:
    return {engine: dict(data['seconds'][engine]) for engine in data['seconds']}


def summarise(report: Dict[str, Any], fig2: Dict[str, Any], fig3: Dict[str, Any],
              table1: Dict[str, Any], good: List[Dict[str, Any]]) -> Dict[str, Any]:
    """Fill ``report`` with the JSON-ready numbers of every section; return it."""
    report['fig2'] = {'rows': fig2['rows'], 'm': fig2['m']}
    report['fig3'] = {
        'grasps': fig3['data']['grasps'], 'force_closure': fig3['force_closure'],
        'spearman_rho': fig3['spearman_rho'], 'spearman_p': fig3['spearman_p'],
        'seconds': _seconds_table(fig3['data']), 'runs': fig3['data']['runs'],
        'paper_seconds': PAPER['fig3_seconds']}
    rows = []
    for item in table1['objects']:
        name = item['surface'].name
        data = item['data']
        paper = PAPER['table1'][name]
        rows.append({
            'object': name, 'description': item['surface'].description,
            'grasps': data['grasps'], 'paper_grasps': paper[0],
            'force_closure': int(data['verdicts']['fast']['exact'].sum()),
            'seconds': _seconds_table(data), 'runs': data['runs'],
            'paper_seconds': {'p3': paper[1], 'ray_shooting': paper[2], 'epsilon': paper[3]},
            'generation_s': item['generation_s'], 'spearman_rho': item['spearman_rho'],
            'contacts_histogram': {str(n): int(c) for n, c in zip(*np.unique(
                [g.n_contacts for g in item['grasps']], return_counts=True))}})
    report['table1'] = rows
    sets = dict(fig2['sets'])
    sets[f"Fig. 3 spheroid, {fig3['data']['grasps']} grasps"] = fig3['data']
    for item in table1['objects']:
        sets[f"Table I {item['surface'].name}"] = item['data']
    report['agreement'] = [row for name, data in sets.items()
                           for row in agreement(name, data)]
    report['disagreements'] = [row for name, data in sets.items()
                               for row in disagreements(name, data)]
    report['fig5'] = {'objects': good, 'paper': PAPER['fig5']}
    report['claims'] = claims(report)
    return report


def claims(report: Dict[str, Any]) -> List[Dict[str, Any]]:
    """
    Decide which of the paper's claims held in this run, from the numbers.

    Returns
    -------
    list of dict
        ``claim``, ``held`` (per engine where it applies) and ``evidence``.

    """
    out = []
    fig3 = report['fig3']['seconds']
    table = report['table1']

    def faster(engine: str, a: str, b: str) -> Tuple[bool, float, int]:
        ratios = [row['seconds'][engine][b] / row['seconds'][engine][a] for row in table]
        ratios.append(fig3[engine][b] / fig3[engine][a])
        wins = sum(r > 1.0 for r in ratios)
        return wins == len(ratios), _median(ratios), wins

    for other, text, short in (('ray_shooting', 'ray shooting', 'RS'),
                               ('epsilon', 'the convex hull', 'CH')):
        held = {}
        evidence = []
        for engine in ('reference', 'fast'):
            ok, ratio, wins = faster(engine, 'p3', other)
            held[engine] = ok
            evidence.append(f'{ENGINE_NAMES[engine]}: {short} / CA time ratio '
                            f'{fig3[engine][other] / fig3[engine]["p3"]:.2f} on Fig. 3, '
                            f'median {ratio:.2f} over the {len(table) + 1} data sets (Alg. 1 '
                            f'faster on {wins})')
        paper_ratios = [p[2 if other == 'ray_shooting' else 3] / p[1]
                        for p in PAPER['table1'].values()]
        paper_ratios.append(PAPER['fig3_seconds'][other] / PAPER['fig3_seconds']['p3'])
        evidence.append(f'the paper: {min(paper_ratios):.2f} to {max(paper_ratios):.2f}')
        out.append({'claim': f'Alg. 1 tests force closure faster than {text} (Fig. 3, '
                             'Table I)', 'held': held, 'evidence': '; '.join(evidence)})
    rho = report['fig3']['spearman_rho']
    p_value = report['fig3']['spearman_p']
    out.append({'claim': 'Minimising Q_P3 maximises epsilon (Fig. 3)',
                'held': {'any': bool(rho < 0 and p_value < 0.01)},
                'evidence': f'Spearman rho(Q_P3, epsilon) = {rho:.3f} (p = {p_value:.2g}) '
                            f'over the {report["fig3"]["force_closure"]} force-closure '
                            f'grasps: a {_strength(rho)} monotone decreasing relation'})
    object_rho = [r['spearman_rho'] for r in table]
    out.append({'claim': 'Not claimed by the paper: the same on the Table I hand grasps '
                         '(mu = 1.0)',
                'held': {'any': all(r < 0 for r in object_rho)},
                'evidence': 'Spearman rho over the force-closure grasps of each object: '
                            + ', '.join(f"{r['object']} {r['spearman_rho']:+.2f}"
                                        for r in table)})
    rows = report['fig2']['rows']
    fig2_claims = (
        (0.5, 'p4', 'Fig. 2(a), force closure: Alg. 2 takes more time than Alg. 1', 'more'),
        (0.5, 'ray_shooting', 'Fig. 2(a), force closure: Alg. 1 is faster than ray shooting',
         'more'),
        (0.3, 'p4', 'Fig. 2(b), not force closure: Alg. 1 and Alg. 2 take the same time',
         'same'),
        (0.3, 'ray_shooting', 'Fig. 2(b), not force closure: ray shooting takes more time '
                              'than Alg. 1', 'more'))
    for friction, other, claim, kind in fig2_claims:
        held = {}
        evidence = []
        for engine, column in (('reference', 'reference_us'), ('fast', 'batched_us')):
            time_of = {m: np.array([r[column] for r in rows
                                    if r['mu'] == friction and r['method'] == m])
                       for m in ('p3', other)}
            ratios = time_of[other] / time_of['p3']
            ratio = _median(ratios)
            held[engine] = bool(abs(ratio - 1.0) < 0.2 if kind == 'same' else ratio > 1.0)
            evidence.append(f'{ENGINE_NAMES[engine]}: {LABELS[other]} / Alg. 1 time, median '
                            f'over m {ratio:.2f} (range {ratios.min():.2f}-'
                            f'{ratios.max():.2f})')
        out.append({'claim': claim, 'held': held, 'evidence': '; '.join(evidence)})
    good = report['fig5']['objects']
    failed = [g['object'] for g in good if not g['best_above_0_1']]
    evidence = f'the best grasp by Q_P3 has epsilon > 0.1 on {len(good) - len(failed)} of ' \
               f'{len(good)} objects'
    if failed:
        evidence += f" (not on {', '.join(failed)})"
    ranked = [b for g in good for b in g['best']]
    evidence += (f'; of the {len(ranked)} best ({len(ranked) // max(1, len(good))} per '
                 f"object), {sum(b['epsilon'] > 0.1 for b in ranked)} have epsilon > 0.1")
    out.append({'claim': 'The best grasp found on each object (by Q_P3) has epsilon > 0.1 '
                         '(Fig. 5)', 'held': {'any': not failed}, 'evidence': evidence})
    return out


def _strength(rho: float) -> str:
    size = abs(rho)
    if not math.isfinite(rho) or rho >= 0:
        return 'no'
    return 'strong' if size >= 0.7 else 'moderate' if size >= 0.4 else 'weak'


def _held(held: Dict[str, bool]) -> str:
    if set(held) == {'any'}:
        return 'yes' if held['any'] else 'no'
    return ', '.join(f"{ENGINE_NAMES[e]}: {'yes' if v else 'no'}" for e, v in held.items())


def _s(value: float) -> str:
    return f'{value:.3f}' if value < 10 else f'{value:.1f}'


def markdown(report: Dict[str, Any]) -> str:
    """Render paper.md from the report."""
    env = report['environment']
    params = report['parameters']
    lines: List[str] = ["# The paper's experiments, reproduced", '']
    if params['quick']:
        lines += ['**Reduced run (`--quick`): a smoke test of every section; its numbers '
                  'are not for reporting.**', '']
    lines += [
        'Bounab, Sidobre and Zaatri, *Performances of the Central-Axis Approach in Grasp '
        'Analysis*: Fig. 2, Fig. 3, Table I and Fig. 5 rerun with this package, beside the '
        "paper's own numbers, plus what the paper does not report: how often each test "
        'agrees with the exact one. Generated by `grasp-quality bench paper` '
        f"({report['seconds']:.0f} s on this machine); every draw is seeded "
        f'(seed {SEED}), so the grasps, verdicts and qualities are the same on every run; '
        'only the timings vary.', '', SECTIONS[0], '',
        '| claim of the paper | held here? | evidence |', '| --- | --- | --- |']
    for claim in report['claims']:
        lines.append(f"| {claim['claim']} | {_held(claim['held'])} | {claim['evidence']} |")
    lines += [
        '', "The *per-grasp path* is `engine='reference'`: for each grasp, validation, the "
        'wrenches and one `scipy.optimize.linprog` (HiGHS) call per LP, in Python. The '
        '*batched engine* is the default `evaluate_batch`: a compiled (numba) dense simplex '
        'over the whole batch. Epsilon is qhull (`scipy.spatial.ConvexHull`) per grasp on '
        'both.', '', SECTIONS[1], '',
        f"- machine: {env['cpu']}, {env['cores']} cores shared with other jobs (timings are "
        'noisy: medians of repeats are reported), one thread '
        f"({', '.join(f'{k}={v}' for k, v in env['threads'].items())})",
        f"- Python {env['python']}, numpy {env['numpy']}, scipy {env['scipy']}, numba "
        f"{env['numba']}; {env['platform']}",
        '- the paper: Pentium-M 1.7 GHz laptop, 1.5 GB RAM, Linux; GraspIt! 2.0 for the '
        'hand grasps; its LP solver is not named',
        f"- repeats: Fig. 2 per-grasp path median of {params['fig2_reference_calls']} calls, "
        f"batched engine median of {params['fig2_single_calls']} single calls and of "
        f"{params['fig2_batch_repeats']} batches of {params['fig2_batch']} copies; "
        f'Fig. 3 and Table I: Alg. 1 and ray shooting median of '
        f"{params['repeats_reference']} runs on the per-grasp path and "
        f"{params['repeats_fast']} on the batched engine, the other methods one run",
        '- conventions (tangent frames, cone edges, torque origin = object frame origin, '
        'torque scale r = largest contact distance from it) are those of '
        '`CONVENTIONS.md`; the tolerances those of `grasp_quality/core/tolerances.py`', '']
    lines += _fig2_section(report)
    lines += _fig3_section(report)
    lines += _table1_section(report)
    lines += _agreement_section(report)
    lines += _fig5_section(report)
    lines += _model_section(report)
    lines += _differences_section(report)
    lines += [SECTIONS[9], '']
    for name, text in report['files'].items():
        lines.append(f'- `{name}`: {text}')
    return '\n'.join(lines) + '\n'


def _fig2_section(report: Dict[str, Any]) -> List[str]:
    rows = report['fig2']['rows']
    lines = [SECTIONS[2], '',
             "The paper's 4-contact example (CONVENTIONS.md) at mu = 0.5 (force closure) and "
             'mu = 0.3 (not), m = 4..40. Time per grasp: per-grasp path (`evaluate(..., '
             "engine='reference')`, ms), batched engine (`evaluate_batch` of a batch of "
             'copies, per grasp, us) and one `evaluate` call on the batched engine (us, '
             'mostly Python overhead). The paper plots only its own curves (no numbers are '
             'given in the text), so there is no column for it.', '',
             '![Fig. 2(a)](fig2a_mu05.png)', '', '![Fig. 2(b)](fig2b_mu03.png)', '',
             '| mu | m | FC | Alg. 1 per-grasp [ms] | Alg. 2 per-grasp [ms] | RS per-grasp '
             '[ms] | Alg. 1 batched [us] | Alg. 2 batched [us] | RS batched [us] | Alg. 1 '
             'one call [us] |', '| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |']
    by = {(r['mu'], r['m'], r['method']): r for r in rows}
    for friction in (0.5, 0.3):
        for m in report['fig2']['m']:
            p3, p4, rs = (by[(friction, m, k)] for k in ('p3', 'p4', 'ray_shooting'))
            lines.append(
                f"| {friction} | {m} | {'yes' if p3['force_closure'] else 'no'} | "
                f"{p3['reference_us'] / 1e3:.2f} | {p4['reference_us'] / 1e3:.2f} | "
                f"{rs['reference_us'] / 1e3:.2f} | {p3['batched_us']:.1f} | "
                f"{p4['batched_us']:.1f} | {rs['batched_us']:.1f} | "
                f"{p3['single_fast_us']:.0f} |")
    return lines + ['']


def _fig3_section(report: Dict[str, Any]) -> List[str]:
    fig3 = report['fig3']
    seconds = fig3['seconds']
    paper = fig3['paper_seconds']
    lines = [SECTIONS[3], '',
             f"{fig3['grasps']:,} grasps, 4 random contacts each on the spheroid with "
             'semi-axes (2, 1, 1) (directions uniform on the sphere, mapped to the surface), '
             f"mu = 0.4, m = 12. {fig3['force_closure']} are force closure (exact test). "
             'Total time to test all of them:', '',
             '| method | paper [s] | ours, per-grasp path [s] | ours, batched engine [s] | '
             'ratio to Alg. 1: paper | per-grasp | batched |',
             '| --- | --- | --- | --- | --- | --- | --- |']
    for method in ('p3', 'ray_shooting', 'epsilon', 'p4', 'exact'):
        reference = seconds['reference'][method]
        fast = seconds['fast'][method]
        paper_s = paper.get(method)
        lines.append(
            f'| {LABELS[method]} | {_s(paper_s) if paper_s else "-"} | {_s(reference)} | '
            f'{_s(fast)} | '
            f"{_s(paper_s / paper['p3']) if paper_s else '-'} | "
            f"{_s(reference / seconds['reference']['p3'])} | "
            f"{_s(fast / seconds['fast']['p3'])} |")
    lines += ['', f"Spearman's rank correlation of Q_P3 and epsilon over the "
              f"{fig3['force_closure']} force-closure grasps: rho = "
              f"{fig3['spearman_rho']:.3f} (p = {fig3['spearman_p']:.2g}); the paper shows "
              'the scatter only and says that minimising Q_P3 maximises epsilon.', '',
              '![Fig. 3](fig3_qp3_epsilon.png)', '']
    return lines


def _table1_section(report: Dict[str, Any]) -> List[str]:
    lines = [SECTIONS[4], '',
             'Grasps made by the Barrett-like hand of `grasp_quality/bench/barrett.py` '
             f"({report['parameters']['postures']} random starting postures per object, "
             f"up to {report['parameters']['backoffs']} back-offs of 5 mm; see [the hand "
             'model](#the-hand-model-and-the-objects)), mu = 1.0, m = 12. Total seconds to '
             'test every grasp of the object; "ref" is the per-grasp path, "batch" the '
             'batched engine.', '',
             '| object | grasps (paper) | FC | cpu_CA ref | cpu_CA batch | cpu_CA paper | '
             'cpu_RS ref | cpu_RS batch | cpu_RS paper | cpu_CH ref | cpu_CH batch | '
             'cpu_CH paper |',
             '| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |']
    for row in report['table1']:
        s, p = row['seconds'], row['paper_seconds']
        lines.append(
            f"| {row['object']} | {row['grasps']} ({row['paper_grasps']}) | "
            f"{row['force_closure']} | {_s(s['reference']['p3'])} | {_s(s['fast']['p3'])} | "
            f"{_s(p['p3'])} | {_s(s['reference']['ray_shooting'])} | "
            f"{_s(s['fast']['ray_shooting'])} | {_s(p['ray_shooting'])} | "
            f"{_s(s['reference']['epsilon'])} | {_s(s['fast']['epsilon'])} | "
            f"{_s(p['epsilon'])} |")
    lines += ['', 'Per grasp, and as ratios to Alg. 1 (what hardware does not change as much):',
              '', '| object | CA ms/grasp: paper, ref, batch | RS / CA: paper, ref, batch | '
              'CH / CA: paper, ref, batch | Spearman rho(Q_P3, eps) |',
              '| --- | --- | --- | --- | --- |']
    for row in report['table1']:
        s, p, n, n_p = row['seconds'], row['paper_seconds'], row['grasps'], row['paper_grasps']
        per = (f"{1e3 * p['p3'] / n_p:.3f}, {1e3 * s['reference']['p3'] / n:.3f}, "
               f"{1e3 * s['fast']['p3'] / n:.4f}")
        ratios = []
        for method in ('ray_shooting', 'epsilon'):
            ratios.append(f"{_s(p[method] / p['p3'])}, "
                          f"{_s(s['reference'][method] / s['reference']['p3'])}, "
                          f"{_s(s['fast'][method] / s['fast']['p3'])}")
        lines.append(f"| {row['object']} | {per} | {ratios[0]} | {ratios[1]} | "
                     f"{row['spearman_rho']:.3f} |")
    lines += ['', 'Contacts per grasp: ' + '; '.join(
        f"{row['object']} " + ', '.join(f'{c}x{n}' for n, c in row['contacts_histogram'].items())
        for row in report['table1']) + ' (count x contacts).', '']
    return lines


def _agreement_section(report: Dict[str, Any]) -> List[str]:
    lines = [SECTIONS[5], '',
             'For every data set: how many grasps each method calls force closure (FC), how '
             "many verdicts equal the exact test's, false positives and negatives on the "
             'non-marginal grasps, disagreements on marginal grasps (within the tolerance '
             'band of the boundary, reported as not FC), and non-marginal grasps where the '
             'per-grasp path and the batched engine disagree. Verdicts are the batched '
             "engine's.", '',
             '| data set | method | grasps | FC | agree with exact | false pos. | false neg. | '
             'marginal (disagree) | engines disagree |',
             '| --- | --- | --- | --- | --- | --- | --- | --- | --- |']
    for row in report['agreement']:
        lines.append(f"| {row['data_set']} | {row['method']} | {row['grasps']} | "
                     f"{row['force_closure']} | {row['agree']} | {row['false_positive']} | "
                     f"{row['false_negative']} | {row['marginal']} "
                     f"({row['marginal_disagree']}) | {row['engine_mismatch']} |")
    wrong = report['disagreements']
    if not wrong:
        lines += ['', 'Every method agrees with the exact test on every non-marginal grasp.', '']
        return lines
    lines += ['', f'{len(wrong)} verdict(s) differ from the exact test on non-marginal grasps '
              '(index = position in the data set, as in `grasps.csv`):', '',
              "| data set | grasp | method | its verdict | its reason | exact test's reason |",
              '| --- | --- | --- | --- | --- | --- |']
    for row in wrong:
        reason = row['reason'].replace('|', '/')
        lines.append(f"| {row['data_set']} | {row['index']} | {row['method']} | "
                     f"{'FC' if row['force_closure'] else 'not FC'} | {reason} | "
                     f"{row['exact_reason']} |")
    if any(r['method'] == 'epsilon' and 'qhull' in r['reason'] for r in wrong):
        lines += ['', 'qhull failed on the epsilon row(s) with a topology error on wrenches '
                  'of full rank, which the epsilon method reports as "flat" and so as not '
                  'force closure, although the exact LP (and Alg. 1, Alg. 2, ray shooting) '
                  'find a clear margin. The input is degenerate for a hull in R^6 (each '
                  "contact's 12 wrenches are coplanar, and axis-aligned normals on flat "
                  'faces give facets through more than 6 points), which is the likely reason '
                  'qhull cannot merge its facets. It is a weakness of the convex-hull '
                  'baseline, and of `grasp_quality/core/epsilon.py` treating any qhull error '
                  'as a flat hull, not of the LP tests.']
    return lines + ['']


def _fig5_section(report: Dict[str, Any]) -> List[str]:
    fig5 = report['fig5']
    lines = [SECTIONS[6], '',
             'The paper shows the best grasp found on each object (its Fig. 5) with '
             '[Q_P3, epsilon] = ' + ', '.join(f'[{q}, {e}]' for q, e in fig5['paper'])
             + ' (which panel is which object is not stated) and notes that all have '
             'epsilon > 0.1, "good power grasps". Ours, the best grasps by Q_P3 (lowest) on '
             'each object:', '',
             '| object | rank | Q_P3 | epsilon | eps > 0.1 | contacts | links | posture, '
             'back-off |', '| --- | --- | --- | --- | --- | --- | --- | --- |']
    for row in fig5['objects']:
        for best in row['best']:
            lines.append(f"| {row['object']} | {best['rank']} | {best['q_p3']:.3f} | "
                         f"{best['epsilon']:.3f} | {'yes' if best['epsilon'] > 0.1 else 'NO'} "
                         f"| {best['n']} | {', '.join(best['links'])} | {best['posture']}, "
                         f"{best['iteration']} |")
    lines += ['', 'Share of all force-closure grasps with epsilon > 0.1: ' + '; '.join(
        f"{row['object']} {row['epsilon_above_0_1']}/{row['force_closure']}"
        for row in fig5['objects']) + '.', '', '![Fig. 5](fig5_best_grasps.png)', '']
    return lines


def _model_section(report: Dict[str, Any]) -> List[str]:
    hand = report['hand']
    lines = [SECTIONS[7], '',
             'The paper used GraspIt! 2.0 with the Barrett hand model and polyhedral objects '
             'whose dimensions it does not give. We use a kinematic model of our own '
             '(`grasp_quality/bench/barrett.py`, documented there) and analytic solids '
             '(`grasp_quality/bench/objects.py`):', '',
             f"- palm: a disc of radius {hand['palm_radius']} m; fingers: proximal "
             f"{hand['proximal_length']} m and distal {hand['distal_length']} m line "
             'segments; fingers 1 and 2 spread symmetrically about axes at '
             f"({hand['spread_pivot']}, +-{hand['spread_pivot']}) m, finger 3 fixed at "
             f"(-{hand['thumb_knuckle']}, 0) m;",
             '- joints as in Fig. 4: q_i1 in [0, 144] deg from flat (fingers in the palm '
             'plane) towards the approach axis, q_i2 = 0.333 q_i1 + 40 deg; with breakaway '
             '(the distal joint closes on alone when the proximal link is stopped);',
             '- starting postures: q1 (azimuth) and q4 (palm roll) uniform in [0, 2 pi], q2 '
             "(polar angle) and q3 (spread) in [0, pi]; the palm faces the object's origin "
             'from r_h = bounding radius + 0.2 m;',
             '- approach along z_h until the palm or a link touches (rays cast from sample '
             'points of palm and links), closing in 1 deg steps refined by bisection, contact '
             '= where a link first enters the surface, outward normal there; grasps with at '
             'least 3 contacts are kept; back-off: 5 mm along z_h, fingers reopened and '
             f"closed again, up to {report['parameters']['backoffs']} times, stopping at the "
             'first back-off with fewer than 3 contacts;',
             '- simplified: no link thickness, no finger-finger or finger-palm collisions, '
             'point contacts only (one per link; a face flat on the palm gives one contact), '
             'the object does not move.', '', '| object | description | bounding radius [m] '
             '| grasps | generation [s] |', '| --- | --- | --- | --- | --- |']
    for row in report['table1']:
        lines.append(f"| {row['object']} | {row['description']} | "
                     f"{row['bounding_radius']:.4f} | {row['grasps']} | "
                     f"{row['generation_s']:.1f} |")
    return lines + ['', "Every object's frame origin is the centroid of the solid (the torque "
                    'origin); the surfaces of revolution have their axis along z.', '']


def _differences_section(report: Dict[str, Any]) -> List[str]:
    fig3 = report['fig3']['seconds']
    paper = report['fig3']['paper_seconds']
    table = report['table1']
    ours = sum(r['grasps'] for r in table)
    theirs = sum(r['paper_grasps'] for r in table)
    per_ch = 1e3 * fig3['reference']['epsilon'] / report['fig3']['grasps']
    rs_claim = report['claims'][0]['held']
    paper_rs = [p[2] / p[1] for p in PAPER['table1'].values()]
    paper_rs.append(paper['ray_shooting'] / paper['p3'])
    ch_ratio = {e: _median([r['seconds'][e]['epsilon'] / r['seconds'][e]['p3'] for r in table]
                           + [fig3[e]['epsilon'] / fig3[e]['p3']])
                for e in ('reference', 'fast')}
    paper_ch = [p[3] / p[1] for p in PAPER['table1'].values()]
    paper_ch.append(paper['epsilon'] / paper['p3'])
    slower = [ENGINE_NAMES[e] for e, v in rs_claim.items() if not v]
    rs_fig3 = {e: fig3[e]['ray_shooting'] / fig3[e]['p3'] for e in ('reference', 'fast')}
    rs_table = {e: [r['seconds'][e]['ray_shooting'] / r['seconds'][e]['p3'] for r in table]
                for e in ('reference', 'fast')}
    slow_objects = [r['object'] for r in table
                    if r['seconds']['fast']['p3'] > 2.0 * r['seconds']['fast']['ray_shooting']]
    lines = [
        SECTIONS[8], '',
        '- **Hardware.** A Pentium-M at 1.7 GHz (2005) against a shared '
        f"{report['environment']['cpu']} core: absolute times are not comparable, ratios "
        'between methods are more telling.',
        '- **LP solver and implementation.** The paper does not name its LP solver; its '
        f"times ({1e3 * paper['p3'] / 1000:.2f} ms per Fig. 3 grasp for Alg. 1) suggest "
        'compiled code. Our per-grasp path spends most of its '
        f"{1e3 * fig3['reference']['p3'] / report['fig3']['grasps']:.2f} ms per grasp in "
        "Python and in `linprog`'s set-up (HiGHS), not in the pivots; the batched engine "
        f"needs {1e6 * fig3['fast']['p3'] / report['fig3']['grasps']:.1f} us. Either way, "
        'the comparison between methods inside one engine is what carries over.',
        *([f"- **Batched engine and degenerate grasps.** On the {', '.join(slow_objects)} the "
           "batched engine's Alg. 1 is much slower than its ray shooting: contacts on flat, "
           'parallel faces give LP supports whose torques have exactly zero moment about '
           "N_P or rank(M) < 2 (Prop. 5's boundary and m_ball cases), which the compiled "
           'kernels hand to the reference functions grasp by grasp (README, "Engines and '
           'performance"); ray shooting has no such case.'] if slow_objects else []),
        "- **Ray shooting.** Liu's test needs an interior point of the wrench hull; "
        'following CONVENTIONS.md we take the centroid of the primitive wrenches, so our '
        "ray shooting is a single LP of the same size as Alg. 1's (it is the LP dual of the "
        "exact test), and it needs neither Prop. 5's rank test nor the completion LPs "
        'Alg. 1 runs on rank-deficient supports. '
        + 'So the gap between them is small and not consistent here: RS / CA = '
        f"{rs_fig3['reference']:.2f} (per-grasp path) and {rs_fig3['fast']:.2f} (batched "
        f"engine) on Fig. 3 (the paper: {paper['ray_shooting'] / paper['p3']:.2f}), and "
        f"{min(rs_table['reference']):.2f}-{max(rs_table['reference']):.2f} and "
        f"{min(rs_table['fast']):.2f}-{max(rs_table['fast']):.2f} over the Table I objects, "
        f'where the paper has {min(paper_rs[:-1]):.2f}-{max(paper_rs[:-1]):.2f}. '
        + ('Alg. 1 is faster than ray shooting on every data set, as in the paper.'
           if not slower else 'Alg. 1 is not faster on every data set, and its advantage is '
           'small next to the run-to-run noise of this shared machine.'),
        f'- **Convex hull.** qhull through scipy takes {per_ch:.1f} ms per grasp here (the '
        f"paper: {1e3 * paper['epsilon'] / 1000:.0f} ms). CH / CA time ratios, median over "
        f"the data sets: {ch_ratio['reference']:.1f} on the per-grasp path, "
        f"{ch_ratio['fast']:.0f} on the batched engine (the paper: {min(paper_ch):.0f} to "
        f'{max(paper_ch):.0f}). '
        + ('On the per-grasp path the gap is much smaller than in the paper because the '
           'fixed cost of a `linprog` call dominates Alg. 1 there, while qhull is compiled; '
           if ch_ratio['reference'] < min(paper_ch) else '')
        + ('the batched engine, whose LPs cost microseconds, shows a gap as large as the '
           "paper's or larger." if ch_ratio['fast'] >= min(paper_ch) else
           "the batched engine's gap is also smaller than the paper's."),
        f'- **Grasps.** Our hand model makes {ours:,} grasps on the six objects from '
        f"{report['parameters']['postures']} postures each (the paper: {theirs:,}). Counts "
        "depend on the hand model, the objects' sizes, how contacts are counted and the "
        'back-off stopping rule, which the paper does not fully specify; ours are '
        'analytic objects, segment fingers and point contacts (see above), where GraspIt! '
        'collides polyhedral links of finite thickness with polyhedral objects (and can '
        'report several contact points where a link lies flat on a face). So the grasps, '
        "their number and their qualities differ from the paper's; times per grasp are "
        'comparable, counts are not.',
        '- **Quality values.** Epsilon depends on the wrench normalisation (here the L1 '
        'hull of the primitive wrenches w_ij = [v ; (c - o) x v / r] with non-unit cone '
        'edges |s_j| = sqrt(1 + mu^2)) and on the torque scale r; the paper does not state '
        'its normalisation, so our epsilon values, and hence the Fig. 5 threshold '
        "epsilon > 0.1, are not necessarily on the paper's scale. The rank correlation "
        'with Q_P3 does not depend on the scale.',
        '- **What the paper does not report.** Agreement: every method (Alg. 1, Alg. 2, ray '
        'shooting, epsilon > 0) was checked against the exact LP on every grasp; see the '
        'agreement table.', '']
    return lines


def _write_csv(path: Path, rows: List[Dict[str, Any]]) -> None:
    if not rows:
        path.write_text('')
        return
    with path.open('w', newline='') as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0].keys()))
        writer.writeheader()
        for row in rows:
            writer.writerow(row)


def _number(value: float) -> Any:
    """Return a JSON-safe number (inf and NaN as strings)."""
    value = float(value)
    return value if math.isfinite(value) else str(value)


def _grasp_rows(name: str, data: Dict[str, Any], extra: List[Dict[str, Any]]
                ) -> List[Dict[str, Any]]:
    rows = []
    verdicts = data['verdicts']['fast']
    for index in range(data['grasps']):
        row = {'data_set': name, 'index': index}
        row.update(extra[index] if extra else {})
        for method in METHODS:
            row[f'fc_{method}'] = int(verdicts[method][index])
        row['marginal'] = int(data['marginal'][index])
        for method, column in (('p3', 'q_p3'), ('p4', 'q_p4'), ('exact', 'margin'),
                               ('ray_shooting', 'z_star'), ('epsilon', 'epsilon')):
            row[column] = f"{data['values'][method][index]:.6g}"
        rows.append(row)
    return rows


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return _number(value)
    return value


def run(out: Path, quick: bool = False, progress: Optional[Progress] = None
        ) -> Dict[str, Any]:
    """
    Run every experiment and write paper.md, paper.json, CSV files and PNG figures.

    Parameters
    ----------
    out : pathlib.Path
        Output directory (created).
    quick : bool
        A reduced version of every section (few postures, grasps and m values).
    progress : callable(str), optional
        Receives a line per step (default: stderr).

    Returns
    -------
    dict
        The report written to paper.json.

    """
    progress = progress or (lambda text: print(text, file=sys.stderr, flush=True))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    settings = _settings(quick)
    started = time.perf_counter()
    report: Dict[str, Any] = {'parameters': dict(settings, quick=quick, seed=SEED),
                              'environment': _environment()}
    fig2 = measure_fig2(settings, progress)
    fig3 = measure_fig3(settings, progress)
    table1 = measure_table1(settings, progress)
    good = good_grasps(table1, settings['best_grasps'])
    summarise(report, fig2, fig3, table1, good)
    hand = table1['hand']
    report['hand'] = {k: getattr(hand, k) for k in (
        'palm_radius', 'spread_pivot', 'knuckle_offset', 'thumb_knuckle', 'proximal_length',
        'distal_length', 'coupling', 'distal_offset', 'proximal_limit', 'breakaway',
        'angle_step')}
    for row, item in zip(report['table1'], table1['objects']):
        row['bounding_radius'] = item['surface'].bounding_radius
        row['dimensions'] = item['surface'].dimensions
    progress('plots')
    plots = plot_fig2(fig2, out) + plot_fig3(fig3, out) + plot_fig5(table1, good, out)
    grasp_rows = _grasp_rows(f"Fig. 3 spheroid, {fig3['data']['grasps']} grasps",
                             fig3['data'], [])
    for item in table1['objects']:
        extra = [{'object': g.object_name, 'posture': g.posture, 'iteration': g.iteration,
                  'n': g.n_contacts, 'links': ' + '.join(g.links)} for g in item['grasps']]
        grasp_rows += _grasp_rows(f"Table I {item['surface'].name}", item['data'], extra)
    for row in grasp_rows:
        for key in ('object', 'posture', 'iteration', 'n', 'links'):
            row.setdefault(key, '')
    files = {
        'paper.md': 'this report',
        'paper.json': 'every number of the report, the parameters and the environment',
        'fig2.csv': 'Fig. 2 timings per (mu, m, method): per-grasp path, batched engine',
        'table1.csv': 'Table I: grasps and seconds per object, method and engine, and the '
                      "paper's",
        'agreement.csv': 'the agreement table',
        'grasps.csv': 'every grasp of Fig. 3 and Table I: verdicts of every method, '
                      'marginal flag, Q_P3, Q_P4, t*, z*, epsilon (and for hand grasps the '
                      'posture, back-off and links in contact)',
    }
    for name in plots:
        files[name] = 'figure'
    report['files'] = files
    report['plots'] = plots
    _write_csv(out / 'fig2.csv', report['fig2']['rows'])
    table_rows = []
    for row in report['table1']:
        for method in ('p3', 'ray_shooting', 'epsilon', 'p4', 'exact'):
            table_rows.append({
                'object': row['object'], 'grasps': row['grasps'],
                'paper_grasps': row['paper_grasps'], 'force_closure': row['force_closure'],
                'method': method, 'reference_s': row['seconds']['reference'][method],
                'batched_s': row['seconds']['fast'][method],
                'paper_s': row['paper_seconds'].get(method, '')})
    _write_csv(out / 'table1.csv', table_rows)
    _write_csv(out / 'agreement.csv', report['agreement'])
    _write_csv(out / 'grasps.csv', grasp_rows)
    report['seconds'] = time.perf_counter() - started
    (out / 'paper.md').write_text(markdown(report))
    report = _jsonable(report)
    (out / 'paper.json').write_text(json.dumps(report, indent=1) + '\n')
    return report


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run ``python -m grasp_quality.bench.paper [--out DIR] [--quick]``, threads pinned."""
    import argparse
    parser = argparse.ArgumentParser(
        prog='python -m grasp_quality.bench.paper', description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, default=Path('docs/results'),
                        help='output directory (default: docs/results/)')
    parser.add_argument('--quick', action='store_true',
                        help='a reduced version of every section (not for reporting)')
    args = parser.parse_args(argv)
    if pin_threads():
        os.execv(sys.executable, [sys.executable, '-m', 'grasp_quality.bench.paper']
                 + list(sys.argv[1:] if argv is None else argv))
    report = run(args.out, quick=args.quick)
    print(f"wrote {args.out / 'paper.md'} and {len(report['files']) - 1} other files in "
          f"{report['seconds']:.0f} s")
    return 0


if __name__ == '__main__':
    sys.exit(main())

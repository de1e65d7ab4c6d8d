"""
Measure the paper's experiments: Fig. 2, Fig. 3, Table I and the agreement with the exact test.

Each ``measure_*`` function runs one experiment and returns its raw data (timings,
verdicts, values, as numpy arrays); :mod:`.paper_report` turns them into the report and
:mod:`.paper_plots` into figures.  Every random draw is seeded from :data:`SEED`.
"""

import math
import os
import platform
import time
from typing import Any, Callable, Dict, List, Sequence

import numpy as np

from .machine import cpu_name
from ..core.results import METHODS
from ..dataset.cluster import THREAD_VARIABLES

#: Seed of every random draw of the benchmark.
SEED = 2008

LABELS = {'p3': 'Alg. 1 (CA, Q_P3)', 'p4': 'Alg. 2 (Q_P4)', 'exact': 'exact LP',
          'ray_shooting': 'ray shooting (RS)', 'epsilon': 'convex hull (CH, epsilon)'}
ENGINE_NAMES = {'reference': 'per-grasp path', 'fast': 'batched engine'}

Progress = Callable[[str], None]


def experiment_sizes(quick: bool) -> Dict[str, Any]:
    """Return the sizes of every experiment, full or reduced (``quick``)."""
    if quick:
        return {'fig2_m': [4, 12, 20], 'fig2_reference_calls': 3, 'fig2_single_calls': 20,
                'fig2_batch': 50, 'fig2_batch_repeats': 1, 'fig3_grasps': 60,
                'postures': 8, 'backoffs': 1, 'repeats_fast': 1, 'repeats_reference': 1,
                'best_grasps': 2}
    return {'fig2_m': list(range(4, 41, 2)), 'fig2_reference_calls': 25,
            'fig2_single_calls': 200, 'fig2_batch': 1000, 'fig2_batch_repeats': 5,
            'fig3_grasps': 1000, 'postures': 200, 'backoffs': 2, 'repeats_fast': 5,
            'repeats_reference': 3, 'best_grasps': 5}


def median(values: Sequence[float]) -> float:
    """Return the median of ``values`` as a float."""
    return float(np.median(np.asarray(values, dtype=np.float64)))


def environment() -> Dict[str, Any]:
    """Describe the machine and the libraries the timings were taken with."""
    import numba
    import scipy
    return {'cpu': cpu_name(), 'cores': os.cpu_count(), 'python': platform.python_version(),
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
            if engine == 'fast':
                evaluate_batch(points[:4], normals[:4], friction, 12, method,
                               normal_direction)
            times = []
            for _ in range(max(1, repeats[engine][method])):
                start = time.perf_counter()
                result = evaluate_batch(points, normals, friction, 12, method,
                                        normal_direction, engine=engine)
                times.append(time.perf_counter() - start)
            seconds[engine][method] = median(times)
            runs[engine][method] = times
            verdicts[engine][method] = result.force_closure.copy()
            marginal |= result.marginal
            if engine == 'fast':
                values[method] = getattr(result, VALUE_FIELDS[method]).copy()
                reasons[method] = list(result.reasons[method])
    return {'grasps': count, 'seconds': seconds, 'runs': runs, 'verdicts': verdicts,
            'values': values, 'reasons': reasons, 'marginal': marginal}


def _repeats(settings: Dict[str, Any]) -> Dict[str, Dict[str, int]]:
    """Repeats per engine and method: all of the batched engine's, the per-grasp headline."""
    fast = {m: settings['repeats_fast'] for m in METHODS}
    reference = dict.fromkeys(METHODS, 1)
    for method in ('p3', 'ray_shooting'):
        reference[method] = settings['repeats_reference']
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
                    'reference_us': median(samples['reference']) * 1e6,
                    'reference_calls': len(samples['reference']),
                    'single_fast_us': median(samples['fast']) * 1e6,
                    'single_fast_calls': len(samples['fast']),
                    'batched_us': median(batch_times) * 1e6, 'batch': batch,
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

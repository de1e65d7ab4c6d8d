"""
``grasp-quality bench robustness``: the planner measures, measured.

On the paper's Fig. 3 spheroid grasps (1,000 random 4-contact grasps, semi-axes 2, 1, 1,
mu = 0.4, m = 12) and its Table I hand grasps (a Barrett-like hand on six objects, mu = 1.0,
m = 12; :mod:`.barrett`, :mod:`.objects`), it measures

* ``p_force_closure`` against the noise level, for each kind of noise alone and all together;
* how well nominal Q_P3 and epsilon rank the grasps by ``p_force_closure`` (Spearman);
* the distribution of ``min_friction``, and the task force against gravity on the hand grasps;
* the agreement of the compiled paths with the straightforward reference (per-sample scipy
  LPs on the same seeded samples, scipy bisection, one linprog a grasp);
* the speed of each measure beside its reference path's, in the same run
  (:func:`measure_speed`; ``grasp-quality bench`` reports these figures in bench.json too).

It writes ``robustness.md``, ``robustness.json`` and the plots ``robustness_noise.png`` and
``min_friction.png`` (:mod:`.robustness_report`) to ``--out`` (default ``docs/results/``).
Benchmarks are not tests: nothing here judges a time.
"""

import os
import time
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np

from .timing import rate

Progress = Callable[[str], None]

#: Seed of every random draw (the paper benchmark's).
SEED = 2008
#: The speed targets: (figure key, comparison, threshold, unit); robust_p3's and
#: min_friction's are shares of p3's rate, which ``grasp-quality bench`` measures beside them.
SPEED_TARGETS = [
    ('task_force_grasps_per_s', '>=', 100_000, 'grasps/s'),
]
#: Noise levels of the Fig. 3 study, level k of each kind; level 0 is no noise.  The spheroid's
#: semi-axes are 2, 1, 1, so 0.02 is 1-2 % of its size.
SPHEROID_LEVELS = {
    'position_sigma': (0.0, 0.01, 0.02, 0.05, 0.1),
    'normal_sigma_deg': (0.0, 2.0, 5.0, 10.0, 20.0),
    'friction_sigma': (0.0, 0.1, 0.2, 0.3, 0.5),
}
#: The level whose p_force_closure the rankings and the hand grasps use.
RANKING_LEVEL = 2
#: Hand-scale noise for the Table I objects (about 4 cm across): 2 mm, 5 degrees, 20 %.
HAND_NOISE = {'position_sigma': 0.002, 'normal_sigma_deg': 5.0, 'friction_sigma': 0.2}
#: Gravity on a unit weight, object frame (z up), torque about the centroid.
GRAVITY = (0.0, 0.0, -1.0, 0.0, 0.0, 0.0)


def _pair(fast: Dict[str, float], reference: Dict[str, float]) -> Dict[str, Any]:
    return {'fast': fast, 'reference': reference,
            'speedup': fast['grasps_per_s'] / reference['grasps_per_s']}


def _settings(quick: bool) -> Dict[str, int]:
    if quick:
        return {'robust': 100, 'robust_reference': 1, 'friction': 1000,
                'friction_reference': 5, 'task': 10_000, 'task_reference': 50, 'repeats': 1,
                'fig3': 100, 'samples': 20, 'postures': 8, 'agreement': 4,
                'agreement_friction': 10, 'agreement_task': 100}
    return {'robust': 2000, 'robust_reference': 3, 'friction': 20_000,
            'friction_reference': 20, 'task': 100_000, 'task_reference': 200, 'repeats': 3,
            'fig3': 1000, 'samples': 100, 'postures': 200, 'agreement': 20,
            'agreement_friction': 50, 'agreement_task': 500}


def speed_noise():
    """Return the Uncertainty of the speed figure: 100 samples at the ranking level."""
    from ..core import Uncertainty
    return Uncertainty(samples=100, seed=SEED,
                       **{k: v[RANKING_LEVEL] for k, v in SPHEROID_LEVELS.items()})


def measure_speed(quick: bool, seed: int, progress: Progress) -> Dict[str, Any]:
    """
    Measure each measure's compiled path against its reference path, in one run.

    The rates are the measure functions' own (:func:`~grasp_quality.core.robustness.
    robustness`, :func:`~grasp_quality.core.min_friction.min_friction`,
    :func:`~grasp_quality.core.task_force.task_force`), without the nominal evaluation that
    ``evaluate_batch`` adds (the p3 figure of ``grasp-quality bench``).

    Returns
    -------
    dict
        ``robust_p3``, ``min_friction``, ``task_force``: fast and reference rates, speed-up.

    """
    from ..core.min_friction import min_friction
    from ..core.random_grasps import spheroid_grasps
    from ..core.robustness import robustness
    from ..core.task_force import task_force

    sizes = _settings(quick)
    repeats = sizes['repeats']
    points, normals = spheroid_grasps(np.random.default_rng(seed), max(
        sizes['robust'], sizes['friction'], sizes['task']))
    noise = speed_noise()
    robustness(points[:4], normals[:4], 0.4, noise)
    min_friction(points[:4], normals[:4])
    task_force(points[:4], normals[:4], 0.4, GRAVITY)
    result: Dict[str, Any] = {}
    count, few = sizes['robust'], sizes['robust_reference']
    progress(f'speed: robust p3, {count:,} grasps x 100 samples')
    result['robust_p3'] = _pair(
        rate(lambda: robustness(points[:count], normals[:count], 0.4, noise), count, repeats),
        rate(lambda: robustness(points[:few], normals[:few], 0.4, noise, engine='reference'),
             few, 1))
    count, few = sizes['friction'], sizes['friction_reference']
    progress(f'speed: min_friction, {count:,} grasps')
    result['min_friction'] = _pair(
        rate(lambda: min_friction(points[:count], normals[:count]), count, repeats),
        rate(lambda: min_friction(points[:few], normals[:few], engine='reference'), few, 1))
    count, few = sizes['task'], sizes['task_reference']
    progress(f'speed: task_force, {count:,} grasps')
    result['task_force'] = _pair(
        rate(lambda: task_force(points[:count], normals[:count], 0.4, GRAVITY), count,
             repeats),
        rate(lambda: task_force(points[:few], normals[:few], 0.4, GRAVITY,
                                engine='reference'), few, 1))
    return result


def speed_figures(speed: Dict[str, Any]) -> Dict[str, float]:
    """Return the bench.json figures of :func:`measure_speed`'s result."""
    figures = {}
    for name in ('robust_p3', 'min_friction', 'task_force'):
        figures[f'{name}_grasps_per_s'] = speed[name]['fast']['grasps_per_s']
        figures[f'{name}_reference_grasps_per_s'] = speed[name]['reference']['grasps_per_s']
        figures[f'{name}_speedup'] = speed[name]['speedup']
    return figures


def _noise(kind: Optional[str], level: int, samples: int):
    """Return the Uncertainty of one kind of noise (None: every kind) at a level."""
    from ..core import Uncertainty
    sigmas = {k: (v[level] if kind in (None, k) else 0.0) for k, v in SPHEROID_LEVELS.items()}
    return Uncertainty(samples=samples, seed=SEED, **sigmas)


def _spearman(x: np.ndarray, y: np.ndarray) -> Tuple[float, float]:
    from scipy.stats import spearmanr
    if x.size < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return float('nan'), float('nan')
    rho, p_value = spearmanr(x, y)
    return float(rho), float(p_value)


def fig3_study(sizes: Dict[str, int], progress: Progress) -> Dict[str, Any]:
    """
    Run the Fig. 3 spheroid study: noise sweep, rankings, min_friction distribution.

    Returns
    -------
    dict
        The sweep (mean p_force_closure per kind and level, over all grasps and over the
        nominally force-closure ones), Spearman's rho of Q_P3 and epsilon with
        p_force_closure at :data:`RANKING_LEVEL`, and every grasp's min_friction.

    """
    from ..core import evaluate_batch
    from ..core.min_friction import min_friction
    from ..core.random_grasps import spheroid_grasps
    from ..core.robustness import robustness

    count, samples = sizes['fig3'], sizes['samples']
    points, normals = spheroid_grasps(np.random.default_rng(SEED), count)
    progress(f'Fig. 3: nominal p3 and epsilon on {count:,} grasps')
    nominal = evaluate_batch(points, normals, 0.4, method='p3,exact,epsilon')
    closure = nominal.force_closure
    sweep: Dict[str, List[Dict[str, float]]] = {}
    ranking_p = None
    for kind in list(SPHEROID_LEVELS) + ['all']:
        rows = []
        for level in range(len(SPHEROID_LEVELS['position_sigma'])):
            noise = _noise(None if kind == 'all' else kind, level, samples)
            progress(f'Fig. 3: {kind} level {level}')
            start = time.perf_counter()
            robust = robustness(points, normals, 0.4, noise)
            elapsed = time.perf_counter() - start
            rows.append({'level': level, 'sigma': (
                [v[level] for v in SPHEROID_LEVELS.values()] if kind == 'all'
                else SPHEROID_LEVELS[kind][level]),
                'mean_p_all': float(robust.p_force_closure.mean()),
                'mean_p_closure': float(robust.p_force_closure[closure].mean())
                if closure.any() else float('nan'),
                'share_p_at_least_0_9': float((robust.p_force_closure[closure] >= 0.9).mean())
                if closure.any() else float('nan'),
                'mean_expected_margin': float(robust.expected_margin.mean()),
                'seconds': elapsed})
            if kind == 'all' and level == RANKING_LEVEL:
                ranking_p = robust
        sweep[kind] = rows
    p_closure = ranking_p.p_force_closure[closure]
    rankings = {
        'q_p3': _spearman(nominal.q_p3[closure], p_closure),
        'epsilon': _spearman(nominal.epsilon[closure], p_closure),
        'margin': _spearman(nominal.margin[closure], p_closure),
        'expected_margin': _spearman(ranking_p.expected_margin[closure], p_closure),
        'grasps': int(closure.sum())}
    progress(f'Fig. 3: min_friction of {count:,} grasps')
    frictions = min_friction(points, normals)
    return {'grasps': count, 'samples': samples, 'force_closure': int(closure.sum()),
            'sweep': sweep, 'rankings': rankings, 'min_friction': frictions,
            'nominal_closure': closure}


def hand_study(sizes: Dict[str, int], progress: Progress) -> Dict[str, Any]:
    """
    Run the Table I hand grasps: p_force_closure, min_friction and the gravity task force.

    Returns
    -------
    dict
        Per object: grasp count, nominal force closure, mean p_force_closure, the
        min_friction values and the gravity task forces; and the grasps themselves.

    """
    from ..core import evaluate_batch, Uncertainty
    from .barrett import BarrettHand, generate_grasps, grasp_arrays
    from .objects import paper_objects

    hand = BarrettHand()
    noise = Uncertainty(samples=sizes['samples'], seed=SEED, **HAND_NOISE)
    objects = []
    for index, surface in enumerate(paper_objects()):
        progress(f'Table I: {surface.name}: {sizes["postures"]} postures')
        grasps = generate_grasps(surface, sizes['postures'], seed=SEED + 1 + index, hand=hand,
                                 backoffs=2 if sizes['postures'] > 50 else 1)
        points, normals = grasp_arrays(grasps)
        start = time.perf_counter()
        result = evaluate_batch(points, normals, 1.0, method='p3', uncertainty=noise,
                                min_friction=True, task_wrench=GRAVITY)
        objects.append({'name': surface.name, 'grasps': len(grasps),
                        'points': points, 'normals': normals,
                        'force_closure': result.force_closure,
                        'p_force_closure': result.p_force_closure,
                        'min_friction': result.min_friction, 'task_force': result.task_force,
                        'seconds': time.perf_counter() - start})
    return {'noise': HAND_NOISE, 'samples': sizes['samples'], 'objects': objects}


def agreement(sizes: Dict[str, int], fig3: Dict[str, Any], hands: Dict[str, Any],
              progress: Progress) -> Dict[str, Any]:
    """
    Compare the compiled paths with the reference on the same seeded samples.

    Returns
    -------
    dict
        Sample verdict mismatches and the largest expected_margin difference (robustness),
        the largest relative min_friction difference, and the task-force differences.

    """
    from ..core import evaluate, Uncertainty
    from ..core.min_friction import min_friction
    from ..core.random_grasps import spheroid_grasps
    from ..core.robustness import robustness
    from ..core.task_force import task_force

    count = sizes['agreement']
    points, normals = spheroid_grasps(np.random.default_rng(SEED), count)
    noise = _noise(None, RANKING_LEVEL, sizes['samples'])
    progress(f'agreement: robustness, {count} spheroid grasps x {noise.samples} samples')
    rows = {}
    fast = robustness(points, normals, 0.4, noise)
    reference = robustness(points, normals, 0.4, noise, engine='reference')
    spheroid_rows = [_robust_row(fast, reference)]
    hand_noise = Uncertainty(samples=sizes['samples'], seed=SEED, **HAND_NOISE)
    for item in hands['objects']:
        chosen = [i for i, p in enumerate(item['points']) if len(p) == 4][:max(2, count // 6)]
        if not chosen:
            continue
        hand_points = np.stack([item['points'][i] for i in chosen])
        hand_normals = np.stack([item['normals'][i] for i in chosen])
        progress(f'agreement: robustness, {len(chosen)} {item["name"]} grasps')
        spheroid_rows.append(_robust_row(
            robustness(hand_points, hand_normals, 1.0, hand_noise),
            robustness(hand_points, hand_normals, 1.0, hand_noise, engine='reference')))
    rows['robustness'] = {
        'grasps': sum(r['grasps'] for r in spheroid_rows),
        'samples': sum(r['samples'] for r in spheroid_rows),
        'verdict_mismatches': sum(r['verdict_mismatches'] for r in spheroid_rows),
        'p_mismatches': sum(r['p_mismatches'] for r in spheroid_rows),
        'max_margin_difference': max(r['max_margin_difference'] for r in spheroid_rows)}
    count = sizes['agreement_friction']
    progress(f'agreement: min_friction, {count} spheroid grasps (scipy bisection)')
    points, normals = spheroid_grasps(np.random.default_rng(SEED), count)
    fast_mu = min_friction(points, normals)
    reference_mu = min_friction(points, normals, engine='reference')
    both = np.isfinite(fast_mu) & np.isfinite(reference_mu) & (reference_mu > 0)
    relative = np.zeros(count)
    relative[both] = np.abs(fast_mu[both] - reference_mu[both]) / reference_mu[both]
    beyond = []
    for k in np.flatnonzero(relative > 1e-6).tolist():
        # Is the reference's exact test itself at its boundary there (marginal)?
        at_fast = evaluate(points[k], normals[k], float(fast_mu[k]), method='exact',
                           engine='reference')
        beyond.append({'fast': float(fast_mu[k]), 'reference': float(reference_mu[k]),
                       'reference_marginal_at_fast': bool(at_fast.marginal)})
    rows['min_friction'] = {
        'grasps': count, 'same_kind': int((np.isinf(fast_mu) == np.isinf(reference_mu)).sum()),
        'within_1e_6': int(count - len(beyond)), 'beyond_1e_6': beyond,
        'max_relative_difference': float(relative.max()) if count else 0.0}
    count = sizes['agreement_task']
    progress(f'agreement: task_force, {count} spheroid grasps (linprog)')
    points, normals = spheroid_grasps(np.random.default_rng(SEED + 1), count)
    fast_tf = task_force(points, normals, 0.4, GRAVITY)
    reference_tf = task_force(points, normals, 0.4, GRAVITY, engine='reference')
    both = np.isfinite(fast_tf) & np.isfinite(reference_tf)
    rows['task_force'] = {
        'grasps': count, 'finite': int(both.sum()),
        'infinite_agree': int((np.isinf(fast_tf) == np.isinf(reference_tf)).sum()),
        'max_relative_difference': float(np.max(
            np.abs(fast_tf[both] - reference_tf[both]) / np.maximum(reference_tf[both], 1e-12)))
        if both.any() else 0.0}
    return rows


def _robust_row(fast, reference) -> Dict[str, Any]:
    return {'grasps': int(fast.verdicts.shape[0]), 'samples': int(fast.verdicts.size),
            'verdict_mismatches': int((fast.verdicts != reference.verdicts).sum()),
            'p_mismatches': int((fast.p_force_closure != reference.p_force_closure).sum()),
            'max_margin_difference': float(np.abs(fast.margins - reference.margins).max())}


def run(out, quick: bool = False, seed: int = SEED,
        progress: Optional[Progress] = None) -> Dict[str, Any]:
    """
    Run the whole robustness benchmark and write its report, data and plots to ``out``.

    Parameters
    ----------
    out : pathlib.Path
        Output directory (created).
    quick : bool
        Small sizes: a smoke run, not figures to report.
    seed : int
        Seed of the speed figures' grasps.
    progress : callable(str), optional
        Receives a line per step.

    Returns
    -------
    dict
        The report (also written as robustness.json).

    """
    import sys

    from . import robustness_report
    from .paper_measure import environment
    from .strict_json import to_strict_json

    progress = progress or (lambda text: print(text, file=sys.stderr, flush=True))
    out.mkdir(parents=True, exist_ok=True)
    sizes = _settings(quick)
    started = time.perf_counter()
    report: Dict[str, Any] = {'quick': quick, 'sizes': sizes, 'environment': environment(),
                              'load_average_start': os.getloadavg()[0]}
    report['speed'] = measure_speed(quick, seed, progress)
    report['figures'] = speed_figures(report['speed'])
    fig3 = fig3_study(sizes, progress)
    hands = hand_study(sizes, progress)
    report['agreement'] = agreement(sizes, fig3, hands, progress)
    report['fig3'] = robustness_report.summarise_fig3(fig3)
    report['hands'] = robustness_report.summarise_hands(hands)
    report['plots'] = robustness_report.plot(fig3, hands, out)
    report['seconds'] = time.perf_counter() - started
    report['load_average_end'] = os.getloadavg()[0]
    (out / 'robustness.json').write_text(to_strict_json(report, indent=2))
    (out / 'robustness.md').write_text(robustness_report.markdown(report, SPEED_TARGETS))
    return report

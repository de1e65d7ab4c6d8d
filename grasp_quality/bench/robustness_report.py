"""
The report of ``grasp-quality bench robustness``: summaries, plots and robustness.md.

:mod:`.robustness` measures; this module turns its results into the JSON summary, the plots
``robustness_noise.png`` (p_force_closure against noise level) and ``min_friction.png`` (the
distribution of min_friction), and the markdown report.
"""

from pathlib import Path
from typing import Any, Dict, List

import numpy as np

KIND_LABELS = {'position_sigma': 'position only', 'normal_sigma_deg': 'normal only',
               'friction_sigma': 'friction only', 'all': 'all three'}


def _quantiles(values: np.ndarray) -> Dict[str, float]:
    finite = values[np.isfinite(values)]
    result = {'count': int(values.size), 'zero': int((values == 0).sum()),
              'infinite': int(np.isinf(values).sum())}
    if finite.size:
        for q in (10, 25, 50, 75, 90):
            result[f'p{q}'] = float(np.percentile(finite, q))
    return result


def summarise_fig3(fig3: Dict[str, Any]) -> Dict[str, Any]:
    """Return the Fig. 3 study without its per-grasp arrays, plus min_friction quantiles."""
    frictions = fig3['min_friction']
    closure = fig3['nominal_closure']
    return {'grasps': fig3['grasps'], 'samples': fig3['samples'],
            'force_closure': fig3['force_closure'], 'sweep': fig3['sweep'],
            'rankings': fig3['rankings'], 'min_friction': _quantiles(frictions),
            'min_friction_at_most_0_4': int((frictions <= 0.4).sum()),
            'nominal_closure_and_min_friction_above_0_4': int(
                (closure & (frictions > 0.4 * (1 + 1e-6))).sum())}


def summarise_hands(hands: Dict[str, Any]) -> Dict[str, Any]:
    """Return per-object summaries of the hand study."""
    rows = []
    for item in hands['objects']:
        task = item['task_force']
        finite = np.isfinite(task)
        rows.append({
            'name': item['name'], 'grasps': item['grasps'],
            'force_closure': int(item['force_closure'].sum()),
            'mean_p_force_closure': float(np.mean(item['p_force_closure'])),
            'mean_p_force_closure_of_closure': float(np.mean(
                item['p_force_closure'][item['force_closure']]))
            if item['force_closure'].any() else float('nan'),
            'p_at_least_0_9': int((item['p_force_closure'] >= 0.9).sum()),
            'min_friction': _quantiles(item['min_friction']),
            'holds_gravity': int(finite.sum()),
            'task_force_median': float(np.median(task[finite])) if finite.any() else None,
            'task_force_p10': float(np.percentile(task[finite], 10)) if finite.any() else None,
            'holds_gravity_not_closure': int((finite & ~item['force_closure']).sum()),
            'seconds': item['seconds']})
    return {'noise': hands['noise'], 'samples': hands['samples'], 'objects': rows}


def plot(fig3: Dict[str, Any], hands: Dict[str, Any], out: Path) -> List[str]:
    """Draw robustness_noise.png and min_friction.png; return the names written."""
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError:
        return []
    written = []
    figure, axes = plt.subplots(figsize=(6.5, 4))
    for kind, rows in fig3['sweep'].items():
        axes.plot([r['level'] for r in rows], [r['mean_p_closure'] for r in rows], 'o-',
                  label=KIND_LABELS[kind])
    axes.set_xlabel('noise level (position 0-0.1, normal 0-20 deg, log friction 0-0.5)')
    axes.set_ylabel('mean p_force_closure (nominal FC grasps)')
    axes.set_ylim(0, 1.02)
    axes.set_title(f"Fig. 3 spheroid grasps ({fig3['force_closure']} FC of {fig3['grasps']}), "
                   f"{fig3['samples']} samples")
    axes.grid(True, alpha=0.3)
    axes.legend()
    figure.tight_layout()
    figure.savefig(out / 'robustness_noise.png', dpi=120)
    plt.close(figure)
    written.append('robustness_noise.png')
    figure, axes = plt.subplots(figsize=(6.5, 4))
    bins = np.linspace(0, 3, 61)
    series = [('Fig. 3 spheroid (m = 12)', fig3['min_friction'])]
    series.append(('Table I hand grasps', np.concatenate(
        [item['min_friction'] for item in hands['objects']])))
    for label, values in series:
        finite = values[np.isfinite(values)]
        axes.hist(np.minimum(finite, 3.0), bins=bins, histtype='step', density=True,
                  label=f'{label}: {finite.size} finite, {np.isinf(values).sum()} inf')
    axes.axvline(0.4, color='grey', linestyle=':', label='mu = 0.4 (Fig. 3)')
    axes.axvline(1.0, color='grey', linestyle='--', label='mu = 1.0 (Table I)')
    axes.set_xlabel('min_friction (values above 3 drawn at 3)')
    axes.set_ylabel('density')
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(out / 'min_friction.png', dpi=120)
    plt.close(figure)
    written.append('min_friction.png')
    return written


def _beyond(rows: List[Dict[str, Any]]) -> str:
    """Explain the min_friction values further than 1e-6 from the reference's."""
    if not rows:
        return ''
    marginal = sum(row['reference_marginal_at_fast'] for row in rows)
    return (f' Of the {len(rows)} further apart, {marginal} sit where the reference exact test '
            "itself calls the compiled answer marginal: the two LP solvers' t* differ by about "
            "HiGHS's feasibility tolerance there, which moves the threshold.")


def _n(value: Any, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return '—'
    return f'{value:.{digits}g}'


def markdown(report: Dict[str, Any], targets) -> str:
    """Render robustness.md."""
    fig3, hands, speed, agree = (report['fig3'], report['hands'], report['speed'],
                                 report['agreement'])
    lines = ['# Planner measures: robustness, minimum friction, task force', '']
    if report['quick']:
        lines += ['**Quick run (small sizes): a smoke test, not figures to report.**', '']
    environment = report['environment']
    lines += [f"Measured by `grasp-quality bench robustness` on {environment.get('cpu', '?')}, "
              f"Python {environment.get('python', '?')}, one thread, in "
              f"{report['seconds']:.0f} s; the machine's load average (1 min) was "
              f"{report['load_average_start']:.1f} at the start and "
              f"{report['load_average_end']:.1f} at the end (above 1, other processes shared "
              'the cores and the rates are low).', '',
              '## Speed (one core, 4 contacts, m = 12; the measure functions themselves)', '',
              '| measure | compiled | reference | ratio | target |',
              '| --- | --- | --- | --- | --- |']
    checks = {'>=': lambda a, b: a >= b}
    figures = report['figures']
    stated = {key[:-len('_grasps_per_s')]: (key, comparison, threshold, unit)
              for key, comparison, threshold, unit in targets}
    for name in ('robust_p3', 'min_friction', 'task_force'):
        row = speed[name]
        if name in stated:
            key, comparison, threshold, unit = stated[name]
            met = 'met' if checks[comparison](figures[key], threshold) else 'NOT met'
            target = f'{comparison} {threshold:,} {unit}: {met}'
        else:
            target = 'a share of p3_grasps_per_s, measured by `grasp-quality bench`'
        lines.append(f"| {name} | {row['fast']['grasps_per_s']:,.0f} grasps/s | "
                     f"{row['reference']['grasps_per_s']:,.2f} grasps/s | "
                     f"{row['speedup']:,.0f}x | {target} |")
    lines += ['', 'robust_p3: 100 perturbed samples per grasp, p3 primary and the exact margin '
              'of every sample p3 calls force closure; the reference solves p3 and the exact '
              'LP with scipy on every sample. min_friction: the compiled secant search in '
              '1/mu against scipy bisection. task_force: one compiled LP against one linprog.',
              '']
    lines += [f"## p_force_closure against noise (Fig. 3: {fig3['grasps']:,} spheroid grasps, "
              f"{fig3['force_closure']} force closure at mu = 0.4)", '',
              f"{fig3['samples']} samples per grasp; mean p_force_closure over the nominally "
              'force-closure grasps (all grasps in brackets).', '',
              '![p_force_closure against noise](robustness_noise.png)', '',
              '| noise | level 0 | level 1 | level 2 | level 3 | level 4 |',
              '| --- | --- | --- | --- | --- | --- |']
    for kind, rows in fig3['sweep'].items():
        cells = [f"{_n(r['mean_p_closure'])} ({_n(r['mean_p_all'])})" for r in rows]
        lines.append(f"| {kind} | {' | '.join(cells)} |")
    lines += ['', 'Levels: position_sigma 0, 0.01, 0.02, 0.05, 0.1 (semi-axes 2, 1, 1); '
              'normal_sigma_deg 0, 2, 5, 10, 20; friction_sigma 0, 0.1, 0.2, 0.3, 0.5.', '']
    rankings = fig3['rankings']
    lines += ['## Do nominal qualities rank grasps by robustness?', '',
              f"Spearman's rho against p_force_closure at level 2 of all three noises, over "
              f"the {rankings['grasps']} nominally force-closure grasps (a smaller Q_P3 is a "
              'better grasp, so a good ranking has a negative rho for Q_P3 and a positive one '
              'for the others):', '', '| nominal measure | rho | p-value |',
              '| --- | --- | --- |']
    labels = (('q_p3', 'Q_P3'), ('epsilon', 'epsilon'), ('margin', 'exact margin t*'),
              ('expected_margin', 'expected_margin (same samples)'))
    for key, label in labels:
        rho, p_value = rankings[key]
        lines.append(f'| {label} | {_n(rho)} | {_n(p_value, 2)} |')
    mu = fig3['min_friction']
    lines += ['', '## Minimum friction', '',
              '![distribution of min_friction](min_friction.png)', '',
              f"Fig. 3 grasps: median {_n(mu.get('p50'))}, quartiles {_n(mu.get('p25'))} - "
              f"{_n(mu.get('p75'))}; {mu['zero']} need no friction, {mu['infinite']} are not "
              f"force closure at mu = 10; {fig3['min_friction_at_most_0_4']} of "
              f"{fig3['grasps']} are force closure at mu = 0.4 (the nominal verdicts: "
              f"{fig3['force_closure']}).", '']
    lines += [f"## Table I hand grasps (mu = 1.0, m = 12; noise {hands['noise']}, "
              f"{hands['samples']} samples)", '',
              'Gravity is a unit weight along -z of the object frame (the objects stand on '
              'their axis), torque about the centroid; task force per unit weight.', '',
              '| object | grasps | FC | mean p_FC (of FC) | p_FC >= 0.9 | min_friction median '
              '| hold gravity (not FC) | task force median (p10) |',
              '| --- | --- | --- | --- | --- | --- | --- | --- |']
    for row in hands['objects']:
        lines.append(
            f"| {row['name']} | {row['grasps']} | {row['force_closure']} | "
            f"{_n(row['mean_p_force_closure_of_closure'])} | {row['p_at_least_0_9']} | "
            f"{_n(row['min_friction'].get('p50'))} | {row['holds_gravity']} "
            f"({row['holds_gravity_not_closure']}) | {_n(row['task_force_median'])} "
            f"({_n(row['task_force_p10'])}) |")
    robust, friction, task = agree['robustness'], agree['min_friction'], agree['task_force']
    lines += ['', '## Agreement with the straightforward reference', '',
              f"* robustness: {robust['samples']:,} samples of {robust['grasps']} grasps "
              '(spheroid and 4-contact hand grasps), per-sample scipy LPs on the same seeded '
              f"samples: {robust['verdict_mismatches']} per-sample verdict mismatches, "
              f"{robust['p_mismatches']} p_force_closure mismatches, largest expected-margin "
              f"sample difference {robust['max_margin_difference']:.2g}.",
              f"* min_friction: {friction['grasps']} grasps against scipy bisection: "
              f"{friction['same_kind']} agree on finite / infinite, {friction['within_1e_6']} "
              'within 1e-6 relative, largest relative difference '
              f"{friction['max_relative_difference']:.2g}." + _beyond(friction['beyond_1e_6']),
              f"* task_force: {task['grasps']} grasps against one linprog each: "
              f"{task['infinite_agree']} agree on finite / infinite ({task['finite']} finite), "
              f"largest relative difference {task['max_relative_difference']:.2g}.", '',
              '## Files', '',
              '`robustness.json` (every number of this page), `robustness_noise.png`, '
              '`min_friction.png`; regenerate with `grasp-quality bench robustness` '
              '(`--quick` for a smoke run).', '']
    return '\n'.join(lines)

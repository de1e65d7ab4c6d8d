"""
Turn the paper benchmark's measurements into its report: numbers, claims and paper.md.

:func:`summarise` gathers the JSON-ready numbers of every section, :func:`claims` decides
which of the paper's claims held in the run, and :func:`markdown` writes paper.md, section
by section in :data:`SECTIONS` order, beside the paper's own numbers (:data:`PAPER`).
"""

import math
from typing import Any, Dict, List, Tuple

import numpy as np

from .paper_measure import agreement, disagreements, ENGINE_NAMES, LABELS, median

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
        return wins == len(ratios), median(ratios), wins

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
            ratio = median(ratios)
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
        f"(seed {params['seed']}), so the grasps, verdicts and qualities are the same on every "
        'run; '
        'only the timings vary.', '', SECTIONS[0], '',
        '| claim of the paper | held here? | evidence |', '| --- | --- | --- |']
    for claim in report['claims']:
        lines.append(f"| {claim['claim']} | {_held(claim['held'])} | {claim['evidence']} |")
    lines += [
        '', "The *per-grasp path* is `engine='reference'`: for each grasp, validation, the "
        'wrenches and one `scipy.optimize.linprog` (HiGHS) call per LP, in Python. The '
        '*batched engine* is the default `evaluate_batch`: a compiled (numba) dense simplex '
        'over the whole batch. Epsilon is qhull (`scipy.spatial.ConvexHull`) per grasp on '
        'the per-grasp path; the batched engine decides force closure by the exact LP and '
        'finds the facet nearest the origin without the whole hull, by a compiled search that '
        'grows an inner hull where it is nearest (qhull only where that search cannot certify '
        'its answer).', '', SECTIONS[1], '',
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
        f"Fig. 3 and Table I: every method median of {params['repeats_fast']} runs on the "
        'batched engine; Alg. 1 and ray shooting median of '
        f"{params['repeats_reference']} runs on the per-grasp path, the other methods one "
        'run there',
        '- conventions (tangent frames, cone edges, torque origin = object frame origin, '
        'torque scale r = largest contact distance from it) are those of '
        '[docs/conventions.md](../conventions.md); the tolerances those of '
        '`grasp_quality/core/tolerances.py`', '']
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
             "The paper's 4-contact example (taken from Liu [13]; its contacts are in "
             '[docs/conventions.md](../conventions.md)) at mu = 0.5 (force closure) and '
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
    fast_ch = 1e6 * fig3['fast']['epsilon'] / report['fig3']['grasps']
    rs_claim = report['claims'][0]['held']
    paper_rs = [p[2] / p[1] for p in PAPER['table1'].values()]
    paper_rs.append(paper['ray_shooting'] / paper['p3'])
    ch_ratio = {e: median([r['seconds'][e]['epsilon'] / r['seconds'][e]['p3'] for r in table]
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
        'as [docs/conventions.md](../conventions.md) says, we take the centroid of the '
        'primitive wrenches, so our '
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
        f"paper: {1e3 * paper['epsilon'] / 1000:.0f} ms); the batched engine's epsilon, "
        'which builds only the part of the hull nearest the origin and only for '
        f'force-closure grasps, {fast_ch:.0f} us. CH / CA time ratios, median over the data '
        f"sets: {ch_ratio['reference']:.1f} on the per-grasp path, {ch_ratio['fast']:.0f} on "
        f'the batched engine (the paper: {min(paper_ch):.0f} to {max(paper_ch):.0f}). '
        + ('On the per-grasp path the gap is much smaller than in the paper because the '
           'fixed cost of a `linprog` call dominates Alg. 1 there, while qhull is compiled. '
           if ch_ratio['reference'] < min(paper_ch) else '')
        + ("The batched engine's gap is as large as the paper's or larger."
           if ch_ratio['fast'] >= min(paper_ch) else
           "The batched engine's gap is smaller than the paper's: its epsilon does not "
           'compute the whole hull, which is the cost the paper measures.'),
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

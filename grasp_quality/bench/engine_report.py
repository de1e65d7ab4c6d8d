"""
Present the engine benchmark: bench.md (medians, ratios, targets) and the growth plots.

Works from the report :func:`grasp_quality.bench.engine.run` measured; nothing here
measures or judges a time beyond comparing each figure with its stated target.
"""

from pathlib import Path
from typing import Any, Dict, List, Sequence, Tuple

#: A target: (figure key, comparison '>=', '<=', '<' or '==', threshold, unit).
Target = Tuple[str, str, float, str]


def plot_growth(growth: Dict[str, List[Dict]], out: Path) -> List[str]:
    """Plot the cost per grasp against m and against n; return the PNG names written."""
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError:
        return []
    written = []
    for key, label in (('m', 'cone edges m (n = 4)'), ('n', 'contacts n (m = 12)')):
        rows = growth[key]
        figure, axes = plt.subplots(figsize=(6, 4))
        axes.plot([r[key] for r in rows], [r['fast_us'] for r in rows], 'o-',
                  label='batched engine')
        axes.plot([r[key] for r in rows], [r['reference_us'] for r in rows], 's--',
                  label='scipy reference')
        axes.plot([r[key] for r in rows], [r['epsilon_us'] for r in rows], '^-',
                  label='epsilon, batched engine')
        axes.set_xlabel(label)
        axes.set_ylabel('time per grasp, p3 unless named [µs]')
        axes.set_yscale('log')
        axes.grid(True, which='both', alpha=0.3)
        axes.legend()
        figure.tight_layout()
        path = out / f'growth_{key}.png'
        figure.savefig(path, dpi=120)
        plt.close(figure)
        written.append(path.name)
    return written


def markdown(report: Dict[str, Any], targets: Sequence[Target]) -> str:
    """
    Render the report as markdown: medians and ratios, then each target and its figure.

    Parameters
    ----------
    report : dict
        What :func:`grasp_quality.bench.engine.run` measured, ``figures`` included.
    targets : sequence of (figure key, comparison, threshold, unit)
        The targets to check; one whose figure was not measured is left out.

    Returns
    -------
    str
        The text of bench.md.

    """
    engine = report['engine']
    lines = ['# grasp_quality benchmark', '',
             f"{report['environment']['cpu']}, Python {report['environment']['python']}, "
             f"one thread; {report['parameters']['batch']:,} random spheroid grasps "
             '(n = 4, m = 12, mu = 0.4); reference = per-grasp scipy/HiGHS, same run.', '',
             '| measure | batched engine | scipy reference | ratio |', '| --- | --- | --- | --- |']
    for method in ('p3', 'p4', 'exact', 'ray_shooting'):
        row = engine[method]
        lines.append(f"| `evaluate_batch` {method} | {row['fast']['grasps_per_s']:,.0f} grasps/s"
                     f" | {row['reference']['grasps_per_s']:,.0f} grasps/s"
                     f" | {row['speedup']:,.0f}x |")
    for key in ('m12', 'm24'):
        row = report['epsilon'][key]
        lines.append(f"| `evaluate_batch` epsilon, m = {row['cone_edges']} | "
                     f"{row['fast']['grasps_per_s']:,.0f} grasps/s | qhull per grasp "
                     f"{row['qhull']['grasps_per_s']:,.1f} grasps/s | {row['speedup']:,.0f}x |")
    single = engine['single_p3']
    lines.append(f"| `evaluate` one grasp, p3 (median) | {single['fast']['median_us']:.1f} us"
                 f" | {single['reference']['median_us']:.0f} us | {single['speedup']:.0f}x |")
    memory = report['memory']
    lines.append(f"| {memory['grasps']:,}-grasp batch, peak RSS | "
                 f"{memory['peak_rss_mb']:,.0f} MB ({memory['grasps_per_s']:,.0f} grasps/s) "
                 '| | |')
    for method in ('p3', 'p4', 'exact', 'ray_shooting'):
        row = engine[method]
        lines.append(f"| verdicts {method} vs reference | {row['verdict_mismatches']} "
                     f"mismatches of {row['compared']} ({row['marginal']} marginal skipped)"
                     ' | | |')
    for key in ('m12', 'm24'):
        row = report['epsilon'][key]
        lines.append(f"| epsilon m = {row['cone_edges']} vs qhull | {row['mismatches']} "
                     f"mismatches of {row['compared']} (verdict, code, flag, value to 1e-9);"
                     f" {row['fallbacks']:,} of {row['fallback_of']:,} grasps left to qhull"
                     ' | | |')
    for row in report.get('node', {}).get('rows', []) + report.get('label', {}).get('rows', []):
        lines.append(row)
    if 'p3_again' in report:
        start = engine['p3']['fast']['grasps_per_s']
        again = dict(report['p3_again'])
        end = again.pop('end')['grasps_per_s']
        before = ''.join(f", before {name} {rate['grasps_per_s']:,.0f}"
                         for name, rate in again.items())
        lines.append(f'| `evaluate_batch` p3 again, at the end of the run (the `*_per_p3` '
                     f'figures divide by the first; grasps/s{before}) | '
                     f'{end:,.0f} grasps/s | at the start '
                     f'{start:,.0f} grasps/s | {end / start:.2f}x |')
    lines += ['', '## Targets', '', '| target | measured | met |', '| --- | --- | --- |']
    figures = report['figures']
    checks = {'>=': lambda a, b: a >= b, '<=': lambda a, b: a <= b,
              '<': lambda a, b: a < b, '==': lambda a, b: a == b}
    for key, comparison, threshold, unit in targets:
        if key not in figures:
            continue
        value = figures[key]
        if isinstance(value, int):
            shown = f'{value:,}'
        else:
            shown = (f'{value:.3g}' if abs(value) < 0.1 else f'{value:,.2f}' if abs(value) < 10
                     else f'{value:,.1f}')           # 1.46, not 1.5; 0.0412, not 0.04
        limit = f'{threshold:.3g}' if 0 < abs(threshold) < 0.1 else f'{threshold:,}'
        lines.append(f'| {key} {comparison} {limit} {unit} | {shown} | '
                     f"{'yes' if checks[comparison](value, threshold) else 'NO'} |")
    lines += ['', '## Growth (per grasp)', '',
              '| n | m | p3 batched [us] | p3 reference [us] | epsilon batched [us] |',
              '| --- | --- | --- | --- | --- |']
    for key in ('m', 'n'):
        for row in report['growth'][key]:
            lines.append(f"| {row['n']} | {row['m']} | {row['fast_us']:.1f} | "
                         f"{row['reference_us']:.0f} | {row['epsilon_us']:.1f} |")
    return '\n'.join(lines) + '\n'

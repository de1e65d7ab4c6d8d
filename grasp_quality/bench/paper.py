"""
Reproduce the paper's experiments (Fig. 2, Fig. 3, Table I, Fig. 5) and report them honestly.

``grasp-quality bench paper [--out DIR] [--quick]`` (or ``python -m
grasp_quality.bench.paper``) runs, deterministically (fixed seeds), on one thread:

* **Fig. 2**: run time against the cone sides m = 4..40 for the paper's 4-contact example
  (``docs/conventions.md``) at mu = 0.5 (force closure) and mu = 0.3 (not), for Alg. 1 (p3), Alg. 2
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
output directory (default ``docs/results/``).  Measuring is :mod:`.paper_measure`, the
figures :mod:`.paper_plots`, the report's numbers, claims and text :mod:`.paper_report`;
this module runs them in order and writes the files.  ``quick=True`` runs a reduced
version of every section (a smoke test; its numbers are not for reporting).
"""

import csv
import os
from pathlib import Path
import sys
import time
from typing import Any, Dict, List, Optional, Sequence

from .engine import pin_threads
from .paper_measure import (environment, experiment_sizes, good_grasps, measure_fig2,
                            measure_fig3, measure_table1, METHODS, Progress, SEED)
from .paper_plots import plot_fig2, plot_fig3, plot_fig5
from .paper_report import markdown, summarise
from .strict_json import jsonable, to_strict_json


def _write_csv(path: Path, rows: List[Dict[str, Any]]) -> None:
    if not rows:
        path.write_text('')
        return
    with path.open('w', newline='') as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0].keys()))
        writer.writeheader()
        for row in rows:
            writer.writerow(row)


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
    settings = experiment_sizes(quick)
    started = time.perf_counter()
    report: Dict[str, Any] = {'parameters': dict(settings, quick=quick, seed=SEED),
                              'environment': environment()}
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
    report = jsonable(report)
    (out / 'paper.json').write_text(to_strict_json(report, indent=1))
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

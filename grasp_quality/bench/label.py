"""
How ``grasp-quality label`` scales with workers, and what it costs over ``evaluate_batch``.

On the paper's random spheroid grasps (4 contacts, p3, m = 12, mu = 0.5):

* ``label_scaling`` = rate of :func:`grasp_quality.dataset.label` with 2 workers / its rate
  with 1 worker (target >= 1.7 on 2 cores);
* ``label_overhead`` = time of ``label`` with 1 worker / time of one process doing the same
  job without Dask, Parquet read and write included (target <= 1.25): pyarrow reads the
  input a row group (250,000 grasps) at a time, numpy reshapes the columns into (B, 4, 3)
  arrays, :func:`~grasp_quality.evaluate_batch` evaluates them and pyarrow writes label's
  columns into one file.  ``label``'s time is the whole call: planning (reading the ids),
  reading the contacts, evaluating, writing the labels, Dask's scheduling; the cluster is
  started and its workers have loaded the compiled kernels before the clock starts, as the
  one process has.  ``engine_overhead`` = ``label``'s time / the one process's
  ``evaluate_batch`` calls alone is reported beside it.

The input is written once, to a cache directory, and reused by later runs.

Run alone: ``python -m grasp_quality.bench.label --grasps 200000`` (a check of direction);
``grasp-quality bench --label`` adds it to bench.json with 5,000,000 grasps.
"""

import argparse
import json
import os
from pathlib import Path
import shutil
import sys
import tempfile
import time
from typing import Any, Callable, Dict, Iterator, List, Optional, Sequence, Tuple

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..core import evaluate_batch
from ..core.random_grasps import spheroid_grasps
from ..dataset import dask_client, DEFAULT_PARTITION_GRASPS, label, LabelOptions
from ..dataset.schema import NORMAL_COLUMNS, POINT_COLUMNS

__all__ = ['LABEL_TARGETS', 'GRASPS', 'bench_input', 'measure_label', 'label_figures',
           'main']

#: The labelling targets: (figure key, comparison, threshold, unit).
LABEL_TARGETS = [
    ('label_scaling', '>=', 1.7, 'x (2 workers / 1 worker, p3, 4 contacts)'),
    ('label_overhead', '<=', 1.25,
     'x (label, 1 worker / one process: Parquet in, evaluate_batch, Parquet out)'),
]
#: Grasps of the measurement that counts.
GRASPS = 5_000_000
#: Grasps generated, written and evaluated by the reference at a time.
_SLICE = 250_000
_CONTACTS = 4
_FRICTION = 0.5


def _cache_directory() -> Path:
    root = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
    return Path(root) / 'grasp_quality' / 'bench'


def _slices(grasps: int, seed: int) -> Iterator[Tuple[int, np.ndarray, np.ndarray]]:
    """Yield (first grasp, points, normals) of the dataset, slice by slice, from one seed."""
    rng = np.random.default_rng(seed)
    for first in range(0, grasps, _SLICE):
        points, normals = spheroid_grasps(rng, min(_SLICE, grasps - first), _CONTACTS)
        yield first, points, normals


def bench_input(grasps: int, seed: int, directory: Optional[Path] = None) -> Path:
    """
    Return the benchmark's contact file, writing it if no earlier run did.

    Parameters
    ----------
    grasps : int
        Grasps (4 contacts each).
    seed : int
        Seed of the spheroid grasps.
    directory : pathlib.Path, optional
        Where to keep it (default: ``$XDG_CACHE_HOME/grasp_quality/bench``).

    Returns
    -------
    pathlib.Path
        ``label-<grasps>-<seed>.parquet``, one row group per 250,000 grasps.

    """
    directory = directory or _cache_directory()
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f'label-{grasps}-{seed}.parquet'
    if path.exists():
        return path
    schema = pa.schema([('grasp_id', pa.int64())] + [
        (name, pa.float64()) for name in ('x', 'y', 'z', 'normal_x', 'normal_y', 'normal_z')])
    temporary = path.with_name(f'.{path.name}.{os.getpid()}.tmp')
    with pq.ParquetWriter(temporary, schema) as writer:
        for first, points, normals in _slices(grasps, seed):
            count = points.shape[0]
            columns = [np.repeat(np.arange(first, first + count), _CONTACTS)]
            columns += [points[..., k].ravel() for k in range(3)]
            columns += [normals[..., k].ravel() for k in range(3)]
            writer.write_table(pa.Table.from_arrays(columns, schema=schema),
                               row_group_size=count * _CONTACTS)
    os.replace(temporary, path)
    return path


def _warm_up() -> None:
    """Load the compiled p3 kernels, as the reference's process has them."""
    points, normals = spheroid_grasps(np.random.default_rng(0), 64, _CONTACTS)
    evaluate_batch(points, normals, _FRICTION)


def _reference_labels(ids: np.ndarray, result: Any, schema: pa.Schema) -> pa.Table:
    """Build the label table of one row group's results: label's columns, from a BatchResult."""
    columns = {'grasp_id': ids, 'valid': result.valid, 'code': result.code,
               'detail': result.detail, 'error': result.errors,
               'force_closure': result.force_closure, 'quality': result.quality,
               'marginal': result.marginal, 'n_contacts': result.n_contacts.astype(np.int32),
               'q_p3': result.q_p3}
    return pa.Table.from_arrays([pa.array(columns[name], type=schema.field(name).type)
                                 for name in schema.names], schema=schema)


def _time_reference(source: Path, scratch: Path) -> Tuple[float, float, int]:
    """
    Time one process labelling the input: each row group read, evaluated, its labels written.

    Returns (seconds, seconds of the evaluate_batch calls, force-closure grasps).  The
    script a user would write without Dask: pyarrow reads a row group (250,000 grasps, 4
    contacts each in order), numpy reshapes its columns into (B, 4, 3) arrays,
    :func:`evaluate_batch` evaluates them, and pyarrow writes label's columns into one
    Parquet file.
    """
    _warm_up()
    schema = LabelOptions.build(friction=_FRICTION).schema()
    closure, engine_s = 0, 0.0
    started = time.perf_counter()
    contacts = pq.ParquetFile(source)
    # Written as label writes its partitions: a dictionary for the errors only.
    with pq.ParquetWriter(scratch / 'reference.parquet', schema,
                          use_dictionary=['error']) as writer:
        for group in range(contacts.num_row_groups):
            table = contacts.read_row_group(group)

            def grid(names: Sequence[str]) -> np.ndarray:
                return np.stack([table.column(name).to_numpy() for name in names],
                                axis=-1).reshape(-1, _CONTACTS, 3)

            points, normals = grid(POINT_COLUMNS), grid(NORMAL_COLUMNS)
            evaluating = time.perf_counter()
            result = evaluate_batch(points, normals, _FRICTION)
            engine_s += time.perf_counter() - evaluating
            ids = table.column('grasp_id').to_numpy()[::_CONTACTS]
            writer.write_table(_reference_labels(ids, result, schema))
            closure += int(result.force_closure.sum())
    return time.perf_counter() - started, engine_s, closure


def _time_label(source: Path, workers: int, partition_grasps: int,
                scratch: Path) -> Dict[str, Any]:
    output = scratch / f'labels-{workers}'
    shutil.rmtree(output, ignore_errors=True)
    with dask_client(workers=workers) as client:
        # Every worker loads the kernels, pyarrow and the dataset code before the clock starts.
        client.run(_warm_up)
        label(bench_input(4 * workers, 0, source.parent), scratch / f'warm-up-{workers}',
              partition_grasps=1, client=client)
        started = time.perf_counter()
        summary = label(source, output, friction=_FRICTION, partition_grasps=partition_grasps,
                        client=client)
        seconds = time.perf_counter() - started
    shutil.rmtree(output, ignore_errors=True)
    return {'workers': workers, 'seconds': seconds, 'grasps_per_s': summary.grasps / seconds,
            'partitions': summary.partitions, 'force_closure': summary.force_closure}


def measure_label(grasps: int = GRASPS, seed: int = 2015,
                  partition_grasps: Optional[int] = None,
                  directory: Optional[Path] = None,
                  progress: Optional[Callable[[str], None]] = None) -> Dict[str, Any]:
    """
    Measure ``label`` with 1 and 2 workers and ``evaluate_batch`` on the same grasps.

    Parameters
    ----------
    grasps : int
        Grasps of the dataset (>= 5,000,000 for the figures that count).
    seed : int
        Seed of the spheroid grasps.
    partition_grasps : int, optional
        Grasps per partition (default: label's, or an eighth of the grasps if smaller, so
        that both workers have partitions to share).
    directory : pathlib.Path, optional
        Where the input is kept between runs.
    progress : callable(str), optional
        Receives a line per step.

    Returns
    -------
    dict
        ``reference`` (seconds, grasps_per_s, evaluate_batch_seconds), ``workers_1`` and
        ``workers_2`` (seconds, grasps_per_s, partitions), ``label_scaling``,
        ``label_overhead``, ``engine_overhead``, ``force_closure_agrees`` (label's count of
        force-closure grasps is evaluate_batch's) and ``rows`` (bench.md's lines).

    """
    progress = progress or (lambda text: print(text, file=sys.stderr, flush=True))
    if partition_grasps is None:
        partition_grasps = max(1, min(DEFAULT_PARTITION_GRASPS, grasps // 8))
    progress(f'label: the input, {grasps:,} spheroid grasps (written once, then reused)')
    source = bench_input(grasps, seed, directory)
    with tempfile.TemporaryDirectory(prefix='gq-label-bench-') as scratch:
        progress('label: evaluate_batch in this process')
        reference_s, engine_s, closure = _time_reference(source, Path(scratch))
    report: Dict[str, Any] = {
        'parameters': {'grasps': grasps, 'seed': seed, 'contacts': _CONTACTS,
                       'method': 'p3', 'cone_edges': 12, 'friction': _FRICTION,
                       'partition_grasps': partition_grasps},
        'reference': {'seconds': reference_s, 'grasps_per_s': grasps / reference_s,
                      'evaluate_batch_seconds': engine_s}}
    with tempfile.TemporaryDirectory(prefix='gq-label-bench-') as scratch:
        for workers in (1, 2):
            progress(f'label: {workers} worker(s)')
            report[f'workers_{workers}'] = _time_label(source, workers, partition_grasps,
                                                       Path(scratch))
    report['label_scaling'] = (report['workers_2']['grasps_per_s']
                               / report['workers_1']['grasps_per_s'])
    report['label_overhead'] = report['workers_1']['seconds'] / reference_s
    report['engine_overhead'] = report['workers_1']['seconds'] / engine_s
    report['force_closure_agrees'] = all(report[f'workers_{w}']['force_closure'] == closure
                                         for w in (1, 2))
    report['rows'] = markdown_rows(report)
    return report


def label_figures(report: Dict[str, Any]) -> Dict[str, float]:
    """Return the figures of :data:`LABEL_TARGETS` from :func:`measure_label`'s report."""
    return {'label_scaling': report['label_scaling'],
            'label_overhead': report['label_overhead']}


def markdown_rows(report: Dict[str, Any]) -> List[str]:
    """Return the report's rows for a markdown table (measure | label | reference | ratio)."""
    reference = report['reference']
    rows = []
    for workers in (1, 2):
        run = report[f'workers_{workers}']
        rows.append(f"| `label`, {workers} worker(s), {report['parameters']['grasps']:,} grasps"
                    f" (Parquet in and out) | {run['grasps_per_s']:,.0f} grasps/s | "
                    'one process (Parquet in, `evaluate_batch`, Parquet out) '
                    f"{reference['grasps_per_s']:,.0f} grasps/s | "
                    f"{reference['seconds'] / run['seconds']:.2f}x |")
    return rows


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Measure at the size given and print the report as JSON (a check of direction)."""
    parser = argparse.ArgumentParser(prog='python -m grasp_quality.bench.label',
                                     description=__doc__.split('\n\n')[0])
    parser.add_argument('--grasps', type=int, default=GRASPS)
    parser.add_argument('--partition-grasps', type=int, default=None)
    parser.add_argument('--seed', type=int, default=2015)
    args = parser.parse_args(argv)
    from .engine import pin_threads
    if pin_threads():       # one BLAS / numba thread here too, as in the workers
        command = [sys.executable, '-m', 'grasp_quality.bench.label'] + sys.argv[1:]
        os.execv(sys.executable, command)
    report = measure_label(args.grasps, args.seed, args.partition_grasps)
    print(json.dumps(report, indent=2, allow_nan=False))
    return 0


if __name__ == '__main__':
    sys.exit(main())

"""
Labelling Parquet contact datasets (grasp_quality.dataset) on Dask.

On a LocalCluster, on a real ``dask scheduler`` and ``dask worker`` on 127.0.0.1, and a run
killed mid-way and resumed.

Every label is compared with evaluate_batch on the same contacts.  The dataset has grasps of
3, 4 and 5 contacts, bad rows (NaN, a null, a zero normal, a negative friction, too few
contacts), files of float32 and float64 columns, a friction column in one file only, small
row groups and grasps whose rows run from one file into the next.
"""

import json
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import grasp_quality
from grasp_quality import evaluate_batch, Uncertainty
from grasp_quality.core.random_grasps import spheroid_grasps
from grasp_quality.dataset import (cluster_map, dask_client, DatasetError, label,
                                   label_table)
from grasp_quality.dataset.cluster import WORKER_ENVIRONMENT
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

REPO_ROOT = Path(grasp_quality.__file__).resolve().parent.parent
# Every method but epsilon (qhull, some 40 ms a grasp here): kept lean.
METHODS = ('p3', 'p4', 'exact', 'ray_shooting')
VALUES = ('q_p3', 'q_p4', 'margin', 'z_star')
MEASURES = ('p_force_closure', 'p_force_closure_low', 'p_force_closure_high',
            'expected_margin', 'min_friction', 'task_force')
#: Planner measures, small: 8 samples a grasp.
PLANNER_MEASURES = {'uncertainty': Uncertainty(samples=8, position_sigma=0.02,
                                               normal_sigma_deg=3.0, friction_sigma=0.1,
                                               seed=11),
                    'min_friction': True, 'task_wrench': (0.0, 0.0, -1.0, 0.0, 0.0, 0.2)}


def _environment() -> dict:
    return dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(REPO_ROOT)] + os.environ.get('PYTHONPATH', '').split(os.pathsep)))


def _wait(condition, what: str, processes, timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        for process in processes:
            assert process.poll() is None, f'{process.args[3]} exited: {process.communicate()}'
        assert time.monotonic() < deadline, f'no {what} in {timeout_s:g} s'
        time.sleep(0.05)


class Contacts:
    """A contact dataset in memory: one entry per contact, grasps in id order."""

    def __init__(self, seed: int, grasps: int, bad: bool = True) -> None:
        rng = np.random.default_rng(seed)
        counts = rng.choice([3, 4, 4, 4, 5], size=grasps)
        if bad:
            counts[7] = 1                                    # too few contacts
        self.ids = np.repeat(100 + 3 * np.arange(grasps), counts)
        points, normals = [], []
        for count in counts:
            p, n = spheroid_grasps(rng, 1, int(count))
            points.append(p[0])
            normals.append(n[0])
        self.points = np.concatenate(points)
        self.normals = np.concatenate(normals)
        self.friction = np.full(self.ids.size, 0.5)
        if bad:
            starts = np.r_[0, np.cumsum(counts)[:-1]]
            self.points[starts[3], 1] = math.nan
            self.normals[starts[5] + 1] = 0.0
            self.null_row = starts[9] + 2                    # x is null in the file
            self.points[self.null_row, 0] = math.nan
        self.counts = counts

    def table(self, rows: slice, float32: bool = False, friction: bool = False) -> pa.Table:
        kind = np.float32 if float32 else np.float64
        columns = {'grasp_id': pa.array(self.ids[rows], pa.int32() if float32 else pa.int64())}
        for k, name in enumerate(('x', 'y', 'z')):
            columns[name] = self.points[rows, k].astype(kind)
        for k, name in enumerate(('normal_x', 'normal_y', 'normal_z')):
            columns[name] = self.normals[rows, k].astype(kind)
        if friction:
            columns['friction'] = self.friction[rows].astype(kind)
        table = pa.table(columns)
        null_row = getattr(self, 'null_row', -1)
        start, stop, _ = rows.indices(self.ids.size)
        if start <= null_row < stop:
            x = table.column('x').to_pylist()
            x[null_row - start] = None
            table = table.set_column(1, 'x', pa.array(x, table.schema.field('x').type))
        return table

    def write(self, directory: Path, cuts, float32=(), friction=()) -> None:
        """Write files a.parquet, b.parquet, ... cut at the given rows (row groups of 7)."""
        directory.mkdir(parents=True, exist_ok=True)
        bounds = [0] + list(cuts) + [self.ids.size]
        for number, (low, high) in enumerate(zip(bounds[:-1], bounds[1:])):
            rows = slice(low, high)
            if number in float32:
                for array in (self.points, self.normals, self.friction):
                    array[rows] = array[rows].astype(np.float32)
            if number in friction:
                self.friction[rows] = np.linspace(0.2, 0.9, high - low).astype(
                    np.float32 if number in float32 else np.float64)
                if number == friction[0] and high - low > 4:
                    self.friction[low + 4] = -1.0
            table = self.table(rows, number in float32, number in friction)
            pq.write_table(table, directory / f'{chr(97 + number)}.parquet', row_group_size=7)

    def expected(self, method=METHODS, friction=None, **measures) -> dict:
        """Evaluate every grasp with evaluate_batch, one call per contact count."""
        starts = np.r_[0, np.cumsum(self.counts)[:-1]]
        grasps = self.counts.size
        columns = {name: np.full(grasps, math.nan)
                   for name in ('quality',) + VALUES + MEASURES}
        columns.update({name: np.zeros(grasps, bool)
                        for name in ('valid', 'force_closure', 'marginal')})
        columns['error'] = np.full(grasps, None, object)
        for count in np.unique(self.counts):
            chosen = np.flatnonzero(self.counts == count)
            rows = starts[chosen, None] + np.arange(count)
            result = evaluate_batch(self.points[rows], self.normals[rows],
                                    self.friction[rows] if friction is None else friction,
                                    method=method, **measures)
            for name in ('valid', 'force_closure', 'marginal', 'quality') + VALUES + MEASURES:
                if getattr(result, name) is not None:
                    columns[name][chosen] = getattr(result, name)
            columns['error'][chosen] = result.errors
        columns['grasp_id'] = self.ids[starts]
        columns['n_contacts'] = self.counts
        return columns


def assert_labels_equal(table: pa.Table, expected: dict, values=VALUES) -> None:
    """Every verdict, value and error of ``table`` equals evaluate_batch's, one row a grasp."""
    table = table.sort_by('grasp_id')
    assert table.num_rows == expected['grasp_id'].size
    np.testing.assert_array_equal(table.column('grasp_id').to_numpy(), expected['grasp_id'])
    for name in ('valid', 'force_closure', 'marginal', 'n_contacts'):
        np.testing.assert_array_equal(table.column(name).to_numpy(zero_copy_only=False),
                                      expected[name], err_msg=name)
    for name in ('quality',) + tuple(values):
        np.testing.assert_array_equal(table.column(name).to_numpy(), expected[name],
                                      err_msg=name)
    assert table.column('error').to_pylist() == list(expected['error'])


_STARTED_WITH_TRIM = os.getenv('MALLOC_TRIM_THRESHOLD_')


@pytest.fixture(scope='module')
def client():
    with dask_client(workers=2) as connected:
        yield connected


@pytest.fixture(scope='module')
def dataset(tmp_path_factory):
    contacts = Contacts(seed=15, grasps=150)
    directory = tmp_path_factory.mktemp('contacts')
    # Cut inside grasps (rows 201, 402 fall mid-grasp for this seed: checked below).
    contacts.write(directory, cuts=(201, 402), float32=(1,), friction=(1,))
    return contacts, directory


def test_embedded_workers_run_one_thread_and_keep_the_adaptive_allocator(client):
    for name, value in WORKER_ENVIRONMENT.items():
        assert set(client.run(os.getenv, name).values()) == {value}
    # Dask's default MALLOC_TRIM_THRESHOLD_ would slow labelling by a fifth.  A worker
    # inherits this process's own value (and a nanny with the default writes the default
    # into this process's environment), so compare with the value this process started with.
    trim = client.run(os.getenv, 'MALLOC_TRIM_THRESHOLD_')
    assert len(trim) == 2 and set(trim.values()) == {_STARTED_WITH_TRIM}


def test_dataset_cuts_fall_inside_grasps(dataset):
    contacts, _ = dataset
    assert contacts.ids[200] == contacts.ids[201] and contacts.ids[401] == contacts.ids[402]


def test_label_on_a_local_cluster_equals_evaluate_batch(client, dataset, tmp_path):
    contacts, directory = dataset
    output = tmp_path / 'labels'
    summary = label(directory, output, method=METHODS, partition_grasps=16, client=client)
    expected = contacts.expected()
    assert summary.grasps == expected['grasp_id'].size
    assert summary.valid == int(expected['valid'].sum()) < summary.grasps
    assert summary.force_closure == int(expected['force_closure'].sum()) > 0
    parts = sorted(output.glob('part-*.parquet'))
    assert len(parts) == summary.partitions
    assert all(pq.ParquetFile(part).metadata.num_rows <= 16 for part in parts)
    assert_labels_equal(pq.read_table(output), expected)
    errors = [e for e in pq.read_table(output).column('error').to_pylist() if e]
    assert any('NaN' in error for error in errors) and any('zero' in error for error in errors)
    assert any('friction' in error for error in errors)

    times = {part: part.stat().st_mtime_ns for part in parts}
    again = label(directory, output, method=METHODS, partition_grasps=16, client=client)
    assert again.skipped_partitions == summary.partitions and again.valid == 0
    assert {part: part.stat().st_mtime_ns for part in parts} == times


def test_label_table_groups_shuffled_rows(dataset):
    contacts, _ = dataset
    table = contacts.table(slice(None), friction=True)
    # Rows of different grasps interleaved; a grasp's own rows keep their order (its
    # contacts' order is part of the grasp: Q_P3 starts from its first contact).
    keys = np.random.default_rng(3).random(table.num_rows)
    for start, count in zip(np.r_[0, np.cumsum(contacts.counts)[:-1]], contacts.counts):
        keys[start:start + count] = np.sort(keys[start:start + count])
    order = np.argsort(keys)
    assert (np.diff(contacts.ids[order]) < 0).any()
    labels = label_table(table.take(pa.array(order)), method='p3,exact', **PLANNER_MEASURES)
    assert_labels_equal(labels, contacts.expected(('p3', 'exact'), **PLANNER_MEASURES),
                        values=('q_p3', 'margin') + MEASURES)
    assert labels.schema.names[-8:] == ['q_p3', 'margin'] + list(MEASURES)
    assert 0 < np.nanmean(labels.column('p_force_closure').to_numpy()) < 1


def test_other_options_are_refused_then_overwritten(client, tmp_path):
    contacts = Contacts(seed=4, grasps=30, bad=False)
    contacts.write(tmp_path / 'in', cuts=())
    output = tmp_path / 'out'
    label(tmp_path / 'in', output, partition_grasps=8, client=client)
    with pytest.raises(DatasetError, match='options.friction'):
        label(tmp_path / 'in', output, friction=0.3, partition_grasps=8, client=client)
    summary = label(tmp_path / 'in', output, friction=0.3, partition_grasps=8, client=client,
                    overwrite=True)
    assert summary.skipped_partitions == 0
    assert_labels_equal(pq.read_table(output), contacts.expected(('p3',), friction=0.3),
                        values=('q_p3',))


def test_unreadable_or_malformed_file_is_named(client, tmp_path):
    contacts = Contacts(seed=5, grasps=10, bad=False)
    contacts.write(tmp_path / 'in', cuts=(20,))
    (tmp_path / 'in' / 'b.parquet').write_bytes(b'not parquet at all')
    with pytest.raises(DatasetError, match=r'b\.parquet.*not a readable Parquet file'):
        label(tmp_path / 'in', tmp_path / 'out', client=client)
    pq.write_table(contacts.table(slice(20, None)).drop_columns(['normal_y']),
                   tmp_path / 'in' / 'b.parquet')
    with pytest.raises(DatasetError, match=r'b\.parquet: missing column\(s\) normal_y'):
        label(tmp_path / 'in', tmp_path / 'out2', client=client)


def test_unsorted_input_is_refused_naming_file_and_row(client, tmp_path):
    contacts = Contacts(seed=6, grasps=12, bad=False)
    contacts.ids[20:24] = contacts.ids[0]
    contacts.write(tmp_path / 'in', cuts=())
    with pytest.raises(DatasetError, match=r'a\.parquet: grasp_id decreases at row 20'):
        label(tmp_path / 'in', tmp_path / 'out', client=client)
    contacts = Contacts(seed=6, grasps=12, bad=False)
    contacts.write(tmp_path / 'in2', cuts=(20,))
    os.replace(tmp_path / 'in2' / 'a.parquet', tmp_path / 'in2' / 'c.parquet')
    with pytest.raises(DatasetError, match=r'c\.parquet.*below the last grasp_id.*b\.parquet'):
        label(tmp_path / 'in2', tmp_path / 'out2', client=client)


def test_cluster_map_keeps_the_order_of_items_and_raises_failures(client):
    seen = []
    assert cluster_map(abs, [-3, 2, -1, 0], client=client,
                       progress=lambda done, total: seen.append((done, total))) == [3, 2, 1, 0]
    assert seen == [(1, 4), (2, 4), (3, 4), (4, 4)]
    with pytest.raises(ValueError, match='math domain error'):
        cluster_map(math.sqrt, [4.0, -1.0], client=client)


def _part_files(output: Path) -> list:
    return sorted(output.glob('part-*.parquet'))


def test_a_run_killed_mid_way_resumes_with_one_row_per_grasp(client, tmp_path):
    contacts = Contacts(seed=7, grasps=400)
    contacts.write(tmp_path / 'in', cuts=(500,))
    output = tmp_path / 'out'
    command = [sys.executable, '-m', 'grasp_quality.cli', 'label', str(tmp_path / 'in'),
               str(output), '--workers', '1', '--partition-grasps', '2']
    process = subprocess.Popen(command, env=_environment(), start_new_session=True,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while len(_part_files(output)) < 3:
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline, 'no partition written in 120 s'
            time.sleep(0.002)
        os.killpg(process.pid, signal.SIGKILL)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
        _, stderr = process.communicate()
    assert b'label: 0/400 grasps' in stderr      # the progress line, plain (not a tty)
    written = len(_part_files(output))
    assert process.returncode == -signal.SIGKILL

    summary = label(tmp_path / 'in', output, partition_grasps=2, client=client)
    assert 3 <= written < summary.partitions, 'the run was not killed mid-way'
    assert summary.skipped_partitions >= written
    assert summary.partitions >= 200 and summary.grasps == 400
    assert not list(output.glob('.*.tmp'))
    assert len(_part_files(output)) == summary.partitions
    assert_labels_equal(pq.read_table(output), contacts.expected(('p3',)), values=('q_p3',))


@pytest.fixture
def scheduler(tmp_path):
    """Start a scheduler and one worker process; yield the scheduler's address."""
    scheduler_file = tmp_path / 'scheduler.json'
    dask = [sys.executable, '-m', 'dask']
    started = []
    try:
        started.append(subprocess.Popen(
            dask + ['scheduler', '--host', '127.0.0.1', '--port', '0', '--no-dashboard',
                    '--scheduler-file', str(scheduler_file)],
            env=_environment(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE))
        _wait(scheduler_file.exists, 'scheduler file', started)
        started.append(subprocess.Popen(
            dask + ['worker', '--scheduler-file', str(scheduler_file), '--host', '127.0.0.1',
                    '--no-dashboard', '--nthreads', '1', '--nworkers', '1'],
            env=_environment(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE))
        from distributed import Client
        with Client(scheduler_file=str(scheduler_file)) as client:
            client.wait_for_workers(1, timeout=120)
        address = json.loads(scheduler_file.read_text())['address']
        assert address.startswith('tcp://127.0.0.1:')
        yield address
    finally:
        # The worker first, alone: one that loses its scheduler while stopping retries the
        # connection for about 8 s before it exits.
        for process in reversed(started):
            process.terminate()
            try:
                process.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()
                process.communicate()


def test_label_through_a_dask_scheduler_and_worker_equals_evaluate_batch(scheduler, tmp_path):
    contacts = Contacts(seed=21, grasps=60)
    contacts.write(tmp_path / 'in', cuts=(90,), float32=(0,))
    summary = label(tmp_path / 'in', tmp_path / 'out', method='p3,exact', partition_grasps=9,
                    scheduler=scheduler, **PLANNER_MEASURES)
    assert summary.partitions == len(list((tmp_path / 'out').glob('part-*.parquet'))) >= 7
    assert_labels_equal(pq.read_table(tmp_path / 'out'),
                        contacts.expected(('p3', 'exact'), **PLANNER_MEASURES),
                        values=('q_p3', 'margin') + MEASURES)

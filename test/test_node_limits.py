"""
The node under a careless or hostile peer: query limits, locked parameters, signals, memory.

Probe style: the node runs in a subprocess (:class:`node_harness.NodeProcess`); this process
sends the queries and changes the parameters over the middleware, as any other would.
"""

import json
from pathlib import Path
import queue
import signal
import subprocess
import sys
import threading
import time

from cloud_helpers import grasps_to_cloud
from grasp_quality import evaluate
from grasp_quality.bag import bag_info, read_bag
from grasp_quality.core.codes import Code, describe
from grasp_quality.core.random_grasps import ellipsoid_contacts, spheroid_grasps
from grasp_quality.ros.cdr import read_header
from grasp_quality.ros.result_cloud import cdr_to_answer
from grasp_quality.service.limits import grasp_work, MeasureWork
from hypothesis import given, settings, strategies as st
from node_harness import NodeProcess
import numpy as np
import pytest
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

pytestmark = pytest.mark.ros

INVALID = 2
START_TIMEOUT = 90.0


def _grasps(sizes, seed=0):
    """Return a batch cloud of grasps with the given numbers of contacts (on an ellipsoid)."""
    rng = np.random.default_rng(seed)
    points, normals = zip(*(ellipsoid_contacts(rng, n) for n in sizes))
    return grasps_to_cloud([p.reshape(-1, 3) for p in points],
                           [n.reshape(-1, 3) for n in normals], friction=0.5, dtype=np.float64)


def _text(row):
    return describe(row['code'], row['detail'], n_contacts=row['n_contacts'],
                    cone_edges=row['cone_edges'])


def _set(peer, **values):
    """Set parameters of the node from this process; return the SetParametersResult list."""
    client = AsyncParameterClient(peer.node, '/grasp_quality')
    peer.spin_until(lambda: client.wait_for_services(timeout_sec=0.0), timeout=20.0)
    future = client.set_parameters([Parameter(k, value=v) for k, v in values.items()])
    peer.spin_until(future.done, timeout=20.0)
    return future.result().results


@pytest.fixture(scope='module')
def probe(tmp_path_factory):
    node = NodeProcess(log_dir=tmp_path_factory.mktemp('limits'))
    peer = node.peer()
    try:
        peer.wait_connected(timeout=START_TIMEOUT)
        yield node, peer
    finally:
        peer.close()
        status, log = node.stop()
        node.close()
        assert status == 0, log


def test_a_grasp_over_a_limit_is_refused_naming_it(probe):
    _, peer = probe
    rows = peer.query(_grasps([4, 65, 5])).rows
    assert rows['status'][0] != INVALID and rows['status'][2] != INVALID
    assert (rows['status'][1], rows['code'][1], rows['detail'][1]) == (
        INVALID, Code.TOO_MANY_CONTACTS, 64)
    assert rows['n_contacts'][1] == 65
    assert _text(rows[1]) == 'grasp has 65 contacts, more than max_contacts_per_grasp = 64'


def test_the_limits_are_read_only(probe):
    _, peer = probe
    for name, value in [('max_points_per_message', 10 ** 8), ('max_query_work', 2 ** 31),
                        ('max_contacts_per_grasp', 10 ** 6), ('max_lp_columns', 10 ** 8),
                        ('max_hull_points', 10 ** 8), ('lock_parameters', True)]:
        (result,) = _set(peer, **{name: value})
        assert not result.successful and 'read-only' in result.reason


def test_limits_hold_for_every_method(probe):
    _, peer = probe
    try:
        assert all(r.successful for r in _set(peer, method='epsilon'))
        rows = peer.query(_grasps([4, 11])).rows
        assert rows['status'][0] != INVALID
        assert (rows['code'][1], rows['detail'][1]) == (Code.TOO_MANY_HULL_POINTS, 128)
        assert _text(rows[1]) == ('epsilon: 11 contacts x 12 cone edges = 132 hull points, '
                                  'more than max_hull_points = 128')
        # epsilon at 4 x 12: 300 * 4 ** 1.2 * 12 ** 0.5 = 5485.1 per grasp, 2187 admitted.
        (row,) = peer.query(_grasps([4] * 2188)).rows
        assert (row['status'], row['n_contacts'], row['code'], row['detail']) == (
            INVALID, 0, Code.QUERY_TOO_COSTLY, 12_000_000)
        rows = peer.query(_grasps([4] * 2187), timeout=60.0).rows
        assert len(rows) == 2187 and (rows['status'] != INVALID).all()
        # exact at 256 edges: 2 x 4 x 256 = 2048 per 4-contact grasp, 5859 grasps admitted.
        assert all(r.successful for r in _set(peer, method='exact', cone_edges=256))
        (row,) = peer.query(_grasps([4] * 5860)).rows
        assert (row['n_contacts'], row['code']) == (0, Code.QUERY_TOO_COSTLY)
        rows = peer.query(_grasps([4] * 5859), timeout=60.0).rows
        assert len(rows) == 5859 and (rows['status'] != INVALID).all()
        assert all(r.successful for r in _set(peer, method='p4', cone_edges=256))
        rows = peer.query(_grasps([16, 17])).rows
        assert rows['status'][0] != INVALID
        assert _text(rows[1]) == ('grasp has 17 contacts x 256 cone edges = 4352 wrenches, '
                                  'more than max_lp_columns = 4096')
    finally:
        _set(peer, method='p3', cone_edges=12)


def test_locked_parameters_refuse_every_change(tmp_path):
    node = NodeProcess('lock_parameters:=true', 'method:=p4', log_dir=tmp_path)
    peer = node.peer()
    try:
        peer.wait_connected(timeout=START_TIMEOUT)
        (result,) = _set(peer, method='p3')
        assert not result.successful
        assert result.reason == ('parameters are locked (lock_parameters was set at start): '
                                 'method not changed')
        assert peer.query(_grasps([4])).rows['method'].tolist() == [1]       # p4
    finally:
        peer.close()
        status, log = node.stop()
        node.close()
    assert status == 0, log


def _heaviest_query():
    """Return the largest query the defaults admit: 1,000,000 points of 4-contact grasps."""
    points, normals = spheroid_grasps(np.random.default_rng(3), 250_000)
    return points, normals, grasps_to_cloud(points, normals, friction=0.5, dtype=np.float64)


#: A second process: connects, says "ready", and on "go" calls ~/evaluate and sends a small
#: query, saying "service <json>" and "sent <stamp>".
_SECOND_PEER = """
import json, sys
sys.path.insert(0, sys.argv[1])
from node_harness import Peer
from grasp_quality.core.fig2 import FIG2_OUTWARD, FIG2_POINTS
from cloud_helpers import contacts_to_cloud
import numpy as np
peer = Peer(domain_id=int(sys.argv[2]))
peer.wait_connected(timeout=60.0)
peer.spin_until(peer.trigger_client.service_is_ready, timeout=60.0)
print('ready', flush=True)
sys.stdin.readline()
success, answer = peer.trigger(timeout=60.0)
print('service', json.dumps({'stamp': answer['stamp'], 'first': answer['results'][0]}),
      flush=True)
peer.stamp_sec = 7000
stamp = peer.send(contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD, dtype=np.float64))
# Closed only once the node has the query: a writer destroyed right after publishing can
# take its sample with it.
from rclpy.duration import Duration
assert peer.publisher.wait_for_all_acked(Duration(seconds=60))
print('sent', stamp, flush=True)
peer.close()
"""


def test_the_heaviest_admitted_query_is_answered_within_800_mb_while_the_node_serves(tmp_path):
    node = NodeProcess(log_dir=tmp_path)
    peer = node.peer()
    second = subprocess.Popen(
        [sys.executable, '-c', _SECOND_PEER, str(Path(__file__).parent), str(node.domain_id)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    lines = queue.Queue()
    threading.Thread(target=lambda: [lines.put((line.strip() + ' ').split(' ', 1))
                                     for line in second.stdout], daemon=True).start()
    said = {}

    def heard(word):
        while not lines.empty():
            key, value = lines.get()
            said[key] = value.strip()
        return word in said

    try:
        peer.wait_connected(timeout=START_TIMEOUT)
        points, normals, cloud = _heaviest_query()
        peer.query(_grasps([4]))                      # every path warmed up
        peer.spin_until(lambda: heard('ready'), timeout=START_TIMEOUT)
        before = node.peak_rss_kib()
        stamp = peer.send(cloud)
        # The other process sends its small query only once the node holds the big one: two
        # writers' samples reach a reader in the order they arrive, and a sample of tens of MB
        # takes longer on the wire than a small one sent after it.
        assert peer.publisher.wait_for_all_acked(Duration(seconds=60))
        second.stdin.write('go\n')
        second.stdin.flush()
        # The other process's service call is answered, with the latest answered query (the
        # warm-up, or the big one when the job ended first: it takes about a second now).
        peer.spin_until(lambda: heard('service'), timeout=60.0)
        service = json.loads(said['service'])
        assert service['stamp']['sec'] in (stamp - 1, stamp) and service['first']['id'] == 0
        peer.spin_until(lambda: heard('sent'), timeout=60.0)
        answer = peer.answer(stamp, timeout=300.0)
        rise_mb = (node.peak_rss_kib() - before) / 1024
        # Queries are answered in arrival order: the small one queued behind the big one.
        small = peer.answer(int(said['sent']), timeout=60.0)
        assert [read_header(r)[0] for r in peer.results[1:]] == [stamp, int(said['sent'])]
        peer.spin_until(lambda: peer.health_values().get('queries') == '3', timeout=10.0)
        health = peer.health_values()
    finally:
        peer.close()
        second.kill()
        status, log = node.stop()
        node.close()
    print(f'1,000,000-point query ({len(cloud.data) / 1e6:.0f} MB): the node was busy '
          f"{float(health['max_query_busy_s']):.2f} s in its steps, its longest callback took "
          f"{float(health['max_callback_s']):.2f} s, its peak RSS rose {rise_mb:.0f} MB "
          f'(answer {len(answer.data) / 1e6:.0f} MB)')
    assert status == 0, log
    assert health['queued_queries'] == '0' and health['internal_errors'] == '0'
    # The job ran in steps, each a callback of its own, so the node served between them.
    assert float(health['max_callback_s']) < float(health['max_query_busy_s'])
    assert small.rows['status'].tolist() == [0]
    rows = answer.rows
    assert rows['grasp_id'].tolist() == list(range(250_000))
    for index in (0, 123_456, 249_999):
        expected = evaluate(points[index], normals[index], friction=0.5)
        assert (rows['status'][index] == 0) == expected.force_closure
        assert rows['quality'][index] == expected.quality
    assert rise_mb < 800


@pytest.mark.parametrize('signum', [signal.SIGTERM, signal.SIGINT], ids=['SIGTERM', 'SIGINT'])
def test_a_signal_during_the_heaviest_query_stops_the_node(tmp_path, signum):
    bag = tmp_path / 'busy'
    node = NodeProcess(f'record_bag:={bag}', log_dir=tmp_path)
    peer = node.peer()
    try:
        peer.wait_connected(timeout=START_TIMEOUT)
        _, _, cloud = _heaviest_query()
        size = len(cloud.data)
        peer.send(cloud)
        # Busy: the recorder thread has written the query (the executor took it), and no
        # answer has come yet.
        mcap_file = bag / 'busy_0.mcap'
        peer.spin_until(lambda: mcap_file.exists() and mcap_file.stat().st_size > size,
                        timeout=120.0)
        assert not peer.results
        signalled = time.monotonic()
        node.send_signal(signum)
        # "Within a few seconds": the stop flag is checked after every slice of the core.
        status, log = node.wait(timeout=30.0)
        print(f'{signal.Signals(signum).name} while busy: exited {status} '
              f'{time.monotonic() - signalled:.2f} s after the signal')
    finally:
        peer.close()
        node.close()
    assert status == 0, log
    assert 'Traceback' not in log and 'closed bag' in log
    info = bag_info(bag)
    assert info.closed and info.has_metadata_yaml
    counts = {t.name: t.message_count for t in info.topics}
    assert counts['/grasp_quality/contacts'] == 1 and counts['/grasp_quality/result'] == 1
    (answer,) = [m.data for m in read_bag(bag, topics=['/grasp_quality/result'])]
    _, _, rows = cdr_to_answer(answer)
    # Stopped while evaluating (one row refusing the query) or after it, with the answer
    # whole.
    said = describe(rows['code'][0], rows['detail'][0]) if len(rows) == 1 else 'whole'
    print(f'the answer: {said}')
    if len(rows) == 1:
        assert (rows['n_contacts'][0], rows['code'][0]) == (0, Code.INTERRUPTED)
        assert rows['detail'][0] < 250_000
    else:
        assert len(rows) == 250_000


@settings(max_examples=60, deadline=None)
@given(counts=st.lists(st.integers(1, 64), min_size=1, max_size=5),
       methods=st.lists(st.sampled_from(['p3', 'p4', 'exact', 'ray_shooting', 'epsilon']),
                        min_size=1, max_size=3, unique=True),
       cone_edges=st.integers(3, 40), samples=st.integers(0, 200),
       min_friction=st.booleans(), task_force=st.booleans())
def test_one_grasp_work_is_the_work_of_that_grasp_in_a_query(counts, methods, cone_edges,
                                                             samples, min_friction, task_force):
    # A one-grasp query's work is computed from an int, a query's from an array: the same
    # numbers, and a float for the int.
    measures = MeasureWork(samples, min_friction, task_force)
    works = grasp_work(np.array(counts), tuple(methods), cone_edges, measures)
    for count, work in zip(counts, works.tolist()):
        one = grasp_work(count, tuple(methods), cone_edges, measures)
        assert isinstance(one, float) and one == work

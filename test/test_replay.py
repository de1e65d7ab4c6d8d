"""Test replaying bags: the committed regression bag, altered bags, the CLI, live replay."""

import json
import math
import os
from pathlib import Path
import shutil
import threading

from cloud_helpers import grasps_to_cloud
from grasp_quality import cli
from grasp_quality.bag import bag_info, BagWriter, read_bag
from grasp_quality.core.random_grasps import spheroid_grasps
from grasp_quality.core.results import MEASURE_FIELDS
from grasp_quality.replay import (NodeNotAnsweringError, replay_bag, replay_bag_publish,
                                  values_close)
from grasp_quality.ros.result_cloud import answer_to_cdr, cdr_to_answer
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from node_harness import Harness
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

REGRESSION_BAG = Path(__file__).resolve().parent / 'data' / 'regression_bag'
EXAMPLES = Path(__file__).resolve().parent.parent / 'msg_examples'
RESULT = '/grasp_quality/result'
PARAMETERS_TOPIC = '/grasp_quality/parameters'


def _copy_bag(source, target, alter_result=None, skip_topics=()):
    """Rewrite a bag through BagWriter; ``alter_result(index, rows)`` edits answers."""
    topics = {t.name: t.type_name for t in bag_info(source).topics}
    index = 0
    with BagWriter(target) as writer:
        for name, type_name in topics.items():
            if name not in skip_topics:
                writer.add_topic(name, type_name)
        for message in read_bag(source):
            if message.topic in skip_topics:
                continue
            data = message.data
            if message.topic == RESULT and alter_result is not None:
                stamp, frame_id, rows = cdr_to_answer(data)
                rows = rows.copy()
                altered = alter_result(index, rows)
                if altered is not None:
                    data = answer_to_cdr(altered, stamp, frame_id)
                index += 1
            writer.write(message.topic, data, message.log_time_ns, message.publish_time_ns)
    return target


def test_committed_regression_bag_replays_without_a_change():
    report = replay_bag(REGRESSION_BAG)
    assert report.ok, report.to_text()
    spatial_files = {'degenerate', 'fig2_mu03', 'fig2_mu05', 'frictionless', 'invalid'}
    assert {p.stem for p in EXAMPLES.glob('*.yaml')} - {'planar'} <= spatial_files
    assert report.queries == len(spatial_files) + 4 + 2 + 2  # 2 with planner measures
    assert report.results == report.queries + 1              # one service re-evaluation
    assert report.grasps == report.matches >= 300 + 11 + 45
    assert not report.unanswered and not report.orphan_results and not report.notes


def test_regression_bag_covers_every_method_and_is_small():
    info = bag_info(REGRESSION_BAG)
    assert info.closed and info.size_bytes < 300_000
    counts = {t.name: t.message_count for t in info.topics}
    assert counts['/grasp_quality/evaluate/_service_event'] >= 12
    methods, epsilons, errors = set(), 0, 0
    measured = dict.fromkeys(MEASURE_FIELDS, 0)
    for message in read_bag(REGRESSION_BAG, topics=[RESULT]):
        rows = cdr_to_answer(message.data)[2]
        methods.update(rows['method'].tolist())
        epsilons += int(np.count_nonzero(~np.isnan(rows['epsilon'])))
        errors += int(np.count_nonzero(rows['status'] == 2))
        for key in MEASURE_FIELDS:
            measured[key] += int(np.count_nonzero(~np.isnan(rows[key])))
    assert methods == {0, 1, 2, 3}                 # p3, p4, exact, ray_shooting
    assert epsilons >= 50 and errors >= 5
    # p3 with every measure (30 grasps), exact with robustness alone (15)
    assert measured == {'p_force_closure': 45, 'p_force_closure_low': 45,
                        'p_force_closure_high': 45, 'expected_margin': 45,
                        'min_friction': 30, 'task_force': 30}


@pytest.mark.parametrize('key, change', [('p_force_closure', lambda p: p + 1 / 30),
                                         ('min_friction', lambda m: m * (1 + 1e-6))])
def test_a_changed_planner_measure_is_a_mismatch(tmp_path, key, change):
    done = {}

    def alter(index, rows):
        chosen = np.flatnonzero((rows[key] > 0) & (rows[key] < 1))
        if done or not chosen.size:
            return None
        rows[key][chosen[0]] = change(rows[key][chosen[0]])
        done.update(grasp_id=int(rows['grasp_id'][chosen[0]]))
        return rows

    report = replay_bag(_copy_bag(REGRESSION_BAG, tmp_path / 'bag', alter))
    assert done and [m.field for m in report.mismatches] == [key], report.to_text()


def test_regression_bag_decodes_with_mcap_ros2():
    factory = DecoderFactory()
    decoded, garbage = 0, []
    for path in REGRESSION_BAG.glob('*.mcap'):
        with open(path, 'rb') as stream:
            reader = make_reader(stream)
            assert reader.get_header().profile == 'ros2'
            for schema, channel, message in reader.iter_messages():
                # mcap-ros2-support 0.6 rejects type names ending in _Event.
                schema = Schema(id=schema.id, name=schema.name.replace('_Event', 'Event'),
                                encoding=schema.encoding, data=schema.data)
                decoder = factory.decoder_for(channel.message_encoding, schema)
                if message.data.startswith(b'\x00\x01\x00\x00not a point cloud'):
                    garbage.append(channel.topic)   # the deliberately undecodable query
                    continue
                decoder(message.data)
                decoded += 1
    assert garbage == ['/grasp_quality/contacts']
    assert decoded + 1 == bag_info(REGRESSION_BAG).message_count


@pytest.fixture(scope='module')
def regression_copy(tmp_path_factory):
    return _copy_bag(REGRESSION_BAG, tmp_path_factory.mktemp('copy') / 'bag')


def test_a_rewritten_copy_still_replays(regression_copy):
    assert replay_bag(regression_copy).ok


def _alter_first_quality(factor):
    done = {}

    def alter(index, rows):
        chosen = np.flatnonzero((rows['status'] == 0) & np.isfinite(rows['quality']))
        if done or not chosen.size:
            return None
        row = chosen[0]
        done.update(index=index, grasp_id=int(rows['grasp_id'][row]),
                    quality=float(rows['quality'][row]))
        rows['quality'][row] *= factor
        return rows

    return alter, done


def test_altered_quality_is_detected_and_exits_1(tmp_path, capsys):
    alter, done = _alter_first_quality(1 + 1e-6)
    bag = _copy_bag(REGRESSION_BAG, tmp_path / 'altered', alter)
    report = replay_bag(bag)
    assert not report.ok and len(report.mismatches) == 1
    (mismatch,) = report.mismatches
    assert mismatch.field == 'quality'
    assert mismatch.grasp_id == done['grasp_id']
    assert mismatch.now == done['quality']
    assert mismatch.recorded == pytest.approx(done['quality'] * (1 + 1e-6), rel=1e-15)
    assert report.matches == report.grasps - 1
    assert cli.main(['replay', str(bag)]) == 1
    out = capsys.readouterr().out
    assert 'MISMATCH query' in out and f'grasp {mismatch.grasp_id}: quality' in out
    assert 'FAILED: 1 mismatches' in out
    assert cli.main(['replay', str(bag), '--json']) == 1
    document = json.loads(capsys.readouterr().out)
    assert document['ok'] is False and document['mismatch_count'] == 1
    assert document['mismatches'][0]['field'] == 'quality'
    assert document['mismatches'][0]['query_index'] == mismatch.query_index


def test_relative_tolerance_applies(tmp_path):
    alter, _ = _alter_first_quality(1 + 1e-12)
    bag = _copy_bag(REGRESSION_BAG, tmp_path / 'tiny', alter)
    assert replay_bag(bag).ok
    report = replay_bag(bag, rtol=1e-13)
    assert [m.field for m in report.mismatches] == ['quality']
    with pytest.raises(ValueError):
        replay_bag(bag, rtol=-1.0)


def test_altered_verdict_and_missing_grasp_are_detected(tmp_path):
    def alter(index, rows):
        if index != 5:
            return None
        rows['status'][0] = 1 - rows['status'][0] if rows['status'][0] < 2 else 0
        return rows[:-1]

    report = replay_bag(_copy_bag(REGRESSION_BAG, tmp_path / 'verdict', alter))
    fields = sorted(m.field for m in report.mismatches)
    assert fields == ['grasp', 'status']
    extra = next(m for m in report.mismatches if m.field == 'grasp')
    assert (extra.recorded, extra.now) == ('missing', 'present')


@pytest.mark.parametrize('a, b, same', [
    (math.inf, math.inf, True), (math.inf, -math.inf, False), (math.nan, math.nan, True),
    (math.nan, 0.0, False), (1.0, 1.0 + 1e-10, True), (1.0, 1.0 + 1e-8, False),
    (0.0, 1e-300, False), (1e-20, -1e-20, False)])
def test_float_comparison_rules(a, b, same):
    assert values_close(a, b, 1e-9) is same


def test_a_missing_bag_exits_2(tmp_path, capsys):
    # Truncated bags: test_replay_failures, on a bag of known chunks (where the committed
    # bag's chunks end depends on how fast it was recorded).
    assert cli.main(['replay', str(tmp_path / 'missing')]) == 2
    assert 'cannot read the bag' in capsys.readouterr().err


def test_bag_info_output(capsys):
    assert cli.main(['bag', 'info', str(REGRESSION_BAG)]) == 0
    out = capsys.readouterr().out
    for text in ('Topic: /grasp_quality/contacts', 'Type: sensor_msgs/msg/PointCloud2',
                 'Count: 13', 'Type: std_srvs/srv/Trigger_Event', 'Duration:', 'Bag size:',
                 'regression_bag_0.mcap'):
        assert text in out
    assert cli.main(['bag', 'info', str(REGRESSION_BAG), '--json']) == 0
    document = json.loads(capsys.readouterr().out)
    assert document['closed'] is True and document['ros_distro'] == 'jazzy'
    topics = {t['name']: t for t in document['topics']}
    assert topics['/grasp_quality/contacts']['message_count'] == 13
    assert topics[RESULT]['type_name'] == 'sensor_msgs/msg/PointCloud2'
    assert document['end_ns'] - document['start_ns'] == document['duration_ns'] > 0
    assert cli.main(['bag', 'info', '/nonexistent/bag']) == 2


def test_bag_recover_leaves_a_closed_bag_alone(tmp_path, capsys):
    bag = tmp_path / 'closed'
    shutil.copytree(REGRESSION_BAG, bag)
    before = {p.name: p.read_bytes() for p in bag.iterdir()}
    assert cli.main(['bag', 'recover', str(bag)]) == 0
    assert 'closed properly; nothing changed' in capsys.readouterr().out
    assert {p.name: p.read_bytes() for p in bag.iterdir()} == before
    assert cli.main(['bag', 'recover', str(tmp_path / 'none')]) == 2


# --------------------------------------------------------------------------- live replay

class NodeThread:
    """A node without recording, spun by its own executor on a thread."""

    def __init__(self, **parameters):
        self.harness = Harness(**parameters)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.stop = threading.Event()
        self.thread.start()

    def _spin(self):
        while not self.stop.is_set():
            self.harness.executor.spin_once(timeout_sec=0.02)

    def close(self):
        self.stop.set()
        self.thread.join()
        self.harness.close()


@pytest.fixture(scope='module')
def default_bag(tmp_path_factory):
    """Record a bag with a node at its default parameters (a live node can match it)."""
    path = tmp_path_factory.mktemp('live') / 'defaults'
    harness = Harness(record_bag=str(path))
    try:
        for seed in range(4):
            points, normals = spheroid_grasps(np.random.default_rng(seed), 15)
            harness.query(grasps_to_cloud(points, normals, dtype=np.float64))
    finally:
        harness.close()
    return path


@pytest.mark.ros
def test_publish_replay_into_a_live_node(default_bag, capsys, monkeypatch):
    node = NodeThread()
    context = Context()     # on the node's domain (the harness gives each node its own)
    rclpy.init(context=context, args=[], domain_id=node.harness.domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    try:
        report = replay_bag_publish(default_bag, rate=4.0, timeout=10.0, context=context)
        assert report.ok, report.to_text()
        assert report.mode == 'publish' and report.queries == report.results == 4
        assert report.grasps == report.matches == 60 and not report.notes
        monkeypatch.setenv('ROS_DOMAIN_ID', str(node.harness.domain_id))
        assert cli.main(['replay', str(default_bag), '--publish', '--rate', '0']) == 0
        assert 'replay (publish)' in capsys.readouterr().out
        node.harness.grasp_node.set_parameters([Parameter('friction_coefficient', value=0.9)])
        changed = replay_bag_publish(default_bag, rate=0.0, timeout=10.0, context=context)
        assert not changed.ok
        assert {m.field for m in changed.mismatches} >= {'friction'}
        assert any('evaluates with' in note for note in changed.notes)
    finally:
        rclpy.try_shutdown(context=context)
        node.close()


@pytest.mark.ros
def test_publish_replay_without_a_node_fails(default_bag, capsys):
    context = Context()
    rclpy.init(context=context, args=[], signal_handler_options=SignalHandlerOptions.NO)
    try:
        with pytest.raises(NodeNotAnsweringError):
            replay_bag_publish(default_bag, timeout=0.5, context=context)
    finally:
        rclpy.try_shutdown(context=context)
    assert cli.main(['replay', str(default_bag), '--publish', '--timeout', '0.5']) == 1
    assert 'no grasp_quality node answered' in capsys.readouterr().err


@pytest.mark.ros
def test_bag_without_parameters_topic_uses_defaults(default_bag, tmp_path):
    bag = _copy_bag(default_bag, tmp_path / 'bare', skip_topics=(PARAMETERS_TOPIC,))
    report = replay_bag(bag)
    assert report.ok and report.grasps == 60
    assert any('no parameters topic' in note for note in report.notes)


def test_record_examples_refuses_to_replace_a_non_bag(tmp_path):
    from grasp_quality.replay.regression_bag import record_examples
    (tmp_path / 'precious').mkdir()
    (tmp_path / 'precious' / 'notes.txt').write_text('keep me')
    with pytest.raises(FileExistsError):
        record_examples(tmp_path / 'precious', replace=True, log=lambda text: None)
    assert os.listdir(tmp_path / 'precious') == ['notes.txt']

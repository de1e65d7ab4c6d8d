"""Replay reports what it cannot compare, names the query and the grasp, and never crashes."""

from dataclasses import replace
import json

from bag_samples import DIAG, diagnostics, PC2, write_sample_bag
from grasp_quality import cli
from grasp_quality.bag import BagWriter
from grasp_quality.core.codes import Code
from grasp_quality.core.random_grasps import spheroid_grasps
from grasp_quality.replay import replay_bag
from grasp_quality.ros.contact_cloud import grasps_to_cdr
from grasp_quality.ros.parameters import default_settings
from grasp_quality.ros.query_message import read_query
from grasp_quality.ros.result_cloud import answer_to_cdr, cdr_to_answer, outcome_to_cdr
from grasp_quality.service.answer import refusal_rows
from grasp_quality.service.evaluation import evaluate_query
from grasp_quality.service.limits import QueryLimits
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String


STRING = 'std_msgs/msg/String'
CONTACTS, RESULT, PARAMETERS = ('/grasp_quality/contacts', '/grasp_quality/result',
                                '/grasp_quality/parameters')
T0 = 1_700_000_000_000_000_000
SETTINGS = default_settings()


def query(index, grasps=4):
    points, normals = spheroid_grasps(np.random.default_rng(index), grasps)
    return grasps_to_cdr(points, normals, stamp=(100 + index, 7), dtype=np.float64)


def answer(data, settings=SETTINGS):
    return outcome_to_cdr(evaluate_query(read_query(data, settings), settings))


def parameters(settings):
    return serialize_message(String(data=json.dumps({'settings': settings.to_record()})))


def write_bag(path, messages, topics=((CONTACTS, PC2), (RESULT, PC2), (PARAMETERS, STRING)),
              **options):
    """Write ``(topic, data)`` pairs, 1 ms apart, as the node records them."""
    with BagWriter(path, **options) as writer:
        for name, type_name in topics:
            writer.add_topic(name, type_name)
        for step, (topic, data) in enumerate(messages):
            writer.write(topic, data, T0 + step * 1_000_000)
    return path


def session(count=3, settings=SETTINGS):
    """Return the messages of a node that answered ``count`` queries."""
    messages = [(PARAMETERS, parameters(settings))]
    for index in range(count):
        data = query(index)
        messages += [(CONTACTS, data), (RESULT, answer(data, settings))]
    return messages


def without_field(data, name):
    """Return result bytes whose cloud lacks the field ``name``."""
    msg = deserialize_message(data, PointCloud2)
    msg.fields = [f for f in msg.fields if f.name != name]
    return serialize_message(msg)


def replay_cli(bag, capsys):
    status = cli.main(['replay', str(bag)])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_a_clean_session_matches(tmp_path, capsys):
    bag = write_bag(tmp_path / 'clean', session())
    report = replay_bag(bag)
    assert report.ok and report.queries == report.results == 3 and report.grasps == 12
    assert replay_cli(bag, capsys)[0] == 0


def test_a_result_that_is_no_result_cloud_is_a_mismatch_naming_its_query(tmp_path, capsys):
    messages = session()
    messages[4] = (RESULT, without_field(messages[4][1], 'code'))      # query 1's answer
    bag = write_bag(tmp_path / 'field', messages)
    report = replay_bag(bag)
    (mismatch,) = report.mismatches
    assert (mismatch.query_index, mismatch.grasp_id, mismatch.field) == (1, None, 'unreadable')
    assert mismatch.stamp == (101, 7) and 'fields code missing' in mismatch.problem
    assert report.grasps == report.matches == 8      # the other answers are compared
    status, out, _ = replay_cli(bag, capsys)
    assert status == 1
    assert ('MISMATCH query 1 (stamp 101.000000007), every grasp: unreadable result '
            '(AnswerFormatError: not a result cloud: fields code missing)') in out
    assert 'FAILED: 1 mismatches' in out


def test_a_bag_that_predates_the_result_cloud_exits_2_saying_so(tmp_path, capsys):
    messages = [(CONTACTS, query(0)), (RESULT, serialize_message(diagnostics(0)))]
    bag = write_bag(tmp_path / 'old', messages,
                    topics=((CONTACTS, PC2), (RESULT, DIAG), (PARAMETERS, STRING)))
    status, _, err = replay_cli(bag, capsys)
    assert status == 2
    assert (f'the bag {bag} predates the result cloud: its {RESULT} answers are {DIAG} '
            'messages of an earlier version of the node') in err


def test_a_truncated_result_is_a_mismatch_naming_its_query(tmp_path, capsys):
    messages = session()
    messages[2] = (RESULT, messages[2][1][:200])
    messages.append((RESULT, b'\x00\x01\x00\x00'))       # not even a header
    bag = write_bag(tmp_path / 'cut', messages)
    report = replay_bag(bag)
    fields = [(m.query_index, m.field, m.stamp) for m in report.mismatches]
    assert fields == [(None, 'unreadable', None), (0, 'unreadable', (100, 7))]
    assert report.results == 2 and report.grasps == report.matches == 8
    status, out, _ = replay_cli(bag, capsys)
    assert status == 1
    assert 'MISMATCH query 0 (stamp 100.000000007), every grasp: unreadable result (' in out
    assert f'MISMATCH {RESULT} message logged at {T0 + 7_000_000} ns: unreadable result' in out


def test_a_query_without_a_result_and_a_result_without_a_query(tmp_path, capsys):
    messages = session()
    del messages[3]                                 # query 1's contacts
    del messages[-1]                                # query 2's result
    bag = write_bag(tmp_path / 'unpaired', messages)
    report = replay_bag(bag)
    assert report.unanswered == [1] and report.orphan_results == 1
    status, out, _ = replay_cli(bag, capsys)
    assert status == 1
    assert 'MISMATCH query 1 (stamp 102.000000007), every grasp: no recorded result' in out
    assert ('MISMATCH query - (stamp 101.000000007), every grasp: recorded result '
            "(4 grasps, frame 'object') without its query") in out


def test_a_foreign_type_on_the_nodes_topic(tmp_path, capsys):
    messages = [m for m in session(2) if m[0] != RESULT]
    messages.append((RESULT, serialize_message(String(data='hello'))))
    bag = write_bag(tmp_path / 'foreign', messages,
                    topics=((CONTACTS, PC2), (RESULT, STRING), (PARAMETERS, STRING)))
    status, out, _ = replay_cli(bag, capsys)
    assert status == 1
    assert (f'MISMATCH topic {RESULT}: type {STRING}, expected {PC2}; its 1 messages were '
            'not read') in out
    assert 'MISMATCH query 0 (stamp 100.000000007), every grasp: no recorded result' in out


def test_an_unreadable_parameters_message(tmp_path, capsys):
    messages = session(1)
    messages.insert(0, (PARAMETERS, serialize_message(String(data='{"settings": 1}'))))
    status, out, _ = replay_cli(write_bag(tmp_path / 'parameters', messages), capsys)
    assert status == 1
    assert f'MISMATCH {PARAMETERS} message logged at {T0} ns is unreadable (' in out


def test_a_truncated_bag_reports_what_it_read_and_stays_as_it_was(tmp_path, capsys):
    bag = write_bag(tmp_path / 'killed', session(12), chunk_size=4096)
    (mcap,) = bag.glob('*.mcap')
    data = mcap.read_bytes()
    mcap.write_bytes(data[:len(data) * 2 // 3])
    (bag / 'metadata.yaml').unlink()
    before = {p.name: p.read_bytes() for p in bag.iterdir()}
    report = replay_bag(bag)
    assert 0 < report.queries < 12 and report.grasps == report.matches > 0
    (lost,) = [m for m in report.mismatches if m.field == 'bag']
    assert 'killed_0.mcap was never closed (no footer)' in lost.problem
    status, out, _ = replay_cli(bag, capsys)
    assert status == 1 and 'MISMATCH bag ' in out and 'grasp-quality bag recover' in out
    assert {p.name: p.read_bytes() for p in bag.iterdir()} == before
    mcap.write_bytes(data[:64])                    # no complete message at all
    status, _, err = replay_cli(bag, capsys)
    assert status == 2 and 'holds no complete message' in err


def test_a_bag_without_queries_exits_3_and_names_its_topics(tmp_path, capsys):
    bag, _ = write_sample_bag(tmp_path / 'others')
    report = replay_bag(bag)
    assert report.compared_nothing and not report.ok
    status, out, _ = replay_cli(bag, capsys)
    assert status == 3 and 'OK' not in out
    assert ('NO QUERIES: the bag holds no grasp_quality query (sensor_msgs/msg/PointCloud2 on '
            'a <namespace>/contacts topic) to compare; topics found: /cloud '
            f'({PC2}), /diagnostics ({DIAG}), /evaluate/_service_event '
            '(std_srvs/srv/Trigger_Event)') in out
    assert cli.main(['replay', str(bag), '--json']) == 3
    document = json.loads(capsys.readouterr().out)
    assert document['compared_nothing'] is True and document['ok'] is False
    assert [t['name'] for t in document['topics']] == ['/cloud', '/diagnostics',
                                                       '/evaluate/_service_event']
    assert cli.main(['replay', str(bag), '--publish', '--timeout', '0.5']) == 3
    assert 'NO QUERIES' in capsys.readouterr().out


def test_an_interrupted_answer_is_not_compared(tmp_path, capsys):
    messages = session(2)
    stopped = query(5)
    messages += [(CONTACTS, stopped), (RESULT, answer_to_cdr(
        refusal_rows(Code.INTERRUPTED, 0, 'p3', 12), (105, 7), 'object'))]
    bag = write_bag(tmp_path / 'interrupted', messages)
    report = replay_bag(bag)
    assert report.ok and report.interrupted == [2] and report.results == 2
    status, out, _ = replay_cli(bag, capsys)
    assert status == 0
    assert ('1 queries not compared (interrupted: the node was stopping): 2' in out
            and 'OK: every result matches' in out)


def test_refusals_for_a_limit_are_compared_with_the_recorded_limits(tmp_path):
    small = replace(SETTINGS, limits=QueryLimits(max_contacts=3))
    costly = replace(SETTINGS, limits=QueryLimits(max_work=10))
    messages = session(1, small) + session(1, costly)
    bag = write_bag(tmp_path / 'limits', messages)
    recorded = [cdr_to_answer(d)[2] for t, d in messages if t == RESULT]
    assert recorded[0]['code'].tolist() == [Code.TOO_MANY_CONTACTS] * 4
    assert recorded[0]['detail'].tolist() == [3] * 4
    assert (recorded[1]['code'][0], recorded[1]['detail'][0]) == (Code.QUERY_TOO_COSTLY, 10)
    report = replay_bag(bag)
    assert report.ok and report.results == 2 and report.grasps == 5
    lifted = [(PARAMETERS, parameters(SETTINGS))] + messages[1:3]   # the limit not recorded
    report = replay_bag(write_bag(tmp_path / 'lifted', lifted))
    assert {m.field for m in report.mismatches} >= {'code', 'status'}


@pytest.mark.ros
def test_a_recording_of_a_live_node_with_refusals_replays_clean(tmp_path, capsys):
    from cloud_helpers import grasps_to_cloud
    from node_harness import Harness

    path = tmp_path / 'live'
    harness = Harness(record_bag=str(path), max_contacts_per_grasp=3)
    try:
        points, normals = spheroid_grasps(np.random.default_rng(3), 4)
        mixed = grasps_to_cloud([points[0], points[1][:3], points[2], points[3][:3]],
                                [normals[0], normals[1][:3], normals[2], normals[3][:3]],
                                dtype=np.float64)
        rows = harness.query(mixed).rows
        assert rows['code'][[0, 2]].tolist() == [Code.TOO_MANY_CONTACTS] * 2
        assert (rows['status'][[1, 3]] != 2).all()
        short = grasps_to_cloud(points, normals, dtype=np.float64)
        short.data = bytes(short.data)[:-5]
        harness.query(short)
    finally:
        harness.close()
    report = replay_bag(path)
    assert report.ok, report.to_text()
    assert report.queries == report.results == 2 and report.grasps == report.matches == 5
    assert replay_cli(path, capsys)[0] == 0

"""Test the fleet replay: several bags, one Dask task each, on a LocalCluster of 2 workers."""

import json
from pathlib import Path
import shutil

from grasp_quality import cli
from grasp_quality.bag import bag_info, BagWriter, read_bag
from grasp_quality.dataset import dask_client
from grasp_quality.replay.fleet import (find_bags, replay_bags, STATUS_MISMATCH,
                                        STATUS_NO_QUERIES, STATUS_OK, STATUS_UNREADABLE,
                                        worst_status)
from grasp_quality.ros.result_cloud import answer_to_cdr, cdr_to_answer
import numpy as np
import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import String

REGRESSION_BAG = Path(__file__).resolve().parent / 'data' / 'regression_bag'
RESULT = '/grasp_quality/result'


def _with_one_quality_changed(source: Path, target: Path) -> int:
    """
    Copy a bag, scaling one grasp's quality in its largest result by 1 + 1e-6.

    The result is read with the package's reader and written back with its writer; the
    bag with its BagWriter.  Returns the grasp id changed.
    """
    messages = list(read_bag(source))
    results = [i for i, m in enumerate(messages) if m.topic == RESULT]
    chosen = max(results, key=lambda i: len(cdr_to_answer(messages[i].data)[2]))
    stamp, frame_id, rows = cdr_to_answer(messages[chosen].data)
    rows = rows.copy()
    finite = (rows['status'] != 2) & np.isfinite(rows['quality']) & (rows['quality'] > 0)
    row = int(np.flatnonzero(finite)[0])
    rows['quality'][row] *= 1.0 + 1e-6
    edited = answer_to_cdr(rows, stamp, frame_id)
    with BagWriter(target) as writer:
        for topic in bag_info(source).topics:
            writer.add_topic(topic.name, topic.type_name)
        for index, message in enumerate(messages):
            data = edited if index == chosen else message.data
            writer.write(message.topic, data, message.log_time_ns, message.publish_time_ns)
    return int(rows['grasp_id'][row])


def _without_queries(target: Path) -> Path:
    with BagWriter(target) as writer:
        writer.add_topic('/chatter', 'std_msgs/msg/String')
        writer.write('/chatter', serialize_message(String(data='hello')), 1, 1)
    return target


@pytest.fixture(scope='module')
def fleet(tmp_path_factory):
    """Make a directory of bags: two copies of the regression bag (one deeper), one changed."""
    root = tmp_path_factory.mktemp('fleet')
    shutil.copytree(REGRESSION_BAG, root / 'robot_a' / 'monday')
    shutil.copytree(REGRESSION_BAG, root / 'robot_b')
    changed = _with_one_quality_changed(REGRESSION_BAG, root / 'robot_c')
    return root, changed


@pytest.fixture(scope='module')
def cluster():
    """Start a LocalCluster of 2 worker processes on 127.0.0.1, shared by the tests."""
    with dask_client(workers=2) as client:
        yield client


def test_a_directory_of_bags_is_found_at_any_depth(fleet, tmp_path):
    root, _ = fleet
    assert find_bags([root]) == [str(root / 'robot_a' / 'monday'), str(root / 'robot_b'),
                                 str(root / 'robot_c')]
    assert find_bags([root / 'robot_b', root]) == [
        str(root / 'robot_b'), str(root / 'robot_a' / 'monday'), str(root / 'robot_c')]
    assert find_bags([tmp_path]) == [str(tmp_path)]     # no bag: reported unreadable


def test_fleet_table_and_exit_1_on_a_mismatch(fleet, cluster, capsys):
    root, changed = fleet
    address = cluster.scheduler.address
    assert address.startswith('tcp://127.0.0.1:')
    status = cli.main(['replay', str(root), '--scheduler', address])
    out = capsys.readouterr().out
    assert status == STATUS_MISMATCH, out
    lines = out.splitlines()
    assert lines[0].split() == ['bag', 'queries', 'grasps', 'mismatches', 'status']
    rows = {line.split()[0]: line.split()[1:] for line in lines[1:4]}
    clean = [str(root / 'robot_a' / 'monday'), str(root / 'robot_b')]
    for bag in clean:
        assert rows[bag][2:] == ['0', 'ok'], out
    assert rows[str(root / 'robot_c')][2:] == ['1', 'MISMATCH'], out
    assert rows[clean[0]][:2] == rows[clean[1]][:2] == rows[str(root / 'robot_c')][:2]
    assert lines[4].startswith('total (3 bags)') and lines[4].endswith('MISMATCH')
    assert f'grasp {changed}: quality recorded' in out


def test_fleet_json_and_the_worst_status(fleet, cluster, tmp_path, capsys):
    root, _ = fleet
    empty = _without_queries(tmp_path / 'other_nodes')
    missing = tmp_path / 'missing'
    report = replay_bags([root / 'robot_b', empty, missing], client=cluster)
    assert [bag.status for bag in report.bags] == [STATUS_OK, STATUS_NO_QUERIES,
                                                   STATUS_UNREADABLE]
    assert report.status == STATUS_UNREADABLE and report.bags[2].report is None
    assert 'cannot read the bag' in report.bags[2].error
    assert report.bags[1].report.topics == [('/chatter', 'std_msgs/msg/String')]
    status = cli.main(['replay', str(root / 'robot_b'), str(empty), '--json',
                       '--scheduler', cluster.scheduler.address])
    document = json.loads(capsys.readouterr().out)
    assert status == document['status'] == STATUS_NO_QUERIES
    assert [b['status'] for b in document['bags']] == [STATUS_OK, STATUS_NO_QUERIES]
    assert document['bags'][0]['report']['mismatch_count'] == 0
    assert worst_status([]) == STATUS_OK
    assert worst_status([STATUS_NO_QUERIES, STATUS_MISMATCH, STATUS_OK]) == STATUS_MISMATCH


def test_one_bag_stays_in_process_and_publish_refuses_a_fleet(fleet, capsys):
    root, changed = fleet
    assert cli.main(['replay', str(root / 'robot_c')]) == STATUS_MISMATCH
    out = capsys.readouterr().out
    assert out.startswith('replay (offline) of ') and f'grasp {changed}: quality' in out
    assert cli.main(['replay', str(root), '--publish']) == 2
    assert '--publish plays one bag' in capsys.readouterr().err

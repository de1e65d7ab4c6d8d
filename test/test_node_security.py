"""
The node's side of trusted answers: with ``auth_key_file`` every answer it sends is signed.

Probe style: the node runs in a subprocess (:class:`node_harness.NodeProcess`) and this
process reads its answers' bytes as received.  The client's side (a keyed
``GraspQualityClient`` among a forger's answers, a wrong key refused) is in
test_client_cross_process.py.
"""

from cloud_helpers import contacts_to_cloud, grasps_to_cloud
from grasp_quality.core.codes import Code
from grasp_quality.core.fig2 import FIG2_OUTWARD, FIG2_POINTS
from grasp_quality.ros.answer_auth import (AnswerAuthenticationError, MAC_FIELD_PREFIX,
                                           read_key_file, verify_answer)
from grasp_quality.ros.result_cloud import answer_to_cdr
from node_harness import NodeProcess
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import PointCloud2

pytestmark = pytest.mark.ros

START_TIMEOUT = 90.0


def _queries():
    """Return one grasp, a batch with an invalid grasp, and a cloud the node cannot use."""
    invalid = FIG2_OUTWARD.copy()
    invalid[1] = 0.0
    batch = grasps_to_cloud(np.stack([FIG2_POINTS] * 2), np.stack([FIG2_OUTWARD, invalid]),
                            friction=0.5, dtype=np.float64)
    unusable = contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD)
    unusable.point_step = 3
    return [contacts_to_cloud(FIG2_POINTS, FIG2_OUTWARD, friction=0.5, dtype=np.float64),
            batch, unusable]


def test_every_answer_of_a_keyed_node_is_signed_with_its_key(tmp_path):
    key_file = tmp_path / 'answer.key'
    key_file.write_text('a shared secret\n')
    key = read_key_file(key_file)
    node = NodeProcess(f'auth_key_file:={key_file}', log_dir=tmp_path)
    peer = node.peer()
    try:
        peer.wait_connected(timeout=START_TIMEOUT)
        answers = [peer.query(cloud) for cloud in _queries()]
    finally:
        peer.close()
        status, log = node.stop()
        node.close()
    assert status == 0, log
    for answer in answers:
        verify_answer(answer.data, key)
        with pytest.raises(AnswerAuthenticationError, match='does not match the shared key'):
            verify_answer(answer.data, b'another secret')
        # Changed on the way: one byte of the points flipped.
        changed = bytearray(answer.data)
        changed[-5] ^= 1
        with pytest.raises(AnswerAuthenticationError):
            verify_answer(bytes(changed), key)
        fields = deserialize_message(answer.data, PointCloud2).fields
        assert fields[-1].name.startswith(MAC_FIELD_PREFIX) and fields[-1].count == 0
    assert [len(a.rows) for a in answers] == [1, 2, 1]
    assert answers[0].rows['status'].tolist() == [0]
    assert answers[1].rows['status'].tolist() == [0, 2]
    assert (answers[2].rows['n_contacts'][0], answers[2].rows['code'][0]) == (
        0, Code.POINT_STEP_SMALL)
    # A forger's answer with the query's stamp carries no MAC (or not the key's): refused.
    forged = answer_to_cdr(answers[0].rows, answers[0].stamp, answers[0].frame_id)
    with pytest.raises(AnswerAuthenticationError, match='carries no hmac_sha256: field'):
        verify_answer(forged, key)
    forged = answer_to_cdr(answers[0].rows, answers[0].stamp, answers[0].frame_id,
                           key=b'a guess')
    with pytest.raises(AnswerAuthenticationError, match='does not match'):
        verify_answer(forged, key)


def test_a_node_without_its_key_file_refuses_to_start(tmp_path):
    empty = tmp_path / 'empty.key'
    empty.write_text('\n')
    for path, reason in [(tmp_path / 'missing.key', 'No such file'), (empty, 'is empty')]:
        node = NodeProcess(f'auth_key_file:={path}', log_dir=tmp_path)
        try:
            status, log = node.wait(timeout=START_TIMEOUT)
        finally:
            node.close()
        assert status == 2, log
        assert f"refusing to start: auth_key_file '{path}'" in log and reason in log
        assert 'Traceback' not in log

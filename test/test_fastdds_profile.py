"""The Fast DDS profile the package's processes give themselves under LOCALHOST discovery."""

import os
import xml.etree.ElementTree as ElementTree

from grasp_quality.core.random_grasps import spheroid_grasps
from grasp_quality.ros.contact_cloud import grasps_to_cdr
from grasp_quality.ros.environment import configure_fastdds, FASTDDS_PROFILE
from grasp_quality.ros.query_message import read_query
from grasp_quality.ros.result_cloud import outcome_to_cdr
from grasp_quality.service.evaluation import evaluate_query
from grasp_quality.service.settings import EvaluationSettings
import numpy as np
import pytest

NAMESPACE = {'dds': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE',
             'RMW_IMPLEMENTATION')


@pytest.fixture
def environ(monkeypatch, tmp_path):
    """LOCALHOST discovery, no profile or middleware chosen, an empty working directory."""
    for name in VARIABLES:
        # setenv first: monkeypatch then restores the variable as it was, set or unset,
        # whatever configure_fastdds writes into os.environ meanwhile.
        monkeypatch.setenv(name, '')
        monkeypatch.delenv(name)
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.chdir(tmp_path)
    return monkeypatch


def test_set_under_localhost_when_nothing_configures_fast_dds(environ):
    assert configure_fastdds()
    assert os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(FASTDDS_PROFILE)
    assert not configure_fastdds()        # set once; a second call keeps it
    environ.setenv('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    environ.delenv('FASTRTPS_DEFAULT_PROFILES_FILE')
    assert configure_fastdds()


@pytest.mark.parametrize('name, value', [
    ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET'),
    ('ROS_AUTOMATIC_DISCOVERY_RANGE', ''),
    ('RMW_IMPLEMENTATION', 'rmw_cyclonedds_cpp'),
    ('FASTRTPS_DEFAULT_PROFILES_FILE', '/etc/robot/fastdds.xml'),
    ('FASTDDS_DEFAULT_PROFILES_FILE', '/etc/robot/fastdds.xml')])
def test_left_alone_where_something_else_decides(environ, name, value):
    environ.setenv(name, value)
    before = os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE')
    assert not configure_fastdds()
    assert os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE') == before


def test_left_alone_beside_a_profiles_file_in_the_working_directory(environ, tmp_path):
    (tmp_path / 'DEFAULT_FASTRTPS_PROFILES.xml').write_text('<profiles/>\n')
    assert not configure_fastdds()
    assert 'FASTRTPS_DEFAULT_PROFILES_FILE' not in os.environ


def _segment_and_transports():
    root = ElementTree.parse(FASTDDS_PROFILE).getroot()
    participants = [p for p in root.findall('dds:participant', NAMESPACE)
                    if p.get('is_default_profile') == 'true']
    assert len(participants) == 1
    rtps = participants[0].find('dds:rtps', NAMESPACE)
    used = [t.text for t in rtps.findall('dds:userTransports/dds:transport_id', NAMESPACE)]
    descriptors = {d.findtext('dds:transport_id', namespaces=NAMESPACE): d
                   for d in root.findall('dds:transport_descriptors/dds:transport_descriptor',
                                         NAMESPACE)}
    return rtps, [descriptors[name] for name in used]


def test_the_profile_holds_shared_memory_only():
    rtps, transports = _segment_and_transports()
    # No UDP of its own: under LOCALHOST rmw_fastrtps adds the localhost-only one.
    assert [t.findtext('dds:type', namespaces=NAMESPACE) for t in transports] == ['SHM']
    assert rtps.findtext('dds:useBuiltinTransports', namespaces=NAMESPACE) == 'false'


def test_the_segment_holds_a_10000_grasp_query_and_its_answer():
    _, (shm,) = _segment_and_transports()
    segment = int(shm.findtext('dds:segment_size', namespaces=NAMESPACE))
    points, normals = spheroid_grasps(np.random.default_rng(0), 10_000)
    query = grasps_to_cdr(points, normals, grasp_ids=np.arange(10_000), frame_id='object',
                          stamp=(1, 0))
    settings = EvaluationSettings(0.4, 12, ('p3',), 'outward', (0.0, 0.0, 0.0), 0.0)
    answer = outcome_to_cdr(evaluate_query(read_query(query, settings), settings), None)
    assert len(query) + len(answer) <= segment
    assert len(query) > 512 * 1024            # more than Fast DDS's own segment

"""
Record the regression bag: the node's answers to the example queries and random grasps.

``test/data/regression_bag`` is such a bag, committed; ``test/test_replay.py`` replays it
(:func:`grasp_quality.replay.replay_bag`), so a change that alters any answer of the node
fails the suite.  When an answer is *meant* to change, first look at exactly which answers
change (``.venv/bin/grasp-quality replay test/data/regression_bag`` lists every mismatch),
then regenerate the bag on purpose and commit it::

    .venv/bin/grasp-quality bag record-examples test/data/regression_bag --replace

``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ``ROS_DOMAIN_ID`` of its own are set when
unset.  With ``--replace`` the old bag is deleted only once the new one replays cleanly.

What is recorded, by one node in this process (a private context; the queries go through
:class:`grasp_quality.ros.client.GraspQualityClient` over the middleware, on localhost):

1. Every spatial grasp of every example file (``msg_examples/*.yaml``), one query per
   file, sent as ``grasp-quality send`` sends it (inward normals flipped to outward, the
   file's friction per contact), the node's ``cone_edges``, ``torque_origin`` and
   ``object_radius`` set to the file's; then a ``~/evaluate`` service call.  Planar grasps
   cannot go over ROS and are skipped.
2. :data:`SPHEROID_GRASPS` random grasps on the paper's spheroid (semi-axes 2, 1, 1; seed
   :data:`SEED`) in four queries with different parameters: p3 with the node's friction
   (no friction field) followed by a friction change and a service call that re-evaluates
   the query; p4 with 8 cone edges and a friction per grasp; exact plus epsilon with inward
   normals, a shifted torque origin and a fixed object radius; ray shooting on
   three-contact grasps.
3. Two queries with the planner measures: p3 with robustness (:data:`MEASURE_SAMPLES`
   samples, every kind of noise), ``compute_min_friction`` and a ``task_wrench``; exact
   with robustness alone.  Their answers carry ``p_force_closure`` and the other measures,
   which replay compares.
4. Two rejected queries: a cloud whose data is too short, and bytes that are no
   PointCloud2 at all.

The node records with ``record_compression: zstd`` (chunk compression, which rosbag2, the
``mcap`` reader and mcap-ros2-support all read): about 100 KB instead of 370 KB.  The
new bag is replayed offline before :func:`record_examples` returns.
"""

import os
import shutil
import time
from typing import Any, Callable, List, Optional, Sequence, Tuple

import numpy as np

__all__ = ['MEASURE_SAMPLES', 'record_examples', 'SEED', 'SPHEROID_GRASPS']

#: Seed of the random spheroid grasps.
SEED = 20240611
#: Random spheroid grasps in the bag, all queries together, planner measures apart.
SPHEROID_GRASPS = 300
#: Perturbed samples per grasp of the queries with planner measures.
MEASURE_SAMPLES = 30
#: ``max_query_work`` of the recording node: above every query of the bag.
RECORDING_MAX_QUERY_WORK = 1_000_000_000

_TIMEOUT_S = 20.0


def _is_bag_directory(path: str) -> bool:
    names = os.listdir(path)
    return bool(names) and all(n == 'metadata.yaml' or n.endswith('.mcap') for n in names)


def record_examples(directory: Any, files: Optional[Sequence[Any]] = None, *,
                    replace: bool = False, seed: int = SEED,
                    log: Callable[[str], Any] = print) -> str:
    """
    Record the regression bag (module documentation) and check that it replays.

    Parameters
    ----------
    directory : str or os.PathLike
        Bag directory to create.  If it exists, a fresh name is chosen (``<dir>_1``, ...)
        unless ``replace`` is set.
    files : sequence of path, optional
        Contact files to send (default: the example files).
    replace : bool
        Replace an existing bag at ``directory`` (a directory holding only
        ``metadata.yaml`` and ``.mcap`` files): it is moved aside, and deleted only once
        the new bag is recorded and replays without a mismatch.
    seed : int
        Seed of the random grasps.
    log : callable
        Called with a line of progress text.

    Returns
    -------
    str
        The bag directory written.

    Raises
    ------
    FileExistsError
        ``replace`` is set but ``directory`` is not a bag directory.
    RuntimeError
        The new bag does not replay cleanly (the old one is then restored).

    """
    from ..files.examples import example_files
    from .offline import replay_bag

    target = os.path.abspath(os.fspath(directory))
    paths = [os.fspath(f) for f in files] if files else [str(f) for f in example_files()]
    aside = None
    if replace and os.path.exists(target):
        if not os.path.isdir(target) or not _is_bag_directory(target):
            raise FileExistsError(f'{target} exists and is not a bag directory; not replaced')
        aside = f'{target}.previous-{os.getpid()}'
        os.replace(target, aside)
    try:
        path, sent = _record(target, paths, seed, log)
        report = replay_bag(path)
        if (not report.ok or report.unanswered or report.orphan_results
                or report.queries != sent):
            raise RuntimeError(f'the new bag does not replay cleanly:\n{report.to_text()}')
    except BaseException:
        if aside is not None:
            if os.path.isdir(target) and _is_bag_directory(target):
                shutil.rmtree(target)
            if not os.path.exists(target):
                os.replace(aside, target)
        raise
    if aside is not None:
        shutil.rmtree(aside)
    log(report.to_text())
    return path


def _record(target: str, paths: List[str], seed: int,
            log: Callable[[str], Any]) -> Tuple[str, int]:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import PointCloud2

    from rclpy.serialization import deserialize_message

    from ..core.codes import Code
    from ..core.random_grasps import ellipsoid_contacts, spheroid_grasps
    from ..files.cloud_grasps import cloud_grasps
    from ..files.contact_file import load_contact_file
    from ..ros.client import GraspQualityClient, QueryError
    from ..ros.contact_cloud import contacts_to_cdr
    from ..ros.environment import configure_fastdds, keep_discovery_local
    from ..ros.interface import CONTACTS_TOPIC, DEFAULT_NAMESPACE, interface_name, RESULT_TOPIC
    from ..ros.node import GraspQualityNode
    from ..ros.result_cloud import cdr_to_answer
    from ..ros.spinning import spin_until

    keep_discovery_local()
    configure_fastdds()
    context = Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    # The bag records answers, not the work estimate's calibration: every query is admitted.
    node = GraspQualityNode(context=context, parameter_overrides=[
        Parameter('record_bag', value=target), Parameter('record_compression', value='zstd'),
        Parameter('max_query_work', value=RECORDING_MAX_QUERY_WORK)])
    peer = rclpy.create_node('grasp_quality_record_examples', context=context,
                             start_parameter_services=False)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    client = GraspQualityClient(node=peer, executor=executor, timeout=_TIMEOUT_S)
    results: List[Any] = []
    peer.create_subscription(PointCloud2, interface_name(DEFAULT_NAMESPACE, RESULT_TOPIC),
                             lambda data: results.append(cdr_to_answer(data)[2]),
                             QoSProfile(depth=100), raw=True)
    path = node.bag_path

    def settings(**values: Any) -> None:
        outcome = node.set_parameters_atomically(
            [Parameter(k, value=v) for k, v in values.items()])
        if not outcome.successful:
            raise RuntimeError(f'parameters {sorted(values)} refused: {outcome.reason}')

    sent = 0

    def answer(label: str, points: Any, normals: Any, **kwargs: Any) -> None:
        nonlocal sent
        pairs = client.evaluate_batch(points, normals, **kwargs)
        sent += 1
        closure = sum(1 for r in pairs if r.force_closure)
        log(f'{label}: {len(pairs)} grasps, {closure} force closure')

    try:
        for file_path in paths:
            contact_file = load_contact_file(file_path)
            carried = cloud_grasps(contact_file)
            if not carried.positions:
                log(f'{os.path.basename(file_path)}: no spatial grasp, skipped')
                continue
            origin = (contact_file.torque_origin if contact_file.torque_origin is not None
                      else np.zeros(3))
            settings(method='p3', compute_epsilon=False, normal_direction='outward',
                     friction_coefficient=float(contact_file.friction),
                     cone_edges=int(contact_file.cone_edges),
                     torque_origin=[float(v) for v in origin],
                     object_radius=float(contact_file.object_radius or 0.0))
            answer(os.path.basename(file_path), carried.points, carried.normals,
                   friction=carried.friction, grasp_ids=carried.positions)
            client.trigger()

        rng = np.random.default_rng(seed)
        share = SPHEROID_GRASPS // 10
        settings(method='p3', friction_coefficient=0.4, cone_edges=12,
                 torque_origin=[0.0, 0.0, 0.0], object_radius=0.0)
        points, normals = spheroid_grasps(rng, 4 * share)
        answer('spheroid p3, mu 0.4 (parameter)', points, normals)
        settings(friction_coefficient=0.3)
        success, _ = client.trigger()
        log(f'~/evaluate after friction 0.3: success {success} (re-evaluated)')

        settings(method='p4', cone_edges=8, friction_coefficient=0.5)
        points, normals = spheroid_grasps(rng, 3 * share)
        mu = rng.uniform(0.2, 1.0, size=3 * share)
        answer('spheroid p4, 8 edges, mu per grasp', points, normals, friction=mu)

        settings(method='exact', compute_epsilon=True, normal_direction='inward',
                 cone_edges=12, torque_origin=[0.1, -0.05, 0.0], object_radius=2.5)
        points, normals = spheroid_grasps(rng, 2 * share, count=5)
        answer('spheroid exact + epsilon, inward, origin shifted', points, -normals,
               friction=0.6)

        settings(method='ray_shooting', compute_epsilon=False, normal_direction='outward',
                 torque_origin=[0.0, 0.0, 0.0], object_radius=0.0)
        points, normals = ellipsoid_contacts(rng, 3, (2.0, 1.0, 1.0), share)
        answer('spheroid ray shooting, 3 contacts', points, normals, friction=0.8)

        settings(method='p3', uncertainty_samples=MEASURE_SAMPLES, position_sigma=0.05,
                 normal_sigma_deg=5.0, friction_sigma=0.2, uncertainty_seed=seed % 2 ** 63,
                 compute_min_friction=True, task_wrench=[0.0, 0.0, -1.0, 0.0, 0.1, 0.0])
        measured, measured_normals = spheroid_grasps(rng, share)
        answer('spheroid p3 + robustness, min_friction, task_force', measured,
               measured_normals, friction=0.5)
        settings(method='exact', compute_min_friction=False, task_wrench=[],
                 normal_sigma_deg=10.0)
        measured, measured_normals = spheroid_grasps(rng, share // 2)
        answer('spheroid exact + robustness', measured, measured_normals, friction=0.7)
        settings(uncertainty_samples=0, position_sigma=0.0, normal_sigma_deg=0.0,
                 friction_sigma=0.0, method='ray_shooting')

        short = deserialize_message(contacts_to_cdr(points[0], normals[0]), PointCloud2)
        short.data = bytes(short.data)[:-5]
        try:
            client.evaluate_cloud(short)
        except QueryError as error:
            log(f'short cloud: rejected ({error})')
        raw = peer.create_publisher(PointCloud2, interface_name(DEFAULT_NAMESPACE, CONTACTS_TOPIC),
                                    QoSProfile(depth=10))
        deadline = time.monotonic() + _TIMEOUT_S

        def undecodable_answered() -> bool:
            return any(len(rows) == 1 and rows['code'][0] == Code.CLOUD_TRUNCATED
                       for rows in results)

        spin_until(executor, deadline, lambda: raw.get_subscription_count() > 0)
        spin_until(executor, time.monotonic() + 0.3)  # the node's side of the match completes
        raw.publish(b'\x00\x01\x00\x00not a point cloud')
        if not spin_until(executor, deadline, undecodable_answered):
            raise RuntimeError('the node did not answer the bytes that are no PointCloud2')
        log('bytes that are no PointCloud2: answered')
        sent += 2
    finally:
        client.close()
        executor.remove_node(node)
        executor.shutdown()
        node.destroy_node()
        peer.destroy_node()
        rclpy.try_shutdown(context=context)
    log(f'recorded {path}: {sent} queries')
    return path, sent

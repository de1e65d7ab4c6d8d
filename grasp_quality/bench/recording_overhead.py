"""
Measure what recording costs the node, and what a SIGKILL loses.

Run ``python -m grasp_quality.bench.recording_overhead [--rounds 8] [--out FILE]``.

Throughput, with and without recording, in one run: two node processes run side by side,
``/bench_off/grasp_quality`` (``record_bag`` empty) and ``/bench_on/grasp_quality``
(``record_bag`` in a temporary directory), both with ``qos_depth:=100`` and
``friction_coefficient:=0.4``, otherwise their defaults (p3, m = 12, markers on).  From this
process, messages of :data:`GRASPS_PER_MESSAGE` random spheroid grasps (4 contacts, FLOAT64)
go to one node, then the other, in alternating order, ``--rounds`` times:

* burst: :data:`BURST` messages published back to back; time from the first publish to the
  last result received; grasps/s = grasps sent / that time;
* sequential: :data:`SEQUENTIAL` messages to each node, alternating message by message, each
  sent when the previous one was answered; the median round trip.

Both nodes are then stopped with SIGINT (exit status and the bag's message count are checked:
nothing may be dropped).  Ratio = throughput with recording / without.

SIGKILL: a third node records while this process streams 100-grasp queries (each sent when
the previous one was answered) for ``--kill-after`` seconds, then kills it with SIGKILL,
runs :func:`grasp_quality.bag.recover` on the bag and reports the queries sent, kept
and lost, and the loss window (from the oldest lost query's send time to the kill).

Prints a markdown summary and writes JSON to ``--out`` (default
``bench-out/recording_overhead.json``).  Discovery stays on this machine; ROS_DOMAIN_ID
defaults to one derived from the process id; every process runs with the package's Fast DDS
profile (:func:`grasp_quality.ros.environment.configure_fastdds`) unless the environment
names another.
"""

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from ..ros.environment import configure_fastdds, keep_discovery_local
from ..ros.interface import CONTACTS_TOPIC, interface_name, NODE_NAME, RESULT_TOPIC
from ..ros.spinning import spin_until

__all__ = ['run', 'main', 'GRASPS_PER_MESSAGE', 'BURST', 'SEQUENTIAL']

#: Grasps in each throughput message.
GRASPS_PER_MESSAGE = 1000
#: Messages of one burst, and sequential messages per round.  A burst of 40 lasts 0.1-0.3 s,
#: several of the recorder's 20 ms batches, so what the writing costs falls inside the timed
#: burst rather than after its last answer.
BURST = 40
SEQUENTIAL = 5
#: Seconds to wait for the node processes, and for an answer.
START_TIMEOUT_S = 60.0
ANSWER_TIMEOUT_S = 60.0
_NAMESPACES = {'off': '/bench_off', 'on': '/bench_on'}
_KILL_NAMESPACE = '/bench_kill'


class _Endpoint:
    """Raw publisher of contacts and raw subscriber of results for one node namespace."""

    def __init__(self, node: Any, namespace: str) -> None:
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import PointCloud2

        from ..ros.cdr import read_header
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
        self.prefix = interface_name(namespace, NODE_NAME)
        self.publisher = node.create_publisher(
            PointCloud2, interface_name(self.prefix, CONTACTS_TOPIC), qos)
        self.answered: Dict[tuple, float] = {}
        self.sizes: Dict[tuple, int] = {}

        def on_result(data: bytes) -> None:
            key = read_header(data)
            self.answered[key] = time.perf_counter()
            self.sizes[key] = len(data)

        self.subscription = node.create_subscription(
            PointCloud2, interface_name(self.prefix, RESULT_TOPIC), on_result, qos, raw=True)

    @property
    def connected(self) -> bool:
        return (self.publisher.get_subscription_count() > 0
                and self.subscription.get_publisher_count() > 0)


class _Stamps:
    def __init__(self) -> None:
        self.sec = 1000

    def stamp(self, cloud: Any) -> tuple:
        self.sec += 1
        cloud.header.stamp.sec = self.sec
        cloud.header.stamp.nanosec = 0
        return (self.sec, 0, str(cloud.header.frame_id))


def _spin_until(executor: Any, condition: Any, timeout: float, what: str) -> None:
    if not spin_until(executor, time.monotonic() + timeout, condition):
        raise RuntimeError(f'timed out waiting for {what}')


def _spin_for(executor: Any, seconds: float) -> None:
    spin_until(executor, time.monotonic() + seconds)


def _cloud(points: np.ndarray, normals: np.ndarray) -> Any:
    """Return grasps as a PointCloud2 message (FLOAT64), whose stamp the timing sets."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import PointCloud2

    from ..ros.contact_cloud import grasps_to_cdr
    return deserialize_message(grasps_to_cdr(points, normals, dtype=np.float64), PointCloud2)


def _burst(executor: Any, endpoint: _Endpoint, clouds: List[Any], stamps: _Stamps) -> float:
    keys = []
    start = time.perf_counter()
    for cloud in clouds:
        keys.append(stamps.stamp(cloud))
        endpoint.publisher.publish(cloud)
    _spin_until(executor, lambda: all(k in endpoint.answered for k in keys),
                ANSWER_TIMEOUT_S, f'{endpoint.prefix} results')
    return max(endpoint.answered[k] for k in keys) - start


def _sequential(executor: Any, endpoint: _Endpoint, clouds: List[Any],
                stamps: _Stamps) -> List[float]:
    times = []
    for cloud in clouds:
        key = stamps.stamp(cloud)
        start = time.perf_counter()
        endpoint.publisher.publish(cloud)
        _spin_until(executor, lambda: key in endpoint.answered, ANSWER_TIMEOUT_S,
                    f'{endpoint.prefix} result')
        times.append(endpoint.answered[key] - start)
    return times


def _node_process(namespace: str, parameters: Sequence[str]) -> 'subprocess.Popen':
    from ..ros.node_process import node_command
    command = node_command() + ['--ros-args', '-r', f'__ns:={namespace}']
    for parameter in parameters:
        command += ['-p', parameter]
    return subprocess.Popen(command, env=dict(os.environ), stderr=subprocess.PIPE, text=True)


def _measure_throughput(rounds: int, seed: int, workdir: str,
                        progress: Any) -> Dict[str, Any]:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from ..ros.node_process import stop_process
    from ..core.random_grasps import spheroid_grasps
    from ..bag import bag_info

    bag = os.path.join(workdir, 'throughput_bag')
    common = ['qos_depth:=100', 'friction_coefficient:=0.4']
    processes = {'off': _node_process(_NAMESPACES['off'], common),
                 'on': _node_process(_NAMESPACES['on'], common + [f'record_bag:={bag}'])}
    rng = np.random.default_rng(seed)
    clouds = [_cloud(*spheroid_grasps(rng, GRASPS_PER_MESSAGE)) for _ in range(BURST)]
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    bursts: Dict[str, List[float]] = {'off': [], 'on': []}
    sequential: Dict[str, List[float]] = {'off': [], 'on': []}
    stamps = _Stamps()
    statuses: Dict[str, int] = {}
    stderr: Dict[str, str] = {}
    try:
        node = rclpy.create_node('grasp_quality_bench_recording')
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        endpoints = {mode: _Endpoint(node, ns) for mode, ns in _NAMESPACES.items()}
        deadline = time.monotonic() + START_TIMEOUT_S
        while not all(e.connected for e in endpoints.values()):
            if any(p.poll() is not None for p in processes.values()):
                raise RuntimeError('a node exited during start-up')
            if time.monotonic() > deadline:
                raise RuntimeError('the nodes did not come up in time')
            executor.spin_once(timeout_sec=0.05)
        _spin_for(executor, 0.5)  # let both directions of each match complete
        for mode in ('off', 'on'):  # warm-up (first calls load the compiled kernels)
            _sequential(executor, endpoints[mode], clouds[:2], stamps)
        for index in range(rounds):
            order = ('off', 'on') if index % 2 == 0 else ('on', 'off')
            for mode in order:
                bursts[mode].append(_burst(executor, endpoints[mode], clouds, stamps))
            _spin_for(executor, 0.5)  # the recording node's writer drains the burst
            for cloud in clouds[:SEQUENTIAL]:  # one message each, alternating
                for mode in order:
                    sequential[mode].extend(
                        _sequential(executor, endpoints[mode], [cloud], stamps))
            progress(f'round {index + 1}/{rounds}: burst off '
                     f'{BURST * GRASPS_PER_MESSAGE / bursts["off"][-1]:,.0f} grasps/s, on '
                     f'{BURST * GRASPS_PER_MESSAGE / bursts["on"][-1]:,.0f} grasps/s')
        result_bytes = int(np.median(list(endpoints['on'].sizes.values())))
        executor.shutdown()
        node.destroy_node()
    finally:
        for mode, process in processes.items():
            statuses[mode] = stop_process(process, timeout=60.0)
            stderr[mode] = process.stderr.read() if process.stderr else ''
        rclpy.try_shutdown()
    sent = 2 + rounds * (BURST + SEQUENTIAL)   # to each node: warm-up, then the rounds
    info = bag_info(bag)
    counts = {t.name: t.message_count for t in info.topics}
    on = interface_name(_NAMESPACES['on'], NODE_NAME)
    expected = {interface_name(on, CONTACTS_TOPIC): sent, interface_name(on, RESULT_TOPIC): sent}
    complete = all(counts.get(name) == count for name, count in expected.items())

    def summary(mode: str) -> Dict[str, Any]:
        rates = [BURST * GRASPS_PER_MESSAGE / t for t in bursts[mode]]
        return {'burst_grasps_per_second_median': float(np.median(rates)),
                'burst_grasps_per_second_all': rates,
                'sequential_roundtrip_ms_median': float(np.median(sequential[mode])) * 1e3,
                'sequential_roundtrip_ms_all': [t * 1e3 for t in sequential[mode]],
                'sequential_grasps_per_second':
                    GRASPS_PER_MESSAGE / float(np.median(sequential[mode]))}

    off, on = summary('off'), summary('on')
    return {
        'grasps_per_message': GRASPS_PER_MESSAGE, 'burst': BURST, 'sequential': SEQUENTIAL,
        'rounds': rounds, 'without_recording': off, 'with_recording': on,
        'burst_ratio': on['burst_grasps_per_second_median']
        / off['burst_grasps_per_second_median'],
        'sequential_ratio': off['sequential_roundtrip_ms_median']
        / on['sequential_roundtrip_ms_median'],
        'result_message_bytes': result_bytes,
        'bag': {'path': bag, 'closed': info.closed, 'messages': info.message_count,
                'size_bytes': info.size_bytes, 'topics': counts,
                'every_query_and_result_recorded': complete},
        'exit_status': statuses,
        'node_stderr_tail': {mode: text.strip().splitlines()[-3:] for mode, text in
                             stderr.items()},
    }


def _measure_sigkill(seconds: float, seed: int, workdir: str) -> Dict[str, Any]:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.serialization import deserialize_message
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import PointCloud2

    from ..core.random_grasps import spheroid_grasps
    from ..bag import read_bag, recover

    bag = os.path.join(workdir, 'killed_bag')
    process = _node_process(_KILL_NAMESPACE, [f'record_bag:={bag}'])
    rng = np.random.default_rng(seed)
    clouds = [_cloud(*spheroid_grasps(rng, 100)) for _ in range(10)]
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    sent: List[tuple] = []
    stamps = _Stamps()
    try:
        node = rclpy.create_node('grasp_quality_bench_sigkill')
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        endpoint = _Endpoint(node, _KILL_NAMESPACE)
        _spin_until(executor, lambda: endpoint.connected, START_TIMEOUT_S, 'the node')
        _spin_for(executor, 0.5)
        end = time.monotonic() + seconds
        index = 0
        while time.monotonic() < end:
            cloud = clouds[index % len(clouds)]
            index += 1
            key = stamps.stamp(cloud)
            sent.append((key[0], time.monotonic()))
            endpoint.publisher.publish(cloud)
            _spin_until(executor, lambda: key in endpoint.answered, ANSWER_TIMEOUT_S,
                        'a result')
        killed_at = time.monotonic()
        process.kill()
        process.wait()
        executor.shutdown()
        node.destroy_node()
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        rclpy.try_shutdown()
    report = recover(bag)
    kept = {deserialize_message(m.data, PointCloud2).header.stamp.sec
            for m in read_bag(bag, topics=[interface_name(endpoint.prefix, CONTACTS_TOPIC)])}
    lost = [(stamp, at) for stamp, at in sent if stamp not in kept]
    older = [stamp for stamp, at in sent if at < killed_at - 1.0]
    return {
        'seconds_streamed': seconds, 'grasps_per_query': 100,
        'queries_sent': len(sent), 'queries_kept': len(kept & {s for s, _ in sent}),
        'queries_lost': len(lost),
        'loss_window_s': (killed_at - min(at for _, at in lost)) if lost else 0.0,
        'all_older_than_1s_kept': set(older) <= kept,
        'messages_kept_by_recover': report.message_count,
        'recover_report': report.to_text(),
    }


def _markdown(report: Dict[str, Any]) -> str:
    t = report['throughput']
    off, on = t['without_recording'], t['with_recording']
    k = report['sigkill']
    return '\n'.join([
        f"## Recording overhead ({t['grasps_per_message']} grasps per message, "
        f"{t['rounds']} rounds, alternating)",
        '',
        '| | without recording | with recording | ratio |',
        '| --- | ---: | ---: | ---: |',
        f"| burst of {t['burst']} messages, grasps/s (median) | "
        f"{off['burst_grasps_per_second_median']:,.0f} | "
        f"{on['burst_grasps_per_second_median']:,.0f} | {t['burst_ratio']:.3f} |",
        f"| sequential round trip, ms (median) | {off['sequential_roundtrip_ms_median']:.1f} | "
        f"{on['sequential_roundtrip_ms_median']:.1f} | {t['sequential_ratio']:.3f} |",
        '',
        f"Bag: {t['bag']['messages']} messages, {t['bag']['size_bytes'] / 2**20:.1f} MiB, "
        f"closed {t['bag']['closed']}, every query and result recorded "
        f"{t['bag']['every_query_and_result_recorded']}; result message "
        f"{t['result_message_bytes'] / 1024:.0f} KiB; node exit status {t['exit_status']}.",
        '',
        f"## SIGKILL after {k['seconds_streamed']:g} s of {k['grasps_per_query']}-grasp queries",
        '',
        f"sent {k['queries_sent']}, kept {k['queries_kept']}, lost {k['queries_lost']} "
        f"(loss window {k['loss_window_s']:.3f} s before the kill); every query sent more "
        f"than 1 s before the kill kept: {k['all_older_than_1s_kept']}; recover kept "
        f"{k['messages_kept_by_recover']} messages.",
    ])


def run(out: Path, rounds: int = 8, seed: int = 0, kill_after: float = 3.0,
        progress: Any = print) -> Dict[str, Any]:
    """
    Measure the recording overhead and a SIGKILL's loss; write the JSON report.

    Parameters
    ----------
    out : pathlib.Path
        JSON report (parent directories are created).
    rounds : int
        Alternating rounds of the throughput measurement.
    seed : int
        Seed of the random grasps.
    kill_after : float
        Seconds of streaming before the SIGKILL.
    progress : callable
        Called with a line of progress text.

    Returns
    -------
    dict
        The report: ``throughput`` and ``sigkill``.

    """
    keep_discovery_local()
    configure_fastdds()
    with tempfile.TemporaryDirectory(prefix='grasp_quality_bench_') as workdir:
        report = {'throughput': _measure_throughput(rounds, seed, workdir, progress),
                  'sigkill': _measure_sigkill(kill_after, seed, workdir),
                  'python': sys.version.split()[0], 'cpus': os.cpu_count()}
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=1) + '\n')
    return report


def main(argv: Optional[Sequence[str]] = None) -> int:
    """
    Run the measurement from the command line.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; ``sys.argv[1:]`` by default.

    Returns
    -------
    int
        0 on success.

    """
    parser = argparse.ArgumentParser(
        prog='python -m grasp_quality.bench.recording_overhead',
        description=__doc__.split('\n', 2)[2].strip(),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--rounds', type=int, default=8, help='alternating rounds (default 8)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the random grasps')
    parser.add_argument('--kill-after', type=float, default=3.0, metavar='S',
                        help='seconds of streaming before the SIGKILL (default 3)')
    parser.add_argument('--out', type=Path,
                        default=Path('bench-out') / 'recording_overhead.json',
                        help='JSON report (default bench-out/recording_overhead.json)')
    args = parser.parse_args(argv)
    report = run(args.out, rounds=args.rounds, seed=args.seed, kill_after=args.kill_after)
    print(_markdown(report))
    print(f'\nwrote {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

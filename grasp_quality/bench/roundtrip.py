"""
Measure the node's round trip and throughput across processes.

Run ``python -m grasp_quality.bench.roundtrip [--calls 500] [--out FILE]``.  The script starts
the grasp_quality node (``grasp_quality_node -p friction_coefficient:=0.4``, otherwise its
defaults: p3, m = 12, markers on) and a tiny std_srvs/Trigger server whose callback only
returns success, each in a subprocess; then, from one client node and one executor:

* round trip: ``GraspQualityClient.evaluate`` for the 4-contact grasp of the paper's Fig. 2
  (outward normals, mu = 0.5 sent per contact; cloud building and result parsing included),
  interleaved call by call with an empty Trigger call (``call_async``, then the executor
  spun until the answer is in, as the client waits:
  :func:`grasp_quality.ros.spinning.spin_until`, because rclpy's
  ``spin_until_future_complete`` slows down call after call), ``--calls`` of each after a
  warm-up, in each of ``--rounds`` rounds (3) with a node and a Trigger server started for
  it: where the OS places the three processes on the cores moves the ratio from one start
  to the next more than the calls do.  Medians are of all rounds'
  calls; each round's ratio is reported too;
* throughput: messages of 1, 100 and 10,000 random grasps on the spheroid of Fig. 3 (4
  contacts, semi-axes 2, 1, 1, mu = 0.4 from the node's parameter, m = 12), timed from
  publish to the matching result cloud's bytes received (``GraspQualityClient.send_cloud``
  with ``raw=True``), and again including the client's reading of the answer into a
  BatchResult; grasps per second = grasps / median time; the node's own evaluation time
  (the sum of the rows' ``eval_time_us``) and the answer's bytes per grasp are reported
  beside it;
* the client's batch: ``GraspQualityClient.evaluate_batch`` of :data:`CLIENT_BATCH_GRASPS`
  such grasps per query, from the arrays to the ``BatchResult`` built from the answer's
  columns (``client_batch_grasps_per_s`` = grasps / median call time).

It prints a markdown table and writes the numbers (and the environment) as JSON to ``--out``
(default ``bench-out/roundtrip.json``).  Discovery stays on this machine; ROS_DOMAIN_ID
defaults to one derived from the process id; every process runs with the package's Fast DDS
profile (:func:`grasp_quality.ros.environment.configure_fastdds`) unless the environment
names another.
"""

import argparse
import json
import os
from pathlib import Path
import platform
import sys
import time
from typing import Any, Callable, Dict, List, Optional, Sequence

import numpy as np

from ..core.fig2 import FIG2_OUTWARD, FIG2_POINTS
from ..ros.environment import configure_fastdds, keep_discovery_local

#: Service name of the empty Trigger server.
TRIGGER_SERVICE = '/grasp_quality_bench/trigger'
#: Grasps per message of the throughput measurement, and messages sent of each size.
THROUGHPUT_SIZES = {1: 200, 100: 20, 10_000: 3}
#: Grasps per query of the client's batch measurement, and queries sent (one untimed first).
CLIENT_BATCH_GRASPS = 10_000
CLIENT_BATCH_QUERIES = 5
#: Friction coefficient of the random grasps (the node's parameter), and of Fig. 2.
SPHEROID_FRICTION = 0.4
FIG2_FRICTION = 0.5
#: Seconds to wait for the subprocesses to come up.
START_TIMEOUT_S = 60.0


def run_trigger_server() -> int:
    """
    Serve an empty std_srvs/Trigger on :data:`TRIGGER_SERVICE` until SIGINT.

    Returns
    -------
    int
        0 on a clean shutdown.

    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from std_srvs.srv import Trigger

    def answer(request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success = True
        return response

    rclpy.init()
    node = None
    try:
        node = rclpy.create_node('grasp_quality_bench_trigger_server')
        node.create_service(Trigger, TRIGGER_SERVICE, answer)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _stats_us(samples_s: Sequence[float]) -> Dict[str, float]:
    values = np.asarray(samples_s, dtype=np.float64) * 1e6
    return {'n': int(values.size), 'median_us': float(np.median(values)),
            'p99_us': float(np.percentile(values, 99)), 'mean_us': float(values.mean()),
            'min_us': float(values.min()), 'max_us': float(values.max())}


def _measure_roundtrip(client: Any, trigger: Any, executor: Any, calls: int,
                       warmup: int) -> Dict[str, Any]:
    from std_srvs.srv import Trigger

    from ..ros.spinning import spin_until
    request = Trigger.Request()
    evaluate_s: List[float] = []
    trigger_s: List[float] = []
    clock = time.perf_counter
    for index in range(warmup + calls):
        start = clock()
        result = client.evaluate(FIG2_POINTS, FIG2_OUTWARD, friction=FIG2_FRICTION)
        middle = clock()
        future = trigger.call_async(request)
        spin_until(executor, time.monotonic() + 10.0, future.done)
        end = clock()
        if not result.force_closure:
            raise RuntimeError(f'Fig. 2 at mu = {FIG2_FRICTION} must be force closure: {result}')
        if not future.done() or not future.result().success:
            raise RuntimeError('the empty Trigger server did not answer')
        if index >= warmup:
            evaluate_s.append(middle - start)
            trigger_s.append(end - middle)
    evaluate_stats = _stats_us(evaluate_s)
    trigger_stats = _stats_us(trigger_s)
    return {
        'grasp': 'Fig. 2 (4 contacts, outward normals, mu 0.5 per contact)',
        'calls': calls, 'warmup': warmup, 'interleaved': True,
        'evaluate': evaluate_stats, 'trigger': trigger_stats,
        'ratio_median': evaluate_stats['median_us'] / trigger_stats['median_us'],
        'ratio_p99': evaluate_stats['p99_us'] / trigger_stats['p99_us'],
        'evaluate_samples_us': [s * 1e6 for s in evaluate_s],
        'trigger_samples_us': [s * 1e6 for s in trigger_s],
    }


def _measure_throughput(client: Any, sizes: Dict[int, int], seed: int) -> List[Dict[str, Any]]:
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import PointCloud2

    from ..core.random_grasps import spheroid_grasps
    from ..ros.contact_cloud import grasps_to_cdr
    from ..ros.result_cloud import cdr_to_answer
    from ..service.answer import rows_batch
    rng = np.random.default_rng(seed)
    rows = []
    for grasps, messages in sizes.items():
        times: List[float] = []
        client_times: List[float] = []
        node_us: List[float] = []
        closure = 0
        answer_bytes = 0
        for _ in range(messages):
            points, normals = spheroid_grasps(rng, grasps)
            cloud = deserialize_message(grasps_to_cdr(points, normals, dtype=np.float64),
                                        PointCloud2)
            start = time.perf_counter()
            data = client.send_cloud(cloud, timeout=120.0, raw=True)
            received = time.perf_counter()
            results = rows_batch(cdr_to_answer(data)[2])
            times.append(received - start)
            client_times.append(time.perf_counter() - start)
            if len(results) != grasps or not results.valid.all():
                raise RuntimeError(f'expected {grasps} grasp results, got {len(results)}')
            node_us.append(float(results.eval_time_us.sum()))
            closure += int(results.force_closure.sum())
            answer_bytes = len(data)
        median_s = float(np.median(times))
        client_s = float(np.median(client_times))
        node_s = float(np.median(node_us)) * 1e-6
        rows.append({
            'grasps_per_message': grasps, 'messages': messages,
            'median_roundtrip_ms': median_s * 1e3,
            'min_roundtrip_ms': float(np.min(times)) * 1e3,
            'grasps_per_second': grasps / median_s,
            'median_with_client_decoding_ms': client_s * 1e3,
            'grasps_per_second_with_client_decoding': grasps / client_s,
            'node_eval_ms': node_s * 1e3,
            'node_eval_grasps_per_second': grasps / node_s if node_s > 0 else None,
            'answer_bytes_per_grasp': answer_bytes / grasps,
            'force_closure_fraction': closure / (grasps * messages),
        })
    return rows


def _measure_client_batch(client: Any, grasps: int, queries: int,
                          seed: int) -> Dict[str, Any]:
    """Time ``evaluate_batch`` from arrays to BatchResult; the first query is untimed."""
    from ..core.random_grasps import spheroid_grasps
    rng = np.random.default_rng(seed)
    times: List[float] = []
    for index in range(queries + 1):
        points, normals = spheroid_grasps(rng, grasps)
        start = time.perf_counter()
        batch = client.evaluate_batch(points, normals, timeout=120.0)
        elapsed = time.perf_counter() - start
        if len(batch) != grasps or not batch.valid.all():
            raise RuntimeError(f'expected {grasps} valid grasp results, got {len(batch)}')
        if index:
            times.append(elapsed)
    median_s = float(np.median(times))
    return {'grasps_per_message': grasps, 'contacts': 4, 'queries': queries,
            'median_ms': median_s * 1e3, 'min_ms': float(np.min(times)) * 1e3,
            'grasps_per_second': grasps / median_s}


def _markdown(report: Dict[str, Any]) -> str:
    rt = report['roundtrip']
    ev, tr = rt['evaluate'], rt['trigger']
    rounds = ', '.join(f'{r:.2f}' for r in rt['round_ratios_median'])
    lines = [
        f"Round trip, {rt['calls']} calls each in each of {rt['rounds']} rounds (interleaved, "
        f"after {rt['warmup']} warm-up; a node and a Trigger server started for each round), "
        f"{report['environment']['rmw']}, localhost; medians and p99 of all rounds' calls; "
        f'the ratio of each round: {rounds}:',
        '',
        '| call | median (µs) | p99 (µs) |',
        '|---|---:|---:|',
        f"| `GraspQualityClient.evaluate`, one 4-contact grasp | {ev['median_us']:.0f} | "
        f"{ev['p99_us']:.0f} |",
        f"| empty `std_srvs/Trigger` | {tr['median_us']:.0f} | {tr['p99_us']:.0f} |",
        f"| ratio | {rt['ratio_median']:.2f} | {rt['ratio_p99']:.2f} |",
        '',
        'Throughput (random spheroid grasps, 4 contacts, mu = 0.4, m = 12; node: '
        f"`{' '.join(report['node_command'][1:])}`):",
        '',
        '| grasps per message | messages | publish → result received (ms) | grasps/s '
        '| + client reading (ms) | grasps/s | node evaluation (ms) | grasps/s | answer bytes '
        'per grasp |',
        '|---:|---:|---:|---:|---:|---:|---:|---:|---:|',
    ]
    for row in report['throughput']:
        only = row['node_eval_grasps_per_second']
        lines.append(
            f"| {row['grasps_per_message']:,} | {row['messages']} | "
            f"{row['median_roundtrip_ms']:.2f} | {row['grasps_per_second']:,.0f} | "
            f"{row['median_with_client_decoding_ms']:.2f} | "
            f"{row['grasps_per_second_with_client_decoding']:,.0f} | "
            f"{row['node_eval_ms']:.2f} | {'—' if only is None else f'{only:,.0f}'} | "
            f"{row['answer_bytes_per_grasp']:,.0f} |")
    batch = report.get('client_batch')
    if batch is not None:
        lines += ['', f"`GraspQualityClient.evaluate_batch`, {batch['grasps_per_message']:,} "
                  f"grasps a query into a BatchResult: {batch['median_ms']:.1f} ms median of "
                  f"{batch['queries']}, {batch['grasps_per_second']:,.0f} grasps/s."]
    lines += [
        '',
        'Received: the result bytes in the client callback (node reading, evaluation, '
        "result and marker messages, transport); client reading: the result cloud's rows "
        "into a BatchResult, as the client does; node evaluation: the sum of the rows' "
        'eval_time_us (the core alone).',
    ]
    return '\n'.join(lines)


def _environment() -> Dict[str, Any]:
    from rclpy.utilities import get_rmw_implementation_identifier
    return {
        'python': platform.python_version(), 'platform': platform.platform(),
        'machine': platform.machine(), 'cpu_count': os.cpu_count(),
        'rmw': get_rmw_implementation_identifier(),
        'ROS_DOMAIN_ID': os.environ.get('ROS_DOMAIN_ID'),
        'ROS_AUTOMATIC_DISCOVERY_RANGE': os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE'),
        'FASTRTPS_DEFAULT_PROFILES_FILE': os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE'),
    }


def _wait_until(condition: Callable[[], bool], executor: Any, what: str,
                failed: Callable[[], bool]) -> None:
    """Spin until ``condition()``; RuntimeError when ``failed()`` or after START_TIMEOUT_S."""
    from ..ros.spinning import spin_until
    spin_until(executor, time.monotonic() + START_TIMEOUT_S, lambda: condition() or failed())
    if failed():
        raise RuntimeError('the node or the Trigger server exited during start-up')
    if not condition():
        raise RuntimeError(f'the node or the Trigger server did not {what} within '
                           f'{START_TIMEOUT_S:g} s')


def _pooled(rounds: List[Dict[str, Any]]) -> Dict[str, Any]:
    """Pool the rounds' samples: medians and ratios of all, and each round's own ratio."""
    evaluate_us = [s for r in rounds for s in r['evaluate_samples_us']]
    trigger_us = [s for r in rounds for s in r['trigger_samples_us']]
    evaluate_stats = _stats_us(np.asarray(evaluate_us) * 1e-6)
    trigger_stats = _stats_us(np.asarray(trigger_us) * 1e-6)
    return {
        'grasp': rounds[0]['grasp'], 'rounds': len(rounds), 'calls': rounds[0]['calls'],
        'warmup': rounds[0]['warmup'], 'interleaved': True,
        'evaluate': evaluate_stats, 'trigger': trigger_stats,
        'ratio_median': evaluate_stats['median_us'] / trigger_stats['median_us'],
        'ratio_p99': evaluate_stats['p99_us'] / trigger_stats['p99_us'],
        'round_ratios_median': [r['ratio_median'] for r in rounds],
        'round_medians_us': [{'evaluate': r['evaluate']['median_us'],
                              'trigger': r['trigger']['median_us']} for r in rounds],
        'evaluate_samples_us': evaluate_us, 'trigger_samples_us': trigger_us,
    }


def run(calls: int, warmup: int, out: Path, seed: int,
        sizes: Optional[Dict[int, int]] = None,
        node_params: Sequence[str] = (), rounds: int = 3) -> Dict[str, Any]:
    """
    Start the node and the Trigger server, measure, stop them, write the JSON report.

    Parameters
    ----------
    calls : int
        Timed calls of each kind in each round of the round-trip measurement.
    warmup : int
        Untimed calls first.
    out : pathlib.Path
        Where the JSON report goes (parent directories are created).
    seed : int
        Seed of the random grasps.
    sizes : dict of int to int, optional
        Grasps per message -> messages sent; :data:`THROUGHPUT_SIZES` by default.
    node_params : sequence of str
        More node parameters, ``NAME:=VALUE`` each (e.g. ``publish_markers:=false``).
    rounds : int
        Round-trip rounds, each with a node and a Trigger server started for it; the
        throughput is measured in the first.

    Returns
    -------
    dict
        The report (also written to ``out``).

    """
    import subprocess

    keep_discovery_local()
    configure_fastdds()
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from std_srvs.srv import Trigger

    from ..ros.client import GraspQualityClient
    from ..ros.node_process import node_command, stop_process

    node_args = ['--ros-args', '-p', f'friction_coefficient:={SPHEROID_FRICTION}']
    for param in node_params:
        node_args += ['-p', param]
    env = dict(os.environ)
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    statuses: Dict[str, int] = {'node': 0, 'trigger_server': 0}
    measured: List[Dict[str, Any]] = []
    report: Dict[str, Any] = {'environment': _environment(),
                              'node_command': node_command() + node_args}
    try:
        node = rclpy.create_node('grasp_quality_bench_client')
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        client = GraspQualityClient(node=node, executor=executor, timeout=30.0)
        trigger = node.create_client(Trigger, TRIGGER_SERVICE)
        # Fresh server processes each round: where the OS puts the three processes on the
        # cores changes the ratio from one start to the next more than the calls do.
        for index in range(rounds):
            node_process = subprocess.Popen(node_command() + node_args, env=env)
            server = subprocess.Popen([sys.executable, '-m', 'grasp_quality.bench.roundtrip',
                                       '--trigger-server'], env=env)
            try:
                _wait_until(lambda: client.wait_for_node(timeout=0.1)
                            and trigger.service_is_ready(), executor, 'come up',
                            lambda: node_process.poll() is not None
                            or server.poll() is not None)
                measured.append(_measure_roundtrip(client, trigger, executor, calls, warmup))
                if index == 0:
                    report['throughput'] = _measure_throughput(
                        client, sizes or THROUGHPUT_SIZES, seed)
                    report['client_batch'] = _measure_client_batch(
                        client, CLIENT_BATCH_GRASPS, CLIENT_BATCH_QUERIES, seed + 1)
            finally:
                for name, process in (('node', node_process), ('trigger_server', server)):
                    statuses[name] = max(statuses[name], abs(stop_process(process)))
            _wait_until(lambda: not client.connected and not trigger.service_is_ready(),
                        executor, 'leave the graph', lambda: False)
        client.close()
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    report['roundtrip'] = _pooled(measured)
    report['exit_status'] = statuses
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
        prog='python -m grasp_quality.bench.roundtrip',
        description=__doc__.split('\n', 2)[2].strip(),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--calls', type=int, default=500,
                        help='timed calls of evaluate and of Trigger each (default 500)')
    parser.add_argument('--warmup', type=int, default=50,
                        help='untimed calls first, in each round')
    parser.add_argument('--rounds', type=int, default=3,
                        help='round-trip rounds, each with a fresh node and Trigger server '
                             '(default 3)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the random grasps')
    parser.add_argument('--out', type=Path, default=Path('bench-out') / 'roundtrip.json',
                        help='JSON report (default bench-out/roundtrip.json)')
    parser.add_argument('--node-param', action='append', default=[], metavar='NAME:=VALUE',
                        help='another node parameter (repeatable), e.g. '
                             'publish_markers:=false')
    parser.add_argument('--trigger-server', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.trigger_server:
        return run_trigger_server()
    if args.calls < 1 or args.warmup < 0 or args.rounds < 1:
        parser.error('--calls and --rounds must be >= 1 and --warmup >= 0')
    report = run(args.calls, args.warmup, args.out, args.seed, node_params=args.node_param,
                 rounds=args.rounds)
    print(_markdown(report))
    print(f'\nwritten: {args.out}')
    if any(report['exit_status'].values()):
        print(f"warning: subprocess exit status {report['exit_status']}", file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())

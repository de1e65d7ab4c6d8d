"""
How the benchmarks time a call: the median of repeated runs, and per-call latencies.

Medians, not means: on a shared VM a run is slowed more often than sped up.  The upper
median of an even count (``times[n // 2]``) is taken, so that two repeats report the slower.
"""

import time
from typing import Any, Callable, Dict

__all__ = ['rate', 'latency']


def rate(function: Callable[[], Any], count: int, repeats: int) -> Dict[str, float]:
    """
    Time ``function`` ``repeats`` times; it handles ``count`` grasps a call.

    Returns
    -------
    dict
        ``median_s``, ``best_s``, ``grasps_per_s`` (count / median), ``grasps``, ``repeats``.

    """
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    times.sort()
    median = times[len(times) // 2]
    return {'median_s': median, 'best_s': times[0], 'grasps_per_s': count / median,
            'grasps': count, 'repeats': repeats}


def latency(function: Callable[[int], Any], calls: int) -> Dict[str, float]:
    """
    Time ``calls`` calls ``function(index)`` one by one.

    Returns
    -------
    dict
        ``median_us``, ``p99_us`` and ``calls``.

    """
    samples = []
    for index in range(calls):
        start = time.perf_counter()
        function(index)
        samples.append(time.perf_counter() - start)
    samples.sort()
    return {'median_us': samples[len(samples) // 2] * 1e6,
            'p99_us': samples[int(0.99 * (len(samples) - 1))] * 1e6, 'calls': calls}

"""Benchmark what the node adds to a solve: ~/plan round trip minus the node's solve time.

Starts ``climb_planner_node`` as a process (twice: default ``path_max_poses``
and a full-resolution path) and calls it from a client node in this process
that receives ~/trajectory and ~/path as raw CDR bytes, as ``climb_planner
call`` does (and not /diagnostics). The client's process keeps the memory it
frees, as the node's does (``malloc.keep_freed_memory``, what the README advises
for a Python subscriber of ~/trajectory): with glibc's defaults each 400 kB
message it takes costs it ~260 page faults, which cost more than the message
(``--default-malloc`` measures that). All in one run it prints:

- the floor: the same node's idle ``get_parameters`` round trip (DDS + two
  rclpy executors, no work), measured in blocks alternating with the plans';
- the plan overhead (round trip - solve_time_s the node reports), p50 and p99,
  paper case back to back, with the default path and with the full path, and
  its ratio to the floor;
- the same for ``standin_node.py``: this node with its per-plan work cut to
  the solve (bytes built once at start, no parsing, no /diagnostics), what
  DDS, rclpy, the two topics and the solve's after-effects cost alone: the
  planner's overhead minus the stand-in's is the node's own work;
- a 10^6-node plan: round trip against its solve time (the first one, which
  touches its memory for the first time, reported apart);
- what building the two messages costs in this process (CDR bytes by numpy).

Run: python benchmarks/bench_service.py [--calls 100]
"""

import argparse
import os
import random
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'test'))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 101)))

from climb_planner.malloc import keep_freed_memory  # noqa: E402

#: Whether the client keeps glibc's defaults (``--default-malloc``); otherwise it
#: makes the node's settings now, before the imports below start threads.
DEFAULT_MALLOC = '--default-malloc' in sys.argv
if not DEFAULT_MALLOC:
    keep_freed_memory()

from builtin_interfaces.msg import Time  # noqa: E402, I100 (after the malloc settings)
from climb_planner import solve_climb  # noqa: E402
from climb_planner.client import plan_request  # noqa: E402
from climb_planner.ros import messages  # noqa: E402
import rclpy  # noqa: E402
from rosnode import PAPER, running_planner  # noqa: E402

#: The stand-in node's command (see its docstring).
STANDIN = [sys.executable, os.path.join(HERE, 'standin_node.py')]


def percentile(values, q):
    """Return the nearest-rank q-th percentile of values."""
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(q / 100 * len(ordered)) - 1))]


def median_ms(function, repeat=20):
    """Median wall time of function() in ms."""
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        function()
        times.append(time.perf_counter() - started)
    return statistics.median(times) * 1e3


def floor(client, calls):
    """Round trips [s] of get_parameters(['nodes']), one after the other, node idle."""
    times = []
    for _ in range(calls):
        started = time.perf_counter()
        client.wait(client.parameters.get_parameters(['nodes']))
        times.append(time.perf_counter() - started)
    return times


def plans(client, request, calls):
    """Call ~/plan ``calls`` times back to back; return (round trips, solve times) [s]."""
    round_trips, solves = [], []
    for _ in range(calls):
        started = time.perf_counter()
        result = client.wait(client.call_async(request), timeout=300).result
        round_trips.append(time.perf_counter() - started)
        assert result.successful, result.reason
        solves.append(float(messages.parse_reason(result.reason)['solve_time_s']))
        client.trajectories.clear()
        client.paths.clear()
    return round_trips, solves


def series(calls, path_max_poses=None, big=False, topics=True, blocks=10, program=None):
    """Run one planner (or ``program``: the stand-in); return its figures.

    The floor and the plans are measured in alternating blocks, so that both
    see the machine as it is at the moment (its speed drifts by ~15%).
    """
    ros_args = [] if path_max_poses is None else ['-p', f'path_max_poses:={path_max_poses}']
    with running_planner(*ros_args, program=program, raw=True, diagnostics=False,
                         topics=topics) as (_, client):
        paper = plan_request(PAPER)
        plans(client, paper, 5)                                      # warm-up
        figures = {'floor': [], 'plans': ([], [])}
        blocks = max(1, min(blocks, calls))         # --calls below 10 still measures
        for _ in range(blocks):
            figures['floor'] += floor(client, calls // blocks)
            for kept, new in zip(figures['plans'], plans(client, paper, calls // blocks)):
                kept += new
        if big:
            request = plan_request({**PAPER, 'nodes': 1_000_000})
            figures['first big'] = plans(client, request, 1)    # the first touch of its memory
            figures['big'] = plans(client, request, 7)
    return figures


def line(label, values, unit=1e3):
    """Print p50 and p99 of values [s] in ms."""
    print(f'  {label:38s} p50 {percentile(values, 50) * unit:8.2f} ms   '
          f'p99 {percentile(values, 99) * unit:8.2f} ms')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--calls', type=int, default=100)
    parser.add_argument('--default-malloc', action='store_true',
                        help="the client keeps glibc's malloc settings")
    args = parser.parse_args()      # --default-malloc: read at import (DEFAULT_MALLOC)
    rclpy.init()
    try:
        default = series(args.calls, big=True)
        standin = series(args.calls, program=STANDIN)
        full = series(args.calls, path_max_poses=10001)
        full_standin = series(args.calls, path_max_poses=10001, program=STANDIN)
        unsubscribed = series(args.calls, topics=False)
        full_unsubscribed = series(args.calls, path_max_poses=10001, topics=False)
    finally:
        rclpy.shutdown()

    print(f'~/plan, paper case (N = 10000), {args.calls} calls back to back; '
          'the client takes both topics as raw CDR')
    for label, figures in (('default path (500 poses)', default),
                           ('stand-in node (solve, bytes built once), default path', standin),
                           ('full path (10001 poses)', full),
                           ('stand-in node, full path', full_standin),
                           ('default path, client not subscribed to the topics', unsubscribed),
                           ('full path, client not subscribed', full_unsubscribed)):
        round_trips, solves = figures['plans']
        overhead = [rt - s for rt, s in zip(round_trips, solves)]
        print(f' {label}')
        line('floor: idle get_parameters round trip', figures['floor'])
        line('round trip', round_trips)
        line('solve (node)', solves)
        line('overhead = round trip - solve', overhead)
        print(f'  {"overhead p50 / floor p50":38s} '
              f'{percentile(overhead, 50) / percentile(figures["floor"], 50):8.2f}x')
    (first_round_trip,), (first_solve,) = default['first big']
    print(' N = 1000000 (40 MB trajectory), the first plan that size: round trip '
          f'{first_round_trip * 1e3:.0f} ms, solve {first_solve * 1e3:.0f} ms; then 7 calls')
    round_trips, solves = default['big']
    line('round trip', round_trips)
    line('solve (node)', solves)
    print(f'  {"round trip / solve (medians)":38s} '
          f'{statistics.median(round_trips) / statistics.median(solves):8.2f}x')

    solution = solve_climb(**PAPER)
    stamp = Time(sec=1, nanosec=2)
    print('building the messages in this process (median):')
    print(f'  ~/trajectory, 50005 doubles              '
          f'{median_ms(lambda: messages.trajectory_bytes(solution)):8.3f} ms')
    for poses in (500, 10001):
        print(f'  ~/path, {poses:5d} poses                      '
              f"{median_ms(lambda: messages.path_bytes(solution, stamp, 'map', poses)):8.3f} ms")


if __name__ == '__main__':
    main()

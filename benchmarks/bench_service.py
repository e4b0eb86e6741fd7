"""Benchmark the ~/plan round trip over Fast DDS on loopback, and where its time goes.

Starts ``climb_planner_node`` as a process, calls the paper case ``--calls``
times from a client node in this process (request sent -> response received)
and prints p50/p99 of the round trip beside the solve time the node reports:
once with calls 0.1 s apart (the node has published the previous plan's
~/path before the next request) and once back to back (the previous path is
still being built, in Python, while the next plan runs). The overhead (round
trip - solve) is then split by timing, in this process, what the node does
besides solving: building the messages and serialising them; the rest is DDS
transport and the two executors.

Run: python benchmarks/bench_service.py [--calls 50] [--nodes 10000]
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

from climb_planner import messages, solve_climb  # noqa: E402
from climb_planner.client import plan_request  # noqa: E402
import rclpy  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rosnode import PAPER, running_planner  # noqa: E402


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


def measure(client, request, calls, gap):
    """Call ~/plan ``calls`` times, ``gap`` s apart; return (round trips, solve times) [s]."""
    round_trips, solves = [], []
    for _ in range(calls):
        started = time.perf_counter()
        result = client.wait(client.call_async(request)).result
        round_trips.append(time.perf_counter() - started)
        assert result.successful, result.reason
        solves.append(float(messages.parse_reason(result.reason)['solve_time_s']))
        client.spin_until(lambda: False, timeout=gap)    # take the published messages
    return round_trips, solves


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--calls', type=int, default=50)
    parser.add_argument('--nodes', type=int, default=10000)
    parser.add_argument('--path-max-poses', type=int, default=None,
                        help="the node's path_max_poses (default: the node's default)")
    args = parser.parse_args()

    rclpy.init()
    ros_args = ([] if args.path_max_poses is None
                else ['-p', f'path_max_poses:={args.path_max_poses}'])
    try:
        with running_planner(*ros_args) as (_, client):
            request = plan_request({**PAPER, 'nodes': args.nodes})
            for _ in range(3):                                   # warm-up
                assert client.plan(parameters=request.parameters).successful
            series = {gap: measure(client, request, args.calls, gap) for gap in (0.1, 0.0)}
    finally:
        rclpy.shutdown()

    print(f'~/plan round trip, paper case, N = {args.nodes}, {args.calls} calls, '
          f'this client subscribed to ~/trajectory and ~/path')
    for gap, (round_trips, solves) in series.items():
        overhead = [rt - s for rt, s in zip(round_trips, solves)]
        print('  calls 0.1 s apart' if gap else '  calls back to back')
        for label, values in (('round trip', round_trips), ('solve (node)', solves),
                              ('round trip - solve', overhead)):
            print(f'    {label:20s} p50 {percentile(values, 50) * 1e3:7.2f} ms   '
                  f'p99 {percentile(values, 99) * 1e3:7.2f} ms')

    solution = solve_climb(**PAPER, nodes=args.nodes)
    stamp = rclpy.clock.Clock().now().to_msg()
    trajectory = messages.trajectory_message(solution)
    poses = args.path_max_poses or 500
    path = messages.path_message(solution, stamp, 'map', poses)
    print('where the overhead goes (medians, measured in this process):')
    print(f'  build Float64MultiArray ({5 * (args.nodes + 1)} doubles)   '
          f'{median_ms(lambda: messages.trajectory_message(solution)):7.2f} ms')
    print(f'  build nav_msgs/Path ({len(path.poses)} poses)          '
          f"{median_ms(lambda: messages.path_message(solution, stamp, 'map', poses)):7.2f} ms")
    print(f'  serialise the trajectory (CDR)            '
          f'{median_ms(lambda: serialize_message(trajectory)):7.2f} ms')
    print(f'  serialise the path (CDR)                  '
          f'{median_ms(lambda: serialize_message(path)):7.2f} ms')
    print('  the rest: DDS (loopback) and the two executors')


if __name__ == '__main__':
    main()

"""Soak the node: plans, invalid requests and parameter calls for a while; watch its memory.

Starts ``climb_planner_node`` and drives it from one client, in rounds of one
plan (N = 500, a random target), eight invalid requests (a missing, misnamed
or out-of-range field), one ``get_parameters`` and one ``set_parameters``
(``path_max_poses``, a valid value), until ``--requests`` requests or
``--minutes`` minutes, whichever comes first. It samples the node's resident
memory (VmRSS) every ``--every`` requests and prints, after a warm-up of
``--warmup`` requests, the growth and the slope of a least-squares line
through the samples (MiB/hour of this load), and the growth per 30,000 requests.

Every answer is checked (plans converge, invalid requests are refused): a
wrong answer stops the soak with an error.

Run: python benchmarks/soak.py [--requests 30000] [--minutes 30] [--every 500]
"""

import argparse
import os
import random
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'test'))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 101)))

from climb_planner.malloc import keep_freed_memory  # noqa: E402

keep_freed_memory()     # the client's process too, before the imports below start threads

import numpy as np  # noqa: E402, I100 (after the malloc settings)
import rclpy  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosnode import PAPER, running_planner  # noqa: E402

#: Requests the node must refuse, one of each kind per round.
INVALID = [{'target_altitude': 35000.0, 'initial_speed': 960.0},
           {**PAPER, 'nodes': 1},
           {**PAPER, 'initial_speed': -1.0},
           {**PAPER, 'speed': 1.0},
           {**PAPER, 'scheme': 'rk99'},
           {**PAPER, 'accuracy': 2.0},
           {**PAPER, 'horizon': 0.0},
           {**PAPER, 'max_iterations': 0}]


def slope_per_hour(seconds, mib):
    """Return the least-squares slope of ``mib`` against ``seconds``, in MiB/hour."""
    if len(seconds) < 2:
        return float('nan')
    return float(np.polyfit(seconds, mib, 1)[0]) * 3600.0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--requests', type=int, default=30000)
    parser.add_argument('--minutes', type=float, default=30.0)
    parser.add_argument('--every', type=int, default=500, help='requests between samples')
    parser.add_argument('--warmup', type=int, default=2000, help='requests before the first '
                        'sample that counts')
    args = parser.parse_args()
    rng = random.Random(11)
    rclpy.init()
    try:
        with running_planner(raw=True, diagnostics=False) as (process, client):
            started = time.monotonic()
            deadline = started + 60.0 * args.minutes
            requests, samples = 0, []      # (seconds since start, requests, MiB)

            def answered(request):
                nonlocal requests
                requests += 1
                if requests % args.every == 0:
                    samples.append((time.monotonic() - started, requests,
                                    process.resident_mib()))
                return request

            print(f'node resident memory at start {process.resident_mib():.1f} MiB')
            while requests < args.requests and time.monotonic() < deadline:
                target = rng.uniform(5000.0, 35000.0)
                result = client.plan({**PAPER, 'target_altitude': target, 'nodes': 500})
                assert result.successful, result.reason
                answered(result)
                client.trajectories.clear()
                client.paths.clear()
                for request in INVALID:
                    result = client.plan(request)
                    assert not result.successful and 'invalid request' in result.reason, \
                        result.reason
                    answered(result)
                answered(client.get_parameter('nodes'))
                poses = rng.choice((200, 500))
                outcome = client.set_parameter(Parameter('path_max_poses', value=poses)
                                               .to_parameter_msg())
                assert outcome.successful, outcome.reason
                answered(outcome)
            elapsed = time.monotonic() - started
            counted = [s for s in samples if s[1] >= args.warmup]
            print(f'{requests} requests in {elapsed:.0f} s ({requests / elapsed:.0f}/s)')
            if len(counted) >= 2:
                growth = counted[-1][2] - counted[0][2]
                span = counted[-1][1] - counted[0][1]
                print(f'after {args.warmup} requests of warm-up: {counted[0][2]:.1f} -> '
                      f'{counted[-1][2]:.1f} MiB over {span} requests '
                      f'(growth {growth:+.2f} MiB, {growth * 30000 / span:+.2f} MiB per 30,000)')
                slope = slope_per_hour([s[0] for s in counted], [s[2] for s in counted])
                print(f'slope {slope:+.2f} MiB/hour at this load')
            else:
                print('too few samples after the warm-up for a slope')
    finally:
        rclpy.shutdown()


if __name__ == '__main__':
    main()

"""What the node's process holds after plans of every size: its resident memory, plan by plan.

Starts ``climb_planner_node`` and calls it ``--plans`` times back to back with
N drawn log-uniformly from 10^3 to 10^6 (a fixed seed: the same sizes in every
run), then 20 paper-case plans, and prints the node's VmRSS every 15 plans and
at the end. The node keeps the memory its plans free (``malloc.keep_freed_memory``):
this shows where that levels off, and that it does not keep growing.

Run: python benchmarks/bench_memory.py [--plans 180]
"""

import argparse
import os
import random
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'test'))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 101)))

from climb_planner.malloc import keep_freed_memory  # noqa: E402

keep_freed_memory()     # the client's process too, before the imports below start threads

from climb_planner.client import plan_request  # noqa: E402, I100 (after the malloc settings)
from climb_planner.numerics.inputs import DEFAULTS  # noqa: E402
import rclpy  # noqa: E402
from rosnode import PAPER, running_planner  # noqa: E402


def plan(client, nodes):
    """One plan on ``nodes`` steps; forget the messages it brought."""
    result = client.wait(client.call_async(plan_request({**PAPER, 'nodes': nodes})),
                         timeout=300).result
    assert result.successful, result.reason
    client.trajectories.clear()
    client.paths.clear()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--plans', type=int, default=180)
    args = parser.parse_args()
    sizes = random.Random(7)
    rclpy.init()
    try:
        with running_planner(raw=True, diagnostics=False) as (process, client):
            print('node resident memory [MiB], plans of N = 10^3 to 10^6 (seed 7):')
            print(f'  before the first plan {process.resident_mib():.0f}')
            for count in range(1, args.plans + 1):
                plan(client, int(10 ** sizes.uniform(3, 6)))
                if count % 15 == 0 or count == args.plans:
                    print(f'  after {count:4d} plans     {process.resident_mib():.0f}')
            for _ in range(20):
                plan(client, DEFAULTS['nodes'])
            print(f'  then 20 paper plans   {process.resident_mib():.0f}')
    finally:
        rclpy.shutdown()


if __name__ == '__main__':
    main()

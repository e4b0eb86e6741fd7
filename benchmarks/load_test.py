"""Load the node: K client processes x M calls at once, mixed valid and invalid requests.

Starts ``climb_planner_node``, then K client processes that each make M ~/plan
calls back to back (valid requests with random targets and N = 2000, and every
fifth call an invalid one), and prints: calls answered, answered correctly
(valid -> a converged plan with the requested N, invalid -> refused naming the
field), lost (no answer within the timeout: must be 0), p50/p99 latency,
throughput, and the node's resident memory before and after.

Run: python benchmarks/load_test.py [--clients 8] [--calls 100]
"""

import argparse
import json
import os
import random
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'test'))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 101)))

CLIENT = r"""
import json, random, sys, time
sys.path.insert(0, {test!r})
import rclpy
from climb_planner.client import plan_request
from climb_planner.ros import messages
from rosnode import RecordingClient
seed, calls, timeout = {seed}, {calls}, {timeout}
rng = random.Random(seed)
rclpy.init()
client = RecordingClient(raw=True, diagnostics=False)   # topics as bytes: the node is measured
client.wait_for_planner()
print('ready', flush=True)
sys.stdin.readline()                                                    # start together
records = []
for i in range(calls):
    invalid = i % 5 == 4
    inputs = {{'target_altitude': rng.uniform(5000.0, 36000.0), 'initial_speed': 960.0,
              'horizon': 40.0, 'nodes': 2000}}
    if invalid:
        inputs['initial_speed'] = -rng.uniform(1.0, 100.0)
    started = time.perf_counter()
    future = client.call_async(plan_request(inputs))
    answered = client.spin_until(future.done, timeout=timeout)
    latency = time.perf_counter() - started
    if not answered:
        records.append({{'invalid': invalid, 'answered': False}})
        continue
    result = future.result().result
    if invalid:
        correct = not result.successful and 'initial_speed must be > 0' in result.reason
    else:
        correct = result.successful and messages.parse_reason(result.reason)['nodes'] == '2000'
    records.append({{'invalid': invalid, 'answered': True, 'correct': correct,
                     'latency': latency}})
print(json.dumps(records), flush=True)
"""


def percentile(values, q):
    """Return the nearest-rank q-th percentile of values."""
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(q / 100 * len(ordered)) - 1))]


def run_load(clients, calls, timeout):
    """Run the load; return a dict of the figures ``main`` prints."""
    from rosnode import PlannerProcess
    node = PlannerProcess()
    try:
        time.sleep(1.0)
        processes = [subprocess.Popen(
            [sys.executable, '-c', CLIENT.format(test=os.path.join(HERE, '..', 'test'), seed=k,
                                                 calls=calls, timeout=timeout)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
            for k in range(clients)]
        for client in processes:
            assert client.stdout.readline().strip() == 'ready'
        time.sleep(0.5)
        before = node.resident_mib()
        started = time.perf_counter()
        for client in processes:
            client.stdin.write('go\n')
            client.stdin.flush()
        records = [record for client in processes
                   for record in json.loads(client.stdout.readline())]
        elapsed = time.perf_counter() - started
        for client in processes:
            client.wait()
        after = node.resident_mib()
        alive = node.process.poll() is None
    finally:
        node.stop()

    answered = [r for r in records if r['answered']]
    latencies = [r['latency'] for r in answered]
    return {'calls': len(records), 'invalid': sum(r['invalid'] for r in records),
            'answered': len(answered), 'correct': sum(r['correct'] for r in answered),
            'lost': len(records) - len(answered), 'p50': percentile(latencies, 50),
            'p99': percentile(latencies, 99), 'throughput': len(answered) / elapsed,
            'elapsed': elapsed, 'rss_before': before, 'rss_after': after, 'alive': alive}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--clients', type=int, default=8)
    parser.add_argument('--calls', type=int, default=100)
    parser.add_argument('--timeout', type=float, default=60.0)
    args = parser.parse_args()
    r = run_load(args.clients, args.calls, args.timeout)
    print(f'{args.clients} clients x {args.calls} calls = {r["calls"]} calls '
          f'({r["invalid"]} invalid), N = 2000, paper aircraft')
    print(f'  answered {r["answered"]}, correct {r["correct"]}, lost {r["lost"]}')
    print(f'  latency p50 {r["p50"] * 1e3:.1f} ms, p99 {r["p99"] * 1e3:.1f} ms; '
          f'throughput {r["throughput"]:.0f} answers/s over {r["elapsed"]:.1f} s')
    print(f'  node RSS {r["rss_before"]:.1f} MiB before, {r["rss_after"]:.1f} MiB after '
          f'(growth {r["rss_after"] - r["rss_before"]:+.1f} MiB); node alive: {r["alive"]}')


if __name__ == '__main__':
    main()

"""Plan cost of this checkout against others, case by case, in alternated fresh processes.

    python benchmarks/bench_plans.py [--rounds 6] [--batch 20] [CHECKOUT ...]

Each round runs, for this checkout and each CHECKOUT given (another revision's
tree, e.g. from ``git worktree add ../base <revision>``), one fresh process
that imports that tree's ``solve_climb``, warms it up (its kernel cache is the
tree's own), then times every case of CASES as the best of five batches of
``--batch`` plans [us a plan]. The order of the checkouts alternates from round
to round; the figures are the medians over rounds of each checkout's time and
of the paired ratio (this checkout / the other, within a round), since a
machine's speed drifts within minutes.
"""

import argparse
import json
from pathlib import Path
import statistics
import subprocess
import sys

HERE = Path(__file__).resolve().parent.parent

#: (name, solve_climb's arguments): the paper plan, the accuracy modes, a coarser grid
#: and a negative answer.
CASES = [
    ('paper, Euler N = 10^4', {}),
    ('rk8, accuracy 1e-9', {'scheme': 'rk8', 'accuracy': 1e-9}),
    ('RK4, accuracy 1e-9', {'scheme': 'rk4', 'accuracy': 1e-9}),
    ('Euler N = 1000', {'nodes': 1000}),
    ('unreachable 60000 ft, rk8 1e-9', {'target_altitude': 60000.0, 'scheme': 'rk8',
                                        'accuracy': 1e-9}),
]

#: Run in each fresh process: {case: us a plan} as JSON.
CODE = """
import json, sys, time
sys.path.insert(0, {tree!r})
from climb_planner import solve_climb
cases = {cases!r}
out = {{}}
for name, extra in cases:
    arguments = {{'target_altitude': 35000.0, 'initial_speed': 960.0, 'horizon': 40.0, **extra}}
    for _ in range(3):
        solve_climb(**arguments)
    best = float('inf')
    for _ in range(5):
        start = time.perf_counter()
        for _ in range({batch}):
            solve_climb(**arguments)
        best = min(best, (time.perf_counter() - start) / {batch})
    out[name] = best * 1e6
print(json.dumps(out))
"""


def measure(tree, batch):
    """Return {case: us a plan} measured in a fresh process on ``tree``."""
    code = CODE.format(tree=str(tree), cases=CASES, batch=batch)
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main():
    """Run the rounds and print the medians and the paired ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('checkouts', nargs='*', type=Path)
    parser.add_argument('--rounds', type=int, default=6)
    parser.add_argument('--batch', type=int, default=20)
    options = parser.parse_args()
    trees = [HERE, *options.checkouts]
    for tree in trees:                  # fill each tree's kernel cache before timing
        measure(tree, 1)
    times = {tree: [] for tree in trees}
    for round_ in range(options.rounds):
        for tree in (trees if round_ % 2 == 0 else trees[::-1]):
            times[tree].append(measure(tree, options.batch))
    print(f'{options.rounds} rounds, best of 5 batches of {options.batch} plans each')
    for name, _ in CASES:
        line = [f'{name:32s}']
        for tree in trees:
            line.append(f'{statistics.median(r[name] for r in times[tree]):9.1f} us')
        for tree in trees[1:]:
            ratios = [ours[name] / theirs[name] for ours, theirs in zip(times[HERE], times[tree])]
            line.append(f'ratio {statistics.median(ratios):.3f} ({min(ratios):.3f}-'
                        f'{max(ratios):.3f})')
        print('  '.join(line))
    print('checkouts: ' + ', '.join(['this', *map(str, options.checkouts)]))


if __name__ == '__main__':
    main()

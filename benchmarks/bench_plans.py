"""Plan cost of this checkout against others, case by case, batches interleaved.

    python benchmarks/bench_plans.py [--rounds 30] [--batch 10] CHECKOUT [CHECKOUT ...]

One process per checkout (this one and each CHECKOUT given: another revision's
tree, e.g. from ``git worktree add ../base <revision>``) imports that tree's
``solve_climb`` and warms it up (its kernel cache is the tree's own). Then,
round after round and case after case, each process in turn (the order
alternating) times one batch of ``--batch`` plans of the case [us a plan]. A
shared machine's speed swings by 1.5x within seconds; batches a few
milliseconds apart see the same speed, so each round's ratio (this checkout /
the other) is paired. The figures are the medians over rounds of each
checkout's time and of the paired ratios, with the middle half of the ratios.

For the certified plans (FLOOR_CASES) a further row times, in this checkout's
process, only the kernels such a plan cannot do without, run back to back
(``certified_floor.py``), against the other checkouts' whole plans: what no
orchestration that runs those kernels one after another can undercut.
"""

import argparse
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
#: The cases whose floor (``certified_floor.kernels_alone``) this checkout also times.
FLOOR_CASES = (1, 2)

#: Run in each process: read a case's index per line ('f' before it: the case's floor in
#: this checkout, its plan in the others), answer us a plan of one batch.
CODE = """
import sys, time
sys.path.insert(0, {tree!r})
from climb_planner import solve_climb
cases = [{{'target_altitude': 35000.0, 'initial_speed': 960.0, 'horizon': 40.0, **extra}}
         for _, extra in {cases!r}]
plans = [lambda arguments=arguments: solve_climb(**arguments) for arguments in cases]
floors = dict(enumerate(plans))
if {floor!r}:
    sys.path.insert(0, {benchmarks!r})
    from certified_floor import kernels_alone
    floors.update((case, kernels_alone(cases[case])[0]) for case in {floor_cases!r})
for plan in [*plans, *floors.values()]:
    for _ in range(3):
        plan()
print('ready', flush=True)
for line in sys.stdin:
    line = line.strip()
    plan = floors[int(line[1:])] if line.startswith('f') else plans[int(line)]
    start = time.perf_counter()
    for _ in range({batch}):
        plan()
    print((time.perf_counter() - start) / {batch} * 1e6, flush=True)
"""


class Checkout:
    """A warmed-up process of one tree that times batches on request."""

    def __init__(self, tree, batch, floor=False):
        code = CODE.format(tree=str(tree), cases=CASES, batch=batch, floor=floor,
                           benchmarks=str(HERE / 'benchmarks'), floor_cases=FLOOR_CASES)
        self.process = subprocess.Popen(
            [sys.executable, '-c', code],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        if self.process.stdout.readline().strip() != 'ready':
            raise SystemExit(f'{tree}: the measuring process did not start')

    def time(self, case):
        """Return us a plan of one batch of CASES[case] (a str 'f<k>': case k's floor)."""
        self.process.stdin.write(f'{case}\n')
        self.process.stdin.flush()
        return float(self.process.stdout.readline())

    def close(self):
        self.process.stdin.close()
        self.process.wait()


def quartiles(values):
    """Return the lower and upper quartiles of ``values``."""
    q = statistics.quantiles(values, n=4)
    return q[0], q[2]


def main():
    """Run the rounds and print the medians and the paired ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('checkouts', nargs='+', type=Path)
    parser.add_argument('--rounds', type=int, default=30)
    parser.add_argument('--batch', type=int, default=10)
    options = parser.parse_args()
    trees = [HERE, *options.checkouts]
    checkouts = [Checkout(tree, options.batch, floor=k == 0) for k, tree in enumerate(trees)]
    rows = [*range(len(CASES)), *(f'f{case}' for case in FLOOR_CASES)]
    names = [name for name, _ in CASES] + [f'  kernels alone: {CASES[case][0]}'
                                           for case in FLOOR_CASES]
    times = [[[] for _ in rows] for _ in trees]
    for round_ in range(options.rounds):
        for case, request in enumerate(rows):
            order = range(len(trees)) if round_ % 2 == 0 else reversed(range(len(trees)))
            for k in order:
                times[k][case].append(checkouts[k].time(request))
    for checkout in checkouts:
        checkout.close()
    print(f'{options.rounds} rounds of one batch of {options.batch} plans per checkout and '
          'case, interleaved')
    for case, name in enumerate(names):
        line = [f'{name:32s}']
        for k in range(len(trees)):
            line.append(f'{statistics.median(times[k][case]):9.1f} us')
        for k in range(1, len(trees)):
            ratios = [ours / theirs for ours, theirs in zip(times[0][case], times[k][case])]
            low, high = quartiles(ratios)
            line.append(f'ratio {statistics.median(ratios):.3f} ({low:.3f}-{high:.3f})')
        print('  '.join(line))
    print('checkouts: ' + ', '.join(['this', *map(str, options.checkouts)]))


if __name__ == '__main__':
    main()

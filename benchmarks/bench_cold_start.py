"""Cold start of this checkout against others: import and every kernel ready, empty caches.

    python benchmarks/bench_cold_start.py [--rounds 10] [CHECKOUT ...]

Each round runs, for this checkout and each CHECKOUT given (another revision's
tree, e.g. from ``git worktree add /tmp/base <revision>``), a fresh process with
an empty ``NUMBA_CACHE_DIR`` that imports ``climb_planner.precompile`` and runs
``precompile()``, and reports the seconds that took inside it (what a node adds
to its start on a fresh machine) and the process's CPU seconds (both of its
processes). The order alternates from round to round. A machine's speed drifts
by up to 1.5x within minutes, so the medians of the differences within a round
(paired) are the figures to compare; the rounds' own spread is printed with them.
"""

import argparse
import os
from pathlib import Path
import resource
import statistics
import subprocess
import sys
import tempfile

HERE = Path(__file__).resolve().parent.parent

#: Run in each fresh process: the seconds from the import to every kernel ready.
CODE = ('import sys, time; sys.path.insert(0, {tree!r}); start = time.perf_counter(); '
        'from climb_planner.precompile import precompile; precompile(); '
        'print(time.perf_counter() - start)')


def cold_start(tree):
    """Return (seconds to every kernel ready, CPU seconds) of a fresh process on ``tree``."""
    with tempfile.TemporaryDirectory() as cache:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        done = subprocess.run([sys.executable, '-c', CODE.format(tree=str(tree))],
                              capture_output=True, text=True, cwd=cache, check=True,
                              env={**os.environ, 'NUMBA_CACHE_DIR': cache})
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    return float(done.stdout.split()[-1]), cpu


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('checkouts', nargs='*', type=Path,
                        help='other trees to compare with this one')
    parser.add_argument('--rounds', type=int, default=10)
    args = parser.parse_args()
    trees = [HERE] + [tree.resolve() for tree in args.checkouts]
    figures = {tree: [] for tree in trees}
    for round_ in range(args.rounds):
        for tree in (trees if round_ % 2 == 0 else trees[::-1]):
            figures[tree].append(cold_start(tree))
            ready, cpu = figures[tree][-1]
            print(f'round {round_ + 1:2d}  {str(tree):40s}  ready {ready:6.2f} s  '
                  f'CPU {cpu:6.2f} s', flush=True)
    print(f'cold start over {args.rounds} rounds (median; CPU: both processes)')
    for tree in trees:
        ready = [r for r, _ in figures[tree]]
        cpu = [c for _, c in figures[tree]]
        print(f'  {str(tree):40s}  ready {statistics.median(ready):6.2f} s '
              f'({min(ready):.2f}-{max(ready):.2f})  CPU {statistics.median(cpu):6.2f} s')
    for tree in trees[1:]:
        differences = [ours[0] - theirs[0] for ours, theirs in zip(figures[HERE], figures[tree])]
        cpu = [ours[1] - theirs[1] for ours, theirs in zip(figures[HERE], figures[tree])]
        print(f'  this checkout - {tree}: ready {statistics.median(differences):+.2f} s '
              f'({min(differences):+.2f} to {max(differences):+.2f}), '
              f'CPU {statistics.median(cpu):+.2f} s (paired medians)')


if __name__ == '__main__':
    main()

"""Install and first start of this checkout against others, as a newcomer gets them.

    python benchmarks/bench_cold_start.py [--rounds 5] [CHECKOUT ...]

Each round, for this checkout and each CHECKOUT given (another revision's tree,
e.g. from ``git worktree add /tmp/base <revision>``), in alternating order:

- a fresh venv whose dependencies are this environment's (a ``.pth`` file), so
  that only the package itself is installed;
- ``pip install --no-deps <tree>``, timed: the README's install of the package
  (with its kernels compiled, where the tree's ``setup.py`` does that);
- ``climb_planner_node`` started from that venv with an empty user cache
  (``XDG_CACHE_HOME``; ``NUMBA_CACHE_DIR`` unset), timed from exec to the
  node's ``ready`` line: the first start; then the same again: a warm start.

A machine's speed drifts by up to 1.5x within minutes, so the medians of the
differences within a round (paired) are the figures to compare.
"""

import argparse
import os
from pathlib import Path
import signal
import statistics
import subprocess
import sys
import tempfile
import time

HERE = Path(__file__).resolve().parent.parent


def _environment(cache):
    env = {**os.environ, 'XDG_CACHE_HOME': cache, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
           'ROS_DOMAIN_ID': str(os.getpid() % 100 + 1)}
    for name in ('NUMBA_CACHE_DIR', 'PYTHONPATH'):
        env.pop(name, None)
    return env


def start(venv, env):
    """Return the seconds from exec of the venv's ``climb_planner_node`` to its ``ready`` line."""
    started = time.perf_counter()
    process = subprocess.Popen([str(venv / 'bin' / 'climb_planner_node')], env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        for line in process.stderr:
            if 'ready:' in line:
                return time.perf_counter() - started
        raise RuntimeError(f'the node ended before ready (exit {process.wait()})')
    finally:
        process.send_signal(signal.SIGINT)
        process.wait()


def round_of(tree):
    """Return (install seconds, first start, warm start) of ``tree`` in a fresh venv."""
    with tempfile.TemporaryDirectory() as scratch:
        venv, cache = Path(scratch) / 'venv', os.path.join(scratch, 'cache')
        subprocess.run([sys.executable, '-m', 'venv', str(venv)], check=True)
        python = str(venv / 'bin' / 'python')
        site = subprocess.run([python, '-c', 'import sysconfig; print(sysconfig.get_path('
                               '"purelib"))'], capture_output=True, text=True,
                              check=True).stdout.strip()
        ours = os.path.dirname(os.path.dirname(__import__('numpy').__file__))
        Path(site, 'dependencies.pth').write_text(ours + '\n')
        env = _environment(cache)
        started = time.perf_counter()
        subprocess.run([python, '-m', 'pip', 'install', '-q', '--no-deps', str(tree)], env=env,
                       cwd=scratch, check=True, stdout=subprocess.DEVNULL)
        installed = time.perf_counter() - started
        return installed, start(venv, env), start(venv, env)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('checkouts', nargs='*', type=Path,
                        help='other trees to compare with this one')
    parser.add_argument('--rounds', type=int, default=5)
    args = parser.parse_args()
    trees = [HERE] + [tree.resolve() for tree in args.checkouts]
    figures = {tree: [] for tree in trees}
    for round_ in range(args.rounds):
        for tree in (trees if round_ % 2 == 0 else trees[::-1]):
            figures[tree].append(round_of(tree))
            install, first, warm = figures[tree][-1]
            print(f'round {round_ + 1:2d}  {str(tree):30s}  install {install:6.2f} s  '
                  f'first start {first:6.2f} s  warm start {warm:5.2f} s', flush=True)
    names = ('install', 'first start', 'warm start')
    print(f'over {args.rounds} rounds (median, min-max)')
    for tree in trees:
        columns = list(zip(*figures[tree]))
        print(f'  {str(tree):30s}  ' + '  '.join(
            f'{name} {statistics.median(values):6.2f} s ({min(values):.2f}-{max(values):.2f})'
            for name, values in zip(names, columns)))
    for tree in trees[1:]:
        pairs = list(zip(figures[HERE], figures[tree]))
        print(f'  this checkout - {tree} (paired medians): ' + ', '.join(
            f'{name} {statistics.median(ours[k] - theirs[k] for ours, theirs in pairs):+.2f} s'
            for k, name in enumerate(names)))


if __name__ == '__main__':
    main()

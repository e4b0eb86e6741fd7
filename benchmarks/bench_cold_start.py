"""Install and first start of this checkout against others, as a newcomer gets them.

    python benchmarks/bench_cold_start.py [--rounds 5] [CHECKOUT ...]

Each round, for this checkout and each CHECKOUT given (another revision's tree,
e.g. from ``git worktree add ../base <revision>``), in alternating order:

- a copy of the tree as a fresh clone has it (no build folders, no caches), and
  a fresh venv whose dependencies are those of ``requirements.txt``, installed
  once per run in a venv of their own (a ``.pth`` file points there), so that
  only the package itself is installed;
- ``pip install --no-deps <copy>``, timed: the README's install of the package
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
import shutil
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


def start(executable, env):
    """Return the seconds from exec of the venv's ``climb_planner_node`` to its ``ready`` line."""
    started = time.perf_counter()
    process = subprocess.Popen([str(executable)], env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        for line in process.stderr:
            if 'ready:' in line:
                return time.perf_counter() - started
        raise RuntimeError(f'the node ended before ready (exit {process.wait()})')
    finally:
        process.send_signal(signal.SIGINT)
        process.wait()


def venv(path):
    """Create a venv at ``path``; return its python and its site-packages folder."""
    subprocess.run([sys.executable, '-m', 'venv', str(path)], check=True)
    python = str(path / 'bin' / 'python')
    site = subprocess.run([python, '-c', 'import sysconfig; print(sysconfig.get_path("purelib"))'],
                          capture_output=True, text=True, check=True).stdout.strip()
    return python, site


def round_of(tree, dependencies):
    """Return (install seconds, first start, warm start) of ``tree`` in a fresh venv."""
    with tempfile.TemporaryDirectory() as scratch:
        clone = Path(scratch) / 'clone'
        shutil.copytree(tree, clone, ignore=shutil.ignore_patterns(
            '.git', '.venv', 'build', 'install', 'log', '__pycache__', '*.egg-info', '_kernels'))
        python, site = venv(Path(scratch) / 'venv')
        Path(site, 'dependencies.pth').write_text(dependencies + '\n')
        env = _environment(os.path.join(scratch, 'cache'))
        started = time.perf_counter()
        subprocess.run([python, '-m', 'pip', 'install', '-q', '--no-deps', str(clone)], env=env,
                       cwd=scratch, check=True, stdout=subprocess.DEVNULL)
        installed = time.perf_counter() - started
        executable = Path(python).parent / 'climb_planner_node'
        return installed, start(executable, env), start(executable, env)


def main():
    """Run the rounds and print each, then the medians and the paired differences."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('checkouts', nargs='*', type=Path,
                        help='other trees to compare with this one')
    parser.add_argument('--rounds', type=int, default=5)
    args = parser.parse_args()
    trees = [HERE] + [tree.resolve() for tree in args.checkouts]
    figures = {tree: [] for tree in trees}
    with tempfile.TemporaryDirectory() as scratch:
        python, dependencies = venv(Path(scratch) / 'dependencies')
        subprocess.run([python, '-m', 'pip', 'install', '-q', '-r',
                        str(HERE / 'requirements.txt')], check=True)
        for round_ in range(args.rounds):
            for tree in (trees if round_ % 2 == 0 else trees[::-1]):
                figures[tree].append(round_of(tree, dependencies))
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

"""Stress the stop at a random moment of a cold start: many more stops than the suite's.

    python benchmarks/stress_stops.py [--stops 300]

Runs ``test_a_stop_at_any_moment_of_a_cold_start`` (test/test_lifecycle.py) with
``--stops`` cold starts, each stopped at a random moment by SIGINT or SIGTERM,
to the node or to its whole process group, half of them on one shared cache;
the suite runs 8 per run, with a new seed each time. Prints the test's summary
line (the cold start's length, the seed, how soon the node exited after the
signal) and pytest's outcome; the exit status is pytest's. About 10 s per stop
on two cores.
"""

import argparse
import os
from pathlib import Path
import subprocess
import sys

HERE = Path(__file__).resolve().parent.parent


def main():
    """Run the test with the number of stops asked for; return pytest's exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--stops', type=int, default=300)
    args = parser.parse_args()
    return subprocess.run(
        [sys.executable, '-m', 'pytest', '-q', '-s', '-n', '0', '-p', 'no:cacheprovider',
         'test/test_lifecycle.py::test_a_stop_at_any_moment_of_a_cold_start'], cwd=HERE,
        env={**os.environ, 'CLIMB_PLANNER_RANDOM_STOPS': str(args.stops)}).returncode


if __name__ == '__main__':
    sys.exit(main())

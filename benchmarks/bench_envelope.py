"""Benchmark the feasibility answers: an envelope map, the shortest horizon, the band.

Prints, after warm-up, in one run:

- the 50 x 50 map of the highest reachable altitude (V0 400-1300 ft/s, t_f 10-120 s,
  accuracy 1e-6): ``climb_planner.envelope``'s median wall time, and scipy doing the same
  point by point (``scipy_highest``: solve_ivp DOP853 on samples of gamma(0), bounded
  maximisation around every sampled peak) on SCIPY_POINTS random points of the map,
  scaled to the map's 2500; their ratio, and how far the two maps' values are apart;
- ``shortest_horizon`` for targets 5000-60000 ft from 960 ft/s: median and worst time;
- ``reachable_band`` of the paper's case: median time.

Run: python benchmarks/bench_envelope.py [--repeat 5]
"""

import argparse
import math
import os
import statistics
import sys
import time

import numpy as np
from scipy import integrate, optimize

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'test'))

import references  # noqa: E402, I100  (the test suite's independent references)

SPEEDS = np.linspace(400.0, 1300.0, 50)
HORIZONS = np.linspace(10.0, 120.0, 50)
SCIPY_POINTS = 25


def scipy_highest(v0, horizon):
    """Return the highest h(t_f) over gamma(0) by scipy alone, as the planner searches.

    solve_ivp DOP853 (rtol 1e-10) on 33 samples of gamma(0) in [-pi/2, pi/2], then
    minimize_scalar's bounded search between the neighbours of every local maximum.
    """
    def final_altitude(g0):
        solution = integrate.solve_ivp(lambda t, u: references.paper_rhs(*u[:3]),
                                       (0.0, horizon), [0.0, g0, v0, 0.0], method='DOP853',
                                       rtol=1e-10, atol=1e-8)
        return solution.y[0, -1] if solution.success else -math.inf
    grid = np.linspace(-0.5 * math.pi, 0.5 * math.pi, 33)
    values = [final_altitude(g0) for g0 in grid]
    best = max(values)
    for j in range(len(grid)):
        if values[j] >= values[max(j - 1, 0)] and values[j] >= values[min(j + 1, 32)]:
            peak = optimize.minimize_scalar(
                lambda g0: -final_altitude(g0), bounds=(grid[max(j - 1, 0)], grid[min(j + 1, 32)]),
                method='bounded', options={'xatol': 1e-8})
            best = max(best, -peak.fun)
    return best


def timed(function, repeat):
    """Return (median, max) wall time [s] of ``function()`` over ``repeat`` calls."""
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        function()
        times.append(time.perf_counter() - started)
    return statistics.median(times), max(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=5)
    args = parser.parse_args()
    from climb_planner import envelope, reachable_band, shortest_horizon
    from climb_planner.precompile import precompile

    print(f'kernels ready in {precompile():.2f} s; {os.cpu_count()} cores')
    envelope(SPEEDS[:3], HORIZONS[:3])                   # warm-up: the thread pool
    ours, worst = timed(lambda: envelope(SPEEDS, HORIZONS), args.repeat)
    result = envelope(SPEEDS, HORIZONS)
    rng = np.random.default_rng(3)
    points = list(zip(rng.integers(0, 50, SCIPY_POINTS), rng.integers(0, 50, SCIPY_POINTS)))
    started = time.perf_counter()
    theirs = [scipy_highest(SPEEDS[i], HORIZONS[j]) for i, j in points]
    scipy_map = (time.perf_counter() - started) / SCIPY_POINTS * SPEEDS.size * HORIZONS.size
    apart = max(abs(result.highest[i, j] - value) / (1.0 + abs(value))
                for (i, j), value in zip(points, theirs))
    print(f'envelope 50 x 50, accuracy 1e-6: {ours:.3f} s median, {worst:.3f} s worst of '
          f'{args.repeat}; error bound <= {result.error.max():.2g} ft')
    print(f'scipy point by point (DOP853, samples + bounded maximisation), scaled from '
          f'{SCIPY_POINTS} '
          f'points: {scipy_map:.1f} s; ratio {scipy_map / ours:.0f}x; largest relative '
          f'difference {apart:.2g}')
    targets = np.linspace(5000.0, 60000.0, 12)
    times = []
    for target in targets:
        shortest_horizon(target, 960.0)
        times.append(timed(lambda: shortest_horizon(target, 960.0), args.repeat)[0])
    print(f'shortest_horizon, 12 targets 5000-60000 ft from 960 ft/s: median '
          f'{statistics.median(times) * 1e3:.2f} ms, worst {max(times) * 1e3:.2f} ms')
    band, _ = timed(lambda: reachable_band(960.0, 40.0), 20)
    print(f'reachable_band(960 ft/s, 40 s): {band * 1e3:.2f} ms')


if __name__ == '__main__':
    main()

"""Benchmark the sweep-based Newton solver against generic baselines, in one process.

Prints, for the paper case (h_f = 35000 ft, V0 = 960 ft/s, t_f = 40 s, N = 10000):
the median wall time of ``solve_climb`` after warm-up; the same Newton with
``scipy.linalg.solve_banded`` linear steps (same discretisation, guess and
stopping rule); ``scipy.integrate.solve_bvp`` on the continuous problem
(tol 1e-8, for context); then N = 10^3 .. 10^6 with peak extra memory. Then RK4
on 200 nodes against solve_bvp, its error (against shooting with solve_ivp, rtol
1e-12) and observed order, hard and unreachable targets, and the cold start
(import + ``precompile()``, every kernel ready) of a fresh process with an empty
kernel cache (compiles) and of a second one (loads the cache).

Run: python benchmarks/bench_solver.py [--repeat 30]
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc

import numpy as np
from scipy.integrate import solve_bvp

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'test'))

import references  # noqa: E402, I100  (the test suite's independent references)

PAPER = {'target_altitude': 35000.0, 'initial_speed': 960.0, 'horizon': 40.0}
HARD = [(37630.0, 960.0, 40.0, 0.0), (10000.0, 500.0, 120.0, 0.0), (0.0, 900.0, 60.0, 30000.0),
        (40000.0, 960.0, 40.0, 0.0), (35000.0, 500.0, 40.0, 0.0)]
COLD_START = ('import time; t = time.perf_counter(); from climb_planner import precompile; '
              'precompile.precompile(); print(time.perf_counter() - t)')


def median_time(function, repeat, warmup=2):
    """Median wall time [s] of ``function()`` over ``repeat`` calls after warm-up."""
    for _ in range(warmup):
        function()
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        function()
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def bvp_paper_case():
    """Solve the continuous paper case with scipy's solve_bvp (tol 1e-8)."""
    t = np.linspace(0.0, 40.0, 50)
    guess = np.array([35000.0 * t / 40.0, np.full_like(t, 1.15), np.full_like(t, 960.0),
                      400.0 * t])

    def rhs(_, u):
        return np.array(references.paper_rhs(u[0], u[1], u[2]))

    def bc(ua, ub):
        return np.array([ua[0], ua[2] - 960.0, ua[3], ub[0] - 35000.0])

    result = solve_bvp(rhs, bc, t, guess, tol=1e-8, max_nodes=100000)
    assert result.success, result.message
    return result


def cold_start_seconds():
    """Import + every kernel ready, in two fresh processes sharing a new, empty kernel cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, PYTHONPATH=os.path.join(HERE, '..'), NUMBA_CACHE_DIR=cache)
        runs = []
        for _ in range(2):
            out = subprocess.run([sys.executable, '-c', COLD_START], env=env, check=True,
                                 capture_output=True, text=True).stdout.split()
            runs.append(float(out[0]))
    return runs


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=30)
    args = parser.parse_args()

    from climb_planner import solve_climb
    from climb_planner.model import PAPER_AIRCRAFT
    from climb_planner.solver import _Problem, _starting_iterate, straight_line_guess
    first = solve_climb(**PAPER)
    assert first.converged, first.message

    ours = median_time(lambda: solve_climb(**PAPER), args.repeat)
    guess = straight_line_guess(35000.0, 960.0, 40.0, 0.0, 0.0, 10000)
    banded_u, banded_iterations = references.banded_newton(35000.0, 960.0, 40.0, 10000, guess)
    banded = median_time(lambda: references.banded_newton(35000.0, 960.0, 40.0, 10000, guess),
                         max(5, args.repeat // 5))
    problem = _Problem(35000.0, 960.0, 40.0, 0.0, 0.0, 0, PAPER_AIRCRAFT.kernel_constants(),
                       1e-10, 1e-10, 50)
    nested, _, _ = _starting_iterate(problem, 10000)
    _, nested_iterations = references.banded_newton(35000.0, 960.0, 40.0, 10000, nested)
    banded_nested = median_time(
        lambda: references.banded_newton(35000.0, 960.0, 40.0, 10000, nested),
        max(5, args.repeat // 5))
    bvp = median_time(bvp_paper_case, args.repeat)
    print('paper case (N = 10000), median of repeated solves after warm-up')
    print(f'  climb_planner sweep + Newton      {ours * 1e3:8.2f} ms  '
          f'({first.iterations} Newton steps after a nested guess)')
    print(f'  Newton + scipy solve_banded       {banded * 1e3:8.2f} ms  '
          f'({banded_iterations} Newton steps from the straight line)  '
          f'ratio {banded / ours:6.1f}x')
    print(f'  the same, from our nested guess     {banded_nested * 1e3:8.2f} ms  '
          f'({nested_iterations} Newton steps; guess not timed)  '
          f'ratio {banded_nested / ours:6.1f}x')
    print(f'  scipy solve_bvp (continuous, 1e-8){bvp * 1e3:8.2f} ms  ratio {bvp / ours:6.1f}x')
    print(f'  gamma(0): sweep {first.gamma[0]:.12f}, banded {banded_u[1, 0]:.12f}, '
          f'solve_bvp {bvp_paper_case().sol(0.0)[1]:.12f} rad')

    print('scaling (median; peak = traced numpy/Python allocations during one solve)')
    for nodes in (1000, 10000, 100000, 1000000):
        seconds = median_time(lambda: solve_climb(**PAPER, nodes=nodes),
                              max(3, int(args.repeat / (nodes / 1000) ** 0.5)), warmup=1)
        tracemalloc.start()
        solve_climb(**PAPER, nodes=nodes)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        print(f'  N = {nodes:8d}  {seconds * 1e3:9.2f} ms  {seconds / nodes * 1e9:6.1f} ns/node'
              f'  peak {peak / 2 ** 20:7.1f} MiB')

    gamma_true, _ = references.continuous_shooting(35000.0, 960.0, 40.0)
    rk4 = median_time(lambda: solve_climb(**PAPER, nodes=200, scheme='rk4'), args.repeat)
    print('RK4 through the same sweep (paper case)')
    print(f'  nodes = 200: {rk4 * 1e3:.2f} ms, solve_bvp / this = {bvp / rk4:.1f}x')
    errors = []
    for nodes in (25, 50, 100, 200):
        error = abs(solve_climb(**PAPER, nodes=nodes, scheme='rk4').gamma[0] - gamma_true)
        order = f'  observed order {np.log2(errors[-1] / error):.2f}' if errors else ''
        errors.append(error)
        print(f'  nodes = {nodes:4d}: |gamma(0) - gamma(0) of the ODE| = {error:.2e} rad{order}')
    print('hard and unreachable targets (median, default guess)')
    for target, speed, horizon, altitude in HARD:
        solution = solve_climb(target, speed, horizon, initial_altitude=altitude)
        seconds = median_time(lambda: solve_climb(target, speed, horizon,
                                                  initial_altitude=altitude), 5, warmup=1)
        print(f'  h_f = {target:7.0f} ft, V0 = {speed:4.0f} ft/s, t_f = {horizon:3.0f} s, '
              f'h0 = {altitude:5.0f} ft: {solution.status.value:11s} {seconds * 1e3:7.2f} ms  '
              f'{solution.message}')

    compile_run, cached_run = cold_start_seconds()
    print(f'cold start, import + every kernel ready (precompile): {compile_run:.2f} s with an '
          f'empty kernel cache (compiles), {cached_run:.2f} s in the next process (loads it)')


if __name__ == '__main__':
    main()

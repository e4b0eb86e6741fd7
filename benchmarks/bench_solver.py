"""Benchmark the sweep-based Newton solver against generic baselines, in one process.

Prints, for the paper case (h_f = 35000 ft, V0 = 960 ft/s, t_f = 40 s, N = 10000): the
median wall time of ``solve_climb`` after warm-up and the kernel floor (the passes the
fine grid cannot avoid: one linearising pass, one back-substitution, one residual-only
pass); the same Newton with ``scipy.linalg.solve_banded`` linear steps from the straight
line (the two timed interleaved, ten of ours to one of it) and
from our guess; ``scipy.integrate.solve_bvp`` on the continuous problem (tol 1e-8, for
context); then N = 10^3 .. 10^6 with peak extra memory. Then ``accuracy=1e-9`` (RK4 and
rk8) against solve_bvp and against CasADi's fastest way to |gamma(0)
error| <= 1e-9 (Legendre collocation, degree 4 on 2 intervals, its Newton rootfinder; timed
interleaved with ours; ``pip install -r
benchmarks/requirements.txt``), with the true errors (shooting with DOP853, rtol 1e-13),
and against the kernels alone each certified plan cannot do without (``certified_floor``);
RK4 on 200 steps, its error and observed order; hard and unreachable targets; and the
cold start (import + ``precompile()``, every kernel ready) of a fresh process with an
empty kernel cache (compiles) and of a second one (loads the cache).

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
from certified_floor import kernels_alone  # noqa: E402, I100  (beside this script)

PAPER = {'target_altitude': 35000.0, 'initial_speed': 960.0, 'horizon': 40.0}
HARD = [(37630.0, 960.0, 40.0, 0.0), (10000.0, 500.0, 120.0, 0.0), (0.0, 900.0, 60.0, 30000.0),
        (40000.0, 960.0, 40.0, 0.0), (35000.0, 500.0, 40.0, 0.0),
        # Slow flight, long horizons: folds 1e-13 to 1e-15 rad wide.
        (73250.0, 356.263, 237.791, 1836.1), (92385.7, 303.2015, 254.0978, 12272.1)]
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


def kernel_floor(plan, repeat):
    """Median time [s] of the passes over the plan's grid no solve can avoid (see module doc)."""
    from climb_planner.numerics.passes import LINEARISING_PASSES, RESIDUAL_PASSES
    from climb_planner.numerics.schemes import EULER
    from climb_planner.numerics.sweep import back_substitute
    u = np.array([plan.h, plan.gamma, plan.V, plan.x])
    nodes = plan.nodes
    constants = plan_constants()
    m, z, scratch = np.empty((nodes + 1, 4)), np.empty((nodes + 1, 4)), np.empty_like(u)
    per_state = [np.empty(4) for _ in range(3)]

    linearising, residual_only = LINEARISING_PASSES[EULER], RESIDUAL_PASSES[EULER]

    def linearise():
        linearising(u, 40.0 / nodes, constants, 0.0, 960.0, 0.0, m, z, *per_state[:2])

    def back():
        back_substitute(m, z, 0.0, 960.0, 0.0, 35000.0, scratch, per_state[2])

    def residual():
        residual_only(u, 40.0 / nodes, constants, 0.0, 960.0, 0.0, m, z, *per_state[:2])
    linearise()
    return sum(median_time(step, repeat) for step in (linearise, back, residual))


def plan_constants():
    """Return the paper aircraft's kernel constants."""
    from climb_planner.numerics.model import PAPER_AIRCRAFT
    return PAPER_AIRCRAFT.kernel_constants()


def casadi_collocation(degree=4, intervals=2):
    """Build CasADi's Legendre collocation of the paper case with its Newton rootfinder.

    Unknowns: gamma(0), the states at the collocation points of every
    interval and at the interval boundaries; equations: collocation, continuity
    and h(t_f) = h_f (``references.paper_rhs``, evaluated on CasADi symbols).
    Returns a function that solves from the straight-line guess and returns gamma(0).
    """
    import casadi
    try:
        casadi.GlobalOptions.setNumpyMode(-1)
    except AttributeError:
        pass
    tau = [0.0] + list(casadi.collocation_points(degree, 'legendre'))
    slope = np.zeros((degree + 1, degree + 1))     # slope[r, j]: basis r's derivative at tau_j
    end = np.zeros(degree + 1)
    for r in range(degree + 1):
        basis = np.poly1d([1.0])
        for q in range(degree + 1):
            if q != r:
                basis *= np.poly1d([1.0, -tau[q]]) / (tau[r] - tau[q])
        end[r] = basis(1.0)
        slope[r] = np.polyder(basis)(tau)
    step = 40.0 / intervals
    gamma0 = casadi.SX.sym('gamma0')
    unknowns, equations, guess = [gamma0], [], [1.14]
    start = casadi.vertcat(0.0, gamma0, 960.0, 0.0)
    for i in range(intervals):
        points = [casadi.SX.sym(f'u_{i}_{j}', 4) for j in range(degree)]
        unknowns += points
        states = [start] + points
        for j in range(1, degree + 1):
            t = (i + tau[j]) * step
            guess += [35000.0 * t / 40.0, 1.14, 960.0, 400.0 * t]
            derivative = sum(slope[r, j] * states[r] for r in range(degree + 1))
            f = casadi.vertcat(*references.paper_rhs(states[j][0], states[j][1], states[j][2]))
            equations.append(derivative - step * f)
        final = sum(end[r] * states[r] for r in range(degree + 1))
        if i < intervals - 1:
            start = casadi.SX.sym(f'u_{i + 1}', 4)
            unknowns.append(start)
            t = (i + 1) * step
            guess += [35000.0 * t / 40.0, 1.14, 960.0, 400.0 * t]
            equations.append(start - final)
        else:
            equations.append(final[0] - 35000.0)
    # abstol on max |g| (ft, rad, ft/s units): the default 1e-12 is below the rounding of h.
    rootfinder = casadi.rootfinder('collocation', 'newton',
                                   {'x': casadi.vertcat(*unknowns),
                                    'g': casadi.vertcat(*equations)}, {'abstol': 1e-7})
    guess = np.array(guess)
    return lambda: float(rootfinder(guess, [])[0])


def interleaved(functions, repeat):
    """Median times [s] of several functions timed in turn, call after call (same load)."""
    times = [[] for _ in functions]
    for function in functions:
        function()
    for _ in range(repeat):
        for index, function in enumerate(functions):
            started = time.perf_counter()
            function()
            times[index].append(time.perf_counter() - started)
    return [statistics.median(t) for t in times]


def accuracy_comparisons(repeat, bvp):
    """accuracy=1e-9 (RK4, rk8) on the paper case against solve_bvp and CasADi; true errors."""
    from climb_planner import solve_climb
    exact = references.continuous_trajectory(35000.0, 960.0, 40.0)
    gamma_exact = float(exact(0.0)[1])
    plans = {scheme: (lambda scheme=scheme: solve_climb(**PAPER, accuracy=1e-9, scheme=scheme))
             for scheme in ('rk4', 'rk8')}
    print('accuracy=1e-9 (paper case)')
    alone = {}
    for scheme, function in plans.items():
        plan = function()
        alone[scheme] = median_time(function, repeat * 10)
        print(f"  scheme '{scheme}' {alone[scheme] * 1e6:8.1f} us  ({plan.nodes} steps; error "
              f'estimate {plan.error_estimate:.2e}, true error '
              f'{references.true_error(plan, exact):.2e}, |gamma(0) error| '
              f'{abs(plan.gamma[0] - gamma_exact):.1e} rad)')
    floors = {scheme: kernels_alone(dict(PAPER, accuracy=1e-9, scheme=scheme))[0]
              for scheme in plans}
    floor = {scheme: median_time(function, repeat * 10) for scheme, function in floors.items()}
    print(f"  kernels alone (certified_floor.py): 'rk4' {floor['rk4'] * 1e6:.1f} us, 'rk8' "
          f"{floor['rk8'] * 1e6:.1f} us")
    result = bvp_paper_case()
    print(f'  scipy solve_bvp (tol 1e-8) {bvp * 1e3:.2f} ms: ratio {bvp / alone["rk4"]:.1f}x '
          f'RK4, {bvp / alone["rk8"]:.1f}x rk8 ({bvp / floor["rk4"]:.1f}x and '
          f'{bvp / floor["rk8"]:.1f}x their kernels alone); its |gamma(0) error| '
          f'{abs(result.sol(0.0)[1] - gamma_exact):.1e} rad')
    try:
        collocation = casadi_collocation()
    except ImportError:
        print('  casadi: not installed (pip install -r benchmarks/requirements.txt)')
        return
    rk4, rk8, floor_rk8, theirs = interleaved(
        [plans['rk4'], plans['rk8'], floors['rk8'], collocation], repeat * 10)
    print(f'  CasADi Legendre d=4 x 2 intervals + Newton rootfinder, interleaved with ours: '
          f'{theirs * 1e6:.1f} us; its |gamma(0) error| {abs(collocation() - gamma_exact):.1e} '
          f'rad')
    print(f"    scheme 'rk8' {rk8 * 1e6:.1f} us: {theirs / rk8:.2f}x faster (its kernels alone "
          f'{floor_rk8 * 1e6:.1f} us: {theirs / floor_rk8:.2f}x); '
          f"'rk4' {rk4 * 1e6:.1f} us: {theirs / rk4:.2f}x")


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
    from climb_planner.numerics.guess import ladder, straight_line_guess
    from climb_planner.numerics.inputs import Problem
    from climb_planner.numerics.model import PAPER_AIRCRAFT
    from climb_planner.numerics.schemes import SCHEMES
    first = solve_climb(**PAPER)
    assert first.converged, first.message

    guess = straight_line_guess(35000.0, 960.0, 40.0, 0.0, 0.0, 10000)
    banded_u, banded_iterations = references.banded_newton(35000.0, 960.0, 40.0, 10000, guess)
    # Interleaved, ten of ours to one banded Newton: the machine's speed drifts by
    # up to 1.5x within a minute, and what is reported is their ratio.
    ours_ten, banded = interleaved(
        [lambda: [solve_climb(**PAPER) for _ in range(10)],
         lambda: references.banded_newton(35000.0, 960.0, 40.0, 10000, guess)],
        max(5, args.repeat // 3))
    ours = ours_ten / 10
    floor = kernel_floor(first, args.repeat)
    problem = Problem(35000.0, 960.0, 40.0, 0.0, 0.0, SCHEMES['euler'],
                      PAPER_AIRCRAFT.kernel_constants(), 1e-10, 1e-10, 50)
    nested = ladder(problem, 10000, [], np.zeros(1))[0]
    _, nested_iterations = references.banded_newton(35000.0, 960.0, 40.0, 10000, nested)
    banded_nested = median_time(
        lambda: references.banded_newton(35000.0, 960.0, 40.0, 10000, nested),
        max(5, args.repeat // 5))
    bvp = median_time(bvp_paper_case, args.repeat)
    print('paper case (N = 10000), median of repeated solves after warm-up')
    print(f'  climb_planner sweep + Newton      {ours * 1e3:8.2f} ms  '
          f"({first.iterations} Newton iteration(s) after the ladder's guess)")
    print(f'  kernel floor (fine-grid passes)   {floor * 1e3:8.2f} ms  '
          f'(1 linearising pass + back-substitution + 1 residual pass; total / floor '
          f'{ours / floor:.2f})')
    print(f'  Newton + scipy solve_banded       {banded * 1e3:8.2f} ms  '
          f'({banded_iterations} Newton iterations from the straight line)  '
          f'ratio {banded / ours:6.1f}x')
    print(f'  the same, from our nested guess     {banded_nested * 1e3:8.2f} ms  '
          f'({nested_iterations} Newton iterations; guess not timed)  '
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

    accuracy_comparisons(args.repeat, bvp)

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

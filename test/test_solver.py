"""solve_climb against single shooting on the same Euler recursion, and its contract."""

import math
import os
import subprocess
import sys

from climb_planner import ClimbStatus, MAX_NODES, PAPER_AIRCRAFT, solve_climb
from climb_planner.numerics.guess import straight_line_guess
from climb_planner.numerics.inputs import Problem
from climb_planner.numerics.newton import run_newton
from climb_planner.numerics.schemes import SCHEMES
import numpy as np
import pytest
import references

# (target_altitude [ft], initial_speed [ft/s], horizon [s], initial_altitude [ft])
PAPER = (35000.0, 960.0, 40.0, 0.0)
CASES = [
    PAPER,
    (30000.0, 900.0, 40.0, 0.0),        # lower target, slower
    (20000.0, 800.0, 60.0, 0.0),        # longer horizon
    (25000.0, 1000.0, 30.0, 0.0),       # shorter horizon, faster
    (30000.0, 950.0, 40.0, 10000.0),    # starting at altitude
    (5000.0, 800.0, 40.0, 20000.0),     # a descent
]


@pytest.fixture(scope='module', params=CASES,
                ids=lambda case: 'hf={:g} V0={:g} tf={:g} h0={:g}'.format(*case))
def case(request):
    target, speed, horizon, altitude = request.param
    solution = solve_climb(target, speed, horizon, initial_altitude=altitude, initial_x=0.0)
    gamma0, final = references.euler_shooting(target, speed, horizon, 10000, h0=altitude)
    return solution, gamma0, np.array(final)


def test_agrees_with_euler_shooting(case):
    solution, gamma0, final = case
    assert solution.converged, solution.message
    assert solution.status is ClimbStatus.CONVERGED
    assert abs(solution.gamma[0] - gamma0) <= 1e-8
    ours = np.array([solution.h[-1], solution.gamma[-1], solution.V[-1], solution.x[-1]])
    np.testing.assert_allclose(ours, final, rtol=1e-8, atol=0)


def test_solution_satisfies_the_discrete_problem(case):
    solution, _, _ = case
    u = np.array([solution.h, solution.gamma, solution.V, solution.x])
    d = solution.t[1] - solution.t[0]
    f = np.array(references.paper_rhs(u[0, :-1], u[1, :-1], u[2, :-1]))
    scale = 1 + np.max(np.abs(u), axis=1)
    residual = np.max(np.abs(u[:, 1:] - u[:, :-1] - d * f), axis=1) / scale
    assert np.max(residual) <= 1e-10
    assert solution.residual <= 1e-10 and solution.update <= 1e-10
    assert solution.residual == pytest.approx(np.max(residual), rel=0.5, abs=1e-15)
    assert np.all(np.isfinite(u))


def test_outputs_have_the_documented_shape():
    solution = solve_climb(35000, 960, 40, initial_altitude=100.0, initial_x=-50.0, nodes=321)
    for name in ('t', 'h', 'gamma', 'V', 'x'):
        assert getattr(solution, name).shape == (322,)
    assert solution.nodes == 321
    assert solution.t[0] == 0.0 and solution.t[-1] == 40.0
    np.testing.assert_allclose(np.diff(solution.t), 40.0 / 321, rtol=1e-12)
    assert (solution.h[0], solution.V[0], solution.x[0], solution.h[-1]) == (
        100.0, 960.0, -50.0, 35000.0)
    assert solution.state(-1) == {'h': 35000.0, 'gamma': solution.gamma[-1], 'V': solution.V[-1],
                                  'x': solution.x[-1]}
    assert solution.solve_time_s > 0


def test_newton_converges_quadratically():
    """Newton alone from the straight-line guess: r_{k+1} ~ C r_k^2."""
    problem = Problem(*PAPER[:3], 0.0, 0.0, SCHEMES['euler'], PAPER_AIRCRAFT.kernel_constants(),
                      1e-10, 1e-10, 50)
    outcome = run_newton(problem, straight_line_guess(*PAPER, 0.0, 500), np.zeros(1))
    assert outcome.status is ClimbStatus.CONVERGED
    history = outcome.history
    assert len(history) >= 4
    # Steps that are above the rounding floor.
    pairs = [(r, r_next) for r, r_next in zip(history, history[1:]) if r_next > 1e-13]
    assert len(pairs) >= 2
    ratios = [r_next / r ** 2 for r, r_next in pairs]
    assert all(r_next < r for r, r_next in pairs)
    # Quadratic: the constant C stays put while r falls by orders of magnitude
    # (for linear convergence r_next / r^2 would grow like 1 / r).
    assert max(ratios) / min(ratios) < 10, (history, ratios)
    assert history[-1] <= 1e-13


def test_nodes_refine_towards_the_continuous_solution():
    """First order: halving the step halves the gamma(0) error (continuous reference)."""
    gamma_true, _ = references.continuous_shooting(*PAPER[:3])
    errors = [abs(solve_climb(*PAPER[:3], nodes=n).gamma[0] - gamma_true)
              for n in (2000, 4000, 8000)]
    for coarse, fine in zip(errors, errors[1:]):
        assert 1.8 < coarse / fine < 2.2


def test_one_iteration_from_the_march_of_the_root():
    """The ladder cannot converge in one iteration a grid; the shot onto the root can."""
    solution = solve_climb(*PAPER[:3], nodes=500, max_iterations=1)
    reference, _ = references.euler_shooting(*PAPER[:3], 500)
    assert solution.converged and solution.iterations == 1
    assert solution.gamma[0] == pytest.approx(reference, abs=1e-12)


def test_more_iterations_than_allowed_is_reported():
    # No iterate is within 1e-300 of the discrete solution: Newton runs out of iterations.
    solution = solve_climb(*PAPER[:3], nodes=500, max_iterations=3, tolerance=1e-300)
    assert not solution.converged
    assert solution.status is ClimbStatus.MAX_ITERATIONS
    assert solution.iterations == 3
    assert solution.message.startswith('not converged after 3 Newton iterations ')


@pytest.mark.parametrize('kwargs, rule', [
    ({'target_altitude': math.nan}, 'target_altitude must be finite'),
    ({'target_altitude': '35000'}, 'target_altitude must be a real number'),
    ({'initial_speed': 0.0}, 'initial_speed must be > 0'),
    ({'initial_speed': -960.0}, 'initial_speed must be > 0'),
    ({'horizon': math.inf}, 'horizon must be finite'),
    ({'horizon': 0}, 'horizon must be > 0'),
    ({'initial_altitude': math.nan}, 'initial_altitude must be finite'),
    ({'initial_x': True}, 'initial_x must be a real number'),
    ({'nodes': 1}, r'nodes must be in \[2, 1000000\]'),
    ({'nodes': MAX_NODES + 1}, r'nodes must be in \[2, 1000000\]'),
    ({'nodes': 100.0}, 'nodes must be an integer'),
    ({'tolerance': 0.0}, 'tolerance must be > 0'),
    ({'residual_tolerance': -1e-10}, 'residual_tolerance must be > 0'),
    ({'max_iterations': 0}, r'max_iterations must be in \[1, 1000\]'),
    ({'aircraft': 'paper'}, 'aircraft must be an AircraftParameters'),
])
def test_invalid_input_names_the_argument_and_the_rule(kwargs, rule):
    arguments = {'target_altitude': 35000.0, 'initial_speed': 960.0, 'horizon': 40.0}
    arguments.update(kwargs)
    with pytest.raises(ValueError, match=rule):
        solve_climb(**arguments)


def test_numpy_scalars_are_accepted():
    solution = solve_climb(np.float64(35000), np.int64(960), np.float32(40), nodes=np.int32(400))
    assert solution.converged


def test_plain_python_fallback_gives_the_same_answer():
    """NUMBA_DISABLE_JIT=1 runs the same kernels as Python: same numbers."""
    code = ('from climb_planner import solve_climb; s = solve_climb(35000, 960, 40, nodes=300); '
            'print(repr(float(s.gamma[0])), s.iterations)')
    env = dict(os.environ, NUMBA_DISABLE_JIT='1')
    out = subprocess.run([sys.executable, '-c', code], env=env, check=True, capture_output=True,
                         text=True).stdout.split()
    jit = solve_climb(35000, 960, 40, nodes=300)
    assert abs(float(out[0]) - jit.gamma[0]) <= 1e-13
    assert int(out[1]) == jit.iterations

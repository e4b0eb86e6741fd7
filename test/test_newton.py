"""The paths of Newton and of the solve that the common cases never take, each produced."""

from climb_planner import ClimbStatus, PAPER_AIRCRAFT, solve_climb
from climb_planner.numerics import solver
from climb_planner.numerics.guess import straight_line_guess
from climb_planner.numerics.inputs import Problem
from climb_planner.numerics.newton import MIN_STEP, Outcome, run_newton, SUFFICIENT_DECREASE
from climb_planner.numerics.schemes import SCHEMES
import numpy as np
import pytest
import references


def problem(target, speed, horizon, altitude=0.0, max_iterations=50):
    return Problem(target, speed, horizon, altitude, 0.0, SCHEMES['euler'],
                   PAPER_AIRCRAFT.kernel_constants(), 1e-10, 1e-10, max_iterations)


def euler_residual(u, horizon):
    """Return the relative residual of u, by the paper's formulas (``references``)."""
    d = horizon / (u.shape[1] - 1)
    f = np.array(references.paper_rhs(*u[:3, :-1]))
    scale = 1.0 + np.max(np.abs(u), axis=1)
    return np.max(np.max(np.abs(u[:, 1:] - u[:, :-1] - d * f), axis=1) / scale)


def newton_step(case, u):
    """Return the full Newton step from u: the linearisation solved by SuperLU (references)."""
    d = case.horizon / (u.shape[1] - 1)
    f, jac = references._rhs_and_jacobian_vectorised(u)
    a = d * jac[:-1]
    a[:, np.arange(4), np.arange(4)] += 1.0
    g = d * (f[:, :-1].T - np.einsum('nkj,jn->nk', jac[:-1], u[:, :-1]))
    return references.sparse_solve(a, g, case.altitude, case.speed, case.x0, case.target)


@pytest.mark.parametrize('case', [(10000.0, 500.0, 120.0), (30000.0, 700.0, 40.0),
                                  (20000.0, 500.0, 60.0)])
def test_a_step_that_does_not_reduce_the_residual_is_halved(case):
    """From the straight line the full step raises the residual; a halved one is taken."""
    start = straight_line_guess(*case, 0.0, 0.0, 200)
    full = newton_step(problem(*case), start)
    r0, r_full = euler_residual(start, case[2]), euler_residual(full, case[2])
    assert r_full > (1.0 - SUFFICIENT_DECREASE) * r0        # the undamped step fails the rule
    u = start.copy()
    outcome = run_newton(problem(*case, max_iterations=1), u, np.zeros(1))
    assert outcome.status is ClimbStatus.MAX_ITERATIONS and outcome.iterations == 1
    step = full - start
    length = np.sum((u - start) * step) / np.sum(step * step)
    assert min(abs(length - 0.5 ** k) for k in range(1, 11)) <= 1e-9, length
    np.testing.assert_allclose(u, start + length * step, rtol=1e-9, atol=1e-9)
    assert outcome.history[-1] == pytest.approx(euler_residual(u, case[2]), rel=1e-6)
    assert outcome.history[-1] <= (1.0 - SUFFICIENT_DECREASE * length) * r0


def test_stalled_newton_returns_its_last_accepted_iterate():
    """A slow aircraft on a long horizon: from the straight line no damped step helps.

    None down to MIN_STEP reduces the residual.
    """
    assert MIN_STEP == 2.0 ** -10
    u = straight_line_guess(6267.3, 300.0, 120.0, 0.0, 0.0, 2000)
    outcome = run_newton(problem(6267.3, 300.0, 120.0), u, np.zeros(1))
    assert outcome.status is ClimbStatus.STALLED
    # Restored: the iterate left in u is the last accepted one, whose residual is reported.
    assert outcome.history[-1] == pytest.approx(euler_residual(u, 120.0), rel=1e-9)
    assert outcome.residual == outcome.history[-1]


def test_a_target_newton_stalls_on_is_planned():
    """The solver shoots onto the root where Newton stalls: the stall becomes a plan."""
    solution = solve_climb(6267.3, 300.0, 120.0, nodes=2000)
    reference, final = references.euler_shooting(6267.3, 300.0, 120.0, 2000)
    assert solution.converged, solution.message
    assert solution.gamma[0] == pytest.approx(reference, abs=1e-10)
    assert solution.state(-1)['V'] == pytest.approx(final[2], rel=1e-10)


def test_an_invalid_iterate_is_diverged_at_its_step():
    u = straight_line_guess(35000.0, 960.0, 40.0, 0.0, 0.0, 100)
    u[2, 7] = -1.0                                                # V <= 0 at step 7
    outcome = run_newton(problem(35000.0, 960.0, 40.0), u, np.zeros(1))
    assert outcome.status is ClimbStatus.DIVERGED and outcome.step == 7
    assert outcome.iterations == 0 and outcome.history == ()


def test_a_pivot_whose_inverse_overflows_is_singular():
    """V0 = 1e-310 (subnormal): the first pivot d V cos(gamma) has no finite inverse."""
    u = straight_line_guess(35000.0, 1e-310, 40.0, 0.0, 0.0, 100)
    outcome = run_newton(problem(35000.0, 1e-310, 40.0), u, np.zeros(1))
    assert outcome.status is ClimbStatus.SINGULAR and outcome.step == 0
    # solve_climb finds out that no gamma(0) gets there.
    assert solve_climb(35000.0, 1e-310, 40.0, nodes=100).status is ClimbStatus.UNREACHABLE


def test_a_failed_coarse_grid_restarts_the_ladder_and_the_plan_still_converges(monkeypatch):
    """1100 ft/s for 200 s down to -2000 ft, where a coarse grid of the ladder fails.

    The plan is still the shallow root of its own recursion: single shooting
    on the Euler recursion finds the same gamma(0), Euler marched again from
    it (``references.euler_final_state``) ends on the target with its final
    state, and the paper's formulas leave no residual.
    """
    target, speed, horizon = -2000.0, 1100.0, 200.0
    failed = []

    def recording(problem_, u, quadratic_constant):
        outcome = run_newton(problem_, u, quadratic_constant)
        if u.shape[1] - 1 < 2000 and outcome.status is not ClimbStatus.CONVERGED:
            failed.append(u.shape[1] - 1)
        return outcome
    monkeypatch.setattr(solver, 'run_newton', recording)
    monkeypatch.setattr('climb_planner.numerics.guess.run_newton', recording)
    solution = solve_climb(target, speed, horizon, nodes=2000)
    assert failed, 'the case no longer fails on a coarse grid: it tests nothing here'
    assert solution.converged, solution.message
    assert solution.gamma[0] == pytest.approx(
        references.euler_shooting(target, speed, horizon, 2000)[0], abs=1e-9)
    final = references.euler_final_state(solution.gamma[0], 0.0, speed, 0.0, horizon, 2000)
    assert final[0] == pytest.approx(target, abs=1e-4)
    assert [solution.state(-1)[name] for name in ('gamma', 'V', 'x')] == pytest.approx(
        list(final[1:]), rel=1e-9)
    u = np.array([solution.h, solution.gamma, solution.V, solution.x])
    assert euler_residual(u, horizon) <= 1e-10 and solution.h[-1] == target
    assert solution.error_estimate > 0


def test_a_warm_start_that_fails_in_newton_falls_back_to_the_ladder(monkeypatch):
    cold = solve_climb(35000.0, 960.0, 40.0)
    calls = []

    def failing_first(problem_, u, quadratic_constant):
        calls.append(u.shape[1] - 1)
        if len(calls) == 1:             # Newton from the warm start
            return Outcome(ClimbStatus.STALLED, 1, 1.0, 1.0, (1.0,), -1)
        return run_newton(problem_, u, quadratic_constant)
    monkeypatch.setattr(solver, 'run_newton', failing_first)
    monkeypatch.setattr('climb_planner.numerics.guess.run_newton', failing_first)
    again = solve_climb(35000.0, 960.0, 40.0, initial_guess=cold)
    assert again.converged and not again.warm_start
    assert calls[0] == 10000 and 156 in calls and 1250 in calls   # then the whole ladder
    assert again.gamma[0] == pytest.approx(cold.gamma[0], abs=1e-12)


@pytest.mark.parametrize('scheme, nodes, tableau', [('rk4', 200, references.RK4_TABLEAU),
                                                    ('rk8', 8, references.RK8_TABLEAU)])
def test_runge_kutta_highest_reachable_matches_its_reference(scheme, nodes, tableau):
    solution = solve_climb(60000.0, 960.0, 40.0, nodes=nodes, scheme=scheme)
    assert solution.status is ClimbStatus.UNREACHABLE
    bound, gamma0 = references.runge_kutta_highest_reachable(960.0, 40.0, nodes,
                                                             tableau=tableau)
    assert solution.highest_reachable == pytest.approx(bound, rel=1e-10)
    assert f'(gamma(0) = {gamma0:.4f} rad)' in solution.message


@pytest.mark.parametrize('tolerance', [1e-3, 1e-5, 1e-7, 1e-9])
@pytest.mark.parametrize('case', [(35000.0, 960.0, 40.0), (20000.0, 500.0, 60.0),
                                  (10000.0, 500.0, 120.0)])
def test_tolerance_bounds_the_distance_from_the_discrete_solution(case, tolerance):
    """Newton from the straight line stops on its quadratic prediction within tolerance.

    The discrete solution: Euler shooting on gamma(0) with brentq (``references``).
    """
    gamma0, _ = references.euler_shooting(*case, 400)
    exact = references.euler_trajectory(gamma0, 0.0, case[1], 0.0, case[2], 400)
    u = straight_line_guess(*case, 0.0, 0.0, 400)
    outcome = run_newton(problem(*case)._replace(tolerance=tolerance), u, np.zeros(1))
    assert outcome.status is ClimbStatus.CONVERGED
    scale = 1.0 + np.max(np.abs(u), axis=1)
    distance = np.max(np.max(np.abs(u - exact), axis=1) / scale)
    assert distance <= tolerance, (distance, outcome)
    assert outcome.update <= tolerance

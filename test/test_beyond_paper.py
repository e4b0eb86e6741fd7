"""RK4 and rk8 through the same sweep, hard and unreachable targets, warm starts, aircraft."""

import dataclasses

from climb_planner import ClimbStatus, PAPER_AIRCRAFT, solve_climb
from climb_planner.numerics import schemes
from climb_planner.numerics.schemes import euler_step, rk4_step, rk8_step, STEP_SCRATCH
from harness import sweep
import numpy as np
import pytest
import references

CONSTANTS = PAPER_AIRCRAFT.kernel_constants()
# (target_altitude [ft], initial_speed [ft/s], horizon [s], initial_altitude [ft])
RK4_CASES = [(35000.0, 960.0, 40.0, 0.0), (30000.0, 900.0, 40.0, 0.0),
             (20000.0, 800.0, 60.0, 0.0), (30000.0, 950.0, 40.0, 10000.0)]
HARD_CASES = [
    (37500.0, 960.0, 40.0, 0.0),        # 136 ft below the highest reachable altitude
    (37630.0, 960.0, 40.0, 0.0),        # 6 ft below it
    (60000.0, 960.0, 120.0, 0.0),       # long horizon
    (10000.0, 500.0, 120.0, 0.0),       # low speed, long horizon
    (15000.0, 500.0, 40.0, 0.0),        # low speed
    (0.0, 900.0, 60.0, 30000.0),        # descent from altitude
    (20000.0, 700.0, 40.0, 25000.0),    # slow descent
]


def case_id(case):
    return 'hf={:g} V0={:g} tf={:g} h0={:g}'.format(*case)


def step_map(step, u, d=0.2):
    """Phi(u), A and g of a scheme's step at one state."""
    phi, a, g = np.empty(4), np.empty((4, 4)), np.empty(4)
    step(np.asarray(u, dtype=float), d, CONSTANTS, phi, a, g, True, np.empty(STEP_SCRATCH))
    return phi, a, g


@pytest.mark.parametrize('step', [euler_step, rk4_step, rk8_step], ids=['euler', 'rk4', 'rk8'])
def test_step_jacobian_matches_central_differences(step):
    u = np.array([12000.0, 1.1, 900.0, 5000.0])
    phi, a, g = step_map(step, u)
    np.testing.assert_allclose(a @ u + g, phi, rtol=1e-14)
    for j, h in enumerate((1.0, 1e-6, 1e-3, 1.0)):
        du = np.zeros(4)
        du[j] = h
        central = (step_map(step, u + du)[0] - step_map(step, u - du)[0]) / (2 * h)
        np.testing.assert_allclose(a[:, j], central, rtol=1e-6, atol=1e-9)


def test_rk4_step_is_the_classical_runge_kutta_step():
    u, d = np.array([8000.0, 0.9, 950.0, 100.0]), 0.25

    def f(v):
        return np.array(references.paper_rhs(*v[:3]))
    k1 = f(u)
    k2 = f(u + d / 2 * k1)
    k3 = f(u + d / 2 * k2)
    k4 = f(u + d * k3)
    expected = u + d / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(step_map(rk4_step, u, d)[0], expected, rtol=1e-14)


def test_rk4_linearisation_is_solved_by_the_unchanged_sweep():
    nodes, d = 200, 0.2
    guess = solve_climb(35000.0, 960.0, 40.0, nodes=nodes, scheme='rk4', max_iterations=1)
    u = np.array([guess.h, guess.gamma, guess.V, guess.x])
    a, g = np.empty((nodes, 4, 4)), np.empty((nodes, 4))
    for n in range(nodes):
        _, a[n], g[n] = step_map(rk4_step, u[:, n], d)
    bc = (0.0, 960.0, 0.0, 35000.0)
    np.testing.assert_allclose(sweep(a, g, *bc), references.sparse_solve(a, g, *bc),
                               rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize('case', RK4_CASES, ids=case_id)
def test_rk4_with_200_nodes_matches_the_continuous_solution(case):
    target, speed, horizon, altitude = case
    gamma_true, final_true = references.continuous_shooting(target, speed, horizon, h0=altitude)
    solution = solve_climb(target, speed, horizon, initial_altitude=altitude, nodes=200,
                           scheme='rk4')
    assert solution.converged, solution.message
    assert solution.scheme == 'rk4'
    assert abs(solution.gamma[0] - gamma_true) <= 1e-9
    np.testing.assert_allclose([solution.gamma[-1], solution.V[-1], solution.x[-1]],
                               final_true[1:], rtol=1e-8)


def test_rk4_is_fourth_order():
    gamma_true, _ = references.continuous_shooting(35000.0, 960.0, 40.0)
    errors = [abs(solve_climb(35000.0, 960.0, 40.0, nodes=n, scheme='rk4').gamma[0] - gamma_true)
              for n in (25, 50, 100)]
    orders = [np.log2(coarse / fine) for coarse, fine in zip(errors, errors[1:])]
    assert all(3.7 < order < 4.3 for order in orders), (errors, orders)


def test_rk8_tableau_is_dop853s_eighth_order_one():
    a, b = references.RK8_TABLEAU
    assert np.array_equal(schemes.RK8_A, a) and np.array_equal(schemes.RK8_B, b)
    c = a.sum(axis=1)
    # Some of the order conditions (the bushy trees): sum b c^(q-1) = 1/q up to q = 8.
    np.testing.assert_allclose([b @ c ** (q - 1) for q in range(1, 9)],
                               [1.0 / q for q in range(1, 9)], rtol=1e-13)


def test_rk8_step_is_the_tableaus_runge_kutta_step():
    u, d = np.array([8000.0, 0.9, 950.0, 100.0]), 5.0
    np.testing.assert_allclose(step_map(rk8_step, u, d)[0],
                               references.runge_kutta_step(u, d, references.RK8_TABLEAU),
                               rtol=1e-14)


@pytest.mark.parametrize('scheme, nodes, tableau', [('rk4', 50, references.RK4_TABLEAU),
                                                    ('rk8', 8, references.RK8_TABLEAU)])
@pytest.mark.parametrize('case', RK4_CASES, ids=case_id)
def test_runge_kutta_plans_are_their_discrete_problems_solution(case, scheme, nodes, tableau):
    """The discrete problem solved by single shooting (brentq) with the tableau's recursion."""
    target, speed, horizon, altitude = case
    solution = solve_climb(target, speed, horizon, initial_altitude=altitude, nodes=nodes,
                           scheme=scheme)
    assert solution.converged and solution.scheme == scheme, solution.message
    gamma0 = references.runge_kutta_shooting(target, speed, horizon, nodes, tableau, h0=altitude)
    assert abs(solution.gamma[0] - gamma0) <= 1e-12


def test_rk8_is_eighth_order():
    gamma_true, _ = references.continuous_shooting(45000.0, 1500.0, 200.0)
    errors = [abs(solve_climb(45000.0, 1500.0, 200.0, nodes=n, scheme='rk8').gamma[0]
                  - gamma_true) for n in (8, 16, 32)]
    orders = [np.log2(coarse / fine) for coarse, fine in zip(errors, errors[1:])]
    assert all(7.5 < order < 9.0 for order in orders), (errors, orders)


@pytest.mark.parametrize('case', HARD_CASES, ids=case_id)
def test_hard_cases_converge_from_the_default_guess(case):
    target, speed, horizon, altitude = case
    solution = solve_climb(target, speed, horizon, initial_altitude=altitude)
    assert solution.converged, solution.message
    gamma0, final = references.euler_shooting(target, speed, horizon, 10000, h0=altitude)
    assert abs(solution.gamma[0] - gamma0) <= 1e-8
    np.testing.assert_allclose([solution.h[-1], solution.gamma[-1], solution.V[-1],
                                solution.x[-1]], final, rtol=1e-8, atol=1e-6)


@pytest.mark.parametrize('target, speed, scheme, nodes', [
    (40000.0, 960.0, 'euler', 10000), (35000.0, 500.0, 'euler', 10000),
    (40000.0, 960.0, 'euler', 500), (38000.0, 960.0, 'rk4', 200)])
def test_unreachable_targets_say_so_with_the_bound(target, speed, scheme, nodes):
    solution = solve_climb(target, speed, 40.0, scheme=scheme, nodes=nodes)
    assert not solution.converged
    assert solution.status is ClimbStatus.UNREACHABLE
    said = f'target {target:.0f} ft is not reachable in 40 s from {speed:g} ft/s'
    assert said in solution.message
    assert f'highest reachable ~ {solution.highest_reachable:.0f} ft' in solution.message
    assert solution.highest_reachable < target
    assert solution.iterations <= 10            # found out quickly, not after 50 iterations
    if scheme == 'euler':
        bound, _ = references.euler_highest_reachable(speed, 40.0, nodes)
        assert solution.highest_reachable == pytest.approx(bound, abs=1e-3)


def test_reachable_failure_reports_the_bound_too():
    solution = solve_climb(35000.0, 960.0, 40.0, nodes=500, max_iterations=2, tolerance=1e-300)
    assert solution.status is ClimbStatus.MAX_ITERATIONS
    assert solution.highest_reachable == pytest.approx(
        references.euler_highest_reachable(960.0, 40.0, 500)[0], abs=1e-3)


def test_warm_start_takes_fewer_iterations():
    cold = solve_climb(35000.0, 960.0, 40.0)
    again = solve_climb(35000.0, 960.0, 40.0, initial_guess=cold)
    near = solve_climb(35000.001, 960.0001, 40.0, initial_guess=cold)
    near_cold = solve_climb(35000.001, 960.0001, 40.0)
    assert again.warm_start and near.warm_start and not cold.warm_start
    assert again.iterations <= cold.iterations and near.iterations <= near_cold.iterations
    # No ladder: the only coarse grid solved is the error estimate's companion, from the plan.
    assert near.coarse_iterations < near_cold.coarse_iterations
    assert near.iterations + near.coarse_iterations < near_cold.iterations + \
        near_cold.coarse_iterations
    assert near.error_estimate == pytest.approx(near_cold.error_estimate, rel=1e-3)
    assert abs(near.gamma[0] - near_cold.gamma[0]) <= 1e-10
    # Another grid: mapped onto this one, and close enough to help.
    refined = solve_climb(35000.0, 960.0, 40.0, nodes=20000, initial_guess=cold)
    assert refined.converged and refined.nodes == 20000
    assert refined.gamma[0] == pytest.approx(solve_climb(35000.0, 960.0, 40.0,
                                                         nodes=20000).gamma[0], abs=1e-10)


def test_distant_warm_start_is_not_used():
    cold = solve_climb(35000.0, 960.0, 40.0)
    other = solve_climb(30000.0, 900.0, 45.0, initial_guess=cold)
    assert other.converged and not other.warm_start


def test_bad_warm_start_falls_back_to_the_default_guess():
    nonsense = solve_climb(35000.0, 960.0, 40.0, nodes=100)
    object.__setattr__(nonsense, 'gamma', np.full(101, -1.5))
    solution = solve_climb(30000.0, 900.0, 40.0, initial_guess=nonsense)
    assert solution.converged and not solution.warm_start


def test_more_wing_area_needs_a_flatter_start():
    """More wing area: more lift (gamma' up) and more drag: less gamma(0) for the same target."""
    paper = solve_climb(35000.0, 960.0, 40.0)
    bigger = solve_climb(35000.0, 960.0, 40.0, aircraft=dataclasses.replace(
        PAPER_AIRCRAFT, wing_area=1.2 * PAPER_AIRCRAFT.wing_area))
    heavier = solve_climb(35000.0, 960.0, 40.0, aircraft=dataclasses.replace(
        PAPER_AIRCRAFT, mass=1.2 * PAPER_AIRCRAFT.mass))
    assert bigger.gamma[0] < paper.gamma[0] < heavier.gamma[0]
    assert bigger.V[-1] < paper.V[-1]           # more drag, more deceleration


def test_unknown_scheme_is_refused():
    with pytest.raises(ValueError, match='scheme must be one of euler, rk4, rk8'):
        solve_climb(35000.0, 960.0, 40.0, scheme='rk45')


def test_a_negative_answer_follows_the_exact_fold_onto_its_grid(monkeypatch):
    """The resolved exact survey has no such climb: its verdict stands, the grid not surveyed.

    The bound is the plan's grid's own highest where the exact fold leads on it.
    """
    from climb_planner.numerics import climbs

    def no_survey(*arguments):
        raise AssertionError("the plan's grid was surveyed")
    monkeypatch.setattr(climbs, 'grid_survey', no_survey)
    bound, _ = references.euler_highest_reachable(960.0, 40.0, 10000)
    for target, climb, status in ((40000.0, 'shallow', ClimbStatus.UNREACHABLE),
                                  (-60000.0, 'steep', ClimbStatus.NO_SUCH_CLIMB)):
        solution = solve_climb(target, 960.0, 40.0, climb=climb)
        assert solution.status is status, solution.message
        assert solution.highest_reachable == pytest.approx(bound, abs=1e-3)


def test_a_grid_that_reaches_what_the_exact_climb_does_not_is_surveyed():
    """37638 ft: above the exact climb's highest (37636 ft), below 100 Euler steps' (37640 ft)."""
    assert references.euler_highest_reachable(960.0, 40.0, 100)[0] > 37638.0
    solution = solve_climb(37638.0, 960.0, 40.0, nodes=100)
    assert solution.converged and solution.h[-1] == 37638.0
    assert solution.gamma[0] == pytest.approx(
        references.euler_shooting(37638.0, 960.0, 40.0, 100)[0], abs=1e-9)

"""error_estimate and accuracy= against the exact climb (DOP853 shooting, rtol 1e-13)."""

import math

from climb_planner import ClimbStatus, MAX_NODES, solve_climb
from climb_planner.numerics import accuracy
from climb_planner.numerics.schemes import SCHEMES
import numpy as np
import pytest
import references

# (target_altitude [ft], initial_speed [ft/s], horizon [s], initial_altitude [ft])
CASES = [(35000.0, 960.0, 40.0, 0.0), (20000.0, 800.0, 60.0, 0.0), (25000.0, 1000.0, 30.0, 0.0),
         (5000.0, 800.0, 40.0, 20000.0)]


@pytest.fixture(scope='module')
def exact():
    """Return the exact climb of every case, by case."""
    return {case: references.continuous_trajectory(*case[:3], h0=case[3]) for case in CASES}


def plan(case, **options):
    target, speed, horizon, altitude = case
    solution = solve_climb(target, speed, horizon, initial_altitude=altitude, **options)
    assert solution.converged, solution.message
    return solution


@pytest.mark.parametrize('scheme, nodes', [('euler', 777), ('euler', 2000), ('euler', 10000),
                                           ('euler', 100001), ('rk4', 40), ('rk4', 123),
                                           ('rk4', 200)])
def test_error_estimate_is_within_a_factor_of_two_of_the_true_error(exact, scheme, nodes):
    for case in CASES:
        solution = plan(case, nodes=nodes, scheme=scheme)
        error = references.true_error(solution, exact[case])
        assert error / 2 <= solution.error_estimate <= 2 * error, (case, error)


def test_a_warm_start_estimates_its_error_too(exact):
    cold = plan(CASES[0])
    near = plan((35000.5, 960.0, 40.0, 0.0), initial_guess=cold)
    assert near.warm_start
    error = references.true_error(near, references.continuous_trajectory(35000.5, 960.0, 40.0))
    assert error / 2 <= near.error_estimate <= 2 * error


#: Cases whose rk8 errors on 4-8 steps are well above the reference's own (~1e-13).
RK8_CASES = [(60000.0, 960.0, 120.0, 0.0), (15000.0, 600.0, 80.0, 0.0),
             (20000.0, 800.0, 60.0, 0.0), (1000.0, 300.0, 20.0, 0.0)]


@pytest.mark.parametrize('nodes', [4, 6, 8])
def test_rk8_error_estimate_bounds_the_true_error(nodes):
    for case in RK8_CASES:
        solution = plan(case, nodes=nodes, scheme='rk8')
        error = references.true_error(solution, references.continuous_trajectory(
            *case[:3], h0=case[3]))
        assert error <= solution.error_estimate <= 3000 * error, (case, error)


@pytest.mark.parametrize('scheme, accuracy', [('euler', 1e-6), ('euler', 1e-4), ('rk4', 1e-9),
                                              ('rk4', 1e-6), ('rk8', 1e-9), ('rk8', 1e-6)])
def test_accuracy_is_met_with_steps_it_needs(exact, scheme, accuracy):
    for case in CASES:
        solution = plan(case, accuracy=accuracy, scheme=scheme, nodes=3)
        error = references.true_error(solution, exact[case])
        assert error <= accuracy and solution.error_estimate <= accuracy, (case, error)
        # Not wasteful: the error is not far below what was asked (error ~ N^-p),
        # unless the pilot grid (the fewest steps accuracy mode uses) already
        # meets it. For rk8 its bound: at most twice the steps needed (its grids
        # double), 2^8 times less.
        pilot = SCHEMES[scheme].pilot_nodes
        least = solution.error_estimate * 1000 if scheme == 'rk8' else error * 4
        assert least >= accuracy or solution.nodes == pilot, (case, error, solution.nodes)
        assert solution.nodes == len(solution.t) - 1 != 3


def test_the_paper_case_meets_1e_9_on_four_rk8_steps():
    """What makes accuracy=1e-9 fast (benchmarks/bench_solver.py): the pilot grid meets it."""
    solution = solve_climb(35000.0, 960.0, 40.0, accuracy=1e-9, scheme='rk8')
    assert solution.converged and solution.nodes == 4
    assert solution.iterations == 1 and solution.error_estimate <= 1e-9


def test_euler_beyond_max_nodes_says_so_and_names_rk4():
    with pytest.raises(ValueError, match=rf'^accuracy must be met within MAX_NODES = {MAX_NODES} '
                                         r'steps: 1e-09 needs about [0-9.e+]+ Euler steps; '
                                         'scheme rk4 meets it'):
        solve_climb(35000.0, 960.0, 40.0, accuracy=1e-9)
    assert solve_climb(35000.0, 960.0, 40.0, accuracy=1e-9, scheme='rk4').converged


RANGE_RULE = r'accuracy must be 0 \(use nodes\) or in \(0, 1\)'


@pytest.mark.parametrize('value, rule', [(-1e-6, RANGE_RULE), (1.0, RANGE_RULE),
                                         (math.nan, 'accuracy must be finite'),
                                         ('1e-6', 'accuracy must be a real number')])
def test_invalid_accuracy_names_the_rule(value, rule):
    with pytest.raises(ValueError, match=rule):
        solve_climb(35000.0, 960.0, 40.0, accuracy=value)


def test_accuracy_zero_means_nodes():
    solution = solve_climb(35000.0, 960.0, 40.0, nodes=777, accuracy=0.0)
    assert solution.nodes == 777 and solution.error_estimate > 0


def test_paper_case_takes_one_newton_iteration_on_its_grid(monkeypatch):
    """The ladder's Richardson guess leaves one iteration; wrong weights leave more."""
    solution = solve_climb(35000.0, 960.0, 40.0)
    assert solution.iterations == 1 and solution.residual_history[0] <= 1e-7
    # The assertion above is what a regression of the weights breaks:
    monkeypatch.setitem(SCHEMES, 'euler', SCHEMES['euler']._replace(order=2))
    assert solve_climb(35000.0, 960.0, 40.0).iterations == 2


def test_an_accuracy_not_met_in_its_rounds_is_reported_inaccurate(monkeypatch):
    monkeypatch.setattr(accuracy, 'ACCURACY_ROUNDS', 0)     # only the pilot grid
    solution = solve_climb(35000.0, 960.0, 40.0, accuracy=1e-5)
    assert solution.status is ClimbStatus.INACCURATE and not solution.converged
    assert solution.nodes == SCHEMES['euler'].pilot_nodes
    assert solution.error_estimate > 1e-5
    assert solution.message == (f'converged on {solution.nodes} steps, but the error estimate '
                                f'{solution.error_estimate:.3g} does not meet accuracy 1e-05 (an '
                                'estimate: at most 8e-06, to spare)')


def test_rk8_bound_is_checked_on_a_third_grid():
    """On 4 steps of 61 s the third grid (1 step) cannot confirm the differences halve.

    No bound is claimed; accuracy mode refines until one is, and meets it.
    """
    target, v0, tf, h0 = 21613.02244168568, 1266.0035084944561, 243.34253297226564, 20613.0224
    coarse = solve_climb(target, v0, tf, initial_altitude=h0, nodes=4, scheme='rk8')
    assert coarse.converged and math.isnan(coarse.error_estimate)
    truth, _ = references.continuous_shooting(target, v0, tf, h0)
    planned = solve_climb(target, v0, tf, initial_altitude=h0, accuracy=1e-8, scheme='rk8')
    assert planned.converged and planned.nodes > 4
    assert planned.error_estimate <= 1e-8
    assert abs(planned.gamma[0] - truth) <= planned.error_estimate * (
        1.0 + np.max(np.abs(planned.gamma)))


@pytest.mark.parametrize('seed', [1, 2])
def test_rk8_bounds_hold_against_the_exact_climb(seed):
    rng = np.random.default_rng(seed)
    for _ in range(3):
        v0, tf = rng.uniform(400.0, 1300.0), rng.uniform(10.0, 150.0)
        band, _ = references.highest(lambda g0: references.continuous_final_state(
            g0, 0.0, v0, 0.0, tf)[0])
        target = rng.uniform(0.2, 0.95) * band
        truth, _ = references.continuous_shooting(target, v0, tf)
        plan = solve_climb(target, v0, tf, accuracy=1e-9, scheme='rk8')
        assert plan.converged, plan.message
        assert abs(plan.gamma[0] - truth) <= plan.error_estimate * (
            1.0 + np.max(np.abs(plan.gamma)))


@pytest.mark.parametrize('ratio, coarser_ratio', [(2.0, 2.0), (2.0, 4.0), (1.5, 2.0)])
@pytest.mark.parametrize('order', [1.0, 2.5, 3.4, 4.0])
def test_the_observed_order_is_the_order_the_differences_fall_with(ratio, coarser_ratio, order):
    """Three grids L < M < N whose errors are C n^-p: the differences give p back."""
    coarse = 12.0
    middle, fine = coarse * coarser_ratio, coarse * coarser_ratio * ratio
    error = {n: 3.7 * n ** -order for n in (coarse, middle, fine)}
    difference, coarser = error[middle] - error[fine], error[coarse] - error[middle]
    assert accuracy.observed_order(difference, coarser, ratio, coarser_ratio, 4) == \
        pytest.approx(order, abs=1e-9)
    # Beyond the scheme's order, or below 1, the bounds.
    assert accuracy.observed_order(difference, coarser * 1e6, ratio, coarser_ratio, 4) == 4.0
    assert accuracy.observed_order(difference, difference * 1e-3, ratio, coarser_ratio, 4) == 1.0

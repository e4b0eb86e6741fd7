"""Every reachable target planned, on the climb asked for; the band, shortest horizon, envelope.

The references are the exact climb's (``references.exact_climbs``: DOP853
shooting on gamma(0), sampled twice as finely as the planner samples) and, for
the plan's own grid, shooting with the scheme's recursion written again.
"""

import functools
import math
import re

from climb_planner import (ClimbStatus, envelope, reachable_band, shortest_horizon,
                           solve_climb)
import numpy as np
import pytest
import references

#: (scheme, keywords): the default Euler plan and the accuracy modes.
PLANS = [('euler', {}), ('rk4', {'accuracy': 1e-8}), ('rk8', {'accuracy': 1e-8})]


@functools.lru_cache
def held_out(seed, count, speeds, horizons, altitudes):
    """Random (target, V0, t_f, h0, exact landscape) with the target inside the band."""
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < count:
        v0, tf, h0 = rng.uniform(*speeds), rng.uniform(*horizons), rng.uniform(*altitudes)
        landscape = references.exact_climbs(h0, v0, tf, h0)
        low = max(landscape['lowest'], h0 - 20000.0)
        target = rng.uniform(low, landscape['highest'])
        cases.append((target, v0, tf, h0, references.exact_climbs(target, v0, tf, h0)))
    return cases


def gamma_bound(solution):
    """Return how far gamma(0) may be from the exact climb's [rad]: the plan's error estimate."""
    return 3.0 * solution.error_estimate * (1.0 + np.max(np.abs(solution.gamma))) + 1e-9


def check_no_such_climb(solution, exact, climb):
    """Check a plan where the exact ODE has no such climb in [-pi/2, pi/2].

    The plan says so, with the exact band's highest altitude and its gamma(0)
    (to its grid's discretisation error, far below the band's width), or it is
    the climb its own grid has, which lies within its error of the edge of
    [-pi/2, pi/2] the exact root has left by.
    """
    if solution.status is ClimbStatus.CONVERGED:
        edge = math.copysign(0.5 * math.pi, solution.gamma[0])
        assert solution.climb == climb
        assert abs(solution.gamma[0] - edge) <= gamma_bound(solution), (solution.gamma[0], exact)
        return
    assert solution.status is ClimbStatus.NO_SUCH_CLIMB, solution.message
    assert not solution.converged and f'no {climb} climb reaches' in solution.message
    highest = exact['highest']
    assert abs(solution.highest_reachable - highest) <= 1e-4 * (1.0 + abs(highest)), exact
    fold = float(re.search(r'\(gamma\(0\) = ([-\d.]+) rad', solution.message)[1])
    assert abs(fold - exact['fold']) <= 2e-4, (solution.message, exact)     # printed to 1e-4


def check_plan(solution, exact, climb):
    """Check a plan is the exact climb asked for, to its error estimate; gamma(0) in (-pi, pi]."""
    assert -math.pi < solution.gamma[0] <= math.pi
    wanted, other = exact[climb], exact['steep' if climb == 'shallow' else 'shallow']
    if wanted is None:
        check_no_such_climb(solution, exact, climb)
        return
    assert solution.converged, solution.message
    assert solution.climb == climb
    assert abs(solution.gamma[0] - wanted) <= gamma_bound(solution), (solution.gamma[0], exact)
    assert (solution.other_climb_gamma0 is None) == (other is None)
    if other is not None:
        assert abs(solution.other_climb_gamma0 - other) <= gamma_bound(solution)


#: Held-out spaces: (seed, cases, V0 [ft/s], t_f [s], h0 [ft]). Long horizons and fast
#: aircraft give h(t_f) several maxima (the climb loops over the top).
SPACES = {'operating': (22, 8, (400.0, 1300.0), (10.0, 150.0), (0.0, 30000.0)),
          'long_horizons': (2201, 6, (300.0, 1500.0), (5.0, 300.0), (0.0, 40000.0))}


@pytest.mark.parametrize('scheme, keywords', PLANS, ids=[scheme for scheme, _ in PLANS])
@pytest.mark.parametrize('space', SPACES)
def test_every_reachable_target_converges(space, scheme, keywords):
    for target, v0, tf, h0, exact in held_out(*SPACES[space]):
        for climb in ('shallow', 'steep'):
            solution = solve_climb(target, v0, tf, initial_altitude=h0, scheme=scheme,
                                   climb=climb, **keywords)
            check_plan(solution, exact, climb)


@pytest.mark.parametrize('case', [(7390.0, 818.0, 177.0, 12068.0), (8906.0, 746.0, 144.0, 0.0),
                                  (6267.3, 300.0, 120.0, 0.0)], ids=str)
def test_the_targets_newton_stalled_on_are_planned(case):
    target, v0, tf, h0 = case
    exact = references.exact_climbs(target, v0, tf, h0)
    for scheme, keywords in PLANS:
        for climb in ('shallow', 'steep'):
            check_plan(solve_climb(target, v0, tf, initial_altitude=h0, scheme=scheme,
                                   climb=climb, **keywords), exact, climb)


def test_shallow_and_steep_on_the_plans_own_grid():
    """Shallow and steep are the roots of the plan's own recursion either side of its fold."""
    shallow = solve_climb(35000.0, 960.0, 40.0)
    steep = solve_climb(35000.0, 960.0, 40.0, climb='steep')
    below, _ = references.euler_shooting(35000.0, 960.0, 40.0, 10000)
    above, _ = references.euler_shooting(35000.0, 960.0, 40.0, 10000, climb='steep')
    _, fold = references.highest(
        lambda g0: references.euler_final_state(g0, 0.0, 960.0, 0.0, 40.0, 10000)[0])
    assert shallow.gamma[0] == pytest.approx(below, abs=1e-12) and below < fold
    # Within the plan's own distance from the discrete solution (its Newton update).
    distance = steep.update * (1.0 + np.max(np.abs(steep.gamma))) + 1e-12
    assert steep.gamma[0] == pytest.approx(above, abs=distance) and above > fold
    assert shallow.other_climb_gamma0 == pytest.approx(above, abs=1e-7)
    assert steep.other_climb_gamma0 == pytest.approx(below, abs=1e-7)


@pytest.mark.parametrize('scheme, nodes', [('rk4', 64), ('rk8', 8)])
def test_the_other_climb_on_a_runge_kutta_grid(scheme, nodes):
    tableau = references.RK4_TABLEAU if scheme == 'rk4' else references.RK8_TABLEAU
    for climb, other in (('shallow', 'steep'), ('steep', 'shallow')):
        solution = solve_climb(35000.0, 960.0, 40.0, nodes=nodes, scheme=scheme, climb=climb)
        mine = references.runge_kutta_shooting(35000.0, 960.0, 40.0, nodes, tableau,
                                               climb=climb)
        theirs = references.runge_kutta_shooting(35000.0, 960.0, 40.0, nodes, tableau,
                                                 climb=other)
        assert solution.gamma[0] == pytest.approx(mine, abs=1e-11)
        assert solution.other_climb_gamma0 == pytest.approx(theirs, abs=1e-11)


@pytest.mark.parametrize('scheme', ['euler', 'rk4', 'rk8'])
def test_a_march_gives_h_and_its_slope(scheme):
    """The survey's march: H(gamma0) and dH/dgamma0 (its tangent along gamma(0)).

    Against the scheme's recursion written again (``references``), H to
    rounding and the slope to a central difference of it.
    """
    from climb_planner.numerics.model import PAPER_AIRCRAFT
    from climb_planner.numerics.schemes import march, SCHEMES
    final = {'euler': lambda *a: references.euler_final_state(*a)[0],
             'rk4': references.runge_kutta_final_altitude,
             'rk8': lambda *a: references.runge_kutta_final_altitude(
                 *a, tableau=references.RK8_TABLEAU)}[scheme]
    rng = np.random.default_rng(8)
    for _ in range(12):
        g0, v0, h0 = rng.uniform(-1.4, 1.4), rng.uniform(300.0, 1500.0), rng.uniform(0.0, 4e4)
        horizon, nodes = rng.uniform(5.0, 120.0), int(rng.integers(1, 40))
        h, slope, _ = march(SCHEMES[scheme].code, g0, h0, v0, 0.0, horizon / nodes, nodes,
                            PAPER_AIRCRAFT.kernel_constants(), True, np.empty((4, 0)))
        if not math.isfinite(h):
            continue
        step = 1e-5
        difference = (final(g0 + step, h0, v0, 0.0, horizon, nodes)
                      - final(g0 - step, h0, v0, 0.0, horizon, nodes)) / (2.0 * step)
        assert h == pytest.approx(final(g0, h0, v0, 0.0, horizon, nodes), rel=1e-11, abs=1e-7)
        assert slope == pytest.approx(difference, rel=1e-5, abs=1e-3)


def test_gamma0_is_reported_in_minus_pi_to_pi():
    """A plan whose Newton lands a turn away reports the same climb in (-pi, pi]."""
    solution = solve_climb(35000.0, 960.0, 40.0, nodes=2000)
    shifted = solution.gamma - 4.0 * math.pi
    guess = type(solution)(**{**solution.__dict__, 'gamma': shifted})
    again = solve_climb(35000.0, 960.0, 40.0, nodes=2000, initial_guess=guess)
    assert again.converged and again.warm_start
    assert again.gamma[0] == pytest.approx(solution.gamma[0], abs=1e-12)


def test_an_unreachable_plan_says_which_longer_horizon_reaches_it():
    # Newton on t_f from the plan's horizon against shortest_horizon's scan from 0: the two
    # searches share nothing but the survey, and meet where the highest altitude grows with t_f.
    # The note rounds up to 6 digits: that horizon reaches the target.
    for target in (60000.0, 200000.0):
        solution = solve_climb(target, 960.0, 40.0)
        assert solution.status is ClimbStatus.UNREACHABLE
        shown = float(re.search(r'reachable with a horizon of ([\d.]+) s', solution.message)[1])
        soonest = shortest_horizon(target, 960.0).horizon
        assert soonest <= shown <= soonest * (1.0 + 1e-5)
        assert reachable_band(960.0, shown).highest >= target
    never = solve_climb(4e6, 960.0, 40.0)
    assert math.isnan(shortest_horizon(4e6, 960.0).horizon)
    assert 'not reachable with t_f in [40, 300] s either' in never.message
    beyond = solve_climb(4e6, 960.0, 400.0, nodes=1000)
    assert beyond.status is ClimbStatus.UNRESOLVED
    assert 'held resolved up to t_f = 300 s only' in beyond.message


@pytest.mark.parametrize('v0, tf, h0', [(960.0, 40.0, 0.0), (500.0, 120.0, 15000.0),
                                        (1300.0, 250.0, 30000.0)])
def test_the_band_is_the_exact_climbs(v0, tf, h0):
    band = reachable_band(v0, tf, initial_altitude=h0)
    exact = references.exact_climbs(h0, v0, tf, h0)
    for value, truth in ((band.highest, exact['highest']), (band.lowest, exact['lowest'])):
        assert abs(value - truth) <= 1e-6 * (1.0 + max(abs(h0), abs(truth)))
    assert band.error <= 1e-6 * (1.0 + abs(band.highest))
    assert band.gamma0 == pytest.approx(exact['fold'], abs=1e-5)


def check_least(target, v0, h0, horizon):
    """Check ``horizon`` [s] is the least at which the exact ODE reaches ``target`` from h0.

    At it the band's edge (the highest altitude for a climb, the lowest for a
    descent) is the target; 0.1% shorter, or half as long, it falls short;
    0.1% longer it reaches.
    """
    def edge(tf):
        band = references.exact_climbs(target, v0, tf, h0)
        return band['highest'] if target >= h0 else band['lowest']

    def reaches(tf):
        return edge(tf) >= target if target >= h0 else edge(tf) <= target
    assert abs(edge(horizon) - target) <= 1e-6 * (1.0 + max(abs(h0), abs(target)))
    delta = 1e-3 * horizon
    assert not reaches(horizon - delta) and not reaches(0.5 * horizon)
    assert reaches(horizon + delta)


@pytest.mark.parametrize('target, v0, h0', [(35000.0, 960.0, 0.0), (12000.0, 400.0, 5000.0),
                                            (2000.0, 800.0, 20000.0)])
def test_the_shortest_horizon_is_the_least(target, v0, h0):
    check_least(target, v0, h0, shortest_horizon(target, v0, initial_altitude=h0).horizon)


def test_the_envelope_is_the_bands():
    speeds, horizons = np.linspace(400.0, 1300.0, 7), np.linspace(10.0, 120.0, 6)
    result = envelope(speeds, horizons, initial_altitude=2000.0, altitudes=[20000.0])
    assert result.highest.shape == result.gamma0.shape == (7, 6)
    assert result.shortest.shape == (1, 7)
    rng = np.random.default_rng(14)
    for i, j in zip(rng.integers(0, 7, 4), rng.integers(0, 6, 4)):
        truth, fold = references.highest(lambda g0: references.continuous_final_state(
            g0, 2000.0, speeds[i], 0.0, horizons[j])[0])
        assert abs(result.highest[i, j] - truth) <= 1e-6 * (1.0 + abs(truth))
        assert result.gamma0[i, j] == pytest.approx(fold, abs=1e-5)
    # Every speed's shortest horizon to 20000 ft is reached well within the default limit.
    for k in sorted(rng.choice(7, 3, replace=False)):
        check_least(20000.0, speeds[k], 2000.0, result.shortest[0, k])


@pytest.mark.parametrize('call, rule', [
    (lambda: reachable_band(-1.0, 40.0), 'initial_speed must be > 0'),
    (lambda: reachable_band(960.0, 40.0, accuracy=0.0), r'accuracy must be in \(0, 1\)'),
    (lambda: shortest_horizon(math.nan, 960.0), 'target_altitude must be finite'),
    (lambda: envelope([], [10.0]), 'speeds must be a non-empty'),
    (lambda: envelope([900.0], [-1.0]), 'horizon must be > 0'),
    (lambda: solve_climb(35000.0, 960.0, 40.0, climb='level'), 'climb must be one of'),
])
def test_bad_input_names_the_field_and_the_rule(call, rule):
    with pytest.raises(ValueError, match=rule):
        call()


def test_long_horizons_are_bounded_work():
    """A horizon of any length is answered (the surveys' steps are capped), or refused."""
    solution = solve_climb(35000.0, 960.0, 1e9)
    # The survey sees no valid climb, but beyond 300 s it is not held resolved.
    assert not solution.converged and solution.status is ClimbStatus.UNRESOLVED
    assert 'surveys are held resolved up to t_f = 300 s only' in solution.message
    assert solution.highest_reachable == -math.inf
    with pytest.raises(ValueError, match='horizon must be at most 3600 s'):
        reachable_band(960.0, 1e6)
    with pytest.raises(ValueError, match='limit must be at most 3600 s'):
        shortest_horizon(35000.0, 960.0, limit=1e6)

"""Issue 33: every verdict right or honestly unsure, against the exact landscape.

The reference is ``references.exact_landscape`` (DOP853 with its tangent on a
dense stacked scan of gamma(0), every extremum and root refined; nothing from
climb_planner). The rules a plan is held to:

- ``converged``: its gamma[0] is nearest the reference root of the climb asked
  for (shallow: the nearest below the fold; steep: above) among all the
  reference's roots, or within twice its own claimed error of that root (two
  roots closer than the plan's accuracy cannot be told apart); in accuracy
  mode its true error (against DOP853 from that root, the package's relative
  max-norm; the reference's own error, shown by rtol 1e-12 against 1e-13,
  allowed) is at most ``accuracy``; a default Euler plan's true error is
  within 2x of its ``error_estimate``;
- ``unreachable`` only when the exact highest is below the target (relative
  REACH_TOLERANCE), and its message does not contradict itself;
- ``no_such_climb`` only when the exact landscape has no root on that side;
- ``unresolved`` is honest; anything else fails.

Bands and envelope cells: |highest - exact highest| <= the claimed error (+
rounding), or the error is inf (the cell says it could not resolve).
"""

import functools
import math
import re

import climb_planner
from climb_planner import envelope, reachable_band, solve_climb
from climb_planner.numerics import shooting
from climb_planner.numerics.climbs import proxy_nodes
from climb_planner.numerics.model import PAPER_AIRCRAFT
from climb_planner.numerics.schemes import RK8
import numpy as np
import pytest
import references

#: (scheme, accuracy): the default Euler plan and the accuracy modes.
MODES = [('euler', 0.0), ('rk4', 1e-6), ('rk4', 1e-9), ('rk8', 1e-8)]
CLIMBS = ('shallow', 'steep')
REACH_TOLERANCE = 1e-6
#: A plan's gamma[0] this far [rad] from the root it is nearest is not that climb.
ROOT_DISTANCE = 0.05


@functools.lru_cache(maxsize=None)
def landscape(v0, horizon, h0, target=None):
    """Return the exact landscape of a case (cached: several tests share one)."""
    return references.exact_landscape(v0, horizon, h0, target=target)


def _status(solution):
    return getattr(solution.status, 'value', str(solution.status))


def contradiction(message, target, horizon):
    """Return why a negative message contradicts itself ('' when it does not)."""
    notes = []
    found = re.search(r'highest reachable ~ (-?[\d.]+) ft', message)
    if found and float(found.group(1)) >= target + 1.0:
        notes.append(f'says the highest is ~{found.group(1)} ft, above the target')
    found = re.search(r'reachable from t_f >= ([\d.e+-]+) s', message)
    if found and float(found.group(1)) < horizon:
        notes.append(f'says reachable from t_f >= {found.group(1)} s, shorter than t_f')
    return '; '.join(notes)


def plan_verdict(solution, exact, target, v0, horizon, h0, climb, accuracy):
    """Return '' when the plan meets the rules (module docstring), else why not."""
    status = _status(solution)
    above = exact['highest'] > target + REACH_TOLERANCE * (1.0 + abs(target))
    if status == 'unresolved':
        return ''
    if status == 'unreachable':
        if above:
            return f'false unreachable: the exact highest is {exact["highest"]:.3f} ft'
        return contradiction(solution.message, target, horizon)
    if status == 'no_such_climb':
        if exact[climb] is not None and above:
            return f'false no_such_climb: the exact {climb} climb starts at {exact[climb]:.10f}'
        return ''
    if status != 'converged':
        return f'status {status}: {solution.message}'
    gamma0, roots, wanted = float(solution.gamma[0]), exact['roots'], exact[climb]
    if not roots or wanted is None:
        return f'converged at {gamma0:.10f}, but the exact landscape has no {climb} root'
    nearest = min(roots, key=lambda root: abs(root - gamma0))
    # Within the plan's own claimed error of the climb asked for, a neighbouring root closer
    # still cannot be told apart at the plan's accuracy (roots 3e-7 rad apart near a fold).
    claimed = 2.0 * solution.error_estimate * (1.0 + np.max(np.abs(solution.gamma)))
    if (nearest != wanted and not abs(gamma0 - wanted) <= claimed
            or abs(gamma0 - wanted) > ROOT_DISTANCE):
        return (f'wrong climb: gamma(0) = {gamma0:.10f}, the exact {climb} one {wanted:.10f} '
                f'(roots {[round(root, 10) for root in roots]}, estimate '
                f'{solution.error_estimate:.3g})')
    exact_path = references.exact_trajectory(wanted, v0, horizon, h0)
    error = references.true_error(solution, exact_path)
    end = exact_path(np.array([horizon]))[0, 0]
    # The reference's own error: near the unstable balance its integration error grows like
    # e^(lambda t); rtol 1e-12 against 1e-13 shows about 7 times the 1e-13 one.
    looser = references.exact_trajectory(wanted, v0, horizon, h0, rtol=1e-12)
    samples = exact_path(solution.t)
    scale = 1.0 + np.max(np.abs(samples), axis=1)
    uncertainty = (abs(end - target) / (1.0 + np.max(np.abs(solution.h)))
                   + 0.5 * float(np.max(np.max(np.abs(looser(solution.t) - samples), axis=1)
                                        / scale)))
    if accuracy:
        if not error <= accuracy * (1.0 + 1e-9) + uncertainty:
            return (f'true error {error:.3g} > accuracy {accuracy:g} (estimate '
                    f'{solution.error_estimate:.3g}, N = {solution.nodes})')
        return ''
    estimate = solution.error_estimate
    if not (estimate > 0.0 and 0.5 <= error / estimate <= 2.0):
        return f'true error {error:.3g} against the estimate {estimate:.3g}'
    return ''


def band_verdict(highest, error, exact):
    """Return '' when a band's or cell's highest is within its claimed error (or inf)."""
    if not math.isfinite(error):
        return ''
    difference = abs(highest - exact['highest'])
    if difference <= error + 1e-9 * (1.0 + abs(exact['highest'])):
        return ''
    return (f'highest {highest:.3f} ft, exact {exact["highest"]:.3f} ft: off by {difference:.4g} '
            f'with a claimed error of {error:.3g}')


def check_plans(target, v0, horizon, h0, modes=MODES, climbs=CLIMBS):
    """Plan every mode and climb; return the list of broken rules (with the calls)."""
    exact = landscape(v0, horizon, h0, target)
    broken = []
    for climb in climbs:
        for scheme, accuracy in modes:
            keywords = {'accuracy': accuracy} if accuracy else {}
            call = (f'solve_climb({target!r}, {v0!r}, {horizon!r}, initial_altitude={h0!r}, '
                    f'climb={climb!r}, scheme={scheme!r}'
                    + (f', accuracy={accuracy!r})' if accuracy else ')'))
            try:
                solution = solve_climb(target, v0, horizon, initial_altitude=h0, climb=climb,
                                       scheme=scheme, **keywords)
                why = plan_verdict(solution, exact, target, v0, horizon, h0, climb, accuracy)
            except ValueError as error:
                why = f'raised {error!r}'
            if why:
                broken.append(f'{call}: {why}')
    return broken


# The reference itself: the issue's numbers.

@pytest.mark.slow
def test_reference_reproduces_the_issue():
    exact = landscape(1020.0, 300.0, 0.0, 100000.0)
    assert exact['highest'] == pytest.approx(274992.0, abs=1.0)
    assert any(abs(root - 1.2462447661) < 1e-9 for root in exact['roots'])
    assert any(abs(root - 1.2508678794) < 1e-9 for root in exact['roots'])
    exact = landscape(1452.9942243698665, 249.18058453918988, 27876.623105298335,
                      -47737.24228356137)
    assert exact['roots'][:2] == pytest.approx([1.1237466660, 1.1352118907], abs=1e-9)
    assert landscape(838.084, 283.074, 10728.8)['highest'] == pytest.approx(221356.0, abs=1.0)
    for v0, highest in ((540.0, 133734.0), (780.0, 204296.0), (1020.0, 274992.0)):
        assert landscape(v0, 300.0, 0.0)['highest'] == pytest.approx(highest, abs=1.0)
    exact = landscape(1202.3140697018223, 176.50534659144833, 11012.784198690135,
                      -49473.5921155257)
    assert exact['shallow'] == pytest.approx(0.9184959833, abs=1e-9)
    exact = landscape(409.43191164754904, 180.80133201166953, 17534.03319618523,
                      38475.79000983738)
    assert exact['highest'] == pytest.approx(81158.0, abs=1.0)
    assert exact['shallow'] == pytest.approx(1.3638556520, abs=1e-9)


def test_reference_locates_a_narrow_peak():
    """Near tan(gamma) = 1 / sin(e3) on a long horizon the fold is a log-like peak."""
    exact = landscape(540.0, 300.0, 0.0, 133000.0)
    left, right = exact['shallow'], exact['steep']
    assert left < exact['fold'] < right
    assert right - left < 1e-9                    # the peak's core: ~7e-10 rad at 133,000 ft
    heights = [references.exact_trajectory(g0, 540.0, 300.0, 0.0)(np.array([300.0]))[0, 0]
               for g0 in (left, exact['fold'], right)]
    # Single marches at rtol 1e-13: slopes ~2e12 ft/rad there, so some 0.01 ft of rounding.
    assert heights == pytest.approx([133000.0, exact['highest'], 133000.0], abs=0.05)


# The issue's cases, as regression tests of the planner.

def test_narrow_peak_is_found():
    assert not check_plans(100000.0, 1020.0, 300.0, 0.0)


def test_narrow_valley_is_found():
    assert not check_plans(-47737.24228356137, 1452.9942243698665, 249.18058453918988,
                           27876.623105298335)


def test_the_shallow_climb_is_not_its_neighbour():
    assert not check_plans(-49473.5921155257, 1202.3140697018223, 176.50534659144833,
                           11012.784198690135, modes=[('rk4', 1e-9), ('euler', 0.0)],
                           climbs=('shallow',))


def test_rk4_meets_its_accuracy_on_few_steps():
    # Its error falls as N^-3.4 from 12 to 96 steps: the estimate from N / 8 alone is 2x short.
    assert not check_plans(-49473.5921155257, 1202.3140697018223, 176.50534659144833,
                           11012.784198690135, modes=[('rk4', 1e-6)], climbs=('shallow',))


def test_a_pilot_grid_verdict_is_not_final():
    assert not check_plans(38475.79000983738, 409.43191164754904, 180.80133201166953,
                           17534.03319618523, modes=[('rk8', 1e-8)], climbs=('shallow',))


def test_a_pilot_grids_unresolved_survey_is_not_the_answer():
    """321 ft/s for 286 s: the rk8 pilot's survey (4 steps of 72 s) is not resolved near 0.566 rad.

    The exact climb is smooth there (DOP853 across the interval: H monotone);
    an accuracy plan doubles such a grid, and its answer, whatever it is, does
    not rest on that interval.
    """
    v0, horizon, h0, target = 320.84445350002073, 286.1541663694825, 11096.746516866784, 85789.8
    pilot = shooting.survey(RK8, PAPER_AIRCRAFT.kernel_constants(), h0, v0, 0.0, horizon, 4)
    low, high = pilot['unresolved_low'], pilot['unresolved_high']
    assert low < high < 0.6
    altitudes = [references.exact_trajectory(g0, v0, horizon, h0)(np.array([horizon]))[0, 0]
                 for g0 in np.linspace(low - 1e-6, high + 1e-6, 9)]
    assert np.all(np.diff(altitudes) > 0.0)
    for climb in CLIMBS:
        solution = solve_climb(target, v0, horizon, initial_altitude=h0, climb=climb,
                               scheme='rk8', accuracy=1e-8)
        named = re.search(r'not resolved in \[([-\d.]+), ([-\d.]+)\]', solution.message)
        assert not (named and float(named.group(1)) < 1.0), solution.message


def test_settled_grids_are_certified_against_a_finer_survey():
    """363 ft/s for 236 s, 179 ft below the top: the root lies 2.4e-12 rad below the fold.

    The exact survey's 12 steps put the root 2.4e-10 rad from where the
    plan's grids agree to 1e-13 rad; a finer survey certifies the plan. The
    climb, shot backward from its final state (where the flight-path angle is
    attracted), is the plan's within its bound, on the rising flank of H below
    the fold, and the other climb lies above it.
    """
    v0, horizon, h0, target = (362.72490553696275, 235.51280082016552, 33100.81690593153,
                               101433.93796222583)
    solution = solve_climb(target, v0, horizon, initial_altitude=h0, scheme='rk8',
                           accuracy=1e-8)
    assert solution.converged, solution.message
    exact, slope = references.backward_climb(target, v0, horizon, h0, solution.gamma[-1],
                                             solution.V[-1])
    assert references.true_error(solution, exact) <= solution.error_estimate <= 1e-8
    assert slope > 0.0
    assert solution.other_climb_gamma0 > solution.gamma[0]


def test_a_bound_near_a_fold_holds_newtons_rounding():
    """435 ft/s for 211 s, 3.6 ft below the top: the steep root 6.5e-10 rad above the fold.

    The residual of the 128 rk8 steps is at its rounding floor (2.7e-12) and
    the plan, one Newton iteration from its 64-step companion prolonged,
    keeps that grid's offset: 1.43e-11 from the exact climb (shot backward),
    where the difference of the two grids plus the update is 1.01e-11.
    """
    v0, horizon, h0, target = (435.3426737191771, 211.48988375987264, 22939.73673484922,
                               100948.56151235955)
    solution = solve_climb(target, v0, horizon, initial_altitude=h0, scheme='rk8',
                           accuracy=1e-10, climb='steep')
    assert solution.converged, solution.message
    exact, slope = references.backward_climb(target, v0, horizon, h0, solution.gamma[-1],
                                             solution.V[-1])
    assert slope < 0.0
    assert references.true_error(solution, exact) <= solution.error_estimate <= 1e-10


def test_an_error_no_grid_can_bound_is_not_met(monkeypatch):
    """A plan whose grids never bound its error says so, rather than printing nan.

    As near a fold narrower than the grids follow (477 ft/s for 250 s, 6 ft
    below the top, rk8 at 1e-6: gamma(0) rounded to a double moves the late
    climb between grids); here every grid's check of rk8's bound fails.
    """
    from climb_planner.numerics import accuracy as module
    monkeypatch.setattr(module, 'checked_estimate', lambda *args: (math.nan, 0))
    solution = solve_climb(35000.0, 960.0, 40.0, scheme='rk8', accuracy=1e-9)
    assert solution.status.value == 'inaccurate' and math.isnan(solution.error_estimate)
    assert 'error against the exact climb is not known' in solution.message
    assert 'nan' not in solution.message


def test_an_accuracy_plans_negative_answer_gives_the_exact_highest():
    """rk8 on its 4-step pilot (62.5 s steps) sees -34143 ft; the exact climb reaches 105136 ft."""
    exact = landscape(500.0, 250.0, 0.0)
    for scheme, accuracy in (('rk8', 1e-8), ('rk4', 1e-6)):
        solution = solve_climb(150000.0, 500.0, 250.0, scheme=scheme, accuracy=accuracy)
        assert solution.status.value == 'unreachable'
        assert solution.highest_reachable == pytest.approx(exact['highest'], rel=1e-8)
        assert f'highest reachable ~ {round(exact["highest"])} ft' in solution.message


@pytest.mark.parametrize('scheme, accuracy', [('euler', 0.0), ('rk8', 1e-8), ('rk4', 1e-9)])
def test_no_negative_answer_at_a_fold_narrower_than_the_steps(scheme, accuracy):
    """300 ft/s for 248 s from 14994 ft: a fold ~1e-15 rad wide, 71239 ft high.

    The exact survey's 13 steps see 70028 ft, the Euler grid's survey finds no
    root representable in doubles beside it. DOP853 from the doubles around
    the fold's gamma(0) goes above the targets (its peak is that narrow), so
    neither is unreachable nor without a climb: the answer must not say so.
    """
    v0, horizon, h0 = 301.4612704073661, 247.65936953635787, 14994.473473953636
    fold = reachable_band(v0, horizon, initial_altitude=h0).gamma0
    gamma0 = [fold]
    for direction in (0.0, 2.0):
        near = fold
        for _ in range(6):
            near = np.nextafter(near, direction)
            gamma0.append(near)
    top = max(references.exact_trajectory(g0, v0, horizon, h0)(np.array([horizon]))[0, 0]
              for g0 in gamma0)
    for target in (70500.0, 71000.0):
        assert top > target
        for climb in CLIMBS:
            keywords = {'accuracy': accuracy} if accuracy else {}
            solution = solve_climb(target, v0, horizon, initial_altitude=h0, climb=climb,
                                   scheme=scheme, **keywords)
            assert _status(solution) not in ('unreachable', 'no_such_climb'), solution.message


@pytest.mark.slow
@pytest.mark.parametrize('v0, horizon, h0, margins', [
    (303.201533189986, 254.09778559555446, 12272.134326455242, (500.0,)),
    (311.8051417951155, 299.6880341341873, 34895.20920676318, (1000.0, 4000.0))])
def test_no_unreachable_below_a_fold_narrower_than_a_double(v0, horizon, h0, margins):
    """Slow flight for 250-300 s: folds narrower than a double's ulp.

    Marched in long doubles (``references.extended_highest``, from the
    reference landscape's fold, the lower of two step counts), climbs reach
    ~69946 ft and ~100542 ft; DOP853 from doubles sees 57752 and 73516 ft, and
    the grids' folds jump by hundreds of feet between doublings (at 312 ft/s
    grids of 60 to 240 steps seem to settle at 90332 +- 5160 ft). A target
    below what the long-double climbs reach is never unreachable.
    """
    fold = landscape(v0, horizon, h0)['fold']
    top = min(references.extended_highest(v0, horizon, h0, fold, steps) for steps in (2000, 4000))
    for margin in margins:
        for scheme, accuracy in (('rk8', 1e-8), ('euler', 0.0)):
            keywords = {'accuracy': accuracy} if accuracy else {}
            solution = solve_climb(top - margin, v0, horizon, initial_altitude=h0,
                                   scheme=scheme, **keywords)
            assert _status(solution) != 'unreachable', solution.message


def test_the_band_is_within_its_error():
    band = reachable_band(838.084, 283.074, initial_altitude=10728.8)
    assert not band_verdict(band.highest, band.error, landscape(838.084, 283.074, 10728.8))


def test_the_envelope_at_300_s():
    # Folds 1e-9 rad wide: each grid's own fold is compared, not H at the coarse grid's.
    cells = envelope([540.0, 780.0, 1020.0], [300.0])
    broken = [band_verdict(cells.highest[i, 0], cells.error[i, 0], landscape(v0, 300.0, 0.0))
              for i, v0 in enumerate((540.0, 780.0, 1020.0))]
    assert not any(broken), broken


@pytest.mark.slow
def test_one_unresolvable_cell_does_not_fail_the_map():
    # The cell (300 ft/s, 300 s) the issue names: its fold does not converge under doubling.
    speeds, horizons = np.linspace(300.0, 1500.0, 6), np.linspace(5.0, 300.0, 6)
    cells = envelope(speeds, horizons)
    assert cells.highest.shape == (6, 6) and np.isfinite(cells.highest).all()
    broken = [band_verdict(cells.highest[i, j], cells.error[i, j],
                           landscape(float(speeds[i]), float(horizons[j]), 0.0))
              for i in range(6) for j in range(6) if horizons[j] >= 240.0]
    assert not any(broken), broken
    assert np.isfinite(cells.error).sum() >= 30


@pytest.mark.slow
def test_beyond_300_s_a_plan_on_another_root_is_not_converged():
    """1300 ft/s for 600 s: H has two dozen roots of 5647.4 ft from -0.89 rad up.

    Newton from the ladder lands on one near -0.84 rad, and the survey of the
    plan's own grid (Euler, 0.3 s steps) puts its shallow climb there too; the
    exact survey's is 1.2169 rad, 4.5e-4 rad from the end of its monotone
    piece. The plan moves 2 rad from it: not certified, so not converged.
    """
    solution = solve_climb(5647.4, 1300.0, 600.0, nodes=2000)
    exact = landscape(1300.0, 600.0, 0.0, 5647.4)
    assert len(exact['roots']) > 10
    assert not plan_verdict(solution, exact, 5647.4, 1300.0, 600.0, 0.0, 'shallow', 0.0)


def test_a_survey_out_of_budget_says_unresolved(monkeypatch):
    from climb_planner.numerics import shooting as module
    monkeypatch.setattr(module, 'MARCH_BUDGET', 36)     # the first samples and three more
    solution = solve_climb(35000.0, 960.0, 40.0)
    assert solution.status.value == 'unresolved' and not solution.converged
    low, high = (float(v) for v in re.search(r'in \[([-\d.e]+), ([-\d.e]+)\] rad within 36 '
                                             r'marches', solution.message).groups())
    assert -math.pi / 2 <= low < high <= math.pi / 2
    assert solution.error_estimate != solution.error_estimate          # nan: no plan claimed
    band = reachable_band(960.0, 40.0)
    assert band.error == math.inf
    cells = envelope([500.0, 960.0], [20.0, 40.0])
    assert np.isinf(cells.error).all() and cells.highest.shape == (2, 2)


def test_an_unresolved_exact_survey_answers_without_the_grids_survey(monkeypatch):
    """Unresolved whatever the plan's grid shows: no survey of 10^4 Euler steps for it.

    Newton misses the unreachable target, and the answer's highest is the
    exact survey's highest seen, not the grid's.
    """
    monkeypatch.setattr(shooting, 'MARCH_BUDGET', 36)
    seen = shooting.survey(RK8, PAPER_AIRCRAFT.kernel_constants(), 0.0, 960.0, 0.0, 40.0,
                           proxy_nodes(40.0), 40000.0)
    assert seen['unresolved_low'] < seen['unresolved_high']
    solution = solve_climb(40000.0, 960.0, 40.0)
    assert solution.status.value == 'unresolved'
    assert solution.highest_reachable == seen['highest']


# The seeded scan over the whole space the docs claim.

def scan_cases(seed, count):
    """Return (target, v0, t_f, h0, kind): in the band, near the fold, above it; long horizons."""
    rng = np.random.default_rng(seed)
    cases = []
    for case in range(count):
        v0 = float(rng.uniform(300.0, 1500.0))
        horizon = float(rng.uniform(200.0, 300.0) if case % 3 == 2 else rng.uniform(5.0, 300.0))
        h0 = float(rng.uniform(0.0, 40000.0))
        exact = landscape(v0, horizon, h0)
        low = exact['lowest'] if math.isfinite(exact['lowest']) else h0 - 60000.0
        width = exact['highest'] - low
        if case % 6 == 5:
            target, kind = exact['highest'] + width * float(rng.uniform(1e-4, 0.2)), 'above'
        elif case % 4 == 3:
            target, kind = exact['highest'] - width * 10.0 ** float(rng.uniform(-6, -2)), 'fold'
        elif case % 4 == 1:
            target, kind = float(rng.uniform(low, min(h0, exact['highest']))), 'descent'
        else:
            target, kind = float(rng.uniform(low, exact['highest'])), 'band'
        cases.append((target, v0, horizon, h0, kind))
    return cases


@pytest.mark.slow
def test_seeded_scan_over_the_whole_space():
    broken = []
    for target, v0, horizon, h0, kind in scan_cases(33, 16):
        broken += [f'[{kind}] {why}' for why in check_plans(target, v0, horizon, h0)]
        band = reachable_band(v0, horizon, initial_altitude=h0)
        why = band_verdict(band.highest, band.error, landscape(v0, horizon, h0))
        if why:
            broken.append(f'reachable_band({v0!r}, {horizon!r}, initial_altitude={h0!r}): {why}')
    assert not broken, f'{len(broken)} broken:\n' + '\n'.join(broken)


def test_public_names():
    assert hasattr(climb_planner, 'solve_climb')

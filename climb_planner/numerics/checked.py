"""The exact climb's survey checked to an accuracy: steps doubled until the fold converges.

A survey (``shooting``) of the exact climb by ``rk8`` marches starts on steps
of at most ``climbs.PROXY_STEP`` s; at its fold (and lowest, when asked) the
altitudes of the 2N- and 4N-step grids' own folds (found again uphill,
``shooting.local_folds``) must show that the error falls (the 2N-to-4N change
at most half the N-to-2N one) and that the N-to-2N change meets the
accuracy; otherwise the steps double. The value reported is the 4N one, its
error bound the 2N-to-4N change (and the fold's rounding).
"""

import math

import numpy as np

from .climbs import proxy_nodes
from .resolve import RESOLVED_HORIZON
from .schemes import RK8
from .shooting import final_altitudes, local_folds, survey

#: Most doublings of a survey's steps.
MAX_DOUBLINGS = 8
#: The fold's rounding is H's spread within this many ulps of its gamma(0).
SPREAD_ULPS = 4
#: A fold given up on when this many doublings running do not halve its change.
STALLED_DOUBLINGS = 2
#: A change this small relative to the scale is rounding: it meets any check.
ROUNDING = 1e-12


def checked_survey(constants, h0, v0, x0, horizon, accuracy, lowest, doublings=MAX_DOUBLINGS,
                   first=None):
    """Survey exact climbs (1-D arrays) to ``accuracy``; return arrays by name.

    ``first``: the survey of the first grid when the caller has it (a plan's
    exact survey, ``climbs.exact_survey``, as floats of one climb, with its
    'nodes').
    Names: those of ``shooting.survey`` on the first grid, with 'highest' (and
    'lowest'), its gamma(0) and rate those of the 4N grid's own fold, followed
    from the first survey's through the doublings (``shooting.local_folds``),
    plus 'error' (the bound) and 'nodes' (N); 'met' False, and 'error' inf,
    where MAX_DOUBLINGS did not bring the error within ``accuracy``, the
    survey did not resolve H (``shooting``), or another fold tops the one
    followed on the last grid (``_confirm``).
    """
    count = h0.shape[0]
    nodes = np.array([proxy_nodes(value) for value in horizon] if first is None else
                     [first['nodes']], dtype=np.int64)
    first_nodes = nodes.copy()
    result = (survey(RK8, constants, h0, v0, x0, horizon, nodes) if first is None else
              {name: np.array([value]) for name, value in first.items() if name != 'nodes'})
    result.update({'error': np.full(count, math.nan), 'met': np.zeros(count, bool)})
    checks = [('highest', 'fold_gamma0', 'highest_rate')] + (
        [('lowest', 'lowest_gamma0', 'lowest_rate')] if lowest else [])
    # Each grid's own fold, found once: a doubling's 2N- and 4N-step grids are the next one's
    # N and 2N. ``coarse`` holds the N grid's height (the first survey's, then the 2N one's
    # of the doubling before), ``middle`` the 2N grid's.
    coarse = {value: result[value].copy() for value, _, _ in checks}
    middle = {value: np.full(count, math.nan) for value, _, _ in checks}
    resolved = np.isnan(result['unresolved_low']) & (horizon <= RESOLVED_HORIZON)
    pending = np.flatnonzero(resolved)
    result['error'][~resolved] = math.inf
    # The N-to-2N change of each climb's last doubling, and its doublings that did not halve it.
    change, stalled = np.full(count, math.inf), np.zeros(count, np.int64)
    for doubling in range(doublings + 1):
        if pending.shape[0] == 0:
            break
        at = (h0[pending], v0[pending], x0[pending], horizon[pending])
        ok, bound = np.ones(pending.shape[0], bool), np.zeros(pending.shape[0])
        largest = np.zeros(pending.shape[0])
        for value, where, rate in checks:
            # Each finer grid's own fold, found again from the coarser one's: at a narrow fold
            # the fold moves between grids, and H at a fixed gamma(0) would drop with it.
            if doubling:
                coarse[value][pending] = middle[value][pending]
                middle[value][pending] = result[value][pending]
            else:
                middle[value][pending] = local_folds(RK8, constants, result[where][pending],
                                                     value == 'highest', *at,
                                                     2 * nodes[pending])[1]
            fine_gamma0, fine, fine_rate = local_folds(RK8, constants, result[where][pending],
                                                       value == 'highest', *at,
                                                       4 * nodes[pending])
            known = middle[value][pending]
            scale = 1.0 + np.maximum(np.abs(h0[pending]), np.abs(fine))
            with np.errstate(invalid='ignore'):         # -inf - -inf: no climb at all
                first, second = np.abs(coarse[value][pending] - known), np.abs(known - fine)
            ok &= ((first <= accuracy * scale) & (second <= 0.5 * first + ROUNDING * scale)
                   | (first <= ROUNDING * scale)) & np.isfinite(fine)
            result[value][pending], result[where][pending] = fine, fine_gamma0
            result[rate][pending] = fine_rate
            bound = np.maximum(bound, second)
            largest = np.maximum(largest, first / scale)
        with np.errstate(invalid='ignore'):
            stalled[pending] = np.where(largest > 0.5 * change[pending], stalled[pending] + 1, 0)
        change[pending] = largest
        # Doublings that do not halve the change twice running: finer steps do not converge.
        store = ok | (stalled[pending] >= STALLED_DOUBLINGS) | (doubling == doublings)
        bound = np.maximum(bound, _rounding_spread(constants, result, checks, pending, at,
                                                   4 * nodes[pending]))
        result['error'][pending[store]] = np.where(ok, bound, math.inf)[store]
        result['met'][pending[store]] = ok[store]
        nodes[pending[~store]] *= 2
        pending = pending[~store]
    _confirm(constants, h0, v0, x0, horizon, nodes, first_nodes, coarse, result, accuracy)
    result['nodes'] = nodes
    return result


def _rounding_spread(constants, result, checks, pending, at, nodes):
    """Return how far H moves [ft] within SPREAD_ULPS of each fold's gamma(0): its rounding.

    At a fold narrower than the rounding of gamma(0) (slopes of 1e15 ft/rad
    beside it), the highest H seen is the highest of that spread, not a
    value known to less.
    """
    spread = np.zeros(pending.shape[0])
    for value, where, _ in checks:
        fold = result[where][pending]
        for side in (-1.0, 1.0):
            near = fold + side * SPREAD_ULPS * np.spacing(np.abs(fold))
            with np.errstate(invalid='ignore'):
                moved = np.abs(final_altitudes(RK8, constants, near, *at, nodes)
                               - result[value][pending])
            spread = np.maximum(spread, np.where(np.isfinite(moved), moved, 0.0))
    return spread


def _confirm(constants, h0, v0, x0, horizon, nodes, first_nodes, coarse, result, accuracy):
    """Survey again the climbs whose steps were doubled, on their last coarse grid.

    The fold followed from the first survey must still be that grid's highest
    (and lowest): where another tops it by more than ``accuracy``, 'met' is
    False and 'error' inf.
    """
    again = np.flatnonzero((nodes > first_nodes) & result['met'])
    if again.shape[0] == 0:
        return
    fields = survey(RK8, constants, h0[again], v0[again], x0[again], horizon[again],
                    nodes[again])
    scale = 1.0 + np.maximum(np.abs(h0[again]), np.abs(result['highest'][again]))
    for value, sign in (('highest', 1.0), ('lowest', -1.0)):
        if value in coarse:
            topped = sign * (fields[value] - coarse[value][again]) > accuracy * scale
            result['met'][again[topped]] = False
            result['error'][again[topped]] = math.inf

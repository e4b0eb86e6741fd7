"""What a climb can reach: the band of final altitudes, the shortest horizon, envelope maps.

All against the exact climb (the ODE), to a relative ``accuracy`` (the plan's
measure: an error in h [ft] over 1 + max(|h0|, |h|)), by surveys of ``rk8``
marches whose steps double until the fold converges (``checked``).
"""

import math
from typing import NamedTuple, Optional, Sequence

import numpy as np

from .checked import checked_survey
from .inputs import check_input
from .model import AircraftParameters, checked_aircraft
from .resolve import RESOLVED_HORIZON
from .rules import positive, real

#: Default relative accuracy of the band, the shortest horizon and envelopes.
DEFAULT_ACCURACY = 1e-6
#: Most doublings of each survey behind an unreachable plan's note (``reachable_from``),
#: and the relative width [s / s] its bracket of horizons closes to: the note prints six
#: digits, rounded up.
NOTE_DOUBLINGS = 1
NOTE_TOLERANCE = 1e-7
#: Most doublings of the check behind an unreachable verdict (``checked_highest``): a fold
#: that has not settled by then is as good as one that never does.
VERDICT_DOUBLINGS = 4
#: The longest horizon [s] a band, an envelope or a shortest-horizon search takes
#: (its surveys' steps grow with it).
MAX_HORIZON = 3600.0
#: ``shortest_horizon`` looks up to this horizon [s] by default ...
SHORTEST_HORIZON_LIMIT = 600.0
#: ... first on horizons this far apart [s], then by Newton's method on t_f
#: (dH/dt_f at the fold is the climb rate there) to HORIZON_TOLERANCE [s].
HORIZON_SPACING = 5.0
HORIZON_TOLERANCE = 1e-9
#: Horizons surveyed in one call of the scan, and most rounds of the Newton search.
SCAN_CHUNK = 8
HORIZON_ROUNDS = 200


class Band(NamedTuple):
    """The final altitudes reachable in a horizon (``reachable_band``)."""

    highest: float          # the highest h(t_f) over gamma(0) [ft]
    gamma0: float           # its gamma(0) [rad]: the fold
    lowest: float           # the lowest h(t_f) over gamma(0) in [-pi/2, pi/2] [ft]
    lowest_gamma0: float    # its gamma(0) [rad]
    error: float            # bound on the error of highest and lowest [ft]
    nodes: int              # the rk8 steps behind it


class Horizon(NamedTuple):
    """The shortest horizon to a target (``shortest_horizon``)."""

    horizon: float          # the least t_f [s] at which the target is reachable; nan: none
    gamma0: float           # gamma(0) [rad] of the only climb there (the fold); nan: none
    limit: float            # the largest t_f [s] looked at


class Envelope(NamedTuple):
    """Highest reachable altitudes over initial speeds x horizons (``envelope``)."""

    speeds: np.ndarray      # V0 [ft/s], shape (S,)
    horizons: np.ndarray    # t_f [s], shape (H,)
    highest: np.ndarray     # [ft], shape (S, H)
    gamma0: np.ndarray      # the fold's gamma(0) [rad], shape (S, H)
    error: np.ndarray       # bound on the error of highest [ft], shape (S, H)
    altitudes: np.ndarray   # targets [ft], shape (A,)
    shortest: np.ndarray    # shortest horizon [s] to each altitude from each speed, (A, S)


def _horizon(name, value):
    value = positive(name, value)
    if value > MAX_HORIZON:
        raise ValueError(f'{name} must be at most {MAX_HORIZON:g} s, got {value!r}')
    return value


def _accuracy(accuracy):
    value = real('accuracy', accuracy)
    if not 0.0 < value < 1.0:
        raise ValueError(f'accuracy must be in (0, 1), got {value!r}')
    return value


def reachable_band(initial_speed: float, horizon: float, *, initial_altitude: float = 0.0,
                   initial_x: float = 0.0, accuracy: float = DEFAULT_ACCURACY,
                   aircraft: Optional[AircraftParameters] = None) -> Band:
    """Return the ``Band`` of final altitudes [ft] reachable in ``horizon`` [s] from V0 [ft/s].

    ``error`` is inf when the accuracy is not met within ``checked.MAX_DOUBLINGS`` doublings
    of the steps, or the survey of h(t_f) over gamma(0) is not resolved
    (``shooting``; beyond RESOLVED_HORIZON s it is not held resolved): the
    band is then not known. Raises ValueError on invalid
    input (the field and its rule).
    """
    fields = checked_survey(
        checked_aircraft(aircraft).kernel_constants(), *(np.array([value]) for value in (
            check_input('initial_altitude', initial_altitude),
            check_input('initial_speed', initial_speed), check_input('initial_x', initial_x),
            _horizon('horizon', horizon))), _accuracy(accuracy), lowest=True)
    return Band(*(float(fields[name][0]) for name in (
        'highest', 'fold_gamma0', 'lowest', 'lowest_gamma0', 'error')), int(fields['nodes'][0]))


def _horizon_search(constants, targets, h0, v0, x0, accuracy, low, high):
    """Shortest horizons in brackets [low, high] [s] (1-D arrays): Newton on t_f, safeguarded.

    The target is out of reach at ``low`` and within it at ``high``; the
    search follows the highest altitude for a climb (target >= h0) and the
    lowest for a descent. Returns (horizon, gamma0).
    """
    climbing = targets >= h0
    count = targets.shape[0]
    horizon, gamma0 = high.copy(), np.full(count, math.nan)
    pending = np.flatnonzero(np.isfinite(high))
    t = 0.5 * (low + high)
    for _ in range(HORIZON_ROUNDS):
        if pending.shape[0] == 0:
            break
        at = t[pending]
        fields = checked_survey(constants, h0[pending], v0[pending], x0[pending], at, accuracy,
                                lowest=bool((~climbing[pending]).any()))
        up = climbing[pending]
        value = np.where(up, fields['highest'], fields['lowest'])
        rate = np.where(up, fields['highest_rate'], fields['lowest_rate'])
        reached = np.where(up, value >= targets[pending], value <= targets[pending])
        high[pending] = np.where(reached, at, high[pending])
        low[pending] = np.where(reached, low[pending], at)
        gamma0[pending] = np.where(up, fields['fold_gamma0'], fields['lowest_gamma0'])
        step = (value - targets[pending]) / rate
        following = at - step
        inside = np.isfinite(following) & (following > low[pending]) & (following < high[pending])
        following = np.where(inside, following, 0.5 * (low[pending] + high[pending]))
        done = (np.abs(following - at) <= HORIZON_TOLERANCE * (1.0 + at)) | (
            high[pending] - low[pending] <= HORIZON_TOLERANCE * (1.0 + at))
        horizon[pending] = np.where(done, np.where(inside, following, high[pending]), at)
        t[pending] = following
        pending = pending[~done]
    return horizon, gamma0


def shortest_horizons(constants, targets, v0, h0, x0, accuracy, limit=SHORTEST_HORIZON_LIMIT):
    """Vectorised ``shortest_horizon`` over 1-D arrays; returns (horizon, gamma0) arrays.

    Horizons HORIZON_SPACING apart are surveyed up to ``limit`` until the
    target is within the band; then ``_horizon_search`` between the last two.
    nan where the target is not reachable up to ``limit``; 0 where it is h0.
    """
    count = targets.shape[0]
    low, high = np.zeros(count), np.full(count, math.nan)
    steps = np.arange(HORIZON_SPACING, limit + HORIZON_SPACING / 2, HORIZON_SPACING)
    if steps.shape[0] == 0 or steps[-1] < limit:
        steps = np.append(steps, limit)
    pending = np.flatnonzero(targets != h0)
    for first in range(0, steps.shape[0], SCAN_CHUNK):
        if pending.shape[0] == 0:
            break
        grid = steps[first:first + SCAN_CHUNK]
        index = np.repeat(pending, grid.shape[0])
        at = np.tile(grid, pending.shape[0])
        fields = checked_survey(constants, h0[index], v0[index], x0[index], at, accuracy,
                                lowest=bool((targets[pending] < h0[pending]).any()))
        up = targets[index] >= h0[index]
        within = np.where(up, fields['highest'] >= targets[index],
                          fields['lowest'] <= targets[index]).reshape(pending.shape[0], -1)
        found = within.any(axis=1)
        where = np.argmax(within, axis=1)
        high[pending[found]] = grid[where[found]]
        low[pending[found]] = np.where(where[found] > 0, grid[np.maximum(where[found] - 1, 0)],
                                       steps[first - 1] if first else 0.0)
        pending = pending[~found]
    horizon, gamma0 = _horizon_search(constants, targets, h0, v0, x0, accuracy, low, high)
    horizon[targets == h0], gamma0[targets == h0] = 0.0, 0.0
    return horizon, gamma0


def shortest_horizon(target_altitude: float, initial_speed: float, *,
                     initial_altitude: float = 0.0, initial_x: float = 0.0,
                     accuracy: float = DEFAULT_ACCURACY,
                     aircraft: Optional[AircraftParameters] = None,
                     limit: float = SHORTEST_HORIZON_LIMIT) -> Horizon:
    """Return the ``Horizon``: the least t_f [s] at which ``target_altitude`` [ft] is reachable.

    From V0 = ``initial_speed`` [ft/s] and h0 = ``initial_altitude`` [ft]: for a
    climb the least t_f whose highest reachable altitude is the target, for a
    descent the least whose lowest is; its gamma(0) [rad] is the one climb
    there. ``horizon`` nan when the target is not reachable up to ``limit`` s.
    """
    limit = _horizon('limit', limit)
    horizon, gamma0 = shortest_horizons(
        checked_aircraft(aircraft).kernel_constants(), *(np.array([value]) for value in (
            check_input('target_altitude', target_altitude),
            check_input('initial_speed', initial_speed),
            check_input('initial_altitude', initial_altitude),
            check_input('initial_x', initial_x))), _accuracy(accuracy), limit)
    return Horizon(float(horizon[0]), float(gamma0[0]), limit)


def checked_highest(problem, accuracy, exact):
    """Return (highest [ft], its gamma(0) [rad], error [ft]) of the exact climb, checked.

    The exact survey's fixed steps can miss the top of a fold narrower than
    they follow (1e-15 rad wide at 250 s from 300 ft/s: 1211 ft short); the
    checked survey (``checked``) doubles its steps, at most VERDICT_DOUBLINGS
    times, until the fold's height settles to ``accuracy``, and says when it
    does not (error inf): an unreachable verdict stands only when the target
    is above highest + error. Settling to the plan's accuracy, not merely to
    the target's margin, is what tells a fold narrower than a double's ulp
    (its height jumps by hundreds of feet between grids, and can lie
    thousands of feet above every grid's) from one the doubles resolve.
    ``exact``, the plan's exact survey, is its first grid's.
    """
    fields = checked_survey(problem.constants, *(np.array([value]) for value in (
        problem.altitude, problem.speed, problem.x0, problem.horizon)), accuracy, lowest=False,
        doublings=VERDICT_DOUBLINGS, first=exact)
    error = float(fields['error'][0]) if fields['met'][0] else math.inf
    return float(fields['highest'][0]), float(fields['fold_gamma0'][0]), error


def reachable_from(problem, exact):
    """Return the unreachable plan's note: the longer horizon [s] that reaches its target.

    Newton's method on t_f from the plan's own horizon, whose exact survey
    ``exact`` gives the highest (for a descent: the lowest) altitude and its
    rate dH/dt_f, safeguarded by the bracket it builds; each step is one
    checked survey of at most NOTE_DOUBLINGS doublings, to NOTE_TOLERANCE,
    so the note costs a few surveys. It looks up to RESOLVED_HORIZON s
    (``resolve``) and says so when that is not enough, or when a horizon on the way is not known to
    DEFAULT_ACCURACY. The horizon is printed rounded up (a horizon rounded
    down can fall short of the target).
    """
    limit = min(SHORTEST_HORIZON_LIMIT, RESOLVED_HORIZON)
    if problem.horizon >= limit:
        return f'horizons beyond {limit:g} s are not searched'
    climbing = problem.target >= problem.altitude
    key = 'highest' if climbing else 'lowest'
    t, value, rate = problem.horizon, exact[key], exact[key + '_rate']
    low, high = t, math.nan
    for _ in range(HORIZON_ROUNDS):
        if t >= limit and not (value >= problem.target if climbing else
                               value <= problem.target):
            return f'not reachable with t_f in [{problem.horizon:g}, {t:g}] s either'
        if value >= problem.target if climbing else value <= problem.target:
            high = t
        else:
            low = t
        if high - low <= NOTE_TOLERANCE * (1.0 + high):
            break
        following = t + (problem.target - value) / rate
        if not (following > low and (math.isnan(high) or following < high)):
            following = 0.5 * (low + high) if math.isfinite(high) else low + HORIZON_SPACING
        t = min(following, limit)
        fields = checked_survey(problem.constants, *(np.array([v]) for v in (
            problem.altitude, problem.speed, problem.x0, t)), DEFAULT_ACCURACY,
            lowest=not climbing, doublings=NOTE_DOUBLINGS)
        if not fields['met'][0]:
            return (f'which longer horizon reaches it is not known: at t_f = {t:.6g} s h(t_f) '
                    'over gamma(0) is not resolved')
        value, rate = float(fields[key][0]), float(fields[key + '_rate'][0])
    digits = 10.0 ** (5 - math.floor(math.log10(high)))
    return f'reachable with a horizon of {math.ceil(high * digits) / digits:.6g} s'


def _grid(name, values):
    array = np.atleast_1d(np.asarray(values, dtype=float))
    if array.ndim != 1 or array.shape[0] == 0:
        raise ValueError(f'{name} must be a non-empty 1-D sequence, got shape {array.shape}')
    for value in array:
        if name == 'horizons':
            _horizon('horizon', value)
        else:
            check_input('initial_speed' if name == 'speeds' else 'target_altitude', value)
    return array


def envelope(speeds: Sequence[float], horizons: Sequence[float], *,
             initial_altitude: float = 0.0, initial_x: float = 0.0,
             accuracy: float = DEFAULT_ACCURACY, altitudes: Sequence[float] = (),
             aircraft: Optional[AircraftParameters] = None) -> Envelope:
    """Map the highest reachable altitude over speeds [ft/s] x horizons [s].

    Returns an ``Envelope``: ``highest``, ``gamma0`` and ``error`` of shape
    (len(speeds), len(horizons)), ``error`` inf in a cell whose accuracy is not
    met or whose survey is not resolved (``reachable_band``); for each of
    ``altitudes`` [ft] the shortest horizon from each speed (nan: not reachable
    within SHORTEST_HORIZON_LIMIT s).
    """
    speeds, horizons = _grid('speeds', speeds), _grid('horizons', horizons)
    altitudes = (_grid('altitudes', altitudes) if np.size(altitudes) else np.empty(0))
    h0 = check_input('initial_altitude', initial_altitude)
    x0 = check_input('initial_x', initial_x)
    accuracy = _accuracy(accuracy)
    constants = checked_aircraft(aircraft).kernel_constants()
    v0, tf = (a.ravel() for a in np.meshgrid(speeds, horizons, indexing='ij'))
    fields = checked_survey(constants, np.full(v0.shape, h0), v0, np.full(v0.shape, x0), tf,
                            accuracy, lowest=False)
    shape = (speeds.shape[0], horizons.shape[0])
    targets, starts = (a.ravel() for a in np.meshgrid(altitudes, speeds, indexing='ij'))
    shortest = shortest_horizons(constants, targets, starts, np.full(targets.shape, h0),
                                 np.full(targets.shape, x0), accuracy)[0]
    return Envelope(speeds, horizons, fields['highest'].reshape(shape),
                    fields['fold_gamma0'].reshape(shape), fields['error'].reshape(shape),
                    altitudes, shortest.reshape(altitudes.shape[0], speeds.shape[0]))

"""h(t_f) as a function of gamma(0): its extrema and the climbs to a target, resolved.

A climb is fixed by gamma(0) alone (h, V, x start where the request says), so
its final altitude is a function ``H(gamma0)``: a forward march of the scheme
(``schemes.march``), whose tangent march gives the slope dH/dgamma0 too. The
kernels here search that function, for many climbs in one call (arrays of
starts, steps and step counts; no Python per climb).

The *survey* resolves H over gamma(0) in [-pi/2, pi/2] the way Chebfun
resolves a function before reading off its roots (``resolve``): it samples H
with its slope, and refines every interval between neighbouring samples until
each is monotone (its cubic Hermite interpolant monotone by Fritsch and
Carlson's test, and the interval at most MONOTONE_WIDTH wide, narrower beyond
LONG_HORIZON: a narrow peak or valley shows as end slopes out of proportion
to the secant, or in one of an interval's parts), a located extremum, flat,
or an edge with climbs that stop being valid (V <= 0: H = -inf). The highest
and lowest H, and the roots of H = target nearest below (the *shallow* climb)
and above (the *steep* one) the fold, each with its monotone piece, are then
read off the samples. A survey that would take more than its budget of
marches reports its first unresolved interval instead.
"""

from concurrent.futures import ThreadPoolExecutor
import math
import os
import threading

import numpy as np

from .resolve import _local_fold, _read_off, _resolve, _root, SAMPLE_COUNT
from .schemes import march
from .._jit import kernel

#: Marches a survey may make (``survey``'s ``budget``; module docstring).
MARCH_BUDGET = 2000
#: Columns of ``survey``'s output: the fold (highest H), the shallow and steep
#: roots, the lowest H, the roots' monotone pieces, the first unresolved
#: interval (nan: resolved) and the marches made.
SURVEY_FIELDS = ('fold_gamma0', 'highest', 'highest_rate', 'shallow', 'steep',
                 'lowest_gamma0', 'lowest', 'lowest_rate', 'shallow_low', 'shallow_high',
                 'steep_low', 'steep_high', 'unresolved_low', 'unresolved_high', 'marches')
#: ``_run``'s path when the states are not asked for.
_NO_PATH = np.empty((4, 0))
#: Steps of a ``survey`` call above which its climbs are split across the cores.
PARALLEL_STEPS = 200_000
_CORES = os.cpu_count() or 1
_pool = None
_pool_lock = threading.Lock()
#: Modes of ``_run``, and the columns of its ``inputs``.
SURVEY, ROOTS, FINALS, FOLDS = 0, 1, 2, 3
_H0, _V0, _X0, _D, _NODES, _TARGET, _LOW, _HIGH, _RISING, _GAMMA0 = range(10)
_INPUTS = 10


@kernel
def _run(mode, scheme, inputs, constants, budget, path, out):
    """Run the searches of ``mode`` for every climb p (a row of ``inputs``).

    SURVEY: ``out[p]`` by SURVEY_FIELDS (nan where none), within ``budget``
    marches; ROOTS: ``out[p, 0]`` the root of H = target in [low, high] from
    gamma0 (``_root``); FINALS: ``out[p, :3]`` the march from gamma0, its
    states into ``path`` when it has nodes + 1 columns; FOLDS: ``out[p, :3]``
    the extremum (a maximum where rising, else a minimum) found uphill from
    gamma0 (``_local_fold``). The one kernel of
    every search: each kernel that calls ``march`` compiles it again.
    """
    capacity = budget + SAMPLE_COUNT + 2 if mode == SURVEY else 1
    g, hv, sv, rv = (np.empty(capacity), np.empty(capacity), np.empty(capacity),
                     np.empty(capacity))
    state = np.empty(capacity, np.int64)
    no_path = np.empty((4, 0))
    # ``march``'s slope flag as variables: a literal True or False would compile it twice more.
    tangent = inputs.shape[1] == _INPUTS
    plain = not tangent
    for p in range(inputs.shape[0]):
        h0, v0, x0, d = inputs[p, _H0], inputs[p, _V0], inputs[p, _X0], inputs[p, _D]
        nodes, target = int(inputs[p, _NODES]), inputs[p, _TARGET]
        if mode == FINALS:
            out[p, 0], out[p, 1], out[p, 2] = march(scheme, inputs[p, _GAMMA0], h0, v0, x0, d,
                                                    nodes, constants, plain, path)
            continue
        if mode == FOLDS:
            out[p, 0], out[p, 1], out[p, 2] = _local_fold(
                scheme, h0, v0, x0, d, nodes, constants, inputs[p, _GAMMA0],
                1.0 if inputs[p, _RISING] > 0.0 else -1.0, no_path, tangent)
            continue
        if mode == ROOTS:
            out[p, 0] = _root(scheme, h0, v0, x0, d, nodes, constants, target, inputs[p, _LOW],
                              inputs[p, _HIGH], inputs[p, _RISING] > 0.0, inputs[p, _GAMMA0],
                              no_path, tangent)
            continue
        count, _tolerance, marches, low, high = _resolve(
            scheme, h0, v0, x0, d, nodes, constants, budget, no_path, tangent, g, hv, sv, rv,
            state)
        failed_low, failed_high = _read_off(scheme, h0, v0, x0, d, nodes, constants, target,
                                            count, g, hv, sv, rv, state, no_path, tangent, out[p])
        if math.isnan(low):                 # resolved, but a root not representable
            low, high = failed_low, failed_high
        out[p, 12], out[p, 13], out[p, 14] = low, high, marches


def _pool_executor():
    """Return the threads that share a large survey (the kernels release the GIL)."""
    global _pool
    with _pool_lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(max_workers=_CORES,
                                       thread_name_prefix='climb_planner-survey')
        return _pool


def _call(mode, scheme, constants, h0, v0, x0, horizon, nodes, target=math.nan, low=math.nan,
          high=math.nan, rising=False, gamma0=math.nan, path=None):
    """Broadcast the arguments into ``_run``'s inputs and run it; return (out, shape).

    One climb (scalars, or arrays of one element) goes in as one row without
    numpy's broadcasting, which costs more than the marches of a short climb;
    more go through ``_many``.
    """
    given = (h0, v0, x0, horizon, nodes, target, low, high, rising, gamma0)
    path = _NO_PATH if path is None else path
    budget = MARCH_BUDGET                   # read at each call: a test may lower it
    shape = ()
    if not all(isinstance(a, (float, int)) for a in given):
        given = [a if isinstance(a, (float, int)) else np.asarray(a, float) for a in given]
        arrays = [a for a in given if isinstance(a, np.ndarray)]
        if not all(a.size == 1 for a in arrays):
            return _many(mode, scheme, constants, given, arrays, budget, path)
        shape = max((a.shape for a in arrays), key=len)
        given = [a.item() if isinstance(a, np.ndarray) else a for a in given]
    row = list(given)
    row[_D] /= row[_NODES]                                  # the horizon column holds d
    out = np.empty((1, len(SURVEY_FIELDS)))
    _run(mode, scheme, np.array([row], dtype=float), constants, budget, path, out)
    return out, shape


def _many(mode, scheme, constants, given, arrays, budget, path):
    """Run ``_run`` on the broadcast of ``given`` (scalars and ``arrays``); return (out, shape).

    A large survey is split across the cores (the result does not depend on it).
    """
    shape = np.broadcast_shapes(*(a.shape for a in arrays))
    inputs = np.empty(shape + (_INPUTS,))
    for k, column in enumerate(given):
        inputs[..., k] = column
    inputs = inputs.reshape(-1, _INPUTS)
    inputs[:, _D] /= inputs[:, _NODES]                      # the horizon column holds d
    out = np.empty((inputs.shape[0], len(SURVEY_FIELDS)))
    workers = min(_CORES, inputs.shape[0])
    if (mode not in (SURVEY, FOLDS) or workers < 2
            or float(inputs[:, _NODES].sum()) * SAMPLE_COUNT < PARALLEL_STEPS):
        _run(mode, scheme, inputs, constants, budget, path, out)
        return out, shape
    bounds = np.linspace(0, inputs.shape[0], workers + 1).astype(int)
    futures = [_pool_executor().submit(_run, mode, scheme, inputs[start:end], constants, budget,
                                       path, out[start:end])
               for start, end in zip(bounds[:-1], bounds[1:])]
    for future in futures:
        future.result()
    return out, shape


def survey(scheme, constants, h0, v0, x0, horizon, nodes, target=math.nan):
    """Survey the climbs given by arrays (or scalars) of start, horizon [s] and steps.

    Returns
    -------
    dict of ndarray
        By SURVEY_FIELDS, each of the broadcast shape: the fold's gamma(0)
        [rad], H [ft] and climb rate V sin(gamma) at t_f [ft/s] (dH/dt_f of
        the highest altitude); the shallow and steep roots of H = ``target``
        [rad] (nan: none, or no target) and their monotone pieces [rad]; the
        lowest H's gamma(0), H and rate; the first interval [rad] the survey
        could not resolve within MARCH_BUDGET marches, or else a bracket of
        the target with no root representable in doubles (nan: none), and
        the marches made. Floats for one climb given as scalars.
    """
    out, shape = _call(SURVEY, scheme, constants, h0, v0, x0, horizon, nodes, target)
    if not shape:
        return dict(zip(SURVEY_FIELDS, out[0].tolist()))
    return {name: out[:, k].reshape(shape) for k, name in enumerate(SURVEY_FIELDS)}


def roots_in(scheme, constants, h0, v0, x0, horizon, nodes, target, low, high, rising, guess):
    """Return the roots of H = target in brackets [low, high] [rad], from ``guess`` [rad].

    H - target < 0 at ``low`` where ``rising``, at ``high`` elsewhere (arrays
    or scalars, broadcast); nan where the bracket holds no root.
    """
    out, shape = _call(ROOTS, scheme, constants, h0, v0, x0, horizon, nodes, target, low, high,
                       rising, guess)
    return out[:, 0].reshape(shape)


def final_altitudes(scheme, constants, gamma0, h0, v0, x0, horizon, nodes):
    """Return H [ft] of the climbs from gamma(0) [rad] (arrays or scalars, broadcast)."""
    out, shape = _call(FINALS, scheme, constants, h0, v0, x0, horizon, nodes, gamma0=gamma0)
    return out[:, 0].reshape(shape)


def local_folds(scheme, constants, gamma0, highest, h0, v0, x0, horizon, nodes):
    """Return (gamma0 [rad], H [ft], rate [ft/s]) of the extremum found uphill from gamma0.

    The highest nearby where ``highest``, else the lowest (arrays or scalars,
    broadcast): a fold of one grid found again on another.
    """
    out, shape = _call(FOLDS, scheme, constants, h0, v0, x0, horizon, nodes, rising=highest,
                       gamma0=gamma0)
    return tuple(out[:, k].reshape(shape) for k in range(3))


def march_path(scheme, constants, gamma0, h0, v0, x0, horizon, nodes):
    """Return the states (4, nodes + 1) of the climb from gamma(0) [rad], and H [ft]."""
    path = np.empty((4, nodes + 1))
    out, _ = _call(FINALS, scheme, constants, h0, v0, x0, horizon, nodes, gamma0=gamma0,
                   path=path)
    return path, float(out[0, 0])

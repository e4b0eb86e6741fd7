"""h(t_f) as a function of gamma(0): its highest and lowest values and the climbs to a target.

A climb is fixed by gamma(0) alone (h, V, x start where the request says), so
its final altitude is a function ``H(gamma0)``: a forward march of the scheme
(``schemes.march``). The kernels here search that function, for many climbs in
one call (arrays of starts, steps and step counts; no Python per climb):

- the *fold*, the highest H over gamma(0) in [-pi/2, pi/2] (``lowest``: the
  lowest): every local maximum of SAMPLE_COUNT samples, spaced pi / 32 (0.098
  rad), refined to the zero of dH/dgamma0 (the tangent march) between its
  neighbours by regula falsi (Illinois), and the best of them. A peak and a
  valley both narrower than the spacing can be missed;
- the *roots* of H = target nearest below (the shallow climb) and above (the
  steep climb) the fold: bracketed by the samples, found by Newton's method on
  the tangent march kept inside the bracket (bisection when a step leaves it).

A march that stops being valid (V <= 0) counts as H = -inf.
"""

from concurrent.futures import ThreadPoolExecutor
import math
import os
import threading

import numpy as np

from .schemes import march
from .._jit import kernel

#: H is sampled at gamma(0) = -pi/2 + j pi / (SAMPLE_COUNT - 1) [rad], j = 0..SAMPLE_COUNT - 1.
SAMPLE_COUNT = 33
SAMPLE_SPACING = math.pi / (SAMPLE_COUNT - 1)
SAMPLES = -0.5 * math.pi + np.arange(SAMPLE_COUNT) * SAMPLE_SPACING
#: A root is found to this [rad], a fold to FOLD_TOLERANCE (H is flat there) ...
ROOT_TOLERANCE = 1e-12
FOLD_TOLERANCE = 1e-10
#: ... in at most this many rounds. A bracket that closes with H - target
#: beyond ROOT_RESIDUAL (1 + |target|) [ft] held no root.
MAX_ROUNDS = 100
ROOT_RESIDUAL = 1e-6
#: Columns of ``survey``'s output.
SURVEY_FIELDS = ('fold_gamma0', 'highest', 'highest_rate', 'shallow', 'steep',
                 'lowest_gamma0', 'lowest', 'lowest_rate')
#: ``_run``'s path when the states are not asked for.
_NO_PATH = np.empty((4, 0))
#: Steps of a ``survey`` call above which its climbs are split across the cores.
PARALLEL_STEPS = 200_000
_CORES = os.cpu_count() or 1
_pool = None
_pool_lock = threading.Lock()

# ``_fold``, ``_peak`` and ``_nearest_root`` have one caller each: IR-inlined into it, they
# are compiled with it (a cold start compiles ~0.2 s less), and run as fast.


@kernel(inline=True)
def _fold(scheme, h0, v0, x0, d, nodes, constants, values, sign, no_path, tangent):
    """Return (gamma0, H, rate) where sign H is largest, from the samples ``values`` of H.

    Every local maximum of the samples (of sign H) is refined (``_peak``): a
    narrow peak between two samples (a climb that loops) shows as one at a
    neighbouring sample, and may top the best sample once refined.
    """
    gamma0, value, rate = math.nan, -math.inf, math.nan
    for j in range(SAMPLE_COUNT):
        here = sign * values[j]
        if not math.isfinite(here):
            continue
        higher_left = j > 0 and sign * values[j - 1] > here
        higher_right = j < SAMPLE_COUNT - 1 and sign * values[j + 1] > here
        if higher_left or higher_right:
            continue
        g, h, r = _peak(scheme, h0, v0, x0, d, nodes, constants, j, sign, no_path, tangent)
        if math.isfinite(h) and (not math.isfinite(value) or sign * h > sign * value):
            gamma0, value, rate = g, h, r
    return gamma0, value, rate


@kernel(inline=True)
def _peak(scheme, h0, v0, x0, d, nodes, constants, best, sign, no_path, tangent):
    """Refine the local maximum of sign H at sample ``best``: (gamma0, H, rate).

    The zero of the slope between the sample's neighbours (regula falsi,
    Illinois); without a change of the slope's sign there, the best point seen.
    """
    low, high = max(best - 1, 0), min(best + 1, SAMPLE_COUNT - 1)
    a = -0.5 * math.pi + low * SAMPLE_SPACING
    c = -0.5 * math.pi + best * SAMPLE_SPACING
    b = -0.5 * math.pi + high * SAMPLE_SPACING
    ha, sa, ra = march(scheme, a, h0, v0, x0, d, nodes, constants, tangent, no_path)
    hc, sc, rc = march(scheme, c, h0, v0, x0, d, nodes, constants, tangent, no_path)
    hb, sb, rb = march(scheme, b, h0, v0, x0, d, nodes, constants, tangent, no_path)
    sa, sb, sc = sign * sa, sign * sb, sign * sc
    # Without a change of the slope's sign in the bracket: the best point seen.
    gamma0, value, rate = c, hc, rc
    if math.isfinite(ha) and sign * ha > sign * value:
        gamma0, value, rate = a, ha, ra
    if math.isfinite(hb) and sign * hb > sign * value:
        gamma0, value, rate = b, hb, rb
    if sc > 0.0:
        a, sa = c, sc
    else:
        b, sb = c, sc
    if not (sa > 0.0 and sb < 0.0):
        return gamma0, value, rate
    kept = 0                                # Illinois: which end stayed last round
    for _ in range(MAX_ROUNDS):
        x = b - sb * (b - a) / (sb - sa)
        if not (a < x < b):
            x = 0.5 * (a + b)
        hx, sx, rx = march(scheme, x, h0, v0, x0, d, nodes, constants, tangent, no_path)
        gamma0, value, rate = x, hx, rx
        sx *= sign
        if not math.isfinite(sx) or sx == 0.0:
            break
        if sx > 0.0:
            a, sa = x, sx
            if kept > 0:
                sb *= 0.5
            kept = 1
        else:
            b, sb = x, sx
            if kept < 0:
                sa *= 0.5
            kept = -1
        if b - a <= FOLD_TOLERANCE:
            break
    return gamma0, value, rate


@kernel
def _root(scheme, h0, v0, x0, d, nodes, constants, target, low, high, rising, x, no_path,
          tangent):
    """Return the root of H = target in [low, high] by Newton from x, kept in the bracket.

    H - target < 0 at ``low`` when ``rising``, at ``high`` otherwise. A step
    that leaves the bracket is replaced by bisection. Newton stops when its
    step is within ROOT_TOLERANCE, or when its quadratic convergence predicts
    the next step is (``step^3 / previous^2``). nan when the bracket closes on
    a point that is not a root (H - target beyond ROOT_RESIDUAL of 1 + |target|):
    the bracket had no sign change.
    """
    previous = 0.0                          # the last Newton step (0: none)
    for _ in range(MAX_ROUNDS):
        h, slope, _rate = march(scheme, x, h0, v0, x0, d, nodes, constants, tangent, no_path)
        f = h - target
        if f == 0.0:
            return x
        if (not f >= 0.0) == rising:        # a march that fails counts as below the target
            low = x
        else:
            high = x
        following = x - f / slope
        newton = low < following < high
        if not newton:
            following = 0.5 * (low + high)
        step = abs(following - x)
        if newton and (step <= ROOT_TOLERANCE or step ** 3 <= ROOT_TOLERANCE * previous ** 2):
            return following
        if high - low <= ROOT_TOLERANCE:
            return x if abs(f) <= ROOT_RESIDUAL * (1.0 + abs(target)) else math.nan
        previous = step if newton else 0.0
        x = following
    return math.nan


@kernel(inline=True)
def _nearest_root(scheme, h0, v0, x0, d, nodes, constants, values, fold_gamma0, fold_value,
                  target, above, no_path, tangent):
    """Return the root of H = target nearest above (or below) the fold; nan when none.

    Bracket: the sample nearest the fold on that side where H < target, and
    its neighbour towards the fold (or the fold itself).
    """
    if not fold_value >= target:
        return math.nan
    outer = -1
    for i in range(SAMPLE_COUNT):
        j = i if above else SAMPLE_COUNT - 1 - i
        gamma = -0.5 * math.pi + j * SAMPLE_SPACING
        if (gamma > fold_gamma0 if above else gamma < fold_gamma0) and not values[j] >= target:
            outer = j
            break
    if outer < 0:
        return math.nan
    far = -0.5 * math.pi + outer * SAMPLE_SPACING
    near = -0.5 * math.pi + (outer - 1 if above else outer + 1) * SAMPLE_SPACING
    if (near <= fold_gamma0) if above else (near >= fold_gamma0):
        near = fold_gamma0
    low, high = (near, far) if above else (far, near)
    return _root(scheme, h0, v0, x0, d, nodes, constants, target, low, high, not above,
                 0.5 * (low + high), no_path, tangent)


#: Modes of ``_run``, and the columns of its ``inputs``.
SURVEY, ROOTS, FINALS = 0, 1, 2
_H0, _V0, _X0, _D, _NODES, _TARGET, _LOW, _HIGH, _RISING, _GAMMA0 = range(10)
_INPUTS = 10


@kernel
def _run(mode, scheme, inputs, constants, lowest, path, out):
    """Run the searches of ``mode`` for every climb p (a row of ``inputs``).

    SURVEY: ``out[p]`` by SURVEY_FIELDS (nan where not asked for or none);
    ROOTS: ``out[p, 0]`` the root of H = target in [low, high] from gamma0
    (``_root``); FINALS: ``out[p, :3]`` the march from gamma0, its states into
    ``path`` when it has nodes + 1 columns. The one kernel of every search:
    each kernel that calls ``march`` compiles it again.
    """
    values = np.empty(SAMPLE_COUNT)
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
        if mode == ROOTS:
            out[p, 0] = _root(scheme, h0, v0, x0, d, nodes, constants, target, inputs[p, _LOW],
                              inputs[p, _HIGH], inputs[p, _RISING] > 0.0, inputs[p, _GAMMA0],
                              no_path, tangent)
            continue
        for j in range(SAMPLE_COUNT):
            values[j] = march(scheme, -0.5 * math.pi + j * SAMPLE_SPACING, h0, v0, x0, d, nodes,
                              constants, plain, no_path)[0]
        for column in range(3, out.shape[1]):
            out[p, column] = math.nan
        for way in range(2 if lowest else 1):
            sign = 1.0 if way == 0 else -1.0
            gamma0, value, rate = _fold(scheme, h0, v0, x0, d, nodes, constants, values, sign,
                                        no_path, tangent)
            out[p, 5 * way], out[p, 5 * way + 1], out[p, 5 * way + 2] = gamma0, value, rate
            if way == 0 and math.isfinite(target):
                for above in range(2):
                    out[p, 3 + above] = _nearest_root(scheme, h0, v0, x0, d, nodes, constants,
                                                      values, gamma0, value, target, above == 1,
                                                      no_path, tangent)


def _pool_executor():
    """Return the threads that share a large survey (the kernels release the GIL)."""
    global _pool
    with _pool_lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(max_workers=_CORES,
                                       thread_name_prefix='climb_planner-survey')
        return _pool


def _call(mode, scheme, constants, h0, v0, x0, horizon, nodes, target=math.nan, low=math.nan,
          high=math.nan, rising=False, gamma0=math.nan, lowest=False, path=None):
    """Broadcast the arguments into ``_run``'s inputs and run it; return (out, shape).

    One climb (a plan's) goes straight in; a large survey is split across the
    cores (the result does not depend on it).
    """
    given = (h0, v0, x0, horizon, nodes, target, low, high, rising, gamma0)
    path = _NO_PATH if path is None else path
    if all(isinstance(a, (float, int)) for a in given):
        inputs = np.array([(h0, v0, x0, horizon / nodes) + given[4:]], dtype=float)
        out = np.empty((1, len(SURVEY_FIELDS)))
        _run(mode, scheme, inputs, constants, lowest, path, out)
        return out, ()
    columns = np.broadcast_arrays(*(np.asarray(a, float) for a in given))
    shape = columns[0].shape
    inputs = np.empty((columns[0].size, _INPUTS))
    for k, column in enumerate(columns):
        inputs[:, k] = column.ravel()
    inputs[:, _D] = inputs[:, _D] / inputs[:, _NODES]       # the horizon column holds d
    out = np.empty((inputs.shape[0], len(SURVEY_FIELDS)))
    workers = min(_CORES, inputs.shape[0])
    if (mode != SURVEY or workers < 2
            or float(inputs[:, _NODES].sum()) * SAMPLE_COUNT < PARALLEL_STEPS):
        _run(mode, scheme, inputs, constants, lowest, path, out)
        return out, shape
    bounds = np.linspace(0, inputs.shape[0], workers + 1).astype(int)
    futures = [_pool_executor().submit(_run, mode, scheme, inputs[start:end], constants, lowest,
                                       path, out[start:end])
               for start, end in zip(bounds[:-1], bounds[1:])]
    for future in futures:
        future.result()
    return out, shape


def survey(scheme, constants, h0, v0, x0, horizon, nodes, target=math.nan, lowest=False):
    """Survey the climbs given by arrays (or scalars) of start, horizon [s] and steps.

    Returns
    -------
    dict of ndarray
        By SURVEY_FIELDS, each of the broadcast shape: the fold's gamma(0)
        [rad], H [ft] and climb rate V sin(gamma) at t_f [ft/s] (dH/dt_f of
        the highest altitude); the shallow and steep roots of H = ``target``
        [rad] (nan: none, or no target); the lowest H's gamma(0), H and rate
        when ``lowest`` (else nan). Floats for one climb given as scalars.
    """
    out, shape = _call(SURVEY, scheme, constants, h0, v0, x0, horizon, nodes, target,
                       lowest=lowest)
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


def march_path(scheme, constants, gamma0, h0, v0, x0, horizon, nodes):
    """Return the states (4, nodes + 1) of the climb from gamma(0) [rad], and H [ft]."""
    path = np.empty((4, nodes + 1))
    out, _ = _call(FINALS, scheme, constants, h0, v0, x0, horizon, nodes, gamma0=gamma0,
                   path=path)
    return path, float(out[0, 0])

"""The resolved survey of H(gamma0) = h(t_f) over [-pi/2, pi/2], and the root finder.

The kernels ``shooting`` runs for every climb of a survey: ``_resolve``
samples H and its slope (tangent marches) and refines until every interval
between neighbouring samples is monotone, a located extremum, flat or an edge
(``shooting``; docs/method.md, "The survey, resolved"); ``_read_off`` reads
the fold, the lowest H and the roots nearest the fold, with their monotone
pieces, off the samples; ``_root`` finds a root of H = target inside a bracket.
"""

import math

from .schemes import march
from .._jit import kernel

#: The survey's first samples: gamma(0) = -pi/2 + j pi / (SAMPLE_COUNT - 1) [rad].
SAMPLE_COUNT = 33
SAMPLE_SPACING = math.pi / (SAMPLE_COUNT - 1)
#: The survey's resolution in H, relative to its scale (module docstring).
RESOLUTION = 1e-10
#: Fritsch and Carlson's bound on alpha^2 + beta^2 for a monotone cubic Hermite interpolant.
MONOTONE_RADIUS = 9.0
#: A monotone interval is at most this wide [rad] ...
MONOTONE_WIDTH = SAMPLE_SPACING * (1.0 + 1e-9)
#: ... and beyond this horizon [s] narrower in proportion (pi / 96 at 300 s): the
#: features of H near the unstable flight-path angle narrow as t_f grows, and a
#: pair of extrema inside an interval then shows in one of its parts.
LONG_HORIZON = 100.0
#: The longest horizon [s] whose surveys are held resolved (checked against an
#: independent reference, ``test/test_exact_scan.py``); beyond it features
#: narrower than the samples can be missed, and what rests on a survey says so.
RESOLVED_HORIZON = 300.0
#: An edge between valid and invalid climbs is resolved this narrow [rad].
EDGE_WIDTH = 1e-9
#: The first step [rad, relative to 1 + |gamma0|] of ``_local_fold``'s search uphill.
FOLD_STEP = 1e-8
#: A root is found to this [rad] in at most MAX_ROUNDS rounds. A bracket that
#: closes with H - target beyond ROOT_RESIDUAL (1 + |target|) [ft] held no root.
ROOT_TOLERANCE = 1e-12
MAX_ROUNDS = 100
ROOT_RESIDUAL = 1e-6
#: What an interval between neighbouring samples is (module docstring).
_PENDING, _MONOTONE, _EXTREMUM, _FLAT, _EDGE = range(5)


@kernel(inline=True)
def _insert(count, after, gamma0, value, slope, rate, g, hv, sv, rv, state):
    """Insert a sample after index ``after`` of the sorted samples; return the new count.

    Both intervals it splits into are pending.
    """
    for k in range(count, after + 1, -1):
        g[k], hv[k], sv[k], rv[k], state[k] = g[k - 1], hv[k - 1], sv[k - 1], rv[k - 1], \
            state[k - 1]
    g[after + 1], hv[after + 1], sv[after + 1], rv[after + 1] = gamma0, value, slope, rate
    state[after] = _PENDING
    state[after + 1] = _PENDING
    return count + 1


@kernel(inline=True)
def _extremum(scheme, h0, v0, x0, d, nodes, constants, a, b, ha, hb, sa, sb, ra, rb,
              tolerance, marches, no_path, tangent):
    """Locate the zero of the slope in [a, b] (sa, sb of opposite signs) to ``tolerance`` in H.

    Regula falsi (Illinois), bisecting when three rounds have not halved the
    bracket. Returns (gamma0, H, slope, rate) of the bracket's two ends and the
    marches made (at most ``marches``); both ends the same point when a march
    inside is not valid.
    """
    wa, wb = sa, sb                         # the Illinois weights of the ends
    kept, rounds, width = 0, 0, b - a
    used = 0
    while used < marches and (b - a) * max(abs(sa), abs(sb)) > tolerance:
        x = b - wb * (b - a) / (wb - wa)
        rounds += 1
        if rounds % 3 == 0:
            if b - a > 0.5 * width:
                x = 0.5 * (a + b)
            width = b - a
        if not (a < x < b):
            x = 0.5 * (a + b)
            if not (a < x < b):
                break
        hx, sx, rx = march(scheme, x, h0, v0, x0, d, nodes, constants, tangent, no_path)
        used += 1
        if not (math.isfinite(hx) and math.isfinite(sx)):
            return x, hx, sx, rx, x, hx, sx, rx, used
        if sx == 0.0:
            return x, hx, sx, rx, x, hx, sx, rx, used
        if (sx > 0.0) == (sa > 0.0):
            a, sa, ha, ra, wa = x, sx, hx, rx, sx
            if kept > 0:
                wb *= 0.5
            kept = 1
        else:
            b, sb, hb, rb, wb = x, sx, hx, rx, sx
            if kept < 0:
                wa *= 0.5
            kept = -1
    return a, ha, sa, ra, b, hb, sb, rb, used


@kernel(inline=True)
def _local_fold(scheme, h0, v0, x0, d, nodes, constants, gamma0, sign, no_path, tangent):
    """Return (gamma0, H, rate) of the extremum of sign H nearest ``gamma0``, uphill from it.

    Steps uphill from ``gamma0`` growing fourfold from FOLD_STEP until the
    slope turns, then ``_extremum`` in that bracket: a fold located on one
    grid, found again on a finer one (where it has moved, by the grids' error).
    """
    ha, sa, ra = march(scheme, gamma0, h0, v0, x0, d, nodes, constants, tangent, no_path)
    if not (math.isfinite(ha) and math.isfinite(sa)) or sa == 0.0:
        return gamma0, ha, ra
    up = 1.0 if sign * sa > 0.0 else -1.0
    a, step = gamma0, FOLD_STEP * (1.0 + abs(gamma0))
    for _ in range(MAX_ROUNDS):
        b = min(max(a + up * step, -0.5 * math.pi), 0.5 * math.pi)
        if b == a:
            return a, ha, ra
        hb, sb, rb = march(scheme, b, h0, v0, x0, d, nodes, constants, tangent, no_path)
        if not (math.isfinite(hb) and math.isfinite(sb)):
            return a, ha, ra
        if sign * sb * up <= 0.0:
            break
        a, ha, sa, ra = b, hb, sb, rb
        step *= 4.0
    else:
        return a, ha, ra
    if sb == 0.0:
        return b, hb, rb
    tolerance = RESOLUTION * (1.0 + max(abs(h0), abs(ha)))
    if up < 0.0:
        a, b, ha, hb, sa, sb, ra, rb = b, a, hb, ha, sb, sa, rb, ra
    lo, hlo, _slo, rlo, hi, hhi, _shi, rhi, _used = _extremum(
        scheme, h0, v0, x0, d, nodes, constants, a, b, ha, hb, sa, sb, ra, rb, tolerance,
        MAX_ROUNDS, no_path, tangent)
    if math.isfinite(hhi) and not sign * hlo >= sign * hhi:
        return hi, hhi, rhi
    return lo, hlo, rlo


@kernel(inline=True)
def _judge(ha, hb, sa, sb, width, tolerance, widest):
    """Return what the interval with these ends is, or _PENDING: it needs a sample inside."""
    finite_a, finite_b = math.isfinite(ha), math.isfinite(hb)
    if not (finite_a or finite_b):
        return _EDGE
    if not (finite_a and finite_b):
        slope = sa if finite_a else sb
        return _EDGE if width <= EDGE_WIDTH or abs(slope) * width <= tolerance else _PENDING
    steepest = max(abs(sa), abs(sb)) * width
    if (sa > 0.0 and sb < 0.0) or (sa < 0.0 and sb > 0.0):
        return _EXTREMUM if steepest <= tolerance else _PENDING
    if abs(hb - ha) <= tolerance and steepest <= tolerance:
        return _FLAT
    secant = (hb - ha) / width
    if secant == 0.0 or sa * secant < 0.0 or sb * secant < 0.0:
        return _PENDING
    alpha, beta = sa / secant, sb / secant
    return (_MONOTONE if alpha * alpha + beta * beta <= MONOTONE_RADIUS
            and width <= widest else _PENDING)


@kernel(inline=True)
def _resolve(scheme, h0, v0, x0, d, nodes, constants, budget, no_path, tangent, g, hv, sv, rv,
             state):
    """Sample and refine H until every interval is resolved (module docstring).

    Returns (samples, resolution [ft], marches, first unresolved interval's
    ends or nan).
    """
    count = SAMPLE_COUNT
    scale = abs(h0)
    for j in range(count):
        g[j] = -0.5 * math.pi + j * SAMPLE_SPACING
        hv[j], sv[j], rv[j] = march(scheme, g[j], h0, v0, x0, d, nodes, constants, tangent,
                                    no_path)
        state[j] = _PENDING
        if math.isfinite(hv[j]):
            scale = max(scale, abs(hv[j]))
    tolerance = RESOLUTION * (1.0 + scale)
    widest = MONOTONE_WIDTH * min(1.0, LONG_HORIZON / (d * nodes))
    marches = count
    i = 0
    while i < count - 1:
        if state[i] != _PENDING:
            i += 1
            continue
        a, b = g[i], g[i + 1]
        verdict = _judge(hv[i], hv[i + 1], sv[i], sv[i + 1], b - a, tolerance, widest)
        middle = 0.5 * (a + b)
        if verdict == _PENDING and not a < middle < b:
            verdict = _EXTREMUM if math.isfinite(hv[i] + hv[i + 1]) else _EDGE
        if verdict != _PENDING:
            state[i] = verdict
            i += 1
            continue
        if marches >= budget or count + 2 > g.shape[0]:
            return count, tolerance, marches, a, b
        extremum = (math.isfinite(hv[i] + hv[i + 1])
                    and ((sv[i] > 0.0 and sv[i + 1] < 0.0) or (sv[i] < 0.0 and sv[i + 1] > 0.0)))
        if not extremum:
            h, s, r = march(scheme, middle, h0, v0, x0, d, nodes, constants, tangent, no_path)
            marches += 1
            count = _insert(count, i, middle, h, s, r, g, hv, sv, rv, state)
            continue
        lo, hlo, slo, rlo, hi, hhi, shi, rhi, used = _extremum(
            scheme, h0, v0, x0, d, nodes, constants, a, b, hv[i], hv[i + 1], sv[i], sv[i + 1],
            rv[i], rv[i + 1], tolerance, budget - marches, no_path, tangent)
        marches += used
        if a < lo < b:
            count = _insert(count, i, lo, hlo, slo, rlo, g, hv, sv, rv, state)
            i += 1
        if lo < hi < g[i + 1]:
            count = _insert(count, i, hi, hhi, shi, rhi, g, hv, sv, rv, state)
        if used == 0:
            return count, tolerance, marches, g[i], g[i + 1]
        i = max(i - 1, 0)
    return count, tolerance, marches, math.nan, math.nan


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
def _hermite_root(a, b, ha, hb, sa, sb, target):
    """Return where the cubic Hermite interpolant of the ends [a, b] meets ``target`` [rad].

    Newton on the cubic from the secant's point, kept inside (a, b): the
    start of ``_root``, a few ulps of the interpolant's error from the root,
    so that ``_root`` takes two or three marches, not five from the middle.
    The middle when an end is not finite.
    """
    middle = 0.5 * (a + b)
    if not (math.isfinite(ha) and math.isfinite(hb) and math.isfinite(sa)
            and math.isfinite(sb)) or ha == hb:
        return middle
    w = b - a
    secant = (hb - ha) / w
    c2 = (3.0 * secant - 2.0 * sa - sb) / w
    c3 = (sa + sb - 2.0 * secant) / (w * w)
    x = (target - ha) / secant              # the secant's root, from a
    if not 0.0 < x < w:
        x = 0.5 * w
    for _ in range(8):
        f = ha - target + x * (sa + x * (c2 + x * c3))
        slope = sa + x * (2.0 * c2 + 3.0 * c3 * x)
        if slope == 0.0:
            break
        following = x - f / slope
        if not 0.0 < following < w:
            break
        x = following
    return a + x


@kernel(inline=True)
def _piece(count, state, i, down):
    """Return the index of the sample that ends the run of monotone intervals from interval i."""
    if down:
        j = i
        while j > 0 and state[j - 1] == _MONOTONE:
            j -= 1
        return j
    j = i + 1
    while j < count - 1 and state[j] == _MONOTONE:
        j += 1
    return j


@kernel(inline=True)
def _read_off(scheme, h0, v0, x0, d, nodes, constants, target, count, g, hv, sv, rv, state,
              no_path, tangent, row):
    """Fill ``row`` (SURVEY_FIELDS from 'fold_gamma0' to 'steep_high') from resolved samples.

    Returns the ends [rad] of a bracket of two valid samples across the
    target in which no root could be found (a fold narrower than the
    rounding of gamma(0): H jumps across the target between neighbouring
    doubles), or nan, nan: the survey is not resolved there.
    """
    best = worst = -1
    for j in range(count):
        if math.isfinite(hv[j]):
            if best < 0 or hv[j] > hv[best]:
                best = j
            if worst < 0 or hv[j] < hv[worst]:
                worst = j
    for column in range(12):
        row[column] = math.nan
    if best < 0:
        row[1] = row[6] = -math.inf
        return math.nan, math.nan
    row[0], row[1], row[2] = g[best], hv[best], rv[best]
    row[5], row[6], row[7] = g[worst], hv[worst], rv[worst]
    if not (math.isfinite(target) and hv[best] >= target):
        return math.nan, math.nan
    failed_low, failed_high = math.nan, math.nan
    for above in range(2):
        # The sign change of H - target nearest the fold on this side: interval i.
        i = -1
        if above:
            for j in range(best, count - 1):
                if not hv[j + 1] >= target:
                    i = j
                    break
        else:
            for j in range(best - 1, -1, -1):
                if not hv[j] >= target:
                    i = j
                    break
        if i < 0:
            continue
        root = _root(scheme, h0, v0, x0, d, nodes, constants, target, g[i], g[i + 1],
                     above == 0, _hermite_root(g[i], g[i + 1], hv[i], hv[i + 1], sv[i],
                                               sv[i + 1], target), no_path, tangent)
        row[3 + above] = root
        if math.isfinite(root):
            row[8 + 2 * above] = g[_piece(count, state, i, True)]
            row[9 + 2 * above] = g[_piece(count, state, i, False)]
        elif math.isfinite(hv[i]) and math.isfinite(hv[i + 1]) and math.isnan(failed_low):
            failed_low, failed_high = g[i], g[i + 1]
    return failed_low, failed_high

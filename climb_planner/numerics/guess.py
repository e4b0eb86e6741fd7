"""Where Newton starts: the straight line, the ladder of coarser grids, a previous plan.

The ladder solves coarser grids first (``ladder_grids``) and starts each from
the ones below it: the coarsest from ``straight_line_guess``, the next from it
interpolated, every further grid from the Richardson extrapolation of the two
grids below it, which removes the leading O(d^p) error of the scheme: the plan's
grid then needs one or two Newton iterations. For ``rk8`` an interpolation's
error would be far above the scheme's: its grids start from the finest grid
below them marched on their own steps (``schemes.prolong_rk8``) when their
steps are a multiple of its. The finest coarse grid is also the companion of
the plan's error estimate (``accuracy``).
"""

import math

import numpy as np

from .newton import run_newton
from .result import ClimbStatus
from .schemes import prolong_rk8
from .._jit import kernel

#: The guess never tilts the flight path beyond this angle [rad]: at pi/2 the
#: first pivot of the sweep (d V cos gamma) vanishes.
GUESS_MAX_GAMMA = 1.4
#: Grid ratio of the ladder, and the fewest steps of a ladder grid below the
#: companion (the companion itself may have fewer: ``companion_nodes``).
NESTED_RATIO = 8
NESTED_MIN_NODES = 100
#: The companion has nodes // NESTED_RATIO steps when that is at least this
#: many, otherwise nodes // 2 (for ``rk8`` always nodes // 2: ``accuracy``).
COMPANION_MIN_NODES = 6
#: A warm start is used when its relative residual is at most this: about what
#: the ladder's guess reaches (so it saves Newton iterations, not just the ladder).
WARM_START_RESIDUAL = 1e-8


def straight_line_guess(target_altitude, initial_speed, horizon, initial_altitude, initial_x,
                        nodes):
    """Straight-line climb at constant speed.

    Returns
    -------
    ndarray, shape (4, nodes + 1)
        h linear from initial_altitude to target_altitude; gamma constant with
        ``V0 sin(gamma) = (h_f - h0) / t_f`` (clipped to +-GUESS_MAX_GAMMA);
        V = V0; x advancing at V0 cos(gamma).
    """
    climb_sine = (target_altitude - initial_altitude) / (initial_speed * horizon)
    gamma = math.asin(max(-math.sin(GUESS_MAX_GAMMA), min(math.sin(GUESS_MAX_GAMMA), climb_sine)))
    u = np.empty((4, nodes + 1))
    _straight_line(u, initial_altitude, target_altitude, gamma, initial_speed, initial_x,
                   initial_speed * math.cos(gamma) * horizon)
    return u


@kernel
def _straight_line(u, h0, hf, gamma, v0, x0, run):
    """Fill u with the straight line: h from h0 to hf and x from x0 to x0 + run, gamma, V = v0.

    The fractions of the way are ``np.linspace(0.0, 1.0, N + 1)``'s.
    """
    big_n = u.shape[1] - 1
    fraction = 1.0 / big_n
    for n in range(big_n + 1):
        s = n * fraction if n < big_n else 1.0
        u[0, n] = h0 + (hf - h0) * s
        u[1, n] = gamma
        u[2, n] = v0
        u[3, n] = x0 + run * s


def companion_nodes(nodes, scheme):
    """Return the steps of the grid the plan's error estimate compares with (>= 1)."""
    coarse = nodes // NESTED_RATIO
    return coarse if coarse >= COMPANION_MIN_NODES and not scheme.bound else max(nodes // 2, 1)


def ladder_grids(nodes, scheme):
    """Return the coarse grids below ``nodes``, coarsest first: the companion and below it.

    Below the companion, grids shrink by NESTED_RATIO while they keep at
    least NESTED_MIN_NODES steps (for 10^4: 156, 1250).
    """
    grids = [companion_nodes(nodes, scheme)]
    while grids[0] // NESTED_RATIO >= NESTED_MIN_NODES:
        grids.insert(0, grids[0] // NESTED_RATIO)
    return grids


def ladder(problem, nodes, solved, quadratic_constant):
    """Solve the coarse grids below ``nodes``; return the guess for ``nodes`` and what was solved.

    Parameters
    ----------
    problem : inputs.Problem
    nodes : int
    solved : list of (int, ndarray)
        Converged grids already known (steps, u), coarsest first: they seed the
        ladder, whose grids at or below the finest of them are skipped.
    quadratic_constant : ndarray, shape (1,)
        Newton's measured quadratic-convergence constant (``newton``).

    Returns
    -------
    (ndarray of shape (4, nodes + 1), list, bool, int)
        The guess; the converged grids (steps, u), coarsest first; False when a
        coarse solve failed (the ladder then restarted from the straight line);
        and the Newton iterations taken.
    """
    finest = solved[-1][0] if solved else 0
    solved = list(solved[-2:])
    all_converged = True
    iterations = 0
    for grid in [g for g in ladder_grids(nodes, problem.scheme) if g > finest] + [nodes]:
        if solved and problem.scheme.bound and grid % solved[-1][0] == 0:
            u = np.empty((4, grid + 1))
            prolong_rk8(solved[-1][1], u, problem.horizon / grid, problem.constants)
        elif len(solved) >= 2:
            u = extrapolate(solved[-2], solved[-1], grid, problem.scheme)
        elif solved:
            u = resample(solved[-1][1], grid, problem.scheme.guess_points)
        else:
            u = straight_line_guess(problem.target, problem.speed, problem.horizon,
                                    problem.altitude, problem.x0, grid)
        if grid == nodes:
            return u, solved, all_converged, iterations
        outcome = run_newton(problem, u, quadratic_constant)
        iterations += outcome.iterations
        if outcome.status is ClimbStatus.CONVERGED:
            solved = (solved + [(grid, u)])[-2:]
        else:
            solved, all_converged = [], False


def extrapolate(coarser, coarse, nodes, scheme):
    """Richardson-extrapolate two solutions of an order-p scheme to ``nodes`` steps.

    The solution on step d is u*(t) + c(t) d^p + ...; from two grids (nodes
    n2 < n1) ``u1 + (d^p - d1^p) / (d2^p - d1^p) (u2 - u1)`` cancels the c(t) d^p term.

    Parameters
    ----------
    coarser, coarse : (int, ndarray of shape (4, n + 1))
        The two solutions, with their numbers of steps n2 < n1.
    nodes : int
        Steps of the grid to extrapolate to.
    scheme : schemes.Scheme
        Its order p and its interpolation between grids (``guess_points``).
    """
    (n2, u2), (n1, u1) = coarser, coarse
    order, points = scheme.order, scheme.guess_points
    weight = (nodes ** -order - n1 ** -order) / (n2 ** -order - n1 ** -order)
    return resample(u1 + weight * (resample(u2, n1, points) - u1), nodes, points)


def resample(u, nodes, points=2):
    """Interpolate states on a uniform grid onto another uniform grid.

    Parameters
    ----------
    u : ndarray, shape (4, M + 1), or a sequence of 4 arrays of shape (M + 1,)
        States at t_j = j T / M. Only the samples the new grid needs are read,
        so the cost is O(nodes) whatever M is (a warm start from a 10^6-step
        plan reads ~2 nodes + 2 samples, not 32 MB).
    nodes : int
        N: the result is at t_n = n T / N, same T.
    points : int
        Samples of the Lagrange polynomial through each new time (``_interpolate``):
        2 (linear, error O(d^2), below Euler's O(d)), 4 (cubic, O(d^4), what
        RK4's guesses need: ``Scheme.guess_points``) or 6 (the error estimate).

    Returns
    -------
    ndarray, shape (4, nodes + 1)
    """
    result = np.empty((len(u), nodes + 1))
    if isinstance(u, np.ndarray) and u.flags.c_contiguous and u.flags.writeable:
        _interpolate(u, result, points)             # the solver's own grids: one call
        return result
    for k, row in enumerate(u):
        # The kernel takes writable rows (one specialisation): copy a read-only one
        # (a plan rebuilt from message bytes), which only a library caller passes.
        row = row if row.flags.writeable else row.copy()
        _interpolate(row.reshape(1, -1), result[k:k + 1], points)
    return result


@kernel
def _interpolate(rows, out, points):
    """Write ``rows`` (M + 1 samples on [0, T] each) interpolated at out's uniform times.

    Each value is the Lagrange polynomial through the ``points`` samples around
    its time (the window shifted inwards at the ends; fewer points when M + 1 <
    ``points``); at a sample's own time, that sample. The windows and their
    weights are found first, once for all rows, which share the sample times.
    """
    coarse_nodes = rows.shape[1] - 1
    nodes = out.shape[1] - 1
    ratio = coarse_nodes / nodes
    points = min(points, coarse_nodes + 1)
    # Weight of sample i at offset s: prod_{j<i}(s - j) prod_{j>i}(s - j) / prod_{j!=i}(i - j);
    # the products by prefix and suffix (no division by s - i), the denominators once.
    inverse_denominator = np.empty(points)
    for i in range(points):
        denominator = 1.0
        for j in range(points):
            if j != i:
                denominator *= i - j
        inverse_denominator[i] = 1.0 / denominator
    firsts = np.empty(nodes + 1, dtype=np.int64)
    weights = np.empty((nodes + 1, points))
    suffix = np.empty(points)
    for n in range(nodes + 1):
        position = n * ratio
        first = min(max(int(position) - (points // 2 - 1), 0), coarse_nodes + 1 - points)
        offset = position - first           # in [0, points - 1]
        firsts[n] = first
        if points == 2:
            weights[n, 0] = 1.0 - offset
            weights[n, 1] = offset
            continue
        suffix[points - 1] = 1.0
        for i in range(points - 1, 0, -1):
            suffix[i - 1] = suffix[i] * (offset - i)
        prefix = 1.0
        for i in range(points):
            weights[n, i] = prefix * suffix[i] * inverse_denominator[i]
            prefix *= offset - i
    for k in range(rows.shape[0]):
        if points == 2:     # linear, written out (here and above): the Euler ladder's hot path
            for n in range(nodes + 1):
                first = firsts[n]
                out[k, n] = weights[n, 0] * rows[k, first] + weights[n, 1] * rows[k, first + 1]
            continue
        for n in range(nodes + 1):
            value = 0.0
            for i in range(points):
                value += weights[n, i] * rows[k, firsts[n] + i]
            out[k, n] = value


def warm_start(problem, previous, nodes):
    """Map a previous plan onto this problem: same shape in t / t_f, endpoints moved.

    h is shifted by a linear ramp so that h(0) = h0 and h(t_f) = h_f, V and x by
    constants so that V(0) = V0 and x(0) = x0; gamma is kept.
    """
    u = resample((previous.h, previous.gamma, previous.V, previous.x), nodes,
                 problem.scheme.guess_points)
    s = np.linspace(0.0, 1.0, nodes + 1)
    u[0] += (problem.altitude - u[0, 0]) * (1.0 - s) + (problem.target - u[0, -1]) * s
    u[2] += problem.speed - u[2, 0]
    u[3] += problem.x0 - u[3, 0]
    return u

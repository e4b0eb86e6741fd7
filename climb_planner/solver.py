"""Newton's method with the paper's sweep for the climb two-point problem.

The climb ODE (``model``) is discretised by a one-step scheme (``schemes``: the
paper's forward Euler, or RK4) on N equal steps of d = horizon / N; Newton
linearises the discrete system about the iterate (for Euler the paper's
``(a_kj)_n``, ``(g_k)_n``) and each linear system is solved by the sweep.

Convergence is judged in the max-norm relative to each state's scale
``scale_k = 1 + max_n |u_k(n)|`` (ft for h and x, rad for gamma, ft/s for V):

- ``update``: ``max_k max_n |u_k(n) - u~_k(n)| / scale_k`` of the last full
  Newton step;
- ``residual``: ``max_k max_n |u_k(n+1) - Phi(u(n))_k| / scale_k`` (for Euler
  ``Phi(u) = u + d f(u)``).

The solve has converged when ``update <= tolerance`` and
``residual <= residual_tolerance``. Newton is damped: a step that does not
reduce the residual by at least SUFFICIENT_DECREASE times its length (and does
not already meet residual_tolerance) is halved, down to MIN_STEP (then the solve
has stalled).
"""

from dataclasses import dataclass, field
from enum import Enum
import functools
import math
import time
from typing import NamedTuple

import numpy as np

from . import rules
from ._jit import kernel
from .model import AircraftParameters, PAPER_AIRCRAFT, STATE_NAMES
from .schemes import EULER, euler_step, MARCHES, ORDERS, RK4, rk4_step, SCHEMES
from .sweep import back_substitute, forward_step

#: Working memory of a solve per node: u and the previous iterate (8 doubles),
#: sweep coefficients m, z (8) and t (1), 8 bytes each.
BYTES_PER_NODE = 17 * 8
#: Largest accepted ``nodes``: about 136 MB of working memory for the solver.
MAX_NODES = 1_000_000
#: Largest accepted ``max_iterations``.
MAX_ITERATIONS_CAP = 1000
#: The initial guess never tilts the flight path beyond this angle [rad]: at
#: pi/2 the first pivot of the sweep (d V cos gamma) vanishes.
GUESS_MAX_GAMMA = 1.4
#: Grid ratio of the coarse solves behind the initial guess, and the fewest
#: steps a coarse grid has (``_starting_iterate``).
NESTED_RATIO = 8
NESTED_MIN_NODES = 100
#: Damped Newton: a step of length lam is accepted when the residual falls to
#: at most (1 - SUFFICIENT_DECREASE * lam) times the last one; otherwise lam is
#: halved, down to MIN_STEP.
SUFFICIENT_DECREASE = 0.2
MIN_STEP = 2.0 ** -10
#: A warm start is used when its relative residual is at most this: about what
#: the coarse-grid guess reaches (so it saves Newton steps, not just the ladder).
WARM_START_RESIDUAL = 1e-8
#: gamma(0) [rad] range and resolution of the search for the highest reachable altitude.
REACH_SEARCH = (-1.5, 1.5)
REACH_SAMPLES = 31
REACH_TOLERANCE = 1e-9

# Outcomes of one pass over the nodes.
_OK, _SINGULAR, _INVALID = 0, 1, 2


class ClimbStatus(str, Enum):
    """How a solve ended."""

    CONVERGED = 'converged'
    MAX_ITERATIONS = 'max_iterations'
    SINGULAR = 'singular'
    DIVERGED = 'diverged'
    STALLED = 'stalled'
    UNREACHABLE = 'unreachable'


# Kernel codes of the statuses the Newton kernel returns (kernels cannot return enums).
_STATUSES = (ClimbStatus.CONVERGED, ClimbStatus.MAX_ITERATIONS, ClimbStatus.SINGULAR,
             ClimbStatus.DIVERGED, ClimbStatus.STALLED)
_CONVERGED, _MAX_ITERATIONS, _SINGULAR_SWEEP, _DIVERGED, _STALLED = range(len(_STATUSES))

MESSAGES = {
    ClimbStatus.CONVERGED: 'converged in {newton_steps}',
    ClimbStatus.MAX_ITERATIONS: ('not converged after {newton_steps} '
                                 '(update {update:.3g}, residual {residual:.3g})'),
    ClimbStatus.SINGULAR: ('singular sweep at Newton iteration {iterations}, step {step}: '
                           'the linearised system does not determine the climb'),
    ClimbStatus.DIVERGED: ('Newton diverged at iteration {iterations}: non-finite state '
                           'or V <= 0 at step {step}'),
    ClimbStatus.STALLED: ('Newton stalled at iteration {iterations}: no step along the '
                          'Newton direction reduces the residual ({residual:.3g})'),
    ClimbStatus.UNREACHABLE: ('target {target:.0f} ft is not reachable in {horizon:g} s from '
                              '{speed:g} ft/s; highest reachable ~ {bound:.0f} ft '
                              '(gamma(0) = {gamma0:.4f} rad)'),
}


def newton_steps(count):
    """Return '1 Newton iteration' or 'N Newton iterations'."""
    return f'{count} Newton iteration' + ('' if count == 1 else 's')


@dataclass(frozen=True, eq=False)
class ClimbSolution:
    """Result of ``solve_climb``.

    Attributes
    ----------
    t, h, gamma, V, x : ndarray, shape (nodes + 1,)
        Time [s], altitude [ft], flight-path angle [rad], speed [ft/s] and
        horizontal position [ft]. When ``converged`` is False they hold the
        last Newton iterate, for diagnosis only.
    converged : bool
    status : ClimbStatus
    message : str
        One line saying how the solve ended.
    iterations : int
        Newton steps taken on the requested grid.
    coarse_iterations : int
        Newton steps taken on the coarser grids behind the initial guess (0
        after a warm start).
    residual, update : float
        Final relative residual and Newton update (see the module docstring).
    residual_history : tuple of float
        Relative residual of the initial guess and of every accepted iterate.
    solve_time_s : float
        Wall time of ``solve_climb`` [s].
    scheme : str
        'euler' or 'rk4'.
    warm_start : bool
        Whether Newton started from the caller's ``initial_guess``.
    highest_reachable : float or None
        When the solve failed: the highest h(t_f) [ft] any gamma(0) reaches.
    """

    t: np.ndarray
    h: np.ndarray
    gamma: np.ndarray
    V: np.ndarray
    x: np.ndarray
    converged: bool
    status: ClimbStatus
    message: str
    iterations: int
    residual: float
    update: float
    residual_history: tuple = field(default=())
    solve_time_s: float = 0.0
    scheme: str = 'euler'
    warm_start: bool = False
    coarse_iterations: int = 0
    highest_reachable: float = None

    @property
    def nodes(self):
        """Return the number of time steps N (the arrays have N + 1 samples)."""
        return len(self.t) - 1

    def state(self, index):
        """Return ``{'h', 'gamma', 'V', 'x'}`` at sample ``index`` (-1: final)."""
        return {name: float(getattr(self, name)[index]) for name in STATE_NAMES}


def _choice(name, value, choices=tuple(SCHEMES)):
    if value not in choices:
        raise ValueError(f'{name} must be one of {", ".join(choices)}, got {value!r}')
    return value


#: The rule each input of ``solve_climb`` follows (shared with the ROS node).
INPUT_RULES = {
    'target_altitude': rules.real,
    'initial_speed': rules.positive,
    'horizon': rules.positive,
    'initial_altitude': rules.real,
    'initial_x': rules.real,
    'nodes': functools.partial(rules.integer, low=2, high=MAX_NODES),
    'tolerance': rules.positive,
    'residual_tolerance': rules.positive,
    'max_iterations': functools.partial(rules.integer, low=1, high=MAX_ITERATIONS_CAP),
    'scheme': _choice,
}


#: The inputs ``solve_climb`` cannot do without.
REQUIRED_INPUTS = ('target_altitude', 'initial_speed', 'horizon')

#: Every default of an optional input, in one place: ``solve_climb``, the node's
#: parameters, the CLI help and config/climb_planner.yaml all read or are tested
#: against this table.
DEFAULTS = {'initial_altitude': 0.0, 'initial_x': 0.0, 'nodes': 10000, 'tolerance': 1e-10,
            'residual_tolerance': 1e-10, 'max_iterations': 50, 'scheme': 'euler'}


def check_input(name, value):
    """Return ``value`` of input ``name`` normalised (float, int or str), or raise ValueError.

    The error names the input and the rule it breaks, e.g.
    ``initial_speed must be > 0, got -1.0``.
    """
    return INPUT_RULES[name](name, value)


def straight_line_guess(target_altitude, initial_speed, horizon, initial_altitude, initial_x,
                        nodes):
    """Straight-line climb at constant speed: the guess Newton starts from.

    Returns
    -------
    ndarray, shape (4, nodes + 1)
        h linear from initial_altitude to target_altitude; gamma constant with
        ``V0 sin(gamma) = (h_f - h0) / t_f`` (clipped to +-GUESS_MAX_GAMMA);
        V = V0; x advancing at V0 cos(gamma).
    """
    s = np.linspace(0.0, 1.0, nodes + 1)
    climb_sine = (target_altitude - initial_altitude) / (initial_speed * horizon)
    gamma = math.asin(max(-math.sin(GUESS_MAX_GAMMA), min(math.sin(GUESS_MAX_GAMMA), climb_sine)))
    u = np.empty((4, nodes + 1))
    u[0] = initial_altitude + (target_altitude - initial_altitude) * s
    u[1] = gamma
    u[2] = initial_speed
    u[3] = initial_x + initial_speed * math.cos(gamma) * horizon * s
    return u


class _Outcome(NamedTuple):
    """How a Newton run ended (see ``_newton``)."""

    status: ClimbStatus
    iterations: int
    residual: float
    update: float
    history: tuple
    step: int


class _Problem(NamedTuple):
    """A validated request, in the units of ``solve_climb``."""

    target: float           # h_f [ft]
    speed: float            # V0 [ft/s]
    horizon: float          # t_f [s]
    altitude: float         # h0 [ft]
    x0: float               # [ft]
    scheme: int             # kernel code, schemes.SCHEMES
    constants: np.ndarray   # AircraftParameters.kernel_constants()
    tolerance: float
    residual_tolerance: float
    max_iterations: int


@kernel(inline=True)
def _pass(step, u, d, constants, h0, v0, x0, m, z, residual, size, linearise):
    """Measure the residual of u and, if asked, linearise about u and start the sweep.

    Parameters
    ----------
    step : function
        ``schemes.euler_step`` or ``schemes.rk4_step``: inlined, so each
        kernel that calls ``_pass`` is compiled for one scheme.
    u : ndarray, shape (4, N + 1)
        The iterate.
    d : float
        Step size [s].
    constants : ndarray, shape (6,)
        ``AircraftParameters.kernel_constants()``.
    h0, v0, x0 : float
        Boundary values at t = 0.
    m, z : ndarray, shape (N + 1, 4)
        Output when ``linearise``: the sweep's forward coefficients.
    residual, size : ndarray, shape (4,)
        Output: ``max_n |u(n+1) - Phi(u(n))|`` and ``max_n |u(n)|`` per state.
    linearise : bool
        False for a residual check only (no Jacobian, no sweep).

    Returns
    -------
    (int, int, float)
        ``(_OK, -1, r)``, ``(_SINGULAR, n, r)`` or ``(_INVALID, n, inf)`` (V <= 0
        or not finite at step n), with r the relative residual (module docstring).
    """
    big_n = u.shape[1] - 1
    u_n = np.empty(4)
    phi = np.empty(4)
    a = np.empty((4, 4))
    g = np.empty(4)
    scratch = np.empty((4, 4, 4))
    for k in range(4):
        residual[k] = 0.0
        size[k] = abs(u[k, big_n])
    for n in range(big_n):
        for k in range(4):
            u_n[k] = u[k, n]
            size[k] = max(size[k], abs(u_n[k]))
        if not (u_n[2] > 0.0 and math.isfinite(u_n[0] + u_n[1] + u_n[2] + u_n[3])):
            return _INVALID, n, math.inf
        step(u_n, d, constants, phi, a, g, linearise, scratch)
        for k in range(4):
            residual[k] = max(residual[k], abs(u[k, n + 1] - phi[k]))
        if linearise and not forward_step(n, a, g, h0, v0, x0, m, z):
            return _SINGULAR, n, _relative_max(residual, size)
    total = 0.0
    for k in range(4):
        total += residual[k] + size[k]
    if not math.isfinite(total):
        return _INVALID, big_n, math.inf
    return _OK, -1, _relative_max(residual, size)


@kernel
def _relative_max(values, size):
    """``max_k values[k] / (1 + size[k])``: the relative max-norm of the module docstring."""
    largest = 0.0
    for k in range(4):
        largest = max(largest, values[k] / (1.0 + size[k]))
    return largest


@kernel
def _linearise_euler(u, d, constants, h0, v0, x0, m, z, residual, size):
    """``_pass`` for forward Euler, linearising."""
    return _pass(euler_step, u, d, constants, h0, v0, x0, m, z, residual, size, True)


@kernel
def _residual_euler(u, d, constants, h0, v0, x0, m, z, residual, size):
    """``_pass`` for forward Euler, residual only."""
    return _pass(euler_step, u, d, constants, h0, v0, x0, m, z, residual, size, False)


@kernel
def _linearise_rk4(u, d, constants, h0, v0, x0, m, z, residual, size):
    """``_pass`` for RK4, linearising."""
    return _pass(rk4_step, u, d, constants, h0, v0, x0, m, z, residual, size, True)


@kernel
def _residual_rk4(u, d, constants, h0, v0, x0, m, z, residual, size):
    """``_pass`` for RK4, residual only."""
    return _pass(rk4_step, u, d, constants, h0, v0, x0, m, z, residual, size, False)


#: The compiled passes by (scheme code, linearise).
PASS_KERNELS = {(EULER, True): _linearise_euler, (EULER, False): _residual_euler,
                (RK4, True): _linearise_rk4, (RK4, False): _residual_rk4}


@kernel(inline=True)
def _sweep_pass(scheme, linearise, u, d, constants, h0, v0, x0, m, z, residual, size):
    """Call the ``_pass`` kernel compiled for this scheme and mode.

    Each is compiled with both as constants: a flag tested inside the loop
    over the nodes would cost a good part of the pass.
    """
    if scheme == RK4:
        if linearise:
            return _linearise_rk4(u, d, constants, h0, v0, x0, m, z, residual, size)
        return _residual_rk4(u, d, constants, h0, v0, x0, m, z, residual, size)
    if linearise:
        return _linearise_euler(u, d, constants, h0, v0, x0, m, z, residual, size)
    return _residual_euler(u, d, constants, h0, v0, x0, m, z, residual, size)


@kernel
def _newton(scheme, u, d, constants, h0, v0, x0, hf, tolerance, residual_tolerance,
            max_iterations, m, z, previous, history):
    """Run damped Newton + sweep from the iterate u (overwritten with the last iterate).

    Parameters
    ----------
    scheme : int
        ``schemes.EULER`` or ``schemes.RK4``.
    u : ndarray, shape (4, N + 1)
        Initial iterate; on return the last accepted iterate.
    d, constants, h0, v0, x0, hf, tolerance, residual_tolerance, max_iterations
        The problem (see ``solve_climb``), d the step size [s].
    m, z : ndarray, shape (N + 1, 4)
        Scratch for the sweep coefficients.
    previous : ndarray, shape (4, N + 1)
        Scratch for the iterate before a step (the damping falls back on it).
    history : ndarray, shape (max_iterations + 2,)
        Output: relative residual of each accepted iterate.

    Returns
    -------
    (int, int, float, float, int, int)
        Index into ``_STATUSES``, Newton steps taken, final residual and update
        (relative, see the module docstring), number of ``history`` entries,
        and the step at which a singular or invalid state was met (-1: none).
    """
    big_n = u.shape[1] - 1
    residual_k = np.empty(4)
    size_k = np.empty(4)
    change_k = np.empty(4)
    update = math.inf
    accepted = math.inf     # residual of the last accepted iterate
    step_length = 1.0
    iterations = 0
    count = 0
    while True:
        if update <= tolerance and step_length == 1.0:
            # Only the residual can still be missing: check it alone first (no
            # Jacobian, no sweep); it usually ends the solve.
            code, step, residual = _sweep_pass(scheme, False, u, d, constants, h0, v0, x0, m,
                                               z, residual_k, size_k)
            if code == _OK and residual <= residual_tolerance:
                history[count] = residual
                return _CONVERGED, iterations, residual, update, count + 1, -1
        code, step, residual = _sweep_pass(scheme, True, u, d, constants, h0, v0, x0, m, z,
                                           residual_k, size_k)
        if (iterations > 0 and residual > residual_tolerance
                and residual > (1.0 - SUFFICIENT_DECREASE * step_length) * accepted):
            # Damping: go back halfway towards the previous iterate.
            if step_length <= MIN_STEP:
                for k in range(4):
                    for n in range(big_n + 1):
                        u[k, n] = previous[k, n]
                status = _DIVERGED if code == _INVALID else _STALLED
                return status, iterations, accepted, update, count, step
            step_length *= 0.5
            for k in range(4):
                for n in range(big_n + 1):
                    u[k, n] = 0.5 * (u[k, n] + previous[k, n])
            continue
        if code == _INVALID:
            return _DIVERGED, iterations, math.inf, update, count, step
        accepted = residual
        history[count] = residual
        count += 1
        if iterations == max_iterations:
            return _MAX_ITERATIONS, iterations, residual, update, count, -1
        if code == _SINGULAR:
            return _SINGULAR_SWEEP, iterations, residual, update, count, step
        for k in range(4):
            for n in range(big_n + 1):
                previous[k, n] = u[k, n]
        back_substitute(m, z, h0, v0, x0, hf, u, change_k)
        update = _relative_max(change_k, size_k)
        step_length = 1.0
        iterations += 1


def _run_newton(problem, u):
    """Run the Newton kernel from u (overwritten).

    Returns
    -------
    _Outcome
    """
    nodes = u.shape[1] - 1
    history = np.empty(problem.max_iterations + 2)
    status, iterations, residual, update, count, step = _newton(
        problem.scheme, u, problem.horizon / nodes, problem.constants, problem.altitude,
        problem.speed, problem.x0, problem.target, problem.tolerance, problem.residual_tolerance,
        problem.max_iterations, np.empty((nodes + 1, 4)), np.empty((nodes + 1, 4)),
        np.empty_like(u), history)
    return _Outcome(_STATUSES[status], int(iterations), float(residual), float(update),
                    tuple(history[:count].tolist()), int(step))


def _starting_iterate(problem, nodes):
    """Return the initial guess for Newton on ``nodes`` steps, from coarser grids.

    Grids ``nodes // NESTED_RATIO**k`` (k = 1, 2, ..., as long as they have at
    least NESTED_MIN_NODES steps) are solved from the coarsest up. The
    coarsest starts from ``straight_line_guess``; the
    next from the coarsest, interpolated; every further grid from the
    Richardson extrapolation of the two grids below it, which removes the
    leading O(d^p) error of the scheme. The fine grid then needs about two
    Newton steps. A coarse solve that fails restarts the ladder from the
    straight line.

    Returns
    -------
    (ndarray of shape (4, nodes + 1), bool, int)
        The guess, False when a coarse solve failed, and the Newton steps
        taken on the coarse grids.
    """
    grids = []
    coarse_nodes = nodes // NESTED_RATIO
    while coarse_nodes >= NESTED_MIN_NODES:
        grids.insert(0, coarse_nodes)
        coarse_nodes //= NESTED_RATIO
    solved = []     # up to two converged (nodes, u) of the grids below
    all_converged = True
    coarse_iterations = 0
    for grid in grids + [nodes]:
        if len(solved) == 2:
            u = _extrapolate(solved[0], solved[1], grid, ORDERS[problem.scheme])
        elif solved:
            u = resample(solved[0][1], grid)
        else:
            u = straight_line_guess(problem.target, problem.speed, problem.horizon,
                                    problem.altitude, problem.x0, grid)
        if grid == nodes:
            return u, all_converged, coarse_iterations
        outcome = _run_newton(problem, u)
        coarse_iterations += outcome.iterations
        if outcome.status is ClimbStatus.CONVERGED:
            solved = (solved + [(grid, u)])[-2:]
        else:
            solved, all_converged = [], False


def _extrapolate(coarser, coarse, nodes, order):
    """Richardson-extrapolate two solutions of an order-p scheme to ``nodes`` steps.

    The solution on step d is u*(t) + c(t) d^p + ...; from two grids (nodes
    n2 < n1) ``u1 + (d^p - d1^p) / (d2^p - d1^p) (u2 - u1)`` cancels the c(t) d^p term.

    Parameters
    ----------
    coarser, coarse : (int, ndarray of shape (4, n + 1))
        The two solutions, with their numbers of steps n2 < n1.
    nodes : int
        Steps of the grid to extrapolate to.
    order : int
        p, the order of the scheme.
    """
    (n2, u2), (n1, u1) = coarser, coarse
    weight = (nodes ** -order - n1 ** -order) / (n2 ** -order - n1 ** -order)
    return resample(u1 + weight * (resample(u2, n1) - u1), nodes)


def resample(u, nodes):
    """Linearly interpolate states on a uniform grid onto another uniform grid.

    Parameters
    ----------
    u : ndarray, shape (4, M + 1), or a sequence of 4 arrays of shape (M + 1,)
        States at t_j = j T / M. Only the samples the new grid needs are read,
        so the cost is O(nodes) whatever M is (a warm start from a 10^6-node
        plan reads ~2 nodes + 2 samples, not 32 MB).
    nodes : int
        N: the result is at t_n = n T / N, same T.

    Returns
    -------
    ndarray, shape (4, nodes + 1)
    """
    coarse_nodes = len(u[0]) - 1
    position = np.arange(nodes + 1) * (coarse_nodes / nodes)
    left = np.minimum(position.astype(np.intp), coarse_nodes - 1)
    weight = position - left
    result = np.empty((len(u), nodes + 1))
    for k, row in enumerate(u):
        result[k] = row[left] * (1.0 - weight) + row[left + 1] * weight
    return result


def _relative_residual(problem, u):
    """Return the relative residual of u (module docstring); inf when u is not valid."""
    unused = np.empty((1, 4))       # m, z: a residual pass does not touch them
    code, _, residual = PASS_KERNELS[problem.scheme, False](
        u, problem.horizon / (u.shape[1] - 1), problem.constants, problem.altitude,
        problem.speed, problem.x0, unused, unused, np.empty(4), np.empty(4))
    return residual if code == _OK else math.inf


def _warm_start(problem, previous, nodes):
    """Map a previous plan onto this problem: same shape in t / t_f, endpoints moved.

    h is shifted by a linear ramp so that h(0) = h0 and h(t_f) = h_f, V and x by
    constants so that V(0) = V0 and x(0) = x0; gamma is kept.
    """
    u = resample((previous.h, previous.gamma, previous.V, previous.x), nodes)
    s = np.linspace(0.0, 1.0, nodes + 1)
    u[0] += (problem.altitude - u[0, 0]) * (1.0 - s) + (problem.target - u[0, -1]) * s
    u[2] += problem.speed - u[2, 0]
    u[3] += problem.x0 - u[3, 0]
    return u


def highest_reachable(problem, nodes):
    """Return the highest h(t_f) [ft] of the discrete climb over gamma(0), and that gamma(0).

    h(t_f) as a function of gamma(0) (a forward march of the scheme from h0,
    V0, x0) rises to one maximum and falls: sampled on REACH_SAMPLES points of
    REACH_SEARCH, then refined by golden-section search around the best sample
    to REACH_TOLERANCE rad.
    """
    d = problem.horizon / nodes

    march = MARCHES[problem.scheme]

    def final_altitude(gamma0):
        return march(gamma0, problem.altitude, problem.speed, problem.x0, d, nodes,
                     problem.constants)

    grid = np.linspace(*REACH_SEARCH, REACH_SAMPLES)
    best = int(np.argmax([final_altitude(g0) for g0 in grid]))
    low, high = grid[max(best - 1, 0)], grid[min(best + 1, REACH_SAMPLES - 1)]
    inverse_golden = (math.sqrt(5.0) - 1.0) / 2.0
    left, right = high - inverse_golden * (high - low), low + inverse_golden * (high - low)
    f_left, f_right = final_altitude(left), final_altitude(right)
    while high - low > REACH_TOLERANCE:
        if f_left < f_right:
            low, left, f_left = left, right, f_right
            right = low + inverse_golden * (high - low)
            f_right = final_altitude(right)
        else:
            high, right, f_right = right, left, f_left
            left = high - inverse_golden * (high - low)
            f_left = final_altitude(left)
    gamma0 = 0.5 * (low + high)
    return final_altitude(gamma0), gamma0


def solve_climb(target_altitude, initial_speed, horizon, *,
                initial_altitude=DEFAULTS['initial_altitude'], initial_x=DEFAULTS['initial_x'],
                nodes=DEFAULTS['nodes'], tolerance=DEFAULTS['tolerance'],
                residual_tolerance=DEFAULTS['residual_tolerance'],
                max_iterations=DEFAULTS['max_iterations'], scheme=DEFAULTS['scheme'],
                aircraft=None, initial_guess=None):
    """Plan a climb: solve the discrete two-point problem by damped Newton + sweep.

    Boundary conditions: h(0) = initial_altitude, V(0) = initial_speed,
    x(0) = initial_x, h(horizon) = target_altitude; gamma(0) is found.

    Parameters
    ----------
    target_altitude : float
        h at t = horizon [ft].
    initial_speed : float
        V(0) [ft/s], > 0.
    horizon : float
        t_f [s], > 0.
    initial_altitude, initial_x : float
        h(0) and x(0) [ft].
    nodes : int
        Number of steps N, 2 <= N <= MAX_NODES.
    tolerance, residual_tolerance : float
        Relative max-norm bounds on the Newton update and the discrete
        residual (module docstring), > 0.
    max_iterations : int
        Newton steps allowed, 1 <= max_iterations <= MAX_ITERATIONS_CAP.
    scheme : {'euler', 'rk4'}
        The paper's forward Euler (first order) or classical Runge-Kutta
        (fourth order), both solved by the same sweep.
    aircraft : AircraftParameters, optional
        Model constants; the paper's by default.
    initial_guess : ClimbSolution, optional
        A previous plan to start from (a warm start): it is mapped onto this
        grid and boundary values (``_warm_start``) and used when its residual
        is at most WARM_START_RESIDUAL (a repeated or nearly repeated request);
        otherwise, or if Newton fails from it, the default guess is used.

    Returns
    -------
    ClimbSolution
        ``converged`` False with a ``status`` and ``message`` when Newton does
        not converge, meets a singular sweep, diverges or stalls, or the target
        is above the highest altitude any gamma(0) reaches ('unreachable').

    Raises
    ------
    ValueError
        On invalid input, naming the argument and the rule it breaks.
    """
    started = time.perf_counter()
    if aircraft is None:
        aircraft = PAPER_AIRCRAFT
    elif not isinstance(aircraft, AircraftParameters):
        raise ValueError(f'aircraft must be an AircraftParameters, got {type(aircraft).__name__}')
    if initial_guess is not None and not isinstance(initial_guess, ClimbSolution):
        raise ValueError('initial_guess must be a ClimbSolution, got '
                         f'{type(initial_guess).__name__}')
    problem = _Problem(
        target=check_input('target_altitude', target_altitude),
        speed=check_input('initial_speed', initial_speed),
        horizon=check_input('horizon', horizon),
        altitude=check_input('initial_altitude', initial_altitude),
        x0=check_input('initial_x', initial_x),
        scheme=SCHEMES[check_input('scheme', scheme)],
        constants=aircraft.kernel_constants(),
        tolerance=check_input('tolerance', tolerance),
        residual_tolerance=check_input('residual_tolerance', residual_tolerance),
        max_iterations=check_input('max_iterations', max_iterations))
    nodes = check_input('nodes', nodes)

    warm = False
    outcome = None
    if initial_guess is not None:
        u = _warm_start(problem, initial_guess, nodes)
        if _relative_residual(problem, u) <= WARM_START_RESIDUAL:
            outcome = _run_newton(problem, u)
            warm = outcome.status is ClimbStatus.CONVERGED
    bound = None            # (highest reachable h(t_f) [ft], its gamma(0) [rad])
    coarse_iterations = 0
    if not warm:
        u, coarse_converged, coarse_iterations = _starting_iterate(problem, nodes)
        if not coarse_converged:
            # A coarse grid failed: the target may be out of reach; find out first.
            bound = highest_reachable(problem, nodes)
        outcome = (_run_newton(problem, u) if bound is None or problem.target <= bound[0]
                   else None)
    if outcome is None or outcome.status is not ClimbStatus.CONVERGED:
        bound = bound or highest_reachable(problem, nodes)
        if problem.target > bound[0]:
            outcome = _Outcome(ClimbStatus.UNREACHABLE, outcome.iterations if outcome else 0,
                               math.inf, math.inf, outcome.history if outcome else (), -1)
    status, iterations, residual, update, history, step = outcome
    message = MESSAGES[status].format(
        newton_steps=newton_steps(iterations), iterations=iterations, step=step,
        update=update, residual=residual,
        target=problem.target, horizon=problem.horizon, speed=problem.speed,
        bound=bound[0] if bound else math.nan, gamma0=bound[1] if bound else math.nan)
    return ClimbSolution(
        t=np.linspace(0.0, problem.horizon, nodes + 1), h=u[0], gamma=u[1], V=u[2], x=u[3],
        converged=status is ClimbStatus.CONVERGED, status=status, message=message,
        iterations=iterations, residual=residual, update=update,
        residual_history=history, solve_time_s=time.perf_counter() - started,
        scheme=scheme, warm_start=warm, coarse_iterations=coarse_iterations,
        highest_reachable=None if bound is None else bound[0])

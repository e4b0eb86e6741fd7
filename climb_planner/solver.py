"""Newton's method with the paper's sweep for the climb two-point problem.

The climb ODE (``model``) is discretised with forward Euler on N equal steps of
d = horizon / N; Newton linearises the discrete system about the iterate (the
paper's ``(a_kj)_n``, ``(g_k)_n``) and each linear system is solved by the sweep.

Convergence is judged in the max-norm relative to each state's scale
``scale_k = 1 + max_n |u_k(n)|`` (ft for h and x, rad for gamma, ft/s for V):

- ``update``: ``max_k max_n |u_k(n) - u~_k(n)| / scale_k`` of the last Newton step;
- ``residual``: ``max_k max_n |u_k(n+1) - u_k(n) - d f_k(u(n))| / scale_k``.

The solve has converged when ``update <= tolerance`` and
``residual <= residual_tolerance``.
"""

from dataclasses import dataclass, field
from enum import Enum
import functools
import math
import numbers
import time

import numpy as np

from ._jit import kernel
from .model import AircraftParameters, PAPER_AIRCRAFT, STATE_NAMES
from .schemes import euler_step
from .sweep import back_substitute, forward_step

#: Working memory of a solve per node: u (4 doubles), sweep coefficients m, z
#: (8) and t (1), 8 bytes each.
BYTES_PER_NODE = 13 * 8
#: Largest accepted ``nodes``: about 104 MB of working memory for the solver.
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

# Outcomes of one pass over the nodes.
_OK, _SINGULAR, _INVALID = 0, 1, 2


class ClimbStatus(str, Enum):
    """How a solve ended."""

    CONVERGED = 'converged'
    MAX_ITERATIONS = 'max_iterations'
    SINGULAR = 'singular'
    DIVERGED = 'diverged'


# Kernel codes of the statuses (the kernels cannot return enums).
_CONVERGED, _MAX_ITERATIONS, _SINGULAR_SWEEP, _DIVERGED = range(4)
_STATUSES = (ClimbStatus.CONVERGED, ClimbStatus.MAX_ITERATIONS, ClimbStatus.SINGULAR,
             ClimbStatus.DIVERGED)

MESSAGES = {
    ClimbStatus.CONVERGED: 'converged in {iterations} Newton iterations',
    ClimbStatus.MAX_ITERATIONS: ('not converged after {iterations} Newton iterations '
                                 '(update {update:.3g}, residual {residual:.3g})'),
    ClimbStatus.SINGULAR: ('singular sweep at Newton iteration {iterations}, step {step}: '
                           'the linearised system does not determine the climb'),
    ClimbStatus.DIVERGED: ('Newton diverged at iteration {iterations}: non-finite state '
                           'or V <= 0 at step {step}'),
}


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
        Newton steps taken.
    residual, update : float
        Final relative residual and Newton update (see the module docstring).
    residual_history : tuple of float
        Relative residual of the initial guess and of every iterate.
    solve_time_s : float
        Wall time of ``solve_climb`` [s].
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

    @property
    def nodes(self):
        """Return the number of time steps N (the arrays have N + 1 samples)."""
        return len(self.t) - 1

    def state(self, index):
        """Return ``{'h', 'gamma', 'V', 'x'}`` at sample ``index`` (-1: final)."""
        return {name: float(getattr(self, name)[index]) for name in STATE_NAMES}


def _real(name, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f'{name} must be a real number, got {value!r}')
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f'{name} must be finite, got {value!r}')
    return value


def _positive(name, value):
    value = _real(name, value)
    if value <= 0.0:
        raise ValueError(f'{name} must be > 0, got {value!r}')
    return value


def _integer(name, value, low, high):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f'{name} must be an integer, got {value!r}')
    if not low <= value <= high:
        raise ValueError(f'{name} must be in [{low}, {high}], got {value!r}')
    return int(value)


#: The rule each input of ``solve_climb`` follows (shared with the ROS node).
INPUT_RULES = {
    'target_altitude': _real,
    'initial_speed': _positive,
    'horizon': _positive,
    'initial_altitude': _real,
    'initial_x': _real,
    'nodes': functools.partial(_integer, low=2, high=MAX_NODES),
    'tolerance': _positive,
    'residual_tolerance': _positive,
    'max_iterations': functools.partial(_integer, low=1, high=MAX_ITERATIONS_CAP),
}


def check_input(name, value):
    """Return ``value`` of input ``name`` normalised (float or int), or raise ValueError.

    The error names the input and the rule it breaks, e.g.
    ``initial_speed must be > 0, got -1.0``.
    """
    return INPUT_RULES[name](name, value)


def initial_guess(target_altitude, initial_speed, horizon, initial_altitude, initial_x, nodes):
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


@kernel(inline=True)
def _pass(u, d, constants, h0, v0, x0, m, z, residual, size, linearise):
    """Measure the Euler residual of u and, if asked, start the sweep about u.

    Parameters
    ----------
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
    (int, int)
        ``(_OK, -1)``, ``(_SINGULAR, n)`` or ``(_INVALID, n)`` (V <= 0 or not
        finite at step n).
    """
    big_n = u.shape[1] - 1
    u_n = np.empty(4)
    f = np.empty(4)
    jac = np.empty((4, 4))
    phi = np.empty(4)
    a = np.empty((4, 4))
    g = np.empty(4)
    for k in range(4):
        residual[k] = 0.0
        size[k] = abs(u[k, big_n])
    for n in range(big_n):
        for k in range(4):
            u_n[k] = u[k, n]
            size[k] = max(size[k], abs(u_n[k]))
        if not (u_n[2] > 0.0 and math.isfinite(u_n[0] + u_n[1] + u_n[2] + u_n[3])):
            return _INVALID, n
        euler_step(u_n, d, constants, f, jac, phi, a, g, linearise)
        for k in range(4):
            residual[k] = max(residual[k], abs(u[k, n + 1] - phi[k]))
        if linearise and not forward_step(n, a, g, h0, v0, x0, m, z):
            return _SINGULAR, n
    total = 0.0
    for k in range(4):
        total += residual[k] + size[k]
    if not math.isfinite(total):
        return _INVALID, big_n
    return _OK, -1


@kernel
def _linearise(u, d, constants, h0, v0, x0, m, z, residual, size):
    """``_pass`` with the linearisation and the sweep's forward recursion."""
    return _pass(u, d, constants, h0, v0, x0, m, z, residual, size, True)


@kernel
def _residual(u, d, constants, residual, size):
    """``_pass`` measuring the residual only (no Jacobian, no sweep)."""
    return _pass(u, d, constants, 0.0, 0.0, 0.0, u, u, residual, size, False)


@kernel
def _relative_max(values, size):
    """``max_k values[k] / (1 + size[k])``: the relative max-norm of the module docstring."""
    largest = 0.0
    for k in range(4):
        largest = max(largest, values[k] / (1.0 + size[k]))
    return largest


@kernel
def _newton(u, d, constants, h0, v0, x0, hf, tolerance, residual_tolerance, max_iterations,
            m, z, history):
    """Run Newton + sweep from the iterate u (overwritten with the last iterate).

    Parameters
    ----------
    u : ndarray, shape (4, N + 1)
        Initial iterate; on return the last iterate.
    m, z : ndarray, shape (N + 1, 4)
        Scratch for the sweep coefficients.
    history : ndarray, shape (max_iterations + 2,)
        Output: relative residual of each iterate measured.

    Returns
    -------
    (int, int, float, float, int, int)
        Index into ``_STATUSES``, Newton steps taken, final residual and update
        (relative, see the module docstring), number of ``history`` entries,
        and the step at which a singular or invalid state was met (-1: none).
    """
    residual_k = np.empty(4)
    size_k = np.empty(4)
    change_k = np.empty(4)
    update = math.inf
    iterations = 0
    count = 0
    while True:
        if update <= tolerance:
            # Only the residual can still be missing: check it alone first (no
            # Jacobian, no sweep); it usually ends the solve.
            code, step = _residual(u, d, constants, residual_k, size_k)
            residual = _relative_max(residual_k, size_k)
            if code == _OK and residual <= residual_tolerance:
                history[count] = residual
                return _CONVERGED, iterations, residual, update, count + 1, -1
        code, step = _linearise(u, d, constants, h0, v0, x0, m, z, residual_k, size_k)
        if code == _INVALID:
            return _DIVERGED, iterations, math.inf, update, count, step
        residual = _relative_max(residual_k, size_k)
        history[count] = residual
        count += 1
        if iterations == max_iterations:
            return _MAX_ITERATIONS, iterations, residual, update, count, -1
        if code == _SINGULAR:
            return _SINGULAR_SWEEP, iterations, residual, update, count, step
        back_substitute(m, z, h0, v0, x0, hf, u, change_k)
        update = _relative_max(change_k, size_k)
        iterations += 1


def _run_newton(u, d, constants, h0, v0, x0, hf, tolerance, residual_tolerance,
                max_iterations):
    """Call the ``_newton`` kernel.

    Returns
    -------
    (ClimbStatus, int, float, float, tuple, int)
        Status, iterations, residual, update, residual history, step.
    """
    nodes = u.shape[1] - 1
    history = np.empty(max_iterations + 2)
    status, iterations, residual, update, count, step = _newton(
        u, d, constants, h0, v0, x0, hf, tolerance, residual_tolerance, max_iterations,
        np.empty((nodes + 1, 4)), np.empty((nodes + 1, 4)), history)
    return (_STATUSES[status], int(iterations), float(residual), float(update),
            tuple(history[:count].tolist()), int(step))


def _starting_iterate(hf, v0, tf, h0, x0, nodes, constants, tolerance, residual_tolerance,
                      max_iterations):
    """Return the initial guess for Newton on ``nodes`` steps, from coarser grids.

    Grids ``nodes // NESTED_RATIO**k`` (k = 1, 2, ..., as long as they have at
    least NESTED_MIN_NODES steps) are solved from the coarsest up. The
    coarsest starts from the straight-line climb of ``initial_guess``; the
    next from the coarsest, interpolated; every further grid from the
    Richardson extrapolation of the two grids below it, which removes the O(d)
    Euler error. The fine grid then needs about two Newton steps. A coarse
    solve that fails restarts the ladder from the straight line.
    """
    grids = []
    coarse_nodes = nodes // NESTED_RATIO
    while coarse_nodes >= NESTED_MIN_NODES:
        grids.insert(0, coarse_nodes)
        coarse_nodes //= NESTED_RATIO
    solved = []     # up to two converged (nodes, u) of the grids below
    for grid in grids + [nodes]:
        if len(solved) == 2:
            u = _extrapolate(solved[0], solved[1], grid)
        elif solved:
            u = resample(solved[0][1], grid)
        else:
            u = initial_guess(hf, v0, tf, h0, x0, grid)
        if grid == nodes:
            return u
        status = _run_newton(u, tf / grid, constants, h0, v0, x0, hf, tolerance,
                             residual_tolerance, max_iterations)[0]
        solved = (solved + [(grid, u)])[-2:] if status is ClimbStatus.CONVERGED else []


def _extrapolate(coarser, coarse, nodes):
    """Richardson-extrapolate two Euler solutions to the grid of ``nodes`` steps.

    The Euler solution on step d is u*(t) + c(t) d + O(d^2); from two grids
    (nodes n2 < n1) ``u1 + (d - d1) / (d2 - d1) (u2 - u1)`` cancels the c(t) d term.

    Parameters
    ----------
    coarser, coarse : (int, ndarray of shape (4, n + 1))
        The two solutions, with their numbers of steps n2 < n1.
    nodes : int
        Steps of the grid to extrapolate to.
    """
    (n2, u2), (n1, u1) = coarser, coarse
    weight = (1.0 / nodes - 1.0 / n1) / (1.0 / n2 - 1.0 / n1)
    return resample(u1 + weight * (resample(u2, n1) - u1), nodes)


def resample(u, nodes):
    """Linearly interpolate states on a uniform grid onto another uniform grid.

    Parameters
    ----------
    u : ndarray, shape (4, M + 1)
        States at t_j = j T / M.
    nodes : int
        N: the result is at t_n = n T / N, same T.

    Returns
    -------
    ndarray, shape (4, nodes + 1)
    """
    coarse_nodes = u.shape[1] - 1
    position = np.arange(nodes + 1) * (coarse_nodes / nodes)
    left = np.minimum(position.astype(np.intp), coarse_nodes - 1)
    weight = position - left
    return np.take(u, left, axis=1) * (1.0 - weight) + np.take(u, left + 1, axis=1) * weight


def solve_climb(target_altitude, initial_speed, horizon, *, initial_altitude=0.0,
                initial_x=0.0, nodes=10000, tolerance=1e-10, residual_tolerance=1e-10,
                max_iterations=50, aircraft=None):
    """Plan a climb: solve the paper's discrete two-point problem by Newton + sweep.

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
        Number of Euler steps N, 2 <= N <= MAX_NODES.
    tolerance, residual_tolerance : float
        Relative max-norm bounds on the Newton update and the discrete
        residual (module docstring), > 0.
    max_iterations : int
        Newton steps allowed, 1 <= max_iterations <= MAX_ITERATIONS_CAP.
    aircraft : AircraftParameters, optional
        Model constants; the paper's by default.

    Returns
    -------
    ClimbSolution
        ``converged`` False with a ``status`` and ``message`` when Newton does
        not converge, meets a singular sweep or diverges.

    Raises
    ------
    ValueError
        On invalid input, naming the argument and the rule it breaks.
    """
    started = time.perf_counter()
    hf = check_input('target_altitude', target_altitude)
    v0 = check_input('initial_speed', initial_speed)
    tf = check_input('horizon', horizon)
    h0 = check_input('initial_altitude', initial_altitude)
    x0 = check_input('initial_x', initial_x)
    nodes = check_input('nodes', nodes)
    tolerance = check_input('tolerance', tolerance)
    residual_tolerance = check_input('residual_tolerance', residual_tolerance)
    max_iterations = check_input('max_iterations', max_iterations)
    if aircraft is None:
        aircraft = PAPER_AIRCRAFT
    elif not isinstance(aircraft, AircraftParameters):
        raise ValueError(f'aircraft must be an AircraftParameters, got {type(aircraft).__name__}')

    constants = aircraft.kernel_constants()
    u = _starting_iterate(hf, v0, tf, h0, x0, nodes, constants, tolerance, residual_tolerance,
                          max_iterations)
    status, iterations, residual, update, history, step = _run_newton(
        u, tf / nodes, constants, h0, v0, x0, hf, tolerance, residual_tolerance, max_iterations)
    message = MESSAGES[status].format(iterations=iterations, step=step, update=update,
                                      residual=residual)
    return ClimbSolution(
        t=np.linspace(0.0, tf, nodes + 1), h=u[0], gamma=u[1], V=u[2], x=u[3],
        converged=status is ClimbStatus.CONVERGED, status=status, message=message,
        iterations=iterations, residual=residual, update=update,
        residual_history=history, solve_time_s=time.perf_counter() - started)

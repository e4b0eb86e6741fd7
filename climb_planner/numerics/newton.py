"""Damped Newton with the paper's sweep on one grid: the compiled passes and the Newton loop.

Each Newton iteration linearises the discrete system about the iterate (one
pass over the steps: the scheme's step map, its Jacobian and the sweep's
forward recursion, ``_loop``) and back-substitutes (``sweep.back_substitute``).

Convergence is judged in the max-norm relative to each state's scale
``scale_k = 1 + max_n |u_k(n)|`` (ft for h and x, rad for gamma, ft/s for V):

- ``update``: ``max_k max_n |u_k(n) - u~_k(n)| / scale_k`` of a full Newton
  step;
- ``residual``: ``max_k max_n |u_k(n+1) - Phi(u(n))_k| / scale_k`` (for Euler
  ``Phi(u) = u + d f(u)``).

The solve has converged when the iterate is within ``tolerance`` of the
discrete solution and its residual is at most ``residual_tolerance``. Newton
converges quadratically: ``update_{k+1} <= c update_k^2`` near the solution,
with ``c`` a property of the problem, not of the grid (the paper case's is of
order 1 on every grid), so the distance of u_k from the discrete solution,
about ``update_{k+1}``, is predicted by ``c update_k^2``.
``c`` is the largest ``update_k / update_{k-1}^2`` observed (over full steps
above rounding, on the coarse grids too). The iterate is accepted without
another linearisation when ``QUADRATIC_SAFETY c update_k^2 <= tolerance`` (or
``update_k <= tolerance``) and a residual-only pass (no Jacobian, no sweep: half
the cost) shows ``residual <= residual_tolerance``; otherwise Newton goes on.
The prediction is what ``update`` then reports.

Newton is damped: a step that does not reduce the residual by at least
SUFFICIENT_DECREASE times its length (and does not already meet
residual_tolerance) is halved, down to MIN_STEP (then the solve has stalled).
A full step is measured by the linearising pass (it is usually accepted, and
the pass is then the next iteration's); a halved one by a residual-only pass,
and linearised once accepted.
"""

import math
from typing import NamedTuple

import numpy as np

from .result import ClimbStatus
from .schemes import EULER, euler_step, RK4, rk4_step, rk8_step, STEP_SCRATCH
from .sweep import back_substitute, forward_step, forward_step_inlined
from .._jit import kernel

#: Damped Newton: a step of length lam is accepted when the residual falls to
#: at most (1 - SUFFICIENT_DECREASE * lam) times the last one; otherwise lam is
#: halved, down to MIN_STEP.
SUFFICIENT_DECREASE = 0.2
MIN_STEP = 2.0 ** -10
#: Margin on the predicted next update ``c update^2`` (module docstring).
QUADRATIC_SAFETY = 10.0
#: Updates at or below this are rounding noise: they do not measure ``c``.
ROUNDING_UPDATE = 1e-12

# Outcomes of one pass over the nodes.
_OK, _SINGULAR, _INVALID = 0, 1, 2

# Kernel codes of the statuses the Newton kernel returns (kernels cannot return enums).
_STATUSES = (ClimbStatus.CONVERGED, ClimbStatus.MAX_ITERATIONS, ClimbStatus.SINGULAR,
             ClimbStatus.DIVERGED, ClimbStatus.STALLED)
_CONVERGED, _MAX_ITERATIONS, _SINGULAR_SWEEP, _DIVERGED, _STALLED = range(len(_STATUSES))


class Outcome(NamedTuple):
    """How a Newton run ended (see ``run_newton``)."""

    status: ClimbStatus
    iterations: int
    residual: float
    update: float
    history: tuple
    step: int
    size: np.ndarray = None     # max_n |u_k(n)| of the converged iterate (None: not known)


@kernel(inline=True)
def _loop(step, forward, u, d, constants, h0, v0, x0, m, z, residual, size, linearise):
    """Measure the residual of u and, if asked, linearise about u and start the sweep.

    Parameters
    ----------
    step : function
        ``schemes.euler_step``, ``rk4_step`` or ``rk8_step``.
    forward : function
        ``sweep.forward_step`` or ``forward_step_inlined``.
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
    scratch = np.empty(STEP_SCRATCH)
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
        if linearise and not forward(n, a, g, h0, v0, x0, m, z):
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


# Each pass is compiled for one scheme with its flag a constant: a flag or a scheme tested
# inside the loop over the nodes would cost a good part of the pass, and one kernel for
# every scheme takes longer to compile than one a scheme (numba caches neither closures
# nor kernels that take kernels as arguments, so these are written out).
@kernel
def _linearise_euler(u, d, constants, h0, v0, x0, m, z, residual, size):
    return _loop(euler_step, forward_step_inlined, u, d, constants, h0, v0, x0, m, z, residual,
                 size, True)


@kernel
def _residual_euler(u, d, constants, h0, v0, x0, m, z, residual, size):
    return _loop(euler_step, forward_step, u, d, constants, h0, v0, x0, m, z, residual,
                 size, False)


@kernel
def _linearise_rk4(u, d, constants, h0, v0, x0, m, z, residual, size):
    return _loop(rk4_step, forward_step, u, d, constants, h0, v0, x0, m, z, residual,
                 size, True)


@kernel
def _residual_rk4(u, d, constants, h0, v0, x0, m, z, residual, size):
    return _loop(rk4_step, forward_step, u, d, constants, h0, v0, x0, m, z, residual,
                 size, False)


@kernel
def _linearise_rk8(u, d, constants, h0, v0, x0, m, z, residual, size):
    return _loop(rk8_step, forward_step, u, d, constants, h0, v0, x0, m, z, residual,
                 size, True)


@kernel
def _residual_rk8(u, d, constants, h0, v0, x0, m, z, residual, size):
    return _loop(rk8_step, forward_step, u, d, constants, h0, v0, x0, m, z, residual,
                 size, False)


# IR-inlined into Newton's kernel: as kernels, each would compile every scheme's passes again.
@kernel(inline=True)
def linearising_pass(code, u, d, constants, h0, v0, x0, m, z, residual, size):
    """``_loop``, linearising, for the scheme with kernel ``code``."""
    if code == EULER:
        return _linearise_euler(u, d, constants, h0, v0, x0, m, z, residual, size)
    if code == RK4:
        return _linearise_rk4(u, d, constants, h0, v0, x0, m, z, residual, size)
    return _linearise_rk8(u, d, constants, h0, v0, x0, m, z, residual, size)


@kernel(inline=True)
def residual_pass(code, u, d, constants, h0, v0, x0, m, z, residual, size):
    """``_loop``, residual only, for the scheme with kernel ``code``."""
    if code == EULER:
        return _residual_euler(u, d, constants, h0, v0, x0, m, z, residual, size)
    if code == RK4:
        return _residual_rk4(u, d, constants, h0, v0, x0, m, z, residual, size)
    return _residual_rk8(u, d, constants, h0, v0, x0, m, z, residual, size)


#: The passes by scheme kernel code (``schemes.Scheme.code``), for callers outside the kernels.
LINEARISING_PASSES = (_linearise_euler, _linearise_rk4, _linearise_rk8)
RESIDUAL_PASSES = (_residual_euler, _residual_rk4, _residual_rk8)


class _State(NamedTuple):
    """Where damped Newton stands between its steps (``_newton``)."""

    update: float           # relative length of the last full step (inf: none yet)
    accepted: float         # relative residual of the last accepted iterate (inf: none yet)
    step_length: float      # of the step being tried: 1, or less after damping
    iterations: int         # Newton steps taken
    count: int              # entries of ``history``


@kernel(inline=True)
def _predicted(state, quadratic_constant):
    """Return the predicted next update ``c update^2`` (inf while c is not measured)."""
    if quadratic_constant > 0.0:
        return quadratic_constant * state.update * state.update
    return math.inf


@kernel(inline=True)
def _close_enough(state, quadratic_constant, tolerance):
    """Tell whether the iterate, after a full step, is within tolerance of the solution."""
    return state.step_length == 1.0 and (
        state.update <= tolerance
        or QUADRATIC_SAFETY * _predicted(state, quadratic_constant) <= tolerance)


@kernel(inline=True)
def _rejected(state, residual, residual_tolerance):
    """Tell whether the step just tried leaves too much residual (the damping's test)."""
    return (state.iterations > 0 and residual > residual_tolerance
            and residual > (1.0 - SUFFICIENT_DECREASE * state.step_length) * state.accepted)


@kernel(inline=True)
def _halve(u, previous, state):
    """Go back halfway towards the previous iterate: the damped step."""
    for k in range(4):
        for n in range(u.shape[1]):
            u[k, n] = 0.5 * (u[k, n] + previous[k, n])
    return _State(state.update, state.accepted, 0.5 * state.step_length, state.iterations,
                  state.count)


@kernel(inline=True)
def _accept(state, residual, history):
    """Record the iterate's residual: it is the one the next step starts from."""
    history[state.count] = residual
    return _State(state.update, residual, state.step_length, state.iterations, state.count + 1)


@kernel(inline=True)
def _step(state, m, z, h0, v0, x0, hf, u, previous, size, change, quadratic_constant):
    """Take the full Newton step (the sweep's back-substitution); measure c on the way.

    The iterate it starts from is kept in ``previous`` for the damping.
    """
    for k in range(4):
        for n in range(u.shape[1]):
            previous[k, n] = u[k, n]
    back_substitute(m, z, h0, v0, x0, hf, u, change)
    update = _relative_max(change, size)
    last = state.update if state.step_length == 1.0 else math.inf
    if update > ROUNDING_UPDATE and math.isfinite(last):
        quadratic_constant[0] = max(quadratic_constant[0], update / (last * last))
    return _State(update, state.accepted, 1.0, state.iterations + 1, state.count)


@kernel(inline=True)
def _ended(status, state, residual, update, failed_at):
    """Return ``_newton``'s result (see there)."""
    return status, state.iterations, residual, update, state.count, failed_at


@kernel
def _newton(scheme, u, d, constants, h0, v0, x0, hf, tolerance, residual_tolerance,
            max_iterations, m, z, previous, history, size, quadratic_constant):
    """Run damped Newton + sweep from the iterate u (overwritten with the last iterate).

    Each round: stop if the iterate is close enough and its residual small
    enough; measure the step just taken (linearising a full step in the same
    pass, a damped one once it is accepted); halve it if rejected; otherwise
    accept it and take the next full step.

    Parameters
    ----------
    scheme : int
        The scheme's kernel code (``schemes.Scheme.code``).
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
    size : ndarray, shape (4,)
        Output: ``max_n |u_k(n)|`` of the last iterate measured (the converged one).
    quadratic_constant : ndarray, shape (1,)
        In and out: the quadratic-convergence constant c measured so far (0:
        none yet; module docstring).

    Returns
    -------
    (int, int, float, float, int, int)
        Index into ``_STATUSES``, Newton iterations, final residual and update
        (relative, see the module docstring), number of ``history`` entries,
        and the step at which a singular or invalid state was met (-1: none).
    """
    residual_k = np.empty(4)
    change_k = np.empty(4)
    state = _State(math.inf, math.inf, 1.0, 0, 0)
    while True:
        if _close_enough(state, quadratic_constant[0], tolerance):
            # Only the residual can still be missing: check it alone first (no
            # Jacobian, no sweep); it usually ends the solve.
            code, _, residual = residual_pass(scheme, u, d, constants, h0, v0, x0, m, z,
                                              residual_k, size)
            if code == _OK and residual <= residual_tolerance:
                state = _accept(state, residual, history)
                update = (state.update if state.update <= tolerance else
                          _predicted(state, quadratic_constant[0]))
                return _ended(_CONVERGED, state, residual, update, -1)
        full = state.step_length == 1.0
        if full:    # usually accepted: measured and linearised in one pass
            code, failed_at, residual = linearising_pass(scheme, u, d, constants, h0, v0, x0, m,
                                                         z, residual_k, size)
        else:
            code, failed_at, residual = residual_pass(scheme, u, d, constants, h0, v0, x0, m, z,
                                                      residual_k, size)
        if _rejected(state, residual, residual_tolerance):
            if state.step_length <= MIN_STEP:
                _copy(previous, u)
                return _ended(_DIVERGED if code == _INVALID else _STALLED, state, state.accepted,
                              state.update, failed_at)
            state = _halve(u, previous, state)
            continue
        if code == _INVALID:
            return _ended(_DIVERGED, state, math.inf, state.update, failed_at)
        if not full:
            code, failed_at, _ = linearising_pass(scheme, u, d, constants, h0, v0, x0, m, z,
                                                  residual_k, size)
        state = _accept(state, residual, history)
        if state.iterations == max_iterations:
            return _ended(_MAX_ITERATIONS, state, residual, state.update, -1)
        if code == _SINGULAR:
            return _ended(_SINGULAR_SWEEP, state, residual, state.update, failed_at)
        state = _step(state, m, z, h0, v0, x0, hf, u, previous, size, change_k,
                      quadratic_constant)


@kernel(inline=True)
def _copy(source, target):
    """``target[...] = source``, for arrays of shape (4, N + 1)."""
    for k in range(4):
        for n in range(source.shape[1]):
            target[k, n] = source[k, n]


def run_newton(problem, u, quadratic_constant):
    """Run the Newton kernel from u (overwritten) on its grid.

    ``quadratic_constant`` (shape (1,)) carries the measured
    quadratic-convergence constant c from grid to grid (module docstring).

    Returns
    -------
    Outcome
    """
    samples = u.shape[1]
    history = np.empty(problem.max_iterations + 2)
    size = np.empty(4)
    work = np.empty((3, samples, 4))        # m, z and (reshaped) the previous iterate
    status, iterations, residual, update, count, step = _newton(
        problem.scheme.code, u, problem.horizon / (samples - 1), problem.constants,
        problem.altitude, problem.speed, problem.x0, problem.target, problem.tolerance,
        problem.residual_tolerance, problem.max_iterations, work[0], work[1],
        work[2].reshape(4, samples), history, size, quadratic_constant)
    return Outcome(_STATUSES[status], int(iterations), float(residual), float(update),
                   tuple(history[:count].tolist()), int(step), size)


def relative_residual(problem, u):
    """Return the relative residual of u (module docstring); inf when u is not valid."""
    unused = np.empty((1, 4))       # m, z: a residual pass does not touch them
    code, _, residual = RESIDUAL_PASSES[problem.scheme.code](
        u, problem.horizon / (u.shape[1] - 1), problem.constants,
        problem.altitude, problem.speed, problem.x0, unused, unused, np.empty(4), np.empty(4))
    return residual if code == _OK else math.inf

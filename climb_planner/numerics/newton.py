"""Damped Newton with the paper's sweep on one grid: the compiled passes and the Newton loop.

Each Newton iteration linearises the discrete system about the iterate (one
pass over the steps: the scheme's step map, its Jacobian and the sweep's
forward recursion, ``_pass``) and back-substitutes (``sweep.back_substitute``).

Convergence is judged in the max-norm relative to each state's scale
``scale_k = 1 + max_n |u_k(n)|`` (ft for h and x, rad for gamma, ft/s for V):

- ``update``: ``max_k max_n |u_k(n) - u~_k(n)| / scale_k`` of a full Newton
  step;
- ``residual``: ``max_k max_n |u_k(n+1) - Phi(u(n))_k| / scale_k`` (for Euler
  ``Phi(u) = u + d f(u)``).

The solve has converged when the iterate is within ``tolerance`` of the
discrete solution and its residual is at most ``residual_tolerance``. Newton
converges quadratically: ``update_{k+1} <= c update_k^2`` near the solution,
with ``c`` a property of the problem, not of the grid (measured: 0.5-1.1 on
the paper case at 156, 1250 and 10^4 steps), so the distance of u_k from the
discrete solution, about ``update_{k+1}``, is predicted by ``c update_k^2``.
``c`` is the largest ``update_k / update_{k-1}^2`` observed (over full steps
above rounding, on the coarse grids too). The iterate is accepted without
another linearisation when ``QUADRATIC_SAFETY c update_k^2 <= tolerance`` (or
``update_k <= tolerance``) and a residual-only pass (no Jacobian, no sweep: half
the cost) shows ``residual <= residual_tolerance``; otherwise Newton goes on.
The prediction is what ``update`` then reports.

Newton is damped: a step that does not reduce the residual by at least
SUFFICIENT_DECREASE times its length (and does not already meet
residual_tolerance) is halved, down to MIN_STEP (then the solve has stalled).
"""

import math
from typing import NamedTuple

import numpy as np

from .result import ClimbStatus
from .schemes import EULER, euler_step, RK4, rk4_step, rk8_step, STEP_SCRATCH
from .sweep import back_substitute, forward_step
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


@kernel(inline=True)
def _pass(code, u, d, constants, h0, v0, x0, m, z, residual, size, linearise):
    """``_loop`` with the step of the scheme with kernel ``code``.

    Dispatched here, once a pass: a branch inside the loop over the nodes
    would keep the compiler from specialising the loop to one step.
    """
    if code == EULER:
        return _loop(euler_step, u, d, constants, h0, v0, x0, m, z, residual, size, linearise)
    if code == RK4:
        return _loop(rk4_step, u, d, constants, h0, v0, x0, m, z, residual, size, linearise)
    return _loop(rk8_step, u, d, constants, h0, v0, x0, m, z, residual, size, linearise)


@kernel(inline=True)
def _loop(step, u, d, constants, h0, v0, x0, m, z, residual, size, linearise):
    """Measure the residual of u and, if asked, linearise about u and start the sweep.

    Parameters
    ----------
    step : function
        ``schemes.euler_step``, ``rk4_step`` or ``rk8_step``.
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
def linearising_pass(code, u, d, constants, h0, v0, x0, m, z, residual, size):
    """``_pass``, linearising, for the scheme with kernel ``code``."""
    return _pass(code, u, d, constants, h0, v0, x0, m, z, residual, size, True)


@kernel
def residual_pass(code, u, d, constants, h0, v0, x0, m, z, residual, size):
    """``_pass``, residual only, for the scheme with kernel ``code``.

    (Each pass is compiled with its flag a constant: tested inside the loop
    over the nodes, it would cost a good part of the pass.)
    """
    return _pass(code, u, d, constants, h0, v0, x0, m, z, residual, size, False)


@kernel
def _newton(scheme, u, d, constants, h0, v0, x0, hf, tolerance, residual_tolerance,
            max_iterations, m, z, previous, history, contraction):
    """Run damped Newton + sweep from the iterate u (overwritten with the last iterate).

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
    contraction : ndarray, shape (1,)
        In and out: the quadratic-convergence constant c measured so far (0:
        none yet; module docstring).

    Returns
    -------
    (int, int, float, float, int, int)
        Index into ``_STATUSES``, Newton iterations, final residual and update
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
        predicted = contraction[0] * update * update if contraction[0] > 0.0 else math.inf
        if step_length == 1.0 and (update <= tolerance
                                   or QUADRATIC_SAFETY * predicted <= tolerance):
            # Only the residual can still be missing: check it alone first (no
            # Jacobian, no sweep); it usually ends the solve.
            code, failed_at, residual = residual_pass(scheme, u, d, constants, h0, v0, x0, m,
                                                      z, residual_k, size_k)
            if code == _OK and residual <= residual_tolerance:
                history[count] = residual
                if update > tolerance:
                    update = predicted
                return _CONVERGED, iterations, residual, update, count + 1, -1
        code, failed_at, residual = linearising_pass(scheme, u, d, constants, h0, v0, x0, m,
                                                     z, residual_k, size_k)
        if (iterations > 0 and residual > residual_tolerance
                and residual > (1.0 - SUFFICIENT_DECREASE * step_length) * accepted):
            # Damping: go back halfway towards the previous iterate.
            if step_length <= MIN_STEP:
                for k in range(4):
                    for n in range(big_n + 1):
                        u[k, n] = previous[k, n]
                status = _DIVERGED if code == _INVALID else _STALLED
                return status, iterations, accepted, update, count, failed_at
            step_length *= 0.5
            for k in range(4):
                for n in range(big_n + 1):
                    u[k, n] = 0.5 * (u[k, n] + previous[k, n])
            continue
        if code == _INVALID:
            return _DIVERGED, iterations, math.inf, update, count, failed_at
        accepted = residual
        history[count] = residual
        count += 1
        if iterations == max_iterations:
            return _MAX_ITERATIONS, iterations, residual, update, count, -1
        if code == _SINGULAR:
            return _SINGULAR_SWEEP, iterations, residual, update, count, failed_at
        for k in range(4):
            for n in range(big_n + 1):
                previous[k, n] = u[k, n]
        back_substitute(m, z, h0, v0, x0, hf, u, change_k)
        last = update if step_length == 1.0 else math.inf
        update = _relative_max(change_k, size_k)
        if update > ROUNDING_UPDATE and math.isfinite(last):
            contraction[0] = max(contraction[0], update / (last * last))
        step_length = 1.0
        iterations += 1


def run_newton(problem, u, contraction):
    """Run the Newton kernel from u (overwritten) on its grid.

    ``contraction`` (shape (1,)) carries the measured quadratic-convergence
    constant from grid to grid (module docstring).

    Returns
    -------
    Outcome
    """
    samples = u.shape[1]
    history = np.empty(problem.max_iterations + 2)
    work = np.empty((3, samples, 4))        # m, z and (reshaped) the previous iterate
    status, iterations, residual, update, count, step = _newton(
        problem.scheme.code, u, problem.horizon / (samples - 1), problem.constants,
        problem.altitude, problem.speed, problem.x0, problem.target, problem.tolerance,
        problem.residual_tolerance, problem.max_iterations, work[0], work[1],
        work[2].reshape(4, samples), history, contraction)
    return Outcome(_STATUSES[status], int(iterations), float(residual), float(update),
                   tuple(history[:count].tolist()), int(step))


def relative_residual(problem, u):
    """Return the relative residual of u (module docstring); inf when u is not valid."""
    unused = np.empty((1, 4))       # m, z: a residual pass does not touch them
    code, _, residual = residual_pass(
        problem.scheme.code, u, problem.horizon / (u.shape[1] - 1), problem.constants,
        problem.altitude, problem.speed, problem.x0, unused, unused, np.empty(4), np.empty(4))
    return residual if code == _OK else math.inf

"""Damped Newton with the paper's sweep on one grid: the compiled passes and the Newton loop.

Each Newton iteration linearises the discrete system about the iterate (one
pass over the steps: the scheme's step map, its Jacobian and the sweep's
forward recursion, ``passes``) and back-substitutes (``sweep.back_substitute``).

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

from .passes import _INVALID, _OK, _relative_max, _SINGULAR, linearising_pass, residual_pass
from .result import ClimbStatus
from .sweep import back_substitute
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

"""Newton's passes over the steps, one pair a scheme: residual, Jacobian and the sweep's start.

A linearising pass measures the residual of the iterate u, linearises each
step map about u (the scheme's step and its Jacobian A_n, g_n) and runs the
sweep's forward recursion (``sweep.forward_step``) as it goes; a residual pass
only measures the residual (no Jacobian, no sweep: half the cost). Newton
(``newton``) back-substitutes after a linearising pass. The residual is
relative, in the max-norm of ``newton``'s module docstring:
``max_k max_n |u_k(n+1) - Phi(u(n))_k| / (1 + max_n |u_k(n)|)``.
"""

import math

import numpy as np

from .schemes import EULER, euler_step, RK4, rk4_step, rk8_step, STEP_SCRATCH
from .sweep import forward_step, forward_step_inlined
from .._jit import kernel

# Outcomes of one pass over the nodes.
_OK, _SINGULAR, _INVALID = 0, 1, 2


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


def relative_residual(problem, u):
    """Return the relative residual of u (module docstring); inf when u is not valid."""
    unused = np.empty((1, 4))       # m, z: a residual pass does not touch them
    code, _, residual = RESIDUAL_PASSES[problem.scheme.code](
        u, problem.horizon / (u.shape[1] - 1), problem.constants,
        problem.altitude, problem.speed, problem.x0, unused, unused, np.empty(4), np.empty(4))
    return residual if code == _OK else math.inf

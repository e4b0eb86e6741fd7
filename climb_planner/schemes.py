"""One-step maps u_{n+1} = Phi(u_n) of the time discretisation, and their Jacobians.

Newton linearises Phi about the iterate u~_n, giving the affine recurrence the
sweep solves:

    u_{n+1} = A_n u_n + g_n,   A_n = dPhi/du (u~_n),   g_n = Phi(u~_n) - A_n u~_n.

For the paper's forward Euler, Phi(u) = u + d f(u), so ``A_n = I + d df/du`` and
``g_n = d (f - df/du u~_n)``: the paper's ``(a_kj)_n`` and ``(g_k)_n``. The
classical Runge-Kutta step ``rk4`` is linearised exactly by the chain rule
through its four stages. Both write ``A_n - I`` first and form g_n from the
increment, ``g_n = (Phi(u~) - u~) - (A_n - I) u~``, which avoids the
cancellation of ``Phi(u~) - A_n u~``.
"""

import math

import numpy as np

from ._jit import kernel
from .model import rhs_and_jacobian


def uniform_grid(end, nodes):
    """Return the times j end / nodes, j = 0..nodes: ``np.linspace(0, end, nodes + 1)`` exactly.

    (linspace computes the same products and sets the last to ``end``, at several
    times the cost: a few microseconds a call, several calls a small solve.)
    """
    grid = np.empty(nodes + 1)
    _fill_grid(grid, end / nodes, end)
    return grid


@kernel
def _fill_grid(grid, step, end):
    """``grid[j] = j step``, the last ``end``."""
    last = grid.shape[0] - 1
    for j in range(last):
        grid[j] = j * step
    grid[last] = end


#: Kernel codes of the schemes, and their orders of accuracy.
EULER, RK4 = 0, 1
SCHEMES = {'euler': EULER, 'rk4': RK4}
ORDERS = {EULER: 1, RK4: 4}


@kernel
def _finish(u_n, increment, a, g):
    """Turn the increment Phi - u and the h, gamma, V columns of ``a = A - I`` into A and g.

    (A's x column is that of the identity: f does not depend on x.)
    """
    for k in range(4):
        g[k] = increment[k] - (a[k, 0] * u_n[0] + a[k, 1] * u_n[1] + a[k, 2] * u_n[2])
        a[k, 3] = 0.0
        a[k, k] += 1.0


@kernel(inline=True)
def euler_step(u_n, d, constants, phi, a, g, linearise):
    """Evaluate the forward-Euler step map and its affine linearisation at u_n.

    Parameters
    ----------
    u_n : ndarray, shape (4,)
        The state (h [ft], gamma [rad], V [ft/s], x [ft]) at step n.
    d : float
        Step size [s].
    constants : ndarray, shape (6,)
        ``AircraftParameters.kernel_constants()``.
    phi : ndarray, shape (4,)
        Output: Phi(u_n) = u_n + d f(u_n).
    a, g : ndarray, shapes (4, 4) and (4,)
        Output when ``linearise``: A_n and g_n.
    linearise : bool
        False to evaluate Phi only.
    """
    f, jac = rhs_and_jacobian(u_n[0], u_n[1], u_n[2], constants)
    increment = _scaled(d, f)               # d f
    for k in range(4):
        phi[k] = u_n[k] + increment[k]
    if not linearise:
        return
    for k in range(4):
        for j in range(3):
            a[k, j] = d * jac[k][j]
    _finish(u_n, increment, a, g)


@kernel
def _scaled(s, x):
    """Return s x for a 4-tuple x."""
    return (s * x[0], s * x[1], s * x[2], s * x[3])


@kernel
def _add_scaled(x, s, y):
    """Return x + s y for 4-tuples x, y."""
    return (x[0] + s * y[0], x[1] + s * y[1], x[2] + s * y[2], x[3] + s * y[3])


@kernel
def _chain_row(row, dk, c_d):
    """One row of ``J (I + c_d dk)`` over the columns h, gamma, V (``row``: J's row)."""
    return (row[0] + c_d * (row[0] * dk[0][0] + row[1] * dk[1][0] + row[2] * dk[2][0]),
            row[1] + c_d * (row[0] * dk[0][1] + row[1] * dk[1][1] + row[2] * dk[2][1]),
            row[2] + c_d * (row[0] * dk[0][2] + row[1] * dk[1][2] + row[2] * dk[2][2]))


@kernel
def _chain(jac, dk, c_d):
    """``jac (I + c_d dk)``: the chain rule through one RK4 stage (rows as ``jac``).

    f does not depend on x, so neither does any stage: only the h, gamma and V
    rows of dk enter, and the x column of the result is zero.
    """
    return (_chain_row(jac[0], dk, c_d), _chain_row(jac[1], dk, c_d),
            _chain_row(jac[2], dk, c_d), _chain_row(jac[3], dk, c_d))


@kernel(inline=True)
def rk4_step(u_n, d, constants, phi, a, g, linearise):
    """Evaluate the classical Runge-Kutta step map and its exact linearisation at u_n.

    Phi(u) = u + d (k1 + 2 k2 + 2 k3 + k4) / 6 with k1 = f(u), k2 = f(u + d k1 / 2),
    k3 = f(u + d k2 / 2), k4 = f(u + d k3); dPhi/du follows the stages:
    dk_i = J(stage_i) (I + c_i d dk_{i-1}). Parameters as for ``euler_step``.
    """
    stage = (u_n[0], u_n[1], u_n[2])        # h, gamma, V of the stage (f ignores x)
    increment = (0.0, 0.0, 0.0, 0.0)
    zeros = (0.0, 0.0, 0.0)
    dk = (zeros, zeros, zeros, zeros)       # d k_i / du of the stage just done
    for i in range(4):
        weight = d / 6.0 if i == 0 or i == 3 else d / 3.0
        k_i, jac = rhs_and_jacobian(stage[0], stage[1], stage[2], constants)
        if linearise:
            # dk_i = J (I + c d dk_{i-1}), c d the stage's step from u_n.
            dk = jac if i == 0 else _chain(jac, dk, d if i == 3 else 0.5 * d)
            for k in range(4):
                for j in range(3):
                    a[k, j] = (0.0 if i == 0 else a[k, j]) + weight * dk[k][j]
        increment = _add_scaled(increment, weight, k_i)
        c_next = 0.5 * d if i < 2 else d
        stage = (u_n[0] + c_next * k_i[0], u_n[1] + c_next * k_i[1], u_n[2] + c_next * k_i[2])
    for k in range(4):
        phi[k] = u_n[k] + increment[k]
    if linearise:
        _finish(u_n, increment, a, g)


@kernel(inline=True)
def _march(step, gamma0, h0, v0, x0, d, nodes, constants):
    """Integrate forward with ``step`` from (h0, gamma0, v0, x0); return h after ``nodes`` steps.

    Returns -inf when the state stops being valid (V <= 0 or not finite).
    """
    u_n = np.array([h0, gamma0, v0, x0])
    phi = np.empty(4)
    a = np.empty((4, 4))
    g = np.empty(4)
    for _ in range(nodes):
        step(u_n, d, constants, phi, a, g, False)
        if not (phi[2] > 0.0 and math.isfinite(phi[0] + phi[1] + phi[2])):
            return -math.inf
        for k in range(4):
            u_n[k] = phi[k]
    return u_n[0]


@kernel
def march_euler(gamma0, h0, v0, x0, d, nodes, constants):
    """``_march`` with forward Euler."""
    return _march(euler_step, gamma0, h0, v0, x0, d, nodes, constants)


@kernel
def march_rk4(gamma0, h0, v0, x0, d, nodes, constants):
    """``_march`` with RK4."""
    return _march(rk4_step, gamma0, h0, v0, x0, d, nodes, constants)


#: The forward march of each scheme, by kernel code.
MARCHES = {EULER: march_euler, RK4: march_rk4}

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

    (linspace computes the same products and sets the last to ``end``, at three
    times the cost: a few microseconds a call, several calls a small solve.)
    """
    grid = np.arange(nodes + 1) * (end / nodes)
    grid[-1] = end
    return grid


#: Kernel codes of the schemes, and their orders of accuracy.
EULER, RK4 = 0, 1
SCHEMES = {'euler': EULER, 'rk4': RK4}
ORDERS = {EULER: 1, RK4: 4}


@kernel
def _finish(u_n, increment, a, g):
    """Turn the increment and ``a = A - I`` into Phi - u (kept), A and g."""
    for k in range(4):
        g[k] = increment[k] - (a[k, 0] * u_n[0] + a[k, 1] * u_n[1]
                               + a[k, 2] * u_n[2] + a[k, 3] * u_n[3])
        a[k, k] += 1.0


@kernel(inline=True)
def euler_step(u_n, d, constants, phi, a, g, linearise, scratch):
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
    scratch : ndarray, shape (4, 4, 4)
        Work space.
    """
    f = scratch[0, 0]
    jac = scratch[1]
    rhs_and_jacobian(u_n[0], u_n[1], u_n[2], constants, f, jac, linearise)
    for k in range(4):
        f[k] *= d                   # the increment d f
        phi[k] = u_n[k] + f[k]
    if not linearise:
        return
    for k in range(4):
        for j in range(4):
            a[k, j] = d * jac[k, j]
    _finish(u_n, f, a, g)


@kernel(inline=True)
def rk4_step(u_n, d, constants, phi, a, g, linearise, scratch):
    """Evaluate the classical Runge-Kutta step map and its exact linearisation at u_n.

    Phi(u) = u + d (k1 + 2 k2 + 2 k3 + k4) / 6 with k1 = f(u), k2 = f(u + d k1 / 2),
    k3 = f(u + d k2 / 2), k4 = f(u + d k3); dPhi/du follows the stages:
    dk_i = J(stage_i) (I + c_i d dk_{i-1}). Parameters as for ``euler_step``.
    """
    stage = scratch[0, 0]
    k_i = scratch[0, 1]
    increment = scratch[0, 2]
    jac = scratch[1]
    dk = scratch[2]                 # d k_i / du of the stage just done
    dk_next = scratch[3]
    for k in range(4):
        stage[k] = u_n[k]
        increment[k] = 0.0
    for i in range(4):
        weight = d / 6.0 if i == 0 or i == 3 else d / 3.0
        rhs_and_jacobian(stage[0], stage[1], stage[2], constants, k_i, jac, linearise)
        if linearise:
            if i == 0:
                for k in range(4):
                    for j in range(4):
                        dk_next[k, j] = jac[k, j]
            else:
                # dk_next = jac (I + c d dk), c d the stage's step from u_n.
                c_d = d if i == 3 else 0.5 * d
                for k in range(4):
                    for j in range(4):
                        dk_next[k, j] = jac[k, j] + c_d * (
                            jac[k, 0] * dk[0, j] + jac[k, 1] * dk[1, j]
                            + jac[k, 2] * dk[2, j] + jac[k, 3] * dk[3, j])
            for k in range(4):
                for j in range(4):
                    a[k, j] = (0.0 if i == 0 else a[k, j]) + weight * dk_next[k, j]
                    dk[k, j] = dk_next[k, j]
        c_next = 0.5 * d if i < 2 else d
        for k in range(4):
            increment[k] += weight * k_i[k]
            stage[k] = u_n[k] + c_next * k_i[k]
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
    scratch = np.empty((4, 4, 4))
    for _ in range(nodes):
        step(u_n, d, constants, phi, a, g, False, scratch)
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

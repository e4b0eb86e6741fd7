"""One-step maps u_{n+1} = Phi(u_n) of the time discretisation, and their Jacobians.

Newton linearises Phi about the iterate u~_n, giving the affine recurrence the
sweep solves:

    u_{n+1} = A_n u_n + g_n,   A_n = dPhi/du (u~_n),   g_n = Phi(u~_n) - A_n u~_n.

For the paper's forward Euler, Phi(u) = u + d f(u), so ``A_n = I + d df/du`` and
``g_n = d (f - df/du u~_n)``: the paper's ``(a_kj)_n`` and ``(g_k)_n``.
"""

from ._jit import kernel
from .model import rhs_and_jacobian


@kernel(inline=True)
def euler_step(u_n, d, constants, f, jac, phi, a, g, linearise):
    """Evaluate the forward-Euler step map and its affine linearisation at u_n.

    Parameters
    ----------
    u_n : ndarray, shape (4,)
        The state (h [ft], gamma [rad], V [ft/s], x [ft]) at step n.
    d : float
        Step size [s].
    constants : ndarray, shape (6,)
        ``AircraftParameters.kernel_constants()``.
    f, jac : ndarray, shapes (4,) and (4, 4)
        Scratch for the model's f(u_n) and df/du(u_n).
    phi : ndarray, shape (4,)
        Output: Phi(u_n) = u_n + d f(u_n).
    a, g : ndarray, shapes (4, 4) and (4,)
        Output when ``linearise``: A_n and g_n.
    linearise : bool
        False to evaluate Phi only.
    """
    rhs_and_jacobian(u_n[0], u_n[1], u_n[2], constants, f, jac, linearise)
    for k in range(4):
        phi[k] = u_n[k] + d * f[k]
    if not linearise:
        return
    for k in range(4):
        for j in range(4):
            a[k, j] = d * jac[k, j]
        a[k, k] += 1.0
    for k in range(4):
        # d (f - J u~): the paper's form, free of the cancellation in phi - A u~.
        g[k] = d * (f[k] - (jac[k, 0] * u_n[0] + jac[k, 1] * u_n[1]
                            + jac[k, 2] * u_n[2] + jac[k, 3] * u_n[3]))

"""The package's kernels driven whole from Python, for tests: every step of a sweep, many states.

The package calls these kernels step by step from inside Newton's kernel; the
tests call them on a whole system or a whole array of states at once, to hold
them against independent references (``references``).
"""

from climb_planner.numerics.model import PAPER_AIRCRAFT, rhs_and_jacobian
from climb_planner.numerics.sweep import back_substitute, forward_step
import numpy as np


class SingularStepError(ArithmeticError):
    """The sweep met a zero pivot at ``step``: u1(n+1) does not determine u1(n)."""

    def __init__(self, step):
        super().__init__(f'singular sweep step {step}: the pivot the paper inverts is zero')
        self.step = step


def sweep(a, g, h0, v0, x0, hf):
    """Solve u_{n+1} = A_n u_n + g_n, u1(0) = h0, u3(0) = V0, u4(0) = x0, u1(N) = hf.

    ``a`` has shape (N, 4, 4), ``g`` (N, 4); returns u, shape (4, N + 1), by the
    package's forward steps and back-substitution.
    """
    a = np.ascontiguousarray(a, dtype=float)
    g = np.ascontiguousarray(g, dtype=float)
    big_n = a.shape[0]
    if a.shape != (big_n, 4, 4) or g.shape != (big_n, 4) or big_n < 1:
        raise ValueError(f'a must have shape (N, 4, 4) and g (N, 4), got {a.shape} and {g.shape}')
    m, z = np.zeros((big_n + 1, 4)), np.zeros((big_n + 1, 4))
    for n in range(big_n):
        if not forward_step(n, a[n], g[n], float(h0), float(v0), float(x0), m, z):
            raise SingularStepError(n)
    u = np.zeros((4, big_n + 1))
    back_substitute(m, z, float(h0), float(v0), float(x0), float(hf), u, np.empty(4))
    return u


def evaluate(u, aircraft=PAPER_AIRCRAFT):
    """Return f (4, n) and its Jacobian (n, 4, 4) at the states ``u`` (4, n): the model's kernel.

    States are columns of h [ft], gamma [rad], V [ft/s], x [ft].
    """
    u = np.asarray(u, dtype=float)
    if u.ndim != 2 or u.shape[0] != 4:
        raise ValueError(f'u must have shape (4, n), got {u.shape}')
    constants = aircraft.kernel_constants()
    f, jac = np.empty_like(u), np.zeros((u.shape[1], 4, 4))
    for n in range(u.shape[1]):
        f_n, jac_n = rhs_and_jacobian(u[0, n], u[1, n], u[2, n], constants)
        f[:, n] = f_n
        jac[n, :, :3] = jac_n
    return f, jac

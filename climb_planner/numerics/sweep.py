"""The paper's sweep for a linear two-point difference system (Botelho, section 2).

Solves, for n = 0..N-1 and a 4-vector u_n (paper's ``(u_k)_n``),

    u_{n+1} = A_n u_n + g_n,
    u1(0) = h0,  u3(0) = V0,  u4(0) = x0,  u1(N) = hf.

Forward recursion: every u_k(n), k = 2..4, is an affine function of u1(n),
``u_k(n) = m_k[n] u1(n) + z_k[n]``; the k = 1 equation of step n then gives
``u1(n) = m~1[n] u1(n+1) + z~1[n]`` (m~1 is the inverse of the paper's bracket
``a11 + a12 m2 + a13 m3 + a14 m4``). Back-substitution starts from u1(N) = hf and
ends with ``u2(0) = m2[0] u1(1) + z~2[0]``. O(N) time and memory.

Coefficient storage (shared by the forward and backward passes), two arrays of
shape (N + 1, 4):

- row n >= 1: ``m[n, 0], z[n, 0] = m~1[n], z~1[n]``; ``m[n, k], z[n, k]`` for
  k = 1..3 hold the paper's m_{k+1}[n], z_{k+1}[n] (m_1 = 1, z_1 = 0 implied);
- row 0: ``m[0, 1], z[0, 1] = m2[0], z~2[0]`` (the rest is unused).

The sweep knows nothing of the model or the scheme that produced A and g.
"""

import math

from .._jit import kernel


def _forward_step(n, a, g, h0, v0, x0, m, z):
    """Do one step of the forward recursion (``forward_step``, ``forward_step_inlined``).

    Parameters
    ----------
    n : int
        Step index, 0 <= n < N.
    a : ndarray, shape (4, 4)
        A_n.
    g : ndarray, shape (4,)
        g_n.
    h0, v0, x0 : float
        Boundary values u1(0), u3(0), u4(0).
    m, z : ndarray, shape (N + 1, 4)
        Coefficients; row n is completed and row n + 1 written.

    Returns
    -------
    bool
        False when the pivot is zero or its inverse is not finite (singular).
    """
    if n == 0:
        # u_j(0) = mt_j u1(1) + zt_j: only u2(0) is unknown, from the k = 1 equation.
        if a[0, 1] == 0.0:
            return False
        mt1 = 0.0
        mt2 = 1.0 / a[0, 1]
        mt3 = 0.0
        mt4 = 0.0
        zt1 = h0
        zt2 = -(g[0] + a[0, 0] * h0 + a[0, 2] * v0 + a[0, 3] * x0) * mt2
        zt3 = v0
        zt4 = x0
        m[0, 1] = mt2
        z[0, 1] = zt2
    else:
        m2 = m[n, 1]
        m3 = m[n, 2]
        m4 = m[n, 3]
        pivot = a[0, 0] + a[0, 1] * m2 + a[0, 2] * m3 + a[0, 3] * m4
        if pivot == 0.0:
            return False
        mt1 = 1.0 / pivot
        zt1 = -mt1 * (a[0, 1] * z[n, 1] + a[0, 2] * z[n, 2] + a[0, 3] * z[n, 3] + g[0])
        mt2 = m2 * mt1
        mt3 = m3 * mt1
        mt4 = m4 * mt1
        zt2 = m2 * zt1 + z[n, 1]
        zt3 = m3 * zt1 + z[n, 2]
        zt4 = m4 * zt1 + z[n, 3]
        m[n, 0] = mt1
        z[n, 0] = zt1
    if not (math.isfinite(mt1) and math.isfinite(mt2)):
        return False
    for k in range(1, 4):
        m[n + 1, k] = a[k, 0] * mt1 + a[k, 1] * mt2 + a[k, 2] * mt3 + a[k, 3] * mt4
        z[n + 1, k] = a[k, 0] * zt1 + a[k, 1] * zt2 + a[k, 2] * zt3 + a[k, 3] * zt4 + g[k]
    return True


#: The forward step as a kernel its callers call: LLVM does not inline it (its arrays,
#: unpacked, make forty arguments).
forward_step = kernel(_forward_step)
#: The same step IR-inlined into its caller, for the Euler linearising pass: the cheapest
#: pass, where the call is a visible part of a step; in the others the step's own work hides
#: it, and a second inlined copy of the sweep would only add to their compile time.
forward_step_inlined = kernel(inline=True)(_forward_step)


@kernel
def back_substitute(m, z, h0, v0, x0, hf, u, change):
    """Recover u from the coefficients, from u1(N) = hf down to u2(0).

    Parameters
    ----------
    m, z : ndarray, shape (N + 1, 4)
        Coefficients from ``forward_step`` for n = 0..N-1.
    h0, v0, x0, hf : float
        Boundary values.
    u : ndarray, shape (4, N + 1)
        Overwritten with the solution (rows h, gamma, V, x).
    change : ndarray, shape (4,)
        Output: the largest ``|new - old|`` of each row of u (what Newton needs).
    """
    big_n = m.shape[0] - 1
    for k in range(4):
        change[k] = 0.0
    u1 = hf
    for n in range(big_n, 0, -1):
        if n < big_n:
            u1 = m[n, 0] * u1 + z[n, 0]
        change[0] = max(change[0], abs(u1 - u[0, n]))
        u[0, n] = u1
        for k in range(1, 4):
            value = m[n, k] * u1 + z[n, k]
            change[k] = max(change[k], abs(value - u[k, n]))
            u[k, n] = value
    u2 = m[0, 1] * u[0, 1] + z[0, 1]
    for k, value in ((0, h0), (1, u2), (2, v0), (3, x0)):
        change[k] = max(change[k], abs(value - u[k, 0]))
        u[k, 0] = value

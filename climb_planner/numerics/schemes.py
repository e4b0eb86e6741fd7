"""One-step maps u_{n+1} = Phi(u_n) of the time discretisation, and their Jacobians.

Newton linearises Phi about the iterate u~_n, giving the affine recurrence the
sweep solves:

    u_{n+1} = A_n u_n + g_n,   A_n = dPhi/du (u~_n),   g_n = Phi(u~_n) - A_n u~_n.

For the paper's forward Euler, Phi(u) = u + d f(u), so ``A_n = I + d df/du`` and
``g_n = d (f - df/du u~_n)``: the paper's ``(a_kj)_n`` and ``(g_k)_n``. The
classical Runge-Kutta step ``rk4`` is linearised exactly by the chain rule
through its four stages, and ``rk8`` (the eighth-order tableau of Dormand and
Prince's DOP853, as a fixed step) through its twelve: to an error of 1e-9 the
paper's climb takes 4 ``rk8`` steps, 64 of RK4. All write ``A_n - I`` first and form g_n from the
increment, ``g_n = (Phi(u~) - u~) - (A_n - I) u~``, which avoids the
cancellation of ``Phi(u~) - A_n u~``.
"""

import math
from typing import NamedTuple

import numpy as np

from .model import rhs_and_jacobian
from .._jit import kernel


#: Kernel codes of the schemes (``Scheme.code``).
EULER, RK4, RK8 = 0, 1, 2
#: The steps' ``linearise`` for one direction's image only (``march``'s slope);
#: False and True: the map alone, the map with A_n and g_n.
TANGENT = 2


class Scheme(NamedTuple):
    """One time-stepping scheme: everything the solver reads about it.

    Its step map is a kernel (``euler_step``, ...) that the kernels stepping
    (``march``, ``newton``'s passes) call by ``code``: a scheme is added here,
    in ``march``'s branch and in ``newton``'s two passes.
    """

    name: str               # as a request gives it
    code: int               # as the kernels take it
    step_name: str          # what its steps are called in messages
    order: int              # p: its error falls as d^p
    stages: int             # evaluations of f a step
    guess_points: int       # Lagrange points of a guess resampled between grids (``guess``)
    pilot_nodes: int        # the first grid of ``accuracy`` mode
    estimate_order: int     # q of the error estimate (``accuracy``)
    order_observed: bool    # q no more than the order a third grid shows (``accuracy``)
    bound: bool             # the error measure is a bound from N / 2 steps, its premise
    #                         checked on N / 4; the ladder's guesses are marched, not resampled


#: The schemes by name.
SCHEMES = {scheme.name: scheme for scheme in (
    # A guess between grids: linear for Euler, cubic for RK4 (its error, O(d^4), is then
    # below the scheme's), degree 5 for rk8 (whose ladder marches instead where it can).
    Scheme('euler', EULER, 'Euler', order=1, stages=1, guess_points=2, pilot_nodes=1000,
           estimate_order=1, order_observed=False, bound=False),
    Scheme('rk4', RK4, 'RK4', order=4, stages=4, guess_points=4, pilot_nodes=16,
           estimate_order=4, order_observed=True, bound=False),
    Scheme('rk8', RK8, 'rk8', order=8, stages=12, guess_points=6, pilot_nodes=4,
           estimate_order=1, order_observed=False, bound=True))}

#: ``rk8``: the 8th-order explicit Runge-Kutta method of Dormand and Prince
#: (DOP853: Hairer, Norsett, Wanner, Solving Ordinary Differential Equations I,
#: 2nd ed., II.10) as a fixed step, its 12 stages' a_ij (row i: j < i) and
#: weights b_i, as scipy.integrate's DOP853 holds them (a test compares).
_RK8_A_ROWS = (
    (),
    (0.05260015195876773,),
    (0.0197250569845379, 0.0591751709536137),
    (0.02958758547680685, 0.0, 0.08876275643042054),
    (0.2413651341592667, 0.0, -0.8845494793282861, 0.924834003261792),
    (0.037037037037037035, 0.0, 0.0, 0.17082860872947386, 0.12546768756682242),
    (0.037109375, 0.0, 0.0, 0.17025221101954405, 0.06021653898045596, -0.017578125),
    (0.03709200011850479, 0.0, 0.0, 0.17038392571223998, 0.10726203044637328,
     -0.015319437748624402, 0.008273789163814023),
    (0.6241109587160757, 0.0, 0.0, -3.3608926294469414, -0.868219346841726, 27.59209969944671,
     20.154067550477894, -43.48988418106996),
    (0.47766253643826434, 0.0, 0.0, -2.4881146199716677, -0.590290826836843,
     21.230051448181193, 15.279233632882423, -33.28821096898486, -0.020331201708508627),
    (-0.9371424300859873, 0.0, 0.0, 5.186372428844064, 1.0914373489967295, -8.149787010746927,
     -18.52006565999696, 22.739487099350505, 2.4936055526796523, -3.0467644718982196),
    (2.273310147516538, 0.0, 0.0, -10.53449546673725, -2.0008720582248625, -17.9589318631188,
     27.94888452941996, -2.8589982771350235, -8.87285693353063, 12.360567175794303,
     0.6433927460157636),
)
_RK8_B = (0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003,
          -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034,
          0.04471061572777259)
RK8_STAGES = len(_RK8_B)
RK8_A = np.array([row + (0.0,) * (RK8_STAGES - len(row)) for row in _RK8_A_ROWS])
RK8_B = np.array(_RK8_B)
#: The work space a step takes (``rk8`` uses it; the others ignore it).
STEP_SCRATCH = (RK8_STAGES, 16)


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
    scratch : ndarray, shape STEP_SCRATCH
        Work space (``rk8``'s stages; the other schemes ignore it).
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
def _times(row, d0, d1, d2):
    """Return a row of J times the 3 x 3 ds given by its rows d0, d1, d2 (h, gamma, V)."""
    return (row[0] * d0[0] + row[1] * d1[0] + row[2] * d2[0],
            row[0] * d0[1] + row[1] * d1[1] + row[2] * d2[1],
            row[0] * d0[2] + row[1] * d1[2] + row[2] * d2[2])


@kernel(inline=True)
def rk4_step(u_n, d, constants, phi, a, g, linearise, scratch):
    """Evaluate the classical Runge-Kutta step map and its exact linearisation at u_n.

    Phi(u) = u + d (k1 + 2 k2 + 2 k3 + k4) / 6 with k1 = f(u), k2 = f(u + d k1 / 2),
    k3 = f(u + d k2 / 2), k4 = f(u + d k3); dPhi/du follows the stages:
    dk_i = J(stage_i) ds_i, ds_i = I + c_i d dk_{i-1}, over the h, gamma, V
    columns (f ignores x: so does every stage). ``linearise`` TANGENT: the
    same chain rule for one direction, g[:3] on entry, ``A_n g[:3]`` in g[:3]
    on exit (``march``'s slope), A and g[3] untouched. Parameters as for
    ``euler_step``.
    """
    stage = (u_n[0], u_n[1], u_n[2])        # h, gamma, V of the stage (f ignores x)
    increment = (0.0, 0.0, 0.0, 0.0)
    zeros = (0.0, 0.0, 0.0)
    dk = (zeros, zeros, zeros, zeros)       # d k_i / du of the stage just done
    direction = (g[0], g[1], g[2]) if linearise == TANGENT else zeros
    moved = direction                       # the direction's image so far, A_n - I
    tangent = zeros                         # d k_i along the direction
    for i in range(4):
        weight = d / 6.0 if i == 0 or i == 3 else d / 3.0
        k_i, jac = rhs_and_jacobian(stage[0], stage[1], stage[2], constants)
        if linearise == TANGENT:            # dk_i = J (t + c_i d dk_{i-1}) t
            c = 0.0 if i == 0 else (d if i == 3 else 0.5 * d)
            ds = (direction[0] + c * tangent[0], direction[1] + c * tangent[1],
                  direction[2] + c * tangent[2])
            tangent = (jac[0][0] * ds[0] + jac[0][1] * ds[1] + jac[0][2] * ds[2],
                       jac[1][0] * ds[0] + jac[1][1] * ds[1] + jac[1][2] * ds[2],
                       jac[2][0] * ds[0] + jac[2][1] * ds[1] + jac[2][2] * ds[2])
            moved = (moved[0] + weight * tangent[0], moved[1] + weight * tangent[1],
                     moved[2] + weight * tangent[2])
        elif linearise:
            if i > 0:                       # dk_i = J ds_i, c the stage's step from u_n
                c = d if i == 3 else 0.5 * d
                d0 = (1.0 + c * dk[0][0], c * dk[0][1], c * dk[0][2])
                d1 = (c * dk[1][0], 1.0 + c * dk[1][1], c * dk[1][2])
                d2 = (c * dk[2][0], c * dk[2][1], 1.0 + c * dk[2][2])
                jac = (_times(jac[0], d0, d1, d2), _times(jac[1], d0, d1, d2),
                       _times(jac[2], d0, d1, d2), _times(jac[3], d0, d1, d2))
            dk = jac
            for k in range(4):
                for j in range(3):
                    a[k, j] = (0.0 if i == 0 else a[k, j]) + weight * dk[k][j]
        increment = _add_scaled(increment, weight, k_i)
        c_next = 0.5 * d if i < 2 else d
        stage = (u_n[0] + c_next * k_i[0], u_n[1] + c_next * k_i[1], u_n[2] + c_next * k_i[2])
    for k in range(4):
        phi[k] = u_n[k] + increment[k]
    if linearise == TANGENT:
        g[0], g[1], g[2] = moved
    elif linearise:
        _finish(u_n, increment, a, g)


@kernel     # not IR-inlined like the other steps: its 4 callers share one compiled copy
def rk8_step(u_n, d, constants, phi, a, g, linearise, scratch):
    """Evaluate the ``rk8`` step map and its exact linearisation at u_n.

    Phi(u) = u + d sum_i b_i k_i, k_i = f(s_i), s_i = u + d sum_{j<i} a_ij k_j;
    dPhi/du follows the stages: dk_i = J(s_i) ds_i, ds_i = I + d sum_{j<i} a_ij
    dk_j, over the h, gamma, V columns (f ignores x). ``scratch``
    (STEP_SCRATCH) keeps row i: k_i (0-3) and dk_i (4-15, row-major 4 x 3) for
    the stages after it. ``linearise`` TANGENT: the same for one direction, as
    in ``rk4_step`` (dk_i's h, gamma, V in 4-6). Other parameters as for
    ``euler_step``.
    """
    increment = (0.0, 0.0, 0.0, 0.0)
    direction = (g[0], g[1], g[2]) if linearise == TANGENT else (0.0, 0.0, 0.0)
    moved = direction                       # the direction's image so far
    for i in range(RK8_STAGES):
        s0, s1, s2 = u_n[0], u_n[1], u_n[2]
        d0, d1, d2 = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)     # ds_i's rows
        t0, t1, t2 = direction                                              # or ds_i t
        for j in range(i):
            c = d * RK8_A[i, j]
            if c != 0.0:
                s0 += c * scratch[j, 0]
                s1 += c * scratch[j, 1]
                s2 += c * scratch[j, 2]
                if linearise == TANGENT:
                    t0 += c * scratch[j, 4]
                    t1 += c * scratch[j, 5]
                    t2 += c * scratch[j, 6]
                elif linearise:
                    d0 = (d0[0] + c * scratch[j, 4], d0[1] + c * scratch[j, 5],
                          d0[2] + c * scratch[j, 6])
                    d1 = (d1[0] + c * scratch[j, 7], d1[1] + c * scratch[j, 8],
                          d1[2] + c * scratch[j, 9])
                    d2 = (d2[0] + c * scratch[j, 10], d2[1] + c * scratch[j, 11],
                          d2[2] + c * scratch[j, 12])
        f, jac = rhs_and_jacobian(s0, s1, s2, constants)
        weight = d * RK8_B[i]
        increment = _add_scaled(increment, weight, f)
        for r in range(4):
            scratch[i, r] = f[r]
        if linearise == TANGENT:            # dk_i t = J ds_i t, for h, gamma, V
            for r in range(3):
                dk_t = jac[r][0] * t0 + jac[r][1] * t1 + jac[r][2] * t2
                scratch[i, 4 + r] = dk_t
            moved = (moved[0] + weight * scratch[i, 4], moved[1] + weight * scratch[i, 5],
                     moved[2] + weight * scratch[i, 6])
        elif linearise:                     # dk_i = J ds_i, row by row; A - I += weight dk_i
            for r in range(4):
                dk = _times(jac[r], d0, d1, d2)
                for col in range(3):
                    scratch[i, 4 + 3 * r + col] = dk[col]
                    a[r, col] = (0.0 if i == 0 else a[r, col]) + weight * dk[col]
    for r in range(4):
        phi[r] = u_n[r] + increment[r]
    if linearise == TANGENT:
        g[0], g[1], g[2] = moved
    elif linearise:
        _finish(u_n, increment, a, g)


@kernel
def _rk4_call(u_n, d, constants, phi, a, g, linearise, scratch):
    """``rk4_step`` as a call, for ``march``.

    IR-inlined into ``march``'s loop, RK4's stages make the Euler march there
    1.5 times slower.
    """
    rk4_step(u_n, d, constants, phi, a, g, linearise, scratch)


@kernel
def march(scheme, gamma0, h0, v0, x0, d, nodes, constants, slope, path):
    """Integrate forward with the step of ``scheme`` (a kernel code) from (h0, gamma0, v0, x0).

    Returns h(t_f) [ft] after ``nodes`` steps of d [s], its derivative by
    gamma(0) [ft/rad] when ``slope`` (the tangent ``s_{n+1} = A_n s_n`` from
    s_0 = the gamma unit vector; nan otherwise) and the climb rate V sin(gamma)
    at t_f [ft/s]: -inf, nan, nan when the state stops being valid (V <= 0 or
    not finite). ``path``, shape (4, nodes + 1), receives every state when it
    has that many columns. (One kernel for every scheme: the branch per step
    costs nothing measurable, a kernel each would cost its compile time.)
    """
    u_n = np.empty(4)               # filled: np.array of a list is one more numba kernel
    u_n[0], u_n[1], u_n[2], u_n[3] = h0, gamma0, v0, x0
    phi = np.empty(4)
    a = np.empty((4, 4))
    g = np.empty(4)
    scratch = np.empty(STEP_SCRATCH)
    keep = path.shape[1] == nodes + 1
    s0, s1, s2 = 0.0, 1.0, 0.0              # d(h, gamma, V) / d gamma(0)
    mode = TANGENT if slope else 0
    for n in range(nodes):
        if keep:
            for k in range(4):
                path[k, n] = u_n[k]
        g[0], g[1], g[2] = s0, s1, s2       # the direction, for TANGENT
        if scheme == EULER:
            euler_step(u_n, d, constants, phi, a, g, slope, scratch)
        elif scheme == RK4:
            _rk4_call(u_n, d, constants, phi, a, g, mode, scratch)
        elif slope:     # rk8_step with a literal flag: one specialisation each
            rk8_step(u_n, d, constants, phi, a, g, TANGENT, scratch)
        else:
            rk8_step(u_n, d, constants, phi, a, g, False, scratch)
        if not (phi[2] > 0.0 and math.isfinite(phi[0] + phi[1] + phi[2])):
            return -math.inf, math.nan, math.nan
        if scheme == EULER and slope:       # A_n s: Euler's A is cheap, its Jacobian at hand
            s0, s1, s2 = (a[0, 0] * s0 + a[0, 1] * s1 + a[0, 2] * s2,
                          a[1, 0] * s0 + a[1, 1] * s1 + a[1, 2] * s2,
                          a[2, 0] * s0 + a[2, 1] * s1 + a[2, 2] * s2)
        elif slope:
            s0, s1, s2 = g[0], g[1], g[2]
        for k in range(4):
            u_n[k] = phi[k]
    if keep:
        for k in range(4):
            path[k, nodes] = u_n[k]
    return u_n[0], (s0 if slope else math.nan), u_n[2] * math.sin(u_n[1])


@kernel
def prolong_rk8(coarse, out, d, constants):
    """Fill ``out`` (N + 1 samples) from ``coarse`` (M + 1 samples, M dividing N).

    The coarse samples where they fall, and between them the ``rk8`` steps of d
    marched from each (``march``): the ladder's guess for ``rk8`` (``guess``).
    """
    ratio = (out.shape[1] - 1) // (coarse.shape[1] - 1)
    path = np.empty((4, ratio))
    # RK8 and False as variables: literals would compile ``march`` again, for them.
    scheme, slope = np.int64(RK8), ratio < 0
    for n in range(coarse.shape[1] - 1):
        path[:, :] = math.nan               # what a march that stops early leaves
        march(scheme, coarse[1, n], coarse[0, n], coarse[2, n], coarse[3, n], d, ratio - 1,
              constants, slope, path)
        for k in range(4):
            for s in range(ratio):
                out[k, ratio * n + s] = path[k, s]
    for k in range(4):
        out[k, out.shape[1] - 1] = coarse[k, coarse.shape[1] - 1]

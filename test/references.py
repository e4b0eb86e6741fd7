"""Independent references for the tests and benchmarks.

Nothing here imports climb_planner: the model is written again from the
paper's formulas (its literal form, section 3), the linear system is assembled
as a sparse matrix and solved by a generic direct solver, and the boundary
value problem is solved by single shooting on gamma(0).
"""

import math

import numpy as np
from scipy import integrate, linalg, optimize, sparse
from scipy.integrate._ivp import dop853_coefficients
from scipy.sparse import linalg as sparse_linalg

# The paper's constants, section 3.
M_F = 120000.0 * 2.2
S_F = 260.0 * 3.2 ** 2
A_DEG = 12.0
E3 = 0.19
G = 32.0
RHO0 = 0.00239
B9 = 26600.0
C_L = -0.0005225 * A_DEG ** 2 + 0.003506 * A_DEG + 0.1577 * 4.5
C_D = 0.0001432 * A_DEG ** 2 + 0.0058 * A_DEG + 0.2204 * 1.8


def paper_rhs(h, gamma, v, wing_area=S_F):
    """f(u) exactly as the paper writes it (works on scalars and arrays)."""
    rho = RHO0 * np.exp(-h / B9)
    lift = 0.5 * rho * v ** 2 * C_L * wing_area
    drag = 0.5 * rho * v ** 2 * C_D * wing_area
    thrust = drag + M_F * G * np.sin(gamma)
    return (v * np.sin(gamma),
            (thrust * np.sin(E3) + lift) / (M_F * v) - G / v * np.cos(gamma),
            (thrust * np.cos(E3) - drag) / M_F - G * np.sin(gamma),
            v * np.cos(gamma))


def paper_jacobian(h, gamma, v):
    """df/du by hand-independent means: complex-step differentiation of paper_rhs.

    Returns an array of shape (n, 4, 4).
    """
    h, gamma, v = (np.atleast_1d(np.asarray(w, dtype=float)) for w in (h, gamma, v))
    step = 1e-30
    jac = np.zeros((h.size, 4, 4))
    for j, (dh, dg, dv) in enumerate(((1, 0, 0), (0, 1, 0), (0, 0, 1))):
        f = paper_rhs(h + 1j * step * dh, gamma + 1j * step * dg, v + 1j * step * dv)
        for k in range(4):
            jac[:, k, j] = np.imag(f[k]) / step
    return jac


def euler_final_state(gamma0, h0, v0, x0, horizon, nodes):
    """March the paper's forward-Euler recursion from (h0, gamma0, v0, x0)."""
    d = horizon / nodes
    h, gamma, v, x = h0, gamma0, v0, x0
    sin, cos, exp = math.sin, math.cos, math.exp
    for _ in range(nodes):
        rho = RHO0 * exp(-h / B9)
        lift = 0.5 * rho * v * v * C_L * S_F
        drag = 0.5 * rho * v * v * C_D * S_F
        thrust = drag + M_F * G * sin(gamma)
        h, gamma, v, x = (h + d * v * sin(gamma),
                          gamma + d * ((thrust * sin(E3) + lift) / (M_F * v) - G / v * cos(gamma)),
                          v + d * ((thrust * cos(E3) - drag) / M_F - G * sin(gamma)),
                          x + d * v * cos(gamma))
    return h, gamma, v, x


def euler_trajectory(gamma0, h0, v0, x0, horizon, nodes):
    """Return every state of the forward-Euler march from (h0, gamma0, v0, x0): (4, nodes + 1)."""
    d = horizon / nodes
    u = np.empty((4, nodes + 1))
    u[:, 0] = h0, gamma0, v0, x0
    for n in range(nodes):
        u[:, n + 1] = u[:, n] + d * np.array(paper_rhs(*u[:3, n]))
    return u


def _sampled_fold(height, samples, sign=1.0, values=None):
    """Sample height over [-pi/2, pi/2]; return (grid, values, gamma*, sign-best height).

    gamma*: where sign * height is largest: every local maximum of the samples
    refined by bounded Brent between its neighbours (a narrow peak between
    two samples shows as one at a neighbour), and the best of them.
    ``values``: the samples, when known.
    """
    grid = np.linspace(-0.5 * math.pi, 0.5 * math.pi, samples)
    if values is None:
        values = np.array([height(g0) for g0 in grid], dtype=float)
        values[~np.isfinite(values)] = -np.inf
    scores = np.where(np.isfinite(values), sign * values, -np.inf)
    best_gamma0, best_score = None, -np.inf
    for j in range(samples):
        left, right = scores[max(j - 1, 0)], scores[min(j + 1, samples - 1)]
        if not np.isfinite(scores[j]) or left > scores[j] or right > scores[j]:
            continue
        refined = optimize.minimize_scalar(
            lambda g0: -sign * height(g0),
            bounds=(grid[max(j - 1, 0)], grid[min(j + 1, samples - 1)]), method='bounded',
            options={'xatol': 1e-12})
        for gamma0, score in ((refined.x, -refined.fun), (grid[j], scores[j])):
            if score > best_score:
                best_gamma0, best_score = gamma0, score
    return grid, values, best_gamma0, sign * best_score


def highest(height, samples=65):
    """Return (max over gamma(0) in [-pi/2, pi/2] of height, its gamma(0))."""
    _, _, fold, peak = _sampled_fold(height, samples)
    return peak, fold


def climb_root(height, target, climb='shallow', samples=65, sampled=None):
    """Return gamma(0) of the climb asked for: a root of height(gamma0) = target.

    With gamma* the gamma(0) of the highest height over [-pi/2, pi/2]
    (``_sampled_fold``, or ``sampled``: its result), 'shallow' is the root
    nearest below gamma*, 'steep' the one nearest above, found by brentq.
    ValueError when the target is above the highest height or there is no
    such root.
    """
    grid, values, fold, peak = sampled or _sampled_fold(height, samples)
    if not peak >= target:
        raise ValueError(f'target not reachable: highest {peak} at gamma(0) = {fold}')
    side = range(samples - 1, -1, -1) if climb == 'shallow' else range(samples)
    for i in side:
        if (grid[i] < fold if climb == 'shallow' else grid[i] > fold) and values[i] < target:
            near = grid[i + 1] if climb == 'shallow' else grid[i - 1]
            if (near >= fold) if climb == 'shallow' else (near <= fold):
                near = fold
            return optimize.brentq(lambda g0: height(g0) - target, min(grid[i], near),
                                   max(grid[i], near), xtol=1e-15,
                                   rtol=4 * np.finfo(float).eps, maxiter=200)
    raise ValueError(f'no {climb} climb: height stays above the target on that side')


def continuous_final_state(g0, h0, v0, x0, horizon, rtol=1e-12):
    """Integrate the ODE from (h0, g0, v0, x0) over the horizon (DOP853); final state."""
    sol = integrate.solve_ivp(lambda t, u: paper_rhs(*u[:3]), (0.0, horizon), [h0, g0, v0, x0],
                              method='DOP853', rtol=rtol, atol=1e-10)
    return sol.y[:, -1] if sol.success else np.full(4, -np.inf)


def exact_climbs(target, v0, horizon, h0=0.0, x0=0.0, samples=65):
    """Return the exact climb's landscape for a target, from one sampling (DOP853, rtol 1e-12).

    Returns a dict: 'highest' and 'fold' (its gamma(0)), 'lowest' and
    'lowest_gamma0', and the 'shallow' and 'steep' roots (``climb_root``'s
    definitions; None when there is none).
    """
    def height(g0):
        return continuous_final_state(g0, h0, v0, x0, horizon)[0]
    sampled = _sampled_fold(height, samples)
    _, values, fold, peak = sampled
    _, _, low_gamma0, low = _sampled_fold(height, samples, sign=-1.0, values=values)
    result = {'highest': peak, 'fold': fold, 'lowest': low, 'lowest_gamma0': low_gamma0}
    for climb in ('shallow', 'steep'):
        try:
            result[climb] = climb_root(height, target, climb, samples, sampled)
        except ValueError:
            result[climb] = None
    return result


def euler_shooting(target, v0, horizon, nodes, h0=0.0, x0=0.0, climb='shallow'):
    """Single shooting on gamma(0) with the Euler recursion and brentq (``climb_root``).

    Returns (gamma0, final_state).
    """
    gamma0 = climb_root(lambda g0: euler_final_state(g0, h0, v0, x0, horizon, nodes)[0], target,
                        climb)
    return gamma0, euler_final_state(gamma0, h0, v0, x0, horizon, nodes)


def continuous_shooting(target, v0, horizon, h0=0.0, x0=0.0, climb='shallow'):
    """Single shooting on the ODE itself (solve_ivp DOP853, rtol 1e-12; ``climb_root``).

    Returns (gamma0, final_state).
    """
    gamma0 = climb_root(lambda g0: continuous_final_state(g0, h0, v0, x0, horizon)[0], target,
                        climb)
    return gamma0, continuous_final_state(gamma0, h0, v0, x0, horizon)


def continuous_trajectory(target, v0, horizon, h0=0.0, x0=0.0):
    """Return the exact climb of the ODE as a function of t (DOP853 shooting, rtol 1e-13).

    ``continuous_shooting``'s gamma(0), refined by brentq at the tighter
    tolerance; returns the dense output (callable: t -> array of shape (4, len(t))).
    """
    def trajectory(g0, dense=False):
        return integrate.solve_ivp(lambda t, u: paper_rhs(*u[:3]), (0.0, horizon),
                                   [h0, g0, v0, x0], method='DOP853', rtol=1e-13, atol=1e-12,
                                   dense_output=dense)

    gamma0, _ = continuous_shooting(target, v0, horizon, h0, x0)
    gamma0 = optimize.brentq(lambda g0: trajectory(g0).y[0, -1] - target, gamma0 - 1e-6,
                             gamma0 + 1e-6, xtol=1e-15)
    return trajectory(gamma0, dense=True).sol


def backward_climb(target, v0, horizon, h0, gamma_f, v_f, rtol=1e-13):
    """Return the exact climb to h(t_f) = target near a final state, shot backward.

    Forward from t = 0 the flight-path angle near tan(gamma) = 1 / sin(e3) is
    repelled, and near a fold of h(t_f) over gamma(0) a forward march loses
    every digit of gamma(0); backward from t_f it is attracted. gamma(t_f) and
    V(t_f), from ``gamma_f`` and ``v_f``, are solved for (scipy's hybrid
    Powell) so that the backward DOP853 march reaches h(0) = h0 and V(0) = v0.
    Returns the dense output, x shifted to x(0) = 0 (callable: t -> array of
    shape (4, len(t))), and dH/dgamma0 [ft/rad] at the root: the variational
    equation marched forward along it (a linear equation, whose growth is the
    climb's own sensitivity).
    """
    def march(final, dense=False):
        return integrate.solve_ivp(lambda t, u: paper_rhs(*u[:3]), (horizon, 0.0),
                                   [target, final[0], final[1], 0.0], method='DOP853',
                                   rtol=rtol, atol=1e-12, dense_output=dense)

    def miss(final):
        start = march(final).y[:, -1]
        return [(start[0] - h0) / (1.0 + abs(h0)), (start[2] - v0) / v0]

    found = optimize.root(miss, [gamma_f, v_f], method='hybr', options={'xtol': 1e-15})
    assert max(abs(w) for w in miss(found.x)) < 1e-12, found
    dense = march(found.x, dense=True).sol
    shift = np.array([[0.0], [0.0], [0.0], [dense(0.0)[3]]])

    def climb(t):
        return dense(np.atleast_1d(t)) - shift

    def tangent(t, w):
        return paper_jacobian(*dense(t)[:3])[0] @ w

    slope = integrate.solve_ivp(tangent, (0.0, horizon), [0.0, 1.0, 0.0, 0.0], method='DOP853',
                                rtol=1e-10, atol=1e-12).y[0, -1]
    return climb, slope


def true_error(solution, exact):
    """Return the plan's error against ``exact`` (continuous_trajectory), as error_estimate's."""
    u = np.array([solution.h, solution.gamma, solution.V, solution.x])
    scale = 1.0 + np.max(np.abs(u), axis=1)
    return float(np.max(np.max(np.abs(u - exact(solution.t)), axis=1) / scale))


def assemble(a, g, h0, v0, x0, hf):
    """Assemble the linear two-point system as one sparse matrix over all unknowns.

    Unknowns are ordered u_0 (4 entries), u_1, ..., u_N. Rows: u1(0) = h0,
    u3(0) = v0, u4(0) = x0, then u_{n+1} - A_n u_n = g_n for n = 0..N-1, then
    u1(N) = hf.

    Returns (matrix as scipy.sparse.csr_matrix, right-hand side).
    """
    big_n = a.shape[0]
    size = 4 * (big_n + 1)
    rows, cols, vals = [[0, 1, 2]], [[0, 2, 3]], [[1.0, 1.0, 1.0]]
    n, k, j = np.meshgrid(np.arange(big_n), np.arange(4), np.arange(4), indexing='ij')
    rows.append((3 + 4 * n + k).ravel())
    cols.append((4 * n + j).ravel())
    vals.append(-a.ravel())
    n, k = np.meshgrid(np.arange(big_n), np.arange(4), indexing='ij')
    rows.append((3 + 4 * n + k).ravel())
    cols.append((4 * (n + 1) + k).ravel())
    vals.append(np.ones(4 * big_n))
    rows.append([size - 1])
    cols.append([4 * big_n])
    vals.append([1.0])
    entries = (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols)))
    matrix = sparse.csr_matrix(entries, shape=(size, size))
    rhs = np.concatenate([[h0, v0, x0], g.ravel(), [hf]])
    return matrix, rhs


def sparse_solve(a, g, h0, v0, x0, hf):
    """Solve the system of ``assemble`` with SuperLU; returns u of shape (4, N + 1)."""
    matrix, rhs = assemble(a, g, h0, v0, x0, hf)
    return sparse_linalg.spsolve(matrix.tocsc(), rhs).reshape(-1, 4).T


def _rhs_and_jacobian_vectorised(u):
    """Analytic f and df/du of the paper's model for all nodes at once (numpy)."""
    h, gamma, v = u[0], u[1], u[2]
    rho = RHO0 * np.exp(-h / B9)
    drag = 0.5 * rho * v ** 2 * C_D * S_F / M_F
    lift = 0.5 * rho * v ** 2 * C_L * S_F / M_F
    sin_g, cos_g = np.sin(gamma), np.cos(gamma)
    thrust = drag + G * sin_g
    f = np.array([v * sin_g, (thrust * np.sin(E3) + lift - G * cos_g) / v,
                  thrust * np.cos(E3) - drag - G * sin_g, v * cos_g])
    jac = np.zeros((u.shape[1], 4, 4))
    jac[:, 0, 1], jac[:, 0, 2] = v * cos_g, sin_g
    jac[:, 1, 0] = -(drag * np.sin(E3) + lift) / (B9 * v)
    jac[:, 1, 1] = G * (cos_g * np.sin(E3) + sin_g) / v
    jac[:, 1, 2] = (2 * (drag * np.sin(E3) + lift) / v - f[1]) / v
    jac[:, 2, 0] = -drag / B9 * (np.cos(E3) - 1)
    jac[:, 2, 1] = G * cos_g * (np.cos(E3) - 1)
    jac[:, 2, 2] = 2 * drag / v * (np.cos(E3) - 1)
    jac[:, 3, 1], jac[:, 3, 2] = -v * sin_g, cos_g
    return f, jac


def banded_newton(target, v0, horizon, nodes, guess, h0=0.0, x0=0.0, tolerance=1e-10,
                  residual_tolerance=1e-10, max_iterations=50):
    """Newton on the same Euler system, linear steps by ``scipy.linalg.solve_banded``.

    The baseline for the benchmark: the same discretisation, linearisation,
    initial guess and stopping rule as climb_planner, with a generic banded
    LAPACK solve (lower bandwidth 6, upper 1 in the ordering of ``assemble``)
    instead of the sweep. Returns (u, iterations).
    """
    d = horizon / nodes
    u = np.array(guess, dtype=float)
    size = 4 * (nodes + 1)
    ab = np.zeros((8, size))              # ab[1 + r - c, c] = M[r, c]
    steps = 4 * np.arange(nodes)
    ab[1, 0] = ab[0, 2] = ab[0, 3] = 1.0  # u1(0), u3(0), u4(0)
    ab[4, 4 * nodes] = 1.0                # u1(N), in row size - 1
    ab[0, 4:] = 1.0                       # u_{n+1} in row 3 + 4n + k
    update = math.inf
    for iteration in range(max_iterations + 1):
        f, jac = _rhs_and_jacobian_vectorised(u)
        phi = u[:, :-1] + d * f[:, :-1]
        scale = 1.0 + np.max(np.abs(u), axis=1)
        residual = np.max(np.max(np.abs(u[:, 1:] - phi), axis=1) / scale)
        if update <= tolerance and residual <= residual_tolerance:
            return u, iteration
        a = d * jac[:-1]
        a[:, np.arange(4), np.arange(4)] += 1.0
        g = d * (f[:, :-1].T - np.einsum('nkj,jn->nk', jac[:-1], u[:, :-1]))
        for k in range(4):                # -A_n on u_n, in row 3 + 4n + k
            for j in range(4):
                ab[4 + k - j, steps + j] = -a[:, k, j]
        rhs = np.concatenate([[h0, v0, x0], g.ravel(), [target]])
        new = linalg.solve_banded((6, 1), ab, rhs, check_finite=False).reshape(-1, 4).T
        update = np.max(np.max(np.abs(new - u), axis=1) / scale)
        u = new
    return u, max_iterations


def euler_highest_reachable(v0, horizon, nodes, h0=0.0, x0=0.0):
    """Return max over gamma(0) of h(t_f) of the Euler recursion (bounded Brent), and gamma(0)."""
    result = optimize.minimize_scalar(
        lambda g0: -euler_final_state(g0, h0, v0, x0, horizon, nodes)[0], bounds=(0.5, 1.55),
        method='bounded', options={'xatol': 1e-10})
    return -result.fun, result.x


#: Butcher tableaux (a, b) of the explicit Runge-Kutta schemes: the classical RK4, and
#: rk8, the 12 stages of Dormand and Prince's DOP853 as scipy holds them.
RK4_TABLEAU = (np.array([[0.0, 0.0, 0.0, 0.0], [0.5, 0.0, 0.0, 0.0], [0.0, 0.5, 0.0, 0.0],
                         [0.0, 0.0, 1.0, 0.0]]), np.array([1.0, 2.0, 2.0, 1.0]) / 6.0)
RK8_TABLEAU = (dop853_coefficients.A[:12, :12], dop853_coefficients.B)


def runge_kutta_step(u, d, tableau):
    """One explicit Runge-Kutta step of the paper's ODE, written from the tableau (a, b)."""
    a, b = tableau
    k = np.zeros((len(b), 4))
    for i in range(len(b)):
        stage = u + d * (a[i, :i] @ k[:i])
        k[i] = paper_rhs(stage[0], stage[1], stage[2])
    return u + d * (b @ k)


def runge_kutta_final_altitude(gamma0, h0, v0, x0, horizon, nodes, tableau=RK4_TABLEAU):
    """March a Runge-Kutta recursion of the paper's ODE; return h(t_f) (or -inf)."""
    u = np.array([h0, gamma0, v0, x0], dtype=float)
    for _ in range(nodes):
        u = runge_kutta_step(u, horizon / nodes, tableau)
        if not (u[2] > 0.0 and np.all(np.isfinite(u))):
            return -math.inf
    return u[0]


def runge_kutta_highest_reachable(v0, horizon, nodes, h0=0.0, x0=0.0, tableau=RK4_TABLEAU):
    """Return max over gamma(0) of h(t_f) of a Runge-Kutta recursion (bounded Brent), gamma(0)."""
    best = optimize.minimize_scalar(
        lambda g0: -runge_kutta_final_altitude(g0, h0, v0, x0, horizon, nodes, tableau),
        bounds=(0.5, 1.55), method='bounded', options={'xatol': 1e-10})
    return -best.fun, best.x


def runge_kutta_shooting(target, v0, horizon, nodes, tableau, h0=0.0, x0=0.0, climb='shallow'):
    """Single shooting on gamma(0) with a Runge-Kutta recursion (``climb_root``); gamma0."""
    return climb_root(
        lambda g0: runge_kutta_final_altitude(g0, h0, v0, x0, horizon, nodes, tableau), target,
        climb)


def trajectory_message(t, h, gamma, v, x, plan=None):
    """Build the ~/trajectory contract as a Python Float64MultiArray, field by field.

    With a plan number, the third dimension {label: 'plan=<number>', size: 1, stride: 1}.
    """
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension
    samples = len(t)
    message = Float64MultiArray()
    message.layout.dim = [
        MultiArrayDimension(label='t,h,gamma,V,x', size=5, stride=5 * samples),
        MultiArrayDimension(label='sample', size=samples, stride=samples)]
    if plan is not None:
        message.layout.dim.append(MultiArrayDimension(label=f'plan={plan}', size=1, stride=1))
    message.layout.data_offset = 0
    message.data = [float(value) for row in (t, h, gamma, v, x) for value in row]
    return message


def path_message(t, h, gamma, x, stamp, frame_id, max_poses):
    """Build the ~/path contract as a Python nav_msgs/Path, pose by pose.

    Poses at samples round(i N / (P - 1)), P = min(N + 1, max_poses); position
    (x, 0, h) in metres; orientation a rotation of -gamma about +y; pose stamp
    = stamp + t, to the nanosecond.
    """
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path
    samples = len(t)
    count = min(samples, max_poses)
    indices = sorted({int(round(i * (samples - 1) / (count - 1))) for i in range(count)})
    message = Path()
    message.header.stamp = stamp
    message.header.frame_id = frame_id
    for index in indices:
        pose = PoseStamped()
        total = stamp.sec * 10 ** 9 + stamp.nanosec + int(round(float(t[index]) * 1e9))
        pose.header.stamp = Time(sec=total // 10 ** 9, nanosec=total % 10 ** 9)
        pose.header.frame_id = frame_id
        pose.pose.position.x = float(x[index]) * 0.3048
        pose.pose.position.z = float(h[index]) * 0.3048
        pose.pose.orientation.y = -math.sin(0.5 * float(gamma[index]))
        pose.pose.orientation.w = math.cos(0.5 * float(gamma[index]))
        message.poses.append(pose)
    return message


# The exact landscape H(gamma0) = h(t_f; gamma0) of the ODE over gamma0 in [-pi/2, pi/2].

_SIN_E3, _COS_E3 = math.sin(E3), math.cos(E3)
_DRAG_K = 0.5 * RHO0 * C_D * S_F / M_F      # D / m_f = _DRAG_K exp(-h / B9) V^2
_LIFT_K = 0.5 * RHO0 * C_L * S_F / M_F
#: Uniform samples of the scan (spacing pi / 1024 = 3.1e-3 rad) and climbs per stacked solve.
LANDSCAPE_SAMPLES = 1025
LANDSCAPE_CHUNK = 257
#: DOP853 tolerances: the scan and its refinement (SCAN_RTOL), the extrema and roots
#: (REFINE_RTOL). A stacked solve of n climbs asks rtol / sqrt(n) (scipy's error norm is
#: the RMS over all components; this keeps every climb's local error within rtol).
SCAN_RTOL = 1e-10
REFINE_RTOL = 1e-12
_SMALLEST_RTOL = 2.5e-14
#: Absolute tolerances per state (h, gamma, V and their tangents) are rtol times these.
_ATOL_SCALE = np.array([1e3, 1.0, 1e2, 1e3, 1.0, 1e2])
#: A march whose V falls to V_FLOOR [ft/s] stops being valid: H = -inf.
V_FLOOR = 1e-3
#: An interval of the samples is bisected (quartered) while the Hermite cubic through its
#: ends (values and slopes) departs from the chord by more than HIDDEN_TOLERANCE (1 +
#: max |H|) [ft], down to MIN_WIDTH [rad]; one between a valid and an invalid march down
#: to BOUNDARY_WIDTH; at most REFINE_LEVELS rounds.
HIDDEN_TOLERANCE = 1e-4
MIN_WIDTH = 1e-11
BOUNDARY_WIDTH = 1e-10
REFINE_LEVELS = 40
#: Extrema (zeros of dH/dgamma0) to EXTREMUM_XTOL [rad], by multisection on the slope's
#: sign with EXTREMUM_POINTS interior points a round; roots of H = target to ROOT_XTOL.
EXTREMUM_XTOL = 1e-12
EXTREMUM_POINTS = 7
EXTREMUM_MERGE = 1e-9
ROOT_XTOL = 1e-14
ROOT_MERGE = 1e-12
#: A round of the refinement of a zero evaluates its estimate and points these fractions of
#: the bracket's width either side of it (and the midpoint).
ZOOM_OFFSETS = np.array([1e-1, 1e-2, 1e-3, 1e-4])


def _tangent_rhs(t, y, alive):
    """Return f of (h, gamma, V) and of their derivatives by gamma(0): y of shape (6 n,)."""
    h, g, v, dh, dg, dv = y.reshape(6, -1)
    e = np.exp(-h / B9)
    sin_g, cos_g = np.sin(g), np.cos(g)
    drag, lift = _DRAG_K * e * v * v, _LIFT_K * e * v * v
    inv_v = 1.0 / v
    f2 = (drag * _SIN_E3 + lift + G * (sin_g * _SIN_E3 - cos_g)) * inv_v
    out = np.empty((6, h.size))
    out[0] = v * sin_g
    out[1] = f2
    out[2] = (_COS_E3 - 1.0) * (drag + G * sin_g)
    out[3] = v * cos_g * dg + sin_g * dv
    out[4] = (-(drag * _SIN_E3 + lift) / B9 * inv_v * dh
              + G * (cos_g * _SIN_E3 + sin_g) * inv_v * dg
              + (2.0 * (drag * _SIN_E3 + lift) * inv_v - f2) * inv_v * dv)
    out[5] = (_COS_E3 - 1.0) * (-drag / B9 * dh + G * cos_g * dg + 2.0 * drag * inv_v * dv)
    out[:, ~alive] = 0.0
    return out.ravel()


def _march(gamma0, v0, horizon, h0, rtol):
    """Return (H, dH/dgamma0) of the ODE's climbs from gamma0 (an array), one stacked DOP853 solve.

    A climb whose V reaches V_FLOOR is stopped there (a terminal event restarts
    the others) and has H = -inf, slope nan; so has one the solver fails on alone.
    """
    n = gamma0.size
    y = np.concatenate([np.full(n, float(h0)), gamma0, np.full(n, float(v0)),
                        np.zeros(n), np.ones(n), np.zeros(n)])
    alive = np.ones(n, dtype=bool)
    tol = max(rtol / math.sqrt(n), _SMALLEST_RTOL)
    atol = np.repeat(tol * _ATOL_SCALE, n)
    t = 0.0

    def floor(t, y):
        return np.min(y[2 * n:3 * n][alive], initial=np.inf) - V_FLOOR
    floor.terminal = True
    floor.direction = -1

    while t < horizon and alive.any():
        sol = integrate.solve_ivp(lambda t, y: _tangent_rhs(t, y, alive), (t, horizon), y,
                                  method='DOP853', rtol=tol, atol=atol, events=floor)
        if sol.status == 1:
            t, y = sol.t_events[0][0], sol.y_events[0][0].copy()
            speeds = np.where(alive, y[2 * n:3 * n], np.inf)
            alive[np.argmin(speeds)] = False
            alive &= speeds > V_FLOOR * (1.0 + 1e-9)
            continue
        if sol.status < 0:
            if n == 1:
                return np.array([-np.inf]), np.array([np.nan])
            half = n // 2
            parts = [_march(part, v0, horizon, h0, rtol)
                     for part in (gamma0[:half], gamma0[half:])]
            return (np.concatenate([parts[0][0], parts[1][0]]),
                    np.concatenate([parts[0][1], parts[1][1]]))
        y = sol.y[:, -1]
        break
    y = y.reshape(6, n)
    ok = alive & np.isfinite(y[0]) & np.isfinite(y[3])
    return np.where(ok, y[0], -np.inf), np.where(ok, y[3], np.nan)


class _Landscape:
    """H and dH/dgamma0 of one start (v0, horizon, h0), evaluated in stacked chunks."""

    def __init__(self, v0, horizon, h0):
        self.v0, self.horizon, self.h0 = float(v0), float(horizon), float(h0)
        self.evaluations = 0

    def __call__(self, gamma0, rtol):
        gamma0 = np.asarray(gamma0, dtype=float)
        order = np.argsort(gamma0)
        values, slopes = np.empty(gamma0.size), np.empty(gamma0.size)
        for start in range(0, gamma0.size, LANDSCAPE_CHUNK):
            chunk = order[start:start + LANDSCAPE_CHUNK]
            values[chunk], slopes[chunk] = _march(gamma0[chunk], self.v0, self.horizon, self.h0,
                                                  rtol)
        self.evaluations += gamma0.size
        return values, slopes


def _unresolved_intervals(grid, values, slopes, tolerance):
    """Return the indices i of the intervals [grid[i], grid[i + 1]] left unresolved."""
    width = np.diff(grid)
    finite = np.isfinite(values)
    both = finite[:-1] & finite[1:]
    with np.errstate(invalid='ignore'):
        chord = np.where(both, np.diff(np.where(finite, values, 0.0)) / width, 0.0)
        bulge = width * np.maximum(np.abs(slopes[:-1] - chord), np.abs(slopes[1:] - chord))
    flagged = (both & (bulge > tolerance) & (width > MIN_WIDTH)) | (
        (finite[:-1] != finite[1:]) & (width > BOUNDARY_WIDTH))
    return np.flatnonzero(flagged)


def _merge(grid, values, slopes, points, new_values, new_slopes):
    grid = np.concatenate([grid, points])
    order = np.argsort(grid, kind='stable')
    return (grid[order], np.concatenate([values, new_values])[order],
            np.concatenate([slopes, new_slopes])[order])


def _sign_changes(values):
    """Return the indices i where values[i] and values[i + 1] have strictly opposite signs."""
    return np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)


def _zeros(landscape, brackets, target, xtol, first_points=0):
    """Refine brackets of sign changes of H - target (target None: of dH/dgamma0).

    A bracket is (a, b, f(a), f(b), dH/dgamma0 at a and b, H at a and b).
    Each round evaluates, in one stacked solve for all brackets, the midpoint,
    an estimate of the zero (Newton's on H from the end nearer the target, the
    chord's on the slope) and points ZOOM_OFFSETS of the width either side of
    it, then follows every sign change among them (more than one: sub-structure
    splits a bracket): at least halving, near a simple zero a thousandfold and
    more. ``first_points``: a first round of that many uniform points instead.
    Returns [(zero, H there, sign of f below it)], each zero the end of a
    bracket at most xtol wide where |f| is smaller.
    """
    def value(h, slope):
        if target is None:
            return np.where(np.isfinite(slope), slope, 0.0)
        return np.where(np.isfinite(h), h - target, -np.inf)

    zeros, rounds = [], 0
    while brackets:
        point_lists = []
        for a, b, fa, fb, sa, sb, _, _ in brackets:
            w = b - a
            if rounds == 0 and first_points:
                point_lists.append(a + w * np.arange(1, first_points + 1) / (first_points + 1))
                continue
            if target is not None:
                x, fx, sx = (a, fa, sa) if abs(fa) < abs(fb) else (b, fb, sb)
                guess = x - fx / sx if np.isfinite(sx) and sx != 0.0 else np.nan
            else:
                guess = a - fa * w / (fb - fa)
            guess = guess if a < guess < b else 0.5 * (a + b)
            candidates = np.concatenate([[0.5 * (a + b), guess], guess - w * ZOOM_OFFSETS,
                                         guess + w * ZOOM_OFFSETS])
            point_lists.append(np.unique(candidates[(candidates > a) & (candidates < b)]))
        points = np.concatenate(point_lists)
        heights, slopes = landscape(points, REFINE_RTOL)
        found, start = [], 0
        for (a, b, fa, fb, sa, sb, ha, hb), inner in zip(brackets, point_lists):
            part = slice(start, start + inner.size)
            start += inner.size
            xs = np.concatenate([[a], inner, [b]])
            fs = np.concatenate([[fa], value(heights[part], slopes[part]), [fb]])
            ss = np.concatenate([[sa], slopes[part], [sb]])
            hs = np.concatenate([[ha], heights[part], [hb]])
            for k in np.flatnonzero(fs[1:-1] == 0.0) + 1:
                zeros.append((xs[k], hs[k], np.sign(fs[k - 1])))
            for k in _sign_changes(fs):
                if xs[k + 1] - xs[k] > xtol:
                    found.append((xs[k], xs[k + 1], fs[k], fs[k + 1], ss[k], ss[k + 1], hs[k],
                                  hs[k + 1]))
                else:
                    end = k if abs(fs[k]) <= abs(fs[k + 1]) else k + 1
                    zeros.append((xs[end], hs[end], np.sign(fs[k])))
        brackets, rounds = found, rounds + 1
    return sorted((float(x), float(h), float(sign)) for x, h, sign in zeros)


def _extrema(landscape, grid, values, slopes):
    """Refine every sign change of the slope to EXTREMUM_XTOL; return [(gamma0, H, kind)]."""
    # The samples on either side of a sign change again at REFINE_RTOL (the scan's slopes
    # near an extremum may have the wrong sign), then the sign changes of those.
    values, slopes = values.copy(), slopes.copy()
    changes = _sign_changes(np.where(np.isfinite(slopes), slopes, 0.0))
    if changes.size:
        near = np.unique(np.clip(np.concatenate([changes + k for k in (-1, 0, 1, 2)]), 0,
                                 grid.size - 1))
        values[near], slopes[near] = landscape(grid[near], REFINE_RTOL)
    finite = np.where(np.isfinite(slopes), slopes, 0.0)
    # A sample where the slope is 0 exactly: a max or min after the sign of its neighbours.
    exact = [(float(grid[i]), float(values[i]), float(np.sign(finite[i - 1])))
             for i in np.flatnonzero(finite[1:-1] == 0.0) + 1]
    brackets = [(grid[i], grid[i + 1], finite[i], finite[i + 1], finite[i], finite[i + 1],
                 values[i], values[i + 1]) for i in _sign_changes(finite)]
    zeros = sorted(exact + _zeros(landscape, brackets, None, EXTREMUM_XTOL,
                                  first_points=EXTREMUM_POINTS))
    # Zeros closer than EXTREMUM_MERGE are the slope's rounding about one extremum (an odd
    # count: of the first one's kind, its best value) or about none (an even count).
    extrema, group = [], []
    for zero in zeros + [(math.inf, 0.0, 0.0)]:
        if group and zero[0] - group[-1][0] > EXTREMUM_MERGE:
            if len(group) % 2 and group[0][2] != 0:
                kind = 'max' if group[0][2] > 0 else 'min'
                best = (max if kind == 'max' else min)(group, key=lambda z: z[1])
                extrema.append((best[0], best[1], kind))
            group = []
        group.append(zero)
    return extrema


def _roots(landscape, grid, values, slopes, target):
    """Every root of H = target between the points of grid (H monotone between them)."""
    values, slopes = values.copy(), slopes.copy()
    f = np.where(np.isfinite(values), values - target, -np.inf)
    # The ends of the brackets again at REFINE_RTOL (the scan's values are less exact).
    changes = _sign_changes(f)
    ends = np.unique(np.concatenate([changes, changes + 1]))
    if ends.size:
        values[ends], slopes[ends] = landscape(grid[ends], REFINE_RTOL)
        f = np.where(np.isfinite(values), values - target, -np.inf)
    brackets = [(grid[i], grid[i + 1], f[i], f[i + 1], slopes[i], slopes[i + 1], values[i],
                 values[i + 1]) for i in _sign_changes(f)]
    roots = sorted([float(x) for x in grid[f == 0.0]]
                   + [x for x, _, _ in _zeros(landscape, brackets, target, ROOT_XTOL)])
    # Roots closer than ROOT_MERGE are one root, seen twice through H's rounding.
    merged = []
    for root in roots:
        if merged and root - merged[-1][-1] <= ROOT_MERGE:
            merged[-1].append(root)
        else:
            merged.append([root])
    return [group[(len(group) - 1) // 2] for group in merged]


def _uncertainties(landscape, result):
    """Return how well 'highest' and 'lowest' are known: 'highest_uncertainty', 'lowest_...'.

    The spread of H over the extremum's gamma0 +- 1, 4, 16, 64 ulps and over
    its march at a tolerance ten times tighter. At a fold whose core is narrower than
    gamma0's rounding (slopes 1e12-1e16 ft/rad: short of speed on a long
    horizon, where the climb rides the unstable equilibrium all the way) this is
    hundreds to thousands of feet; at an ordinary one, far below a foot.
    """
    ulps = np.array([-64.0, -16.0, -4.0, -1.0, 1.0, 4.0, 16.0, 64.0])
    names = [(name, key) for name, key in (('highest', 'fold'), ('lowest', 'lowest_gamma0'))
             if result[key] is not None and math.isfinite(result[name])]
    if not names:
        return {'highest_uncertainty': math.inf, 'lowest_uncertainty': math.inf}
    centres = np.array([result[key] for _, key in names])
    near, _ = landscape(np.concatenate([c + np.spacing(c) * ulps for c in centres]),
                        REFINE_RTOL)
    tight, _ = landscape(centres, REFINE_RTOL / 10.0)
    spreads = {'highest_uncertainty': math.inf, 'lowest_uncertainty': math.inf}
    for j, (name, _) in enumerate(names):
        seen = np.concatenate([near[j * ulps.size:(j + 1) * ulps.size], [tight[j]]])
        spreads[f'{name}_uncertainty'] = float(np.max(np.abs(seen - result[name])))
    return spreads


def exact_landscape(v0, horizon, h0=0.0, x0=0.0, target=None):
    """Return the exact climb's landscape H(gamma0) = h(t_f) over gamma0 in [-pi/2, pi/2].

    The ODE is the paper's (``paper_rhs``; x0 does not enter H), integrated by
    DOP853 together with its tangent (dh, dgamma, dV by gamma(0)), many climbs
    at once as one stacked system (chunks of LANDSCAPE_CHUNK, rtol / sqrt(n)).
    A march whose V falls to V_FLOOR counts as H = -inf.

    1. Scan: LANDSCAPE_SAMPLES uniform samples of H and dH/dgamma0 (SCAN_RTOL).
    2. Resolve: every interval whose Hermite cubic (ends' values and slopes)
       departs from its chord by more than HIDDEN_TOLERANCE (1 + max |H|) is
       quartered, again and again (REFINE_LEVELS rounds, down to MIN_WIDTH),
       and so is one between a valid and an invalid march (to BOUNDARY_WIDTH).
       This zooms geometrically onto the narrow log-like peaks near the
       unstable equilibrium (slopes ~ 1/distance: each ring of points at
       distance r is quartered until its intervals are a fraction of r wide)
       until their core, 1e-8 rad or narrower, is resolved.
    3. Extrema: every sign change of the slope between neighbouring points,
       its ends again at REFINE_RTOL, refined by multisection on the sign of
       the slope (EXTREMUM_POINTS points a round, every sign change among
       them followed: sub-structure splits a bracket) to EXTREMUM_XTOL.
    4. Roots of H = target: every sign change of H - target between the
       neighbouring points of the samples and the extrema (H is monotone
       between them), Newton + chord in a shrinking bracket, to ROOT_XTOL.

    What it resolves: every extremum and root whose neighbourhood leaves a
    Hermite-chord mismatch above HIDDEN_TOLERANCE (1 + max |H|) at the scan's
    spacing or one of its quarterings; a feature narrower than the spacing
    with no such trace on its neighbours (not seen in this model) is missed.
    Intervals the refinement gave up on (MIN_WIDTH or REFINE_LEVELS reached)
    are reported in 'unresolved'.

    Returns a dict: 'highest' and 'fold' (its gamma0; -inf and None when no
    march is valid), 'lowest' and 'lowest_gamma0', 'highest_uncertainty' and
    'lowest_uncertainty' [ft] (``_uncertainties``: how well a fold too narrow
    for double precision is known), 'extrema' (sorted list of
    (gamma0, H, 'max' or 'min'), interior ones), 'unresolved' (list of
    (a, b)), 'points' and 'evaluations' (marches); with a target: 'target',
    'roots' (sorted gamma0 of H = target), 'shallow' (the root nearest below
    the fold, None if none) and 'steep' (the nearest above, None if none).
    """
    landscape = _Landscape(v0, horizon, h0)
    grid = np.linspace(-0.5 * math.pi, 0.5 * math.pi, LANDSCAPE_SAMPLES)
    values, slopes = landscape(grid, SCAN_RTOL)
    unresolved = []
    for level in range(REFINE_LEVELS + 1):
        finite = values[np.isfinite(values)]
        tolerance = HIDDEN_TOLERANCE * (1.0 + (np.max(np.abs(finite)) if finite.size else 0.0))
        flagged = _unresolved_intervals(grid, values, slopes, tolerance)
        if not flagged.size:
            break
        if level == REFINE_LEVELS:
            unresolved = [(float(grid[i]), float(grid[i + 1])) for i in flagged]
            break
        points = np.concatenate([grid[flagged] + np.diff(grid)[flagged] * k / 4.0
                                 for k in (1, 2, 3)])
        grid, values, slopes = _merge(grid, values, slopes, points, *landscape(points, SCAN_RTOL))
    width = np.diff(grid)
    unresolved += [(float(grid[i]), float(grid[i + 1])) for i in
                   _unresolved_intervals(grid, values, slopes, tolerance)
                   if width[i] <= MIN_WIDTH]
    extrema = _extrema(landscape, grid, values, slopes)
    ends = np.array([grid[0], grid[-1]])
    end_values, end_slopes = landscape(ends, REFINE_RTOL)
    candidates = [(float(g0), float(v)) for g0, v in zip(ends, end_values)] + [
        (g0, v) for g0, v, _ in extrema]
    valid = [c for c in candidates if np.isfinite(c[1])]
    result = {'extrema': extrema, 'unresolved': unresolved}
    if valid:
        result['fold'], result['highest'] = max(valid, key=lambda c: c[1])
        if np.any(~np.isfinite(values)):
            result['lowest_gamma0'] = float(grid[np.flatnonzero(~np.isfinite(values))[0]])
            result['lowest'] = -math.inf
        else:
            result['lowest_gamma0'], result['lowest'] = min(valid, key=lambda c: c[1])
    else:
        result.update(fold=None, highest=-math.inf, lowest_gamma0=None, lowest=-math.inf)
    result.update(_uncertainties(landscape, result))
    if target is not None:
        inner = np.array([e[0] for e in extrema])
        points = np.concatenate([grid[1:-1], inner, ends])
        order = np.argsort(points, kind='stable')
        all_values = np.concatenate([values[1:-1], [e[1] for e in extrema], end_values])
        all_slopes = np.concatenate([slopes[1:-1], np.zeros(inner.size), end_slopes])
        roots = _roots(landscape, points[order], all_values[order], all_slopes[order], target)
        fold = result['fold']
        below = [r for r in roots if fold is not None and r < fold]
        above = [r for r in roots if fold is not None and r > fold]
        result.update(target=float(target), roots=roots, shallow=below[-1] if below else None,
                      steep=above[0] if above else None)
    result.update(points=int(grid.size), evaluations=landscape.evaluations)
    return result


def exact_trajectory(gamma0, v0, horizon, h0=0.0, x0=0.0, rtol=1e-13):
    """Return the ODE's climb from gamma0 (DOP853) as a callable: t -> array (4, len(t))."""
    sol = integrate.solve_ivp(lambda t, u: paper_rhs(*u[:3]), (0.0, horizon),
                              [h0, gamma0, v0, x0], method='DOP853', rtol=rtol,
                              atol=rtol * np.array([1e3, 1.0, 1e2, 1e3]), dense_output=True)
    return sol.sol


def extended_final_altitudes(gamma0, v0, horizon, h0, steps):
    """Return h(t_f) [ft] of the climbs from the array gamma0, in 80-bit long doubles.

    Classical RK4 on ``steps`` equal steps of ``paper_rhs``, every operation in
    ``np.longdouble`` (64-bit mantissas): gamma(0) resolved to ~1e-19 rad, finer than
    a double's ulp (2e-16 rad near 1.37), so a fold narrower than that is seen.
    -inf where V stops being positive.
    """
    d = np.longdouble(horizon) / steps
    h = np.full(gamma0.shape, np.longdouble(h0))
    gamma = np.asarray(gamma0, dtype=np.longdouble)
    v = np.full(gamma0.shape, np.longdouble(v0))
    for _ in range(steps):
        k1 = paper_rhs(h, gamma, v)
        k2 = paper_rhs(h + d / 2 * k1[0], gamma + d / 2 * k1[1], v + d / 2 * k1[2])
        k3 = paper_rhs(h + d / 2 * k2[0], gamma + d / 2 * k2[1], v + d / 2 * k2[2])
        k4 = paper_rhs(h + d * k3[0], gamma + d * k3[1], v + d * k3[2])
        h, gamma, v = (w + d / 6 * (a + 2 * b + 2 * c + e) for w, a, b, c, e in
                       zip((h, gamma, v), k1, k2, k3, k4))
        v = np.where(v > 0, v, np.nan)
    return np.where(np.isfinite(h), h, -np.inf)


def extended_highest(v0, horizon, h0, gamma0, steps, width=1e-6, points=41):
    """Return the highest h(t_f) [ft] near gamma0 [rad], zooming in long doubles.

    ``extended_final_altitudes`` on ``points`` gamma(0) across ``width`` rad
    around the best so far, the window shrinking tenfold a round down to 1e-18
    rad: a fold 1e-15 rad wide is resolved. Run it at two ``steps`` to see its
    own error.
    """
    centre, best = np.longdouble(gamma0), -np.inf
    window = np.longdouble(width)
    while window > 1e-18:
        grid = centre + window * np.linspace(-0.5, 0.5, points, dtype=np.longdouble)
        values = extended_final_altitudes(grid, v0, horizon, h0, steps)
        k = int(np.argmax(values))
        if values[k] >= best:
            centre, best = grid[k], values[k]
        window /= 10
    return float(best)

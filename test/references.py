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

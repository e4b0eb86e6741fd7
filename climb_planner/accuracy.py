"""How far a plan is from the exact climb, and how many steps an accuracy needs.

The scheme's solution on step d is ``u*(t) + c(t) d^p + O(d^(p+1))`` (p = 1 for
Euler, 4 for RK4). With the plan u_N and a companion u_M on a coarser grid
(the ladder's finest grid, M ~ N / 8), Richardson's argument gives the plan's
error at the companion's times: ``u_N - u* ~ (u_M - u_N) / ((N / M)^p - 1)``.
``error_estimate`` is that, in the residual's relative max-norm (``newton``),
plus the plan's Newton ``update`` (its distance from the discrete solution).
Measured against shooting on the ODE (DOP853, rtol 1e-13), four cases: 0.955 to
1.079 times the true error for Euler at 777-100 001 steps and RK4 at 40-200
(``test/test_accuracy.py``).

``accuracy`` mode solves a pilot grid, predicts from its estimate the steps
that bring the error to ``accuracy / ACCURACY_AIM`` (error ~ N^-p; beyond twice
the pilot's, rounded up to a multiple of them) and solves there, seeded by the pilot
(``guess.ladder``), whose solution is then the companion; again if the
estimate still exceeds ``accuracy``.
"""

import math

from ._jit import kernel
from .guess import resample

#: The pilot grid of ``accuracy`` mode, by scheme code (euler, rk4).
PILOT_NODES = (1000, 16)
#: The steps for an accuracy aim at this much less than it.
ACCURACY_AIM = 1.5
#: Most grids ``accuracy`` mode solves after the pilot.
ACCURACY_ROUNDS = 3
#: Points of the Lagrange interpolation of the plan at the companion's times
#: when they are not samples of the plan (degree 5: exact to O(d^6)).
INTERPOLATION_POINTS = 6


def error_estimate(u, companion, order, update):
    """Return the estimated relative error of the plan u against the ODE (module docstring).

    Parameters
    ----------
    u : ndarray, shape (4, N + 1)
        The converged plan.
    companion : (int, ndarray of shape (4, M + 1)) or None
        A converged coarser grid, M < N; None gives nan.
    order : int
        p, the scheme's order.
    update : float
        The plan's final Newton update (relative).
    """
    if companion is None:
        return math.nan
    coarse_nodes, coarse = companion
    big_n = u.shape[1] - 1
    # The plan at the companion's times: its samples when M divides N (every
    # stride-th), otherwise its Lagrange interpolation through
    # INTERPOLATION_POINTS samples around each time.
    stride = big_n // coarse_nodes if big_n % coarse_nodes == 0 else 0
    at = coarse if stride else resample(u, coarse_nodes, INTERPOLATION_POINTS)
    return (_relative_difference(u, coarse, at, stride)
            / ((big_n / coarse_nodes) ** order - 1.0) + update)


@kernel
def _relative_difference(u, coarse, at, stride):
    """``max_k max_j |u_k(t_j) - coarse[k, j]| / (1 + max_n |u[k, n]|)``.

    u_k(t_j) is ``u[k, j * stride]``, or ``at[k, j]`` when ``stride`` is 0.
    """
    largest = 0.0
    for k in range(4):
        size = 0.0
        for n in range(u.shape[1]):
            size = max(size, abs(u[k, n]))
        difference = 0.0
        for j in range(coarse.shape[1]):
            value = u[k, j * stride] if stride else at[k, j]
            difference = max(difference, abs(value - coarse[k, j]))
        largest = max(largest, difference / (1.0 + size))
    return largest


def nodes_for(accuracy, nodes, estimate, order):
    """Return the steps that bring ``estimate`` on ``nodes`` steps to accuracy / ACCURACY_AIM.

    Beyond twice ``nodes``, rounded up to a multiple of ``nodes``: the grid
    solved on ``nodes`` steps is then the new one's companion at its own samples
    (no interpolation) for at most half as many steps more.
    """
    needed = math.ceil(nodes * (estimate * ACCURACY_AIM / accuracy) ** (1.0 / order))
    return needed if needed <= 2 * nodes else nodes * math.ceil(needed / nodes)

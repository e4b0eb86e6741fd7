"""How far a plan is from the exact climb, and how many steps an accuracy needs.

The scheme's solution on step d is ``u*(t) + c(t) d^p + O(d^(p+1))`` (p = 1 for
Euler, 4 for RK4, 8 for ``rk8``). With the plan u_N and a companion u_M on a
coarser grid (the ladder's finest grid, M ~ N / 8), Richardson's argument gives
the plan's error at the companion's times: ``u_N - u* ~ (u_M - u_N) / ((N /
M)^q - 1)`` when the error falls as N^-q between the two grids.
``error_estimate`` is that, in the residual's relative max-norm (``newton``),
plus the plan's Newton ``update`` (its distance from the discrete solution).

- Euler and RK4: q = p, an *estimate*. Measured against shooting on the ODE
  (DOP853, rtol 1e-13), four cases: 0.955 to 1.079 times the true error for
  Euler at 777-100 001 steps and RK4 at 40-200 (``test/test_accuracy.py``).
- ``rk8``: q = 1 and M = N / 2, a *bound*: the difference from the plan on half
  its steps, true as soon as doubling the steps at least halves the error. On
  the few steps ``rk8`` is used with, its error does not yet fall as N^-8
  (measured from N / 2 to N on 4-8 steps: 50- to 2500-fold, not 256-fold), so
  the estimate with q = 8 would be 0.2 to 10 times the truth; the bound is 70
  to 2500 times it (about the companion's error, not the plan's): a plan meets
  its accuracy, on up to twice the steps it would need.

``accuracy`` mode solves a pilot grid, predicts from its estimate the steps
that bring it to ``accuracy / ACCURACY_AIM`` (estimate ~ N^-p; beyond twice the
pilot's, rounded up to a multiple of them; for ``rk8`` a multiple of twice
them, at most RK8_GROWTH times them) and solves there, seeded by the pilot
(``guess.ladder``); again if the estimate still exceeds ``accuracy``.
"""

import math

import numpy as np

from .guess import resample
from .._jit import kernel

#: The steps for an accuracy aim at this much less than it.
ACCURACY_AIM = 1.5
#: Most grids ``accuracy`` mode solves after the pilot.
ACCURACY_ROUNDS = 3
#: ``rk8``'s steps grow at most this much a round (its pilot's estimate is the
#: error of 2 steps, far from N^-8: it would ask for many more than needed).
RK8_GROWTH = 4
#: Differences between grids this small are rounding (``solver`` checks rk8's premise).
ROUNDING_DIFFERENCE = 1e-12
#: Points of the Lagrange interpolation of the plan at the companion's times
#: when they are not samples of the plan (degree 5: exact to O(d^6)).
INTERPOLATION_POINTS = 6


def error_estimate(u, companion, scheme, update, size=None):
    """Return the estimated relative error of the plan u against the ODE (module docstring).

    Parameters
    ----------
    u : ndarray, shape (4, N + 1)
        The converged plan.
    companion : (int, ndarray of shape (4, M + 1)) or None
        A converged coarser grid, M < N; None gives nan.
    scheme : schemes.Scheme
        Its ``estimate_order`` is q (module docstring).
    update : float
        The plan's final Newton update (relative).
    size : ndarray, shape (4,), optional
        ``max_n |u_k(n)|`` (Newton's ``Outcome.size``); computed when not given.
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
    if size is None:
        size = np.empty(4)
        _sizes(u, size)
    return (_relative_difference(u, coarse, at, stride, size)
            / ((big_n / coarse_nodes) ** scheme.estimate_order - 1.0) + update)


@kernel
def _sizes(u, size):
    """``size[k] = max_n |u[k, n]|``."""
    for k in range(4):
        largest = 0.0
        for n in range(u.shape[1]):
            largest = max(largest, abs(u[k, n]))
        size[k] = largest


@kernel
def _relative_difference(u, coarse, at, stride, size):
    """``max_k max_j |u_k(t_j) - coarse[k, j]| / (1 + size[k])``, size[k] = max_n |u[k, n]|.

    u_k(t_j) is ``u[k, j * stride]``, or ``at[k, j]`` when ``stride`` is 0.
    """
    largest = 0.0
    for k in range(4):
        difference = 0.0
        for j in range(coarse.shape[1]):
            value = u[k, j * stride] if stride else at[k, j]
            difference = max(difference, abs(value - coarse[k, j]))
        largest = max(largest, difference / (1.0 + size[k]))
    return largest


def nodes_for(accuracy, nodes, estimate, scheme):
    """Return the steps that bring ``estimate`` on ``nodes`` steps to accuracy / ACCURACY_AIM.

    Beyond twice ``nodes``, rounded up to a multiple of ``nodes``: the grid
    solved on ``nodes`` steps is then the new one's companion at its own samples
    (no interpolation) for at most half as many steps more. For ``rk8``, whose
    companion has half the steps: a multiple of twice ``nodes``, at most
    RK8_GROWTH times ``nodes``.
    """
    needed = math.ceil(nodes * (estimate * ACCURACY_AIM / accuracy) ** (1.0 / scheme.order))
    if scheme.bound:
        return 2 * nodes * math.ceil(min(needed, RK8_GROWTH * nodes) / (2 * nodes))
    return needed if needed <= 2 * nodes else nodes * math.ceil(needed / nodes)

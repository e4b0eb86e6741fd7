"""How far a plan is from the exact climb, and how many steps an accuracy needs.

The scheme's solution on step d is ``u*(t) + c(t) d^p + O(d^(p+1))`` (p = 1 for
Euler, 4 for RK4, 8 for ``rk8``). With the plan u_N and a companion u_M on a
coarser grid (the ladder's finest grid, M ~ N / 8), Richardson's argument gives
the plan's error at the companion's times: ``u_N - u* ~ (u_M - u_N) / ((N /
M)^q - 1)`` when the error falls as N^-q between the two grids.
``error_estimate`` is that, in the residual's relative max-norm (``newton``),
plus the plan's distance from the discrete solution (``newton_distance``): its
last Newton update, and NEWTON_NOISE times its update and residual. Near a
fold the residual is at its rounding floor (a few 1e-12 over 128 ``rk8``
steps) and Newton's steps wander with it; a plan seeded from the grid before
keeps that grid's offset, so the difference between the two does not show it.

- Euler and RK4: q = p, an *estimate*. Measured against shooting on the ODE
  (DOP853, rtol 1e-13), four cases: 0.955 to 1.079 times the true error for
  Euler at 777-100 001 steps and RK4 at 40-200 (``test/test_accuracy.py``).
  RK4's few steps in ``accuracy`` mode are not always in the asymptotic range
  (its error then falls slower than N^-4, and the estimate from N / 8 falls
  short of the truth): the plan is solved again on N / 2 steps, the three
  grids show the order p the error falls with (``observed_order``, at most
  4), and the estimate is the larger of the N / 8 one and |u_N - u_{N/2}| /
  (2^p - 1) (``solver``).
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
ACCURACY_ROUNDS = 6
#: ``rk8``'s steps grow at most this much a round (its pilot's estimate is the
#: error of 2 steps, far from N^-8: it would ask for many more than needed).
RK8_GROWTH = 4
#: Differences between grids this small are rounding (``solver`` checks rk8's premise).
ROUNDING_DIFFERENCE = 1e-12
#: A plan's distance from its discrete solution is at most its update and this many times
#: its update and residual (``newton_distance``). Measured near folds in slow flight: over 344
#: ``rk8`` plans within 3000 ft below the top, the true error reached 1.41 times a bound
#: without this term (10^-11, 128 steps, root 6e-10 rad above the fold) and 0.56 times with it.
NEWTON_NOISE = 2.0
#: Points of the Lagrange interpolation of the plan at the companion's times
#: when they are not samples of the plan (degree 5: exact to O(d^6)).
INTERPOLATION_POINTS = 6


def newton_distance(update, residual):
    """Return the converged plan's distance from its discrete solution (module docstring)."""
    return update + NEWTON_NOISE * (update + residual)


def error_estimate(u, companion, scheme, distance, size=None):
    """Return the estimated relative error of the plan u against the ODE (module docstring).

    Parameters
    ----------
    u : ndarray, shape (4, N + 1)
        The converged plan.
    companion : (int, ndarray of shape (4, M + 1)) or None
        A converged coarser grid, M < N; None gives nan.
    scheme : schemes.Scheme
        Its ``estimate_order`` is q (module docstring).
    distance : float
        The plan's distance from its discrete solution (``newton_distance``;
        relative).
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
            / ((big_n / coarse_nodes) ** scheme.estimate_order - 1.0) + distance)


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


def checked_estimate(u, companion, scheme, estimate, distance, solve):
    """Return (the estimate checked on a third grid, Newton iterations that took).

    ``solve(start, steps)`` solves the plan's climb on ``steps`` from the states
    ``start`` resampled: (states or None, iterations). For a scheme whose
    measure is a ``bound``: the bound, or nan when its premise fails
    (``_checked_bound``); for one with ``order_observed``: the estimate with
    the order three grids show (``_observed_estimate``); otherwise as given.
    """
    if scheme.bound:
        return _checked_bound(companion, scheme, estimate, distance, solve)
    if scheme.order_observed:
        return _observed_estimate(u, companion, scheme, estimate, distance, solve)
    return estimate, 0


def _checked_bound(companion, scheme, bound, distance, solve):
    """Check the premise of a ``Scheme.bound`` on a third grid; return (bound or nan, iterations).

    The bound |u_N - u_{N/2}| holds when doubling the steps at least halves the
    error; the grid of N/4 steps checks that the differences do halve:
    |u_N - u_{N/2}| <= |u_{N/2} - u_{N/4}| / 2 (or both are rounding). nan when
    they do not, or N/4 has no steps or does not converge.
    """
    coarse_nodes, coarse = companion
    third = coarse_nodes // 2
    if third < 1:
        return math.nan, 0
    u, iterations = solve(coarse, third)
    if u is None:
        return math.nan, iterations
    coarser = error_estimate(coarse, (third, u), scheme, 0.0)
    finer = bound - distance
    if finer <= 0.5 * coarser or finer <= ROUNDING_DIFFERENCE:
        return bound, iterations
    return math.nan, iterations


def _observed_estimate(u, companion, scheme, estimate, distance, solve):
    """Return (the estimate checked on a middle grid, iterations): ``Scheme.order_observed``.

    The plan u on N steps is solved again on K = N / 2; with the companion's M
    steps the three grids show the order p the error falls with
    (``observed_order``, at most the scheme's), and the estimate is the larger
    of the plan's and ``|u_N - u_K| / (2^p - 1)``: on few steps the error falls
    slower than N^-4, and M is too far from N to see it. The estimate stands
    when K is not above M or does not converge, or the plan's difference is
    rounding.
    """
    nodes = u.shape[1] - 1
    coarse_nodes, _ = companion
    middle = nodes // 2
    if middle <= coarse_nodes or estimate - distance <= ROUNDING_DIFFERENCE:
        return estimate, 0
    u_middle, iterations = solve(u, middle)
    if u_middle is None:
        return estimate, iterations
    q = scheme.estimate_order
    ratio, coarser_ratio = nodes / middle, middle / coarse_nodes
    difference = error_estimate(u, (middle, u_middle), scheme, 0.0) * (ratio ** q - 1.0)
    coarser = error_estimate(u_middle, companion, scheme, 0.0) * (coarser_ratio ** q - 1.0)
    if not difference > ROUNDING_DIFFERENCE:
        return estimate, iterations
    p = observed_order(difference, coarser, ratio, coarser_ratio, q)
    return max(estimate, difference / (ratio ** p - 1.0) + distance), iterations


def observed_order(difference, coarser_difference, ratio, coarser_ratio, order):
    """Return the order p in [1, order] of the error that three grids' differences show.

    With the error ~ C n^-p, ``difference`` = |u_N - u_M| ~ C M^-p (1 -
    ratio^-p) and ``coarser_difference`` = |u_M - u_L| ~ C M^-p (coarser_ratio^p
    - 1), ratio = N / M, coarser_ratio = M / L: their quotient fixes p (by
    bisection; it grows with p). A quotient below p = 1's gives 1.
    """
    quotient = coarser_difference / difference

    def shown(p):
        return (coarser_ratio ** p - 1.0) / (1.0 - ratio ** -p)

    if not quotient > shown(1.0):
        return 1.0
    if quotient >= shown(order):
        return float(order)
    if ratio == coarser_ratio:              # shown(p) = ratio^p: in closed form
        return min(max(math.log(quotient) / math.log(ratio), 1.0), float(order))
    low, high = 1.0, float(order)
    for _ in range(50):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if shown(middle) < quotient else (low, middle)
    return low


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

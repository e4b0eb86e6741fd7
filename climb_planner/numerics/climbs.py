"""Which climb a plan is: shallow or steep, the other one, and shooting onto the one asked for.

Below the highest altitude a horizon reaches there are (at least) two climbs to
a target, two roots gamma(0) of H(gamma0) = h_f (``landscape``). With gamma* the
gamma(0) of the highest H, the *shallow* climb is the root nearest below gamma*,
the *steep* one the root nearest above it, both on the plan's own scheme and
grid.

Newton from the ladder's guess (``guess``) usually lands on the shallow climb.
Every plan is checked against a *survey* of the exact climb (``rk8`` steps of at
most PROXY_STEP s: its roots within ~1e-9 rad of the exact ones): when Newton
found the climb asked for, its gamma(0) is the survey's root give or take the
scheme's error. Otherwise, or when Newton failed, the plan's own grid is
surveyed (samples of H by marches of the plan's scheme and step) and the
root asked for is marched (*shooting*) into the guess of the sweep-Newton, which
then converges in an iteration or two: no reachable target is missed.
"""

import math

from .landscape import march_path, roots_in, SAMPLE_SPACING, survey
from .schemes import RK8

SHALLOW, STEEP = 'shallow', 'steep'
CLIMBS = (SHALLOW, STEEP)
#: The longest step [s] of the survey of the exact climb, and its most steps (a
#: horizon beyond PROXY_STEP PROXY_MAX_NODES s gets longer steps: a coarser guide).
PROXY_STEP = 20.0
PROXY_MAX_NODES = 500
#: Newton's gamma(0) is the survey's root when within this fraction of the gap
#: to the nearest of the fold and the other root ...
MATCH_FRACTION = 0.25
#: ... and within this [rad] (beyond it the plan's grid is surveyed).
MATCH_LIMIT = 0.05
#: A grid of at most DIRECT_STEPS stage evaluations finds the other climb on
#: itself; a finer one extrapolates it from its companion.
DIRECT_STEPS = 4096
#: The extrapolation stands when it predicts the plan's own gamma(0) this well [rad].
EXTRAPOLATION_TOLERANCE = 1e-7


def wrapped(gamma0):
    """Return gamma0 [rad] shifted by a multiple of 2 pi into (-pi, pi]."""
    turns = math.floor((math.pi - gamma0) / (2.0 * math.pi))
    return gamma0 + 2.0 * math.pi * turns


def other(climb):
    """Return 'steep' for 'shallow' and 'shallow' for 'steep'."""
    return STEEP if climb == SHALLOW else SHALLOW


def proxy_nodes(horizon):
    """Return the ``rk8`` steps of the exact climb's survey: >= 2, <= PROXY_MAX_NODES."""
    return min(max(2, math.ceil(horizon / PROXY_STEP)), PROXY_MAX_NODES)


def exact_survey(problem):
    """Survey the exact climb of ``problem`` (``landscape.survey`` fields, as floats)."""
    return survey(RK8, problem.constants, problem.altitude, problem.speed, problem.x0,
                  problem.horizon, proxy_nodes(problem.horizon), problem.target)


def grid_survey(problem, nodes):
    """Survey the plan's own scheme and grid (``landscape.survey`` fields, as floats)."""
    return survey(problem.scheme.code, problem.constants, problem.altitude, problem.speed,
                  problem.x0, problem.horizon, nodes, problem.target)


def is_climb(gamma0, exact, climb):
    """Tell whether the plan's gamma(0) [rad, wrapped] is the exact survey's ``climb``."""
    wanted, unwanted = exact[climb], exact[other(climb)]
    if not math.isfinite(wanted):
        return False
    gap = abs(wanted - exact['fold_gamma0'])
    if math.isfinite(unwanted):
        gap = min(gap, abs(wanted - unwanted))
    return abs(gamma0 - wanted) <= min(MATCH_FRACTION * gap, MATCH_LIMIT)


def shoot(problem, nodes, gamma0):
    """Return the states (4, nodes + 1) marched on the plan's grid from gamma(0) [rad]."""
    return march_path(problem.scheme.code, problem.constants, gamma0, problem.altitude,
                      problem.speed, problem.x0, problem.horizon, nodes)[0]


def _bracket(exact, climb):
    """Return (low, high, rising) around the exact survey's root of ``climb``."""
    root, fold = exact[climb], exact['fold_gamma0']
    if climb == SHALLOW:
        return root - SAMPLE_SPACING, min(fold, root + SAMPLE_SPACING), True
    return max(fold, root - SAMPLE_SPACING), root + SAMPLE_SPACING, False


def _root(problem, nodes, exact, climb, guess):
    low, high, rising = _bracket(exact, climb)
    return float(roots_in(problem.scheme.code, problem.constants, problem.altitude, problem.speed,
                          problem.x0, problem.horizon, nodes, problem.target,
                          max(low, -0.5 * math.pi), min(high, 0.5 * math.pi), rising, guess))


def grid_root(problem, nodes, exact, climb):
    """Return gamma(0) [rad] of ``climb`` on the plan's grid near the exact survey's, or None.

    Newton from the exact root, in its bracket; None when the exact climb has
    no such root, or the grid's root is not the same climb (``is_climb``).
    """
    if not math.isfinite(exact[climb]):
        return None
    root = _root(problem, nodes, exact, climb, exact[climb])
    return root if math.isfinite(root) and is_climb(root, exact, climb) else None


def other_climb(problem, nodes, gamma0, exact, coarser):
    """Return gamma(0) [rad] of the other climb on the plan's grid, or None: there is none.

    ``gamma0`` is the plan's; ``coarser`` (steps, states) a converged coarser
    grid of the same climb (the ladder's coarsest), or None. A grid of at most
    DIRECT_STEPS stage evaluations finds the root on itself (Newton from the
    exact survey's, to ~1e-12 rad). A finer one finds it on the coarser grid's
    M steps and extrapolates, ``r_N = r + (r_M - r) (M / N)^p`` from the exact root r (the
    scheme's error ~ d^p), when the same extrapolation of the plan's own climb
    predicts its gamma(0) within EXTRAPOLATION_TOLERANCE; else on the grid,
    from the extrapolation. None also when the root is not where the exact
    survey puts it (the plan's grid then has no such climb near it).
    """
    climb = other(problem.climb)
    if not math.isfinite(exact[climb]):
        return None
    guess = exact[climb]
    if nodes * problem.scheme.stages > DIRECT_STEPS and coarser is not None:
        coarse_nodes, coarse = coarser
        ratio = (coarse_nodes / nodes) ** problem.scheme.order
        own = exact[problem.climb] + (wrapped(coarse[1, 0]) - exact[problem.climb]) * ratio
        coarse_root = _root(problem, coarse_nodes, exact, climb, guess)
        guess = exact[climb] + (coarse_root - exact[climb]) * ratio
        if math.isfinite(guess) and abs(own - gamma0) <= EXTRAPOLATION_TOLERANCE:
            return guess
        if not math.isfinite(guess):
            guess = exact[climb]
    root = _root(problem, nodes, exact, climb, guess)
    return root if math.isfinite(root) else None

"""Which climb a plan is: shallow or steep, the other one, and shooting onto the one asked for.

Below the highest altitude a horizon reaches there are (at least) two climbs to
a target, two roots gamma(0) of H(gamma0) = h_f (``shooting``). With gamma* the
gamma(0) of the highest H, the *shallow* climb is the root nearest below gamma*,
the *steep* one the root nearest above it, both on the plan's own scheme and
grid.

Newton from the ladder's guess (``guess``) usually lands on the shallow climb.
Every plan is checked against a resolved *survey* of the exact climb (``rk8``
steps of at most PROXY_STEP s): Newton found the climb asked for when its
gamma(0) lies inside that root's *monotone piece*, the run of gamma(0) around
it where the survey shows H monotone and no other root. Otherwise, or when
Newton failed, the root is found on the plan's own grid by Newton's method
inside that piece, or, when the exact climb has no such root, by a resolved
survey of the plan's grid; the root is marched (*shooting*) into the guess of
the sweep-Newton, which then converges in an iteration or two.
"""

import math

from .schemes import RK8
from .shooting import local_folds, march_path, roots_in, survey

SHALLOW, STEEP = 'shallow', 'steep'
CLIMBS = (SHALLOW, STEEP)
#: The longest step [s] of the survey of the exact climb, and its most steps (a
#: horizon beyond PROXY_STEP PROXY_MAX_NODES s gets longer steps: a coarser guide).
PROXY_STEP = 20.0
PROXY_MAX_NODES = 500
#: A plan's climb is certain while its grids' gamma(0) stay within this fraction of the
#: root's distance to the end of its monotone piece (``uncertified``).
CERTIFIED_FRACTION = 0.25
#: Most doublings of the exact survey's steps where a plan's settled grids disagree with it
#: (``certified_against``).
REFERENCE_DOUBLINGS = 4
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


def exact_survey(problem, nodes=None):
    """Survey the exact climb of ``problem`` on ``nodes`` ``rk8`` steps (``proxy_nodes``'s).

    Returns the ``shooting.survey`` fields, as floats, and 'nodes'.
    """
    nodes = proxy_nodes(problem.horizon) if nodes is None else nodes
    return dict(survey(RK8, problem.constants, problem.altitude, problem.speed, problem.x0,
                       problem.horizon, nodes, problem.target), nodes=nodes)


def grid_survey(problem, nodes):
    """Survey the plan's own scheme and grid (``shooting.survey`` fields, as floats)."""
    return survey(problem.scheme.code, problem.constants, problem.altitude, problem.speed,
                  problem.x0, problem.horizon, nodes, problem.target)


def grid_fold(problem, nodes, gamma0):
    """Return (gamma(0) [rad], H [ft]) of the plan's grid's highest found uphill from gamma0.

    The exact fold followed onto the plan's own scheme and grid (a fold moves
    between grids by their error).
    """
    fold, highest, _ = local_folds(problem.scheme.code, problem.constants, gamma0, True,
                                   problem.altitude, problem.speed, problem.x0, problem.horizon,
                                   nodes)
    return float(fold), float(highest)


def unresolved(survey_fields):
    """Return the first gamma(0) interval [rad] a survey could not resolve, or None."""
    low = survey_fields['unresolved_low']
    return None if math.isnan(low) else (low, survey_fields['unresolved_high'])


def negative_bound(problem, nodes, exact):
    """Return (status, bound) of a climb the exact survey says is not there, or None.

    ``status`` is 'unreachable' (the target above the exact climb's highest) or
    'no_such_climb' (below it, without a root on the climb's side), the
    resolved exact survey's verdict; ``bound`` (``grid_bound``'s) the plan's
    grid's own highest where the exact fold leads on it
    (``shooting.local_folds``: a few dozen marches, not a survey's hundreds).
    None when the exact survey is not resolved or has the climb, or the grid's
    fold disagrees with the verdict (then the grid's survey decides).
    """
    if (unresolved(exact) or math.isfinite(exact[problem.climb])
            or not math.isfinite(exact['fold_gamma0'])):
        return None
    gamma0, highest = grid_fold(problem, nodes, exact['fold_gamma0'])
    above = not problem.target <= exact['highest']
    if not math.isfinite(highest) or above != (not problem.target <= highest):
        return None
    return ('unreachable' if above else 'no_such_climb'), (highest, gamma0, None)


def grid_bound(problem, nodes):
    """Survey the plan's grid; return (the survey, bound).

    bound: (highest h(t_f) [ft], its gamma(0) [rad], the survey's unresolved
    gamma(0) interval [rad] or None).
    """
    grid = grid_survey(problem, nodes)
    return grid, (grid['highest'], grid['fold_gamma0'], unresolved(grid))


def is_climb(gamma0, exact, climb):
    """Tell whether the plan's gamma(0) [rad, wrapped] is the exact survey's ``climb``.

    It is when it lies inside that root's monotone piece (the module docstring).
    """
    return (math.isfinite(exact[climb])
            and exact[climb + '_low'] < gamma0 < exact[climb + '_high'])


def uncertified(problem, u, companion, exact):
    """Return (shift, margin) [rad] when the plan's climb is not certain, else None.

    shift: how far the plan's gamma(0) (or its companion's) lies from the exact
    root; margin: the root's distance to the nearer end of its monotone piece
    (the fold, an extremum, or an edge). Beyond CERTIFIED_FRACTION of the
    margin for the plan, or the margin for its companion, the grids move the
    climb across a good part of its piece: near a fold narrower than the
    grids' error, which climb the plan is and its error estimate are not
    known.
    """
    root = exact[problem.climb]
    if not math.isfinite(root):
        return None
    margin = min(root - exact[problem.climb + '_low'], exact[problem.climb + '_high'] - root)
    shift = abs(wrapped(u[1, 0]) - root)
    coarse = abs(wrapped(companion[1][1, 0]) - root) if companion is not None else 0.0
    if shift <= CERTIFIED_FRACTION * margin and coarse < margin:
        return None
    return max(shift, coarse), margin


def certified_against(problem, u, companion, exact):
    """Return (the exact survey the plan is checked against, ``uncertified``'s verdict).

    A plan whose gamma(0) and its companion's agree within CERTIFIED_FRACTION
    of the root's margin has settled; when it is still far from the exact
    root, the exact survey's own error (steps of up to PROXY_STEP s) is what
    separates them (at 428 ft/s and 263 s the root lies 1.8e-11 rad below the
    fold, and the 14-step survey's root 1.1e-10 rad from the grids'). The
    survey's steps are then doubled, at most REFERENCE_DOUBLINGS times, while
    it stays resolved and has the climb, until it certifies the plan; the
    finest such survey is the plan's exact survey from then on.
    """
    verdict = uncertified(problem, u, companion, exact)
    if (verdict is None or companion is None or abs(wrapped(u[1, 0]) - wrapped(companion[1][1, 0]))
            > CERTIFIED_FRACTION * verdict[1]):
        return exact, verdict
    limit = proxy_nodes(problem.horizon) * 2 ** REFERENCE_DOUBLINGS
    while verdict is not None and exact['nodes'] < limit:
        finer = exact_survey(problem, 2 * exact['nodes'])
        if unresolved(finer) or not math.isfinite(finer[problem.climb]):
            break
        exact, verdict = finer, uncertified(problem, u, companion, finer)
    return exact, verdict


def shoot(problem, nodes, gamma0):
    """Return the states (4, nodes + 1) marched on the plan's grid from gamma(0) [rad]."""
    return march_path(problem.scheme.code, problem.constants, gamma0, problem.altitude,
                      problem.speed, problem.x0, problem.horizon, nodes)[0]


def _root(problem, nodes, exact, climb, guess):
    """Return the root of ``climb`` on the plan's grid inside the exact root's piece, or nan.

    Newton starts from ``guess`` [rad] when it lies inside the piece, else from
    the exact root.
    """
    low, high = exact[climb + '_low'], exact[climb + '_high']
    return float(roots_in(problem.scheme.code, problem.constants, problem.altitude, problem.speed,
                          problem.x0, problem.horizon, nodes, problem.target, low, high,
                          climb == SHALLOW, guess if low < guess < high else exact[climb]))


def grid_root(problem, nodes, exact, climb):
    """Return gamma(0) [rad] of ``climb`` on the plan's grid near the exact survey's, or None.

    Newton from the exact root, inside its monotone piece; None when the exact
    climb has no such root, or the grid has none in that piece.
    """
    if not math.isfinite(exact[climb]):
        return None
    root = _root(problem, nodes, exact, climb, exact[climb])
    return root if math.isfinite(root) else None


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

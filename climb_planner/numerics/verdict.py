"""What a plan's answer says: its status and message template, checked against the exact climb.

A grid's plan (``solver``) ends with a status of its own; the answer's status
is that one unless the exact climb's survey (``climbs.exact_survey``) or its
checks say the plan cannot be sure: a survey not resolved, a climb not
certified (``climbs.uncertified``), a root no grid solved, an unreachable
verdict whose fold's height does not settle (``reach.checked_highest``), or a
negative verdict beyond the horizon up to which surveys are held resolved.
Those are ``unresolved``, each with its message (``result``).
"""

import math

from . import climbs, resolve
from .reach import checked_highest, DEFAULT_ACCURACY
from .result import (BEYOND_RESOLVED, ClimbStatus, MESSAGES, NO_VALID_CLIMB, UNCERTIFIED,
                     UNKNOWN_ERROR, UNSETTLED_FOLD, UNSOLVED_GRIDS)

#: An estimate (not a bound) meets an accuracy with this factor to spare.
ESTIMATE_MARGIN = 1.25
#: Verdicts of a grid that ``accuracy`` mode checks against the exact survey.
NOT_FINAL = (ClimbStatus.UNREACHABLE, ClimbStatus.NO_SUCH_CLIMB, ClimbStatus.MAX_ITERATIONS,
             ClimbStatus.STALLED, ClimbStatus.DIVERGED, ClimbStatus.SINGULAR)
_NEGATIVE = (ClimbStatus.UNREACHABLE, ClimbStatus.NO_SUCH_CLIMB)


def meets(plan, accuracy, scheme):
    """Tell whether the plan's error measure meets ``accuracy``.

    A bound as it is; an estimate, which can fall short of the true error,
    with ESTIMATE_MARGIN to spare.
    """
    return plan.error_estimate * (1.0 if scheme.bound else ESTIMATE_MARGIN) <= accuracy


def contradicted(plan, exact, problem):
    """Tell whether the exact survey has the climb a grid's failed plan did not find."""
    return math.isfinite(exact[problem.climb]) and not (plan.bound and plan.bound[2])


def too_coarse(plan, exact, problem):
    """Tell whether a grid's failed plan is the grid's, not the exact climb's: double the grid.

    Its verdict is contradicted by the exact survey (``contradicted``), or
    its own survey is not resolved where the exact one is (a pilot grid of
    72 s steps at t_f = 286 s).
    """
    if plan.outcome.status is ClimbStatus.UNRESOLVED:
        return bool(plan.bound and plan.bound[2]) and not climbs.unresolved(exact)
    return plan.outcome.status in NOT_FINAL and contradicted(plan, exact, problem)


def answer(problem, plan, exact, accuracy):
    """Return (status, message template, gap, bound) of the plan's answer.

    ``gap``: the gamma(0) interval [rad] (or shift and margin) the
    unresolved message names, else None; ``bound``: (highest [ft], its
    gamma(0) [rad], unresolved interval or None) or None. An ``accuracy``
    plan's negative answer gives the exact climb's highest, not a coarse
    grid's (checked to its accuracy where the verdict is unreachable), and
    so does one whose grid's survey is not resolved (the exact survey's
    highest seen).
    """
    status, bound = plan.outcome.status, plan.bound
    if accuracy and (status in _NEGATIVE or status is ClimbStatus.UNRESOLVED):
        bound = (exact['highest'], exact['fold_gamma0'], bound[2] if bound else None)
    if status is ClimbStatus.CONVERGED and accuracy and not meets(plan, accuracy, problem.scheme):
        status = ClimbStatus.INACCURATE
    gap = climbs.unresolved(exact) or (bound[2] if bound else None)
    if gap:
        return ClimbStatus.UNRESOLVED, MESSAGES[ClimbStatus.UNRESOLVED], gap, bound
    if status in (ClimbStatus.CONVERGED, ClimbStatus.INACCURATE) and plan.uncertified:
        return ClimbStatus.UNRESOLVED, UNCERTIFIED, plan.uncertified, bound
    if status in NOT_FINAL and accuracy and contradicted(plan, exact, problem):
        return ClimbStatus.UNRESOLVED, UNSOLVED_GRIDS, (exact[problem.climb],) * 2, bound
    if status in _NEGATIVE and problem.horizon > resolve.RESOLVED_HORIZON:
        return ClimbStatus.UNRESOLVED, BEYOND_RESOLVED.format(
            verdict=status.value, horizon=problem.horizon,
            resolved=resolve.RESOLVED_HORIZON), None, bound
    if status is ClimbStatus.UNREACHABLE and math.isfinite(exact['fold_gamma0']):
        highest, gamma0, error = checked_highest(problem, accuracy or DEFAULT_ACCURACY, exact)
        if not problem.target > highest + error:
            return (ClimbStatus.UNRESOLVED, UNSETTLED_FOLD, (exact['fold_gamma0'],) * 2,
                    bound)
        if accuracy:
            bound = (highest, gamma0, None)
    if status is ClimbStatus.UNREACHABLE and not math.isfinite(bound[0]):
        return status, MESSAGES[status].split(';')[0] + NO_VALID_CLIMB, None, bound
    if status is ClimbStatus.INACCURATE and math.isnan(plan.error_estimate):
        return status, UNKNOWN_ERROR, None, bound
    return status, MESSAGES[status], None, bound

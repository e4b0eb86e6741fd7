"""What a planner's refusals stand for on a client's side: data for a failed plan, else errors.

A ~/plan answer with ``successful`` false is one of three things:

- a plan that did not converge (``messages.failure_reason``): a ``FailedPlan``,
  the ClimbSolution ``solve_climb`` returns for it, less its arrays;
- an invalid request (``invalid request: <field and rule>``): a ValueError
  with the message ``solve_climb``'s ValueError has;
- anything else (a managed planner that is not active, one that is stopping,
  an internal error): a ``CallError``, as no planner or no answer in time is.
"""

from dataclasses import dataclass
import math

import numpy as np

from .messages import parse_failure
from ..numerics.result import ClimbSolution, ClimbStatus

#: How the node begins the reason of a request it refuses as invalid.
INVALID = 'invalid request: '


class CallError(RuntimeError):
    """No answer to use: no planner, one that does not serve now, or no answer in time.

    An invalid request raises ValueError instead, and a plan that does not
    converge is no error: it comes back as a ``FailedPlan``.
    """


@dataclass(frozen=True, eq=False)
class FailedPlan(ClimbSolution):
    """A plan the node answered as failed: the ClimbSolution of the solve, less its arrays.

    ``converged`` is False; ``status``, ``message``, ``iterations``,
    ``residual``, ``update``, ``error_estimate``, ``solve_time_s``,
    ``scheme``, ``climb`` and ``highest_reachable`` [ft] are the solve's.
    t, h, gamma, V and x are empty: the node publishes converged plans only.
    ``nodes`` is the number of steps N the solve used and ``horizon`` its
    t_f [s] (the arrays are not there to tell them).
    """

    planned_nodes: int = 0
    horizon: float = math.nan

    @property
    def nodes(self):
        """Return the number of time steps N the failed solve used."""
        return self.planned_nodes


def failed_plan(reason):
    """Return the FailedPlan of a ``messages.failure_reason`` line, or None for another reason."""
    failed = parse_failure(reason)
    if failed is None:
        return None
    status, message, fields = failed
    empty = np.empty(0)
    return FailedPlan(
        t=empty, h=empty, gamma=empty, V=empty, x=empty, converged=False,
        status=ClimbStatus(status), message=message, iterations=fields['iterations'],
        residual=fields['residual'], update=fields['update'],
        error_estimate=fields['error_estimate'], solve_time_s=fields['solve_time_s'],
        scheme=fields['scheme'], climb=fields['climb'],
        highest_reachable=fields['highest_reachable'], planned_nodes=fields['nodes'],
        horizon=fields['horizon'])


def refusal(reason):
    """Return the exception a refusal that is no failed plan stands for (module docstring)."""
    if reason.startswith(INVALID):
        return ValueError(reason[len(INVALID):])
    return CallError(reason)

"""What a solve returns: ``ClimbSolution``, its statuses and their one-line messages."""

from dataclasses import dataclass, field
from enum import Enum
import math

import numpy as np

from .model import STATE_NAMES
from .resolve import RESOLVED_HORIZON


class ClimbStatus(str, Enum):
    """How a solve ended."""

    CONVERGED = 'converged'
    MAX_ITERATIONS = 'max_iterations'
    SINGULAR = 'singular'
    DIVERGED = 'diverged'
    STALLED = 'stalled'
    UNREACHABLE = 'unreachable'
    INACCURATE = 'inaccurate'
    NO_SUCH_CLIMB = 'no_such_climb'
    UNRESOLVED = 'unresolved'


MESSAGES = {
    ClimbStatus.CONVERGED: 'converged in {newton_steps}',
    ClimbStatus.MAX_ITERATIONS: ('not converged after {newton_steps} '
                                 '(update {update:.3g}, residual {residual:.3g})'),
    ClimbStatus.SINGULAR: ('singular sweep at Newton iteration {iterations}, step {step}: '
                           'the linearised system does not determine the climb'),
    ClimbStatus.DIVERGED: ('Newton diverged at iteration {iterations}: non-finite state '
                           'or V <= 0 at step {step}'),
    ClimbStatus.STALLED: ('Newton stalled at iteration {iterations}: no step along the '
                          'Newton direction reduces the residual ({residual:.3g})'),
    ClimbStatus.UNREACHABLE: ('target {target:.10g} ft is not reachable in {horizon:g} s from '
                              '{speed:g} ft/s; highest reachable ~ {bound:.10g} ft '
                              '(gamma(0) = {gamma0:.4f} rad); {shortest}'),
    ClimbStatus.INACCURATE: ('converged on {nodes} steps, but the error estimate '
                             '{error_estimate:.3g} does not meet accuracy {accuracy:g}{spare}'),
    ClimbStatus.NO_SUCH_CLIMB: ('no {climb} climb reaches {target:.10g} ft in {horizon:g} s from '
                                '{speed:g} ft/s with gamma(0) in [-pi/2, pi/2]: h(t_f) does not '
                                'fall below the target on that side of the fold (gamma(0) = '
                                '{gamma0:.4f} rad, highest seen ~ {bound:.10g} ft)'),
    ClimbStatus.UNRESOLVED: ('h(t_f) over gamma(0) is not resolved in [{low:.10g}, {high:.10g}] '
                             'rad within {budget} marches (or a fold there is narrower than the '
                             'rounding of gamma(0)): whether and where the {climb} climb '
                             'reaches {target:.10g} ft in {horizon:g} s is not known; try a '
                             'slightly different horizon or initial speed'),
}


#: The unresolved message when the exact climb has the root no grid of ``accuracy`` mode solved.
UNSOLVED_GRIDS = ('the exact {climb} climb reaches {target:.10g} ft in {horizon:g} s at gamma(0) '
                  '~ {low:.10g} rad, but no grid up to {nodes} steps solves it: ask with '
                  'nodes instead of accuracy, or another scheme')


#: The unresolved message of a plan whose gamma(0) moves between its grids by more than
#: a fraction of its distance to the fold or the next root (``climbs.uncertified``).
UNCERTIFIED = ('the {climb} climb to {target:.10g} ft in {horizon:g} s starts within {high:.2g} '
               'rad of a fold or another root, and its gamma(0) moves {low:.2g} rad between the '
               'grids of this plan ({nodes} steps): neither which climb it is nor its error is '
               'certain; try scheme rk8 with accuracy')


#: The inaccurate message of a plan whose error no grid could bound or estimate.
UNKNOWN_ERROR = ('converged on {nodes} steps, but its error against the exact climb is not '
                 'known (the differences between its grids do not fall as the steps double) '
                 'and so does not meet accuracy {accuracy:g}')


#: The unresolved message of an unreachable verdict whose fold's height does not settle as the
#: steps of the exact climb are doubled (``reach.checked_highest``).
UNSETTLED_FOLD = ('the highest h(t_f) of the exact climb, at gamma(0) ~ {low:.10g} rad, is not '
                  'known to lie below {target:.10g} ft: its height does not settle as the steps '
                  'are doubled (a fold narrower than they follow), or the target is within its '
                  'error; whether the {climb} climb reaches it in {horizon:g} s is not known; '
                  'try a slightly different horizon or initial speed')


#: The unresolved message of a negative verdict beyond the horizon whose surveys are held resolved.
BEYOND_RESOLVED = ('the survey says {verdict} for {{target:.10g}} ft in {horizon:g} s from '
                   '{{speed:g}} ft/s (highest seen ~ {{bound:.10g}} ft), but surveys are held '
                   'resolved up to t_f = {resolved:g} s only: a narrower climb may reach it')


#: The end of a converged plan's message beyond the horizon whose surveys are held resolved.
UNCHECKED_CLIMB = ('; beyond t_f = {resolved:g} s surveys are not held resolved: that it is the '
                   '{climb} climb rests on one')


def beyond_resolved_note(horizon, climb):
    """Return the end of a converged plan's message: UNCHECKED_CLIMB beyond t_f = 300 s, else ''.

    Beyond RESOLVED_HORIZON a plan's climb is checked against a survey that
    can miss narrow features (``resolve``), and the message says so.
    """
    if not horizon > RESOLVED_HORIZON:
        return ''
    return UNCHECKED_CLIMB.format(resolved=RESOLVED_HORIZON, climb=climb)


def converged_message(iterations, horizon, climb):
    """Return a converged plan's message: its Newton iterations and ``beyond_resolved_note``."""
    return (MESSAGES[ClimbStatus.CONVERGED].format(newton_steps=newton_steps(iterations))
            + beyond_resolved_note(horizon, climb))


#: The end of an unreachable message when every climb stops being valid (V <= 0).
NO_VALID_CLIMB = ('; no gamma(0) in [-pi/2, pi/2] keeps V > 0 over the horizon on this grid; '
                  '{shortest}')


def newton_steps(count):
    """Return '1 Newton iteration' or 'N Newton iterations'."""
    return f'{count} Newton iteration' + ('' if count == 1 else 's')


def sample_times(horizon, samples):
    """Return ``np.linspace(0.0, horizon, samples)`` [s], bit for bit, at a quarter of its cost.

    (linspace's argument handling is about 10 us, 5% of a small plan.)
    """
    t = np.arange(samples, dtype=float)
    t *= horizon / (samples - 1)
    t[-1] = horizon
    return t


def whole_feet(feet):
    """Return an altitude [ft] rounded to whole feet, for a message (nan and inf kept)."""
    return round(feet) if math.isfinite(feet) else feet


@dataclass(frozen=True, eq=False)
class ClimbSolution:
    """Result of ``solve_climb``.

    Attributes
    ----------
    t, h, gamma, V, x : ndarray, shape (nodes + 1,)
        Time [s], altitude [ft], flight-path angle [rad], speed [ft/s] and
        horizontal position [ft]. When ``converged`` is False they hold the
        last Newton iterate, for diagnosis only.
    converged : bool
    status : ClimbStatus
    message : str
        One line saying how the solve ended.
    iterations : int
        Newton iterations on the plan's grid.
    coarse_iterations : int
        Newton iterations on the coarser grids behind the initial guess and
        the error estimate.
    residual, update : float
        Final relative residual, and the Newton update (relative; see
        ``newton``): the size of the last one, or, when the solve stopped on
        Newton's quadratic convergence, the predicted size of the next one.
    error_estimate : float
        Estimated error of the plan against the exact solution of the ODE,
        relative max-norm: ``max_k max_n |u_k(n) - u_k(t_n)| / (1 + max_n
        |u_k(n)|)`` (Richardson, see ``accuracy``; for ``rk8`` a bound, 70 to
        2500 times the error); nan when no companion grid converged (or the
        plan did not).
    residual_history : tuple of float
        Relative residual of the initial guess and of every accepted iterate.
    solve_time_s : float
        Wall time of ``solve_climb`` [s].
    scheme : str
        'euler', 'rk4' or 'rk8'.
    warm_start : bool
        Whether Newton started from the caller's ``initial_guess``.
    highest_reachable : float or None
        The highest h(t_f) [ft] any gamma(0) reaches on the plan's grid, when
        the solve looked for it: always when it failed, and when Newton from
        the ladder missed the climb (None otherwise); where the exact climb
        has no such climb, the grid's highest found uphill from the exact
        fold. An ``accuracy`` plan's ``unreachable``, ``no_such_climb`` or
        unresolved survey gives the exact climb's (its survey's, ``rk8``
        steps of at most 20 s), not a coarse grid's, and so does any plan
        whose exact survey is not resolved. An ``unresolved`` answer's is the
        highest seen: H may rise higher where the survey did not resolve it.
    quadratic_constant : float
        Newton's quadratic-convergence constant c, ``update_{k+1} <= c
        update_k^2``: the largest ratio this solve measured (``newton``; 0: none
        measured). A warm start from this plan starts with it.
    climb : str
        'shallow' or 'steep': the climb asked for (``climbs``), which a
        converged plan is (beyond t_f = 300 s, as far as a survey not held
        resolved tells: the message says so).
    other_climb_gamma0 : float or None
        gamma(0) [rad] of the other climb to the same target on the plan's
        scheme and grid (within ~1e-7 rad, ``climbs.other_climb``); None when
        there is none or the plan did not converge.
    """

    t: np.ndarray
    h: np.ndarray
    gamma: np.ndarray
    V: np.ndarray
    x: np.ndarray
    converged: bool
    status: ClimbStatus
    message: str
    iterations: int
    residual: float
    update: float
    residual_history: tuple = field(default=())
    solve_time_s: float = 0.0
    scheme: str = 'euler'
    warm_start: bool = False
    coarse_iterations: int = 0
    highest_reachable: float = None
    error_estimate: float = math.nan
    quadratic_constant: float = 0.0
    climb: str = 'shallow'
    other_climb_gamma0: float = None

    @property
    def nodes(self):
        """Return the number of time steps N (the arrays have N + 1 samples)."""
        return len(self.t) - 1

    def state(self, index):
        """Return ``{'h', 'gamma', 'V', 'x'}`` at sample ``index`` (-1: final)."""
        return {name: float(getattr(self, name)[index]) for name in STATE_NAMES}

"""``solve_climb``: plan a climb by Newton's method with the paper's sweep.

The climb ODE (``model``) is discretised by a one-step scheme (``schemes``: the
paper's forward Euler, RK4 or rk8) on N equal steps of d = horizon / N; Newton
(``newton``) linearises the discrete system about the iterate (for Euler the
paper's ``(a_kj)_n``, ``(g_k)_n``) and each linear system is solved by the sweep
(``sweep``). Newton starts from the ladder of coarser grids or a previous plan
(``guess``), and lands on the climb asked for, shallow or steep (``climbs``: a
survey of the exact climb checks it; shooting onto the root when Newton fails or
lands elsewhere). Every converged plan carries its estimated error against the
ODE (``accuracy``), and ``accuracy=`` chooses N to meet a bound. An unreachable
target is told the highest altitude it can have and from which horizon it is
reachable (``reach``). Inputs and defaults: ``inputs``; the result: ``result``.
"""

import math
import time
from typing import NamedTuple, Optional

import numpy as np

from . import accuracy as accuracy_module, climbs, resolve, shooting
from .guess import companion_nodes, ladder, resample, warm_start, WARM_START_RESIDUAL
from .inputs import check_input, DEFAULTS, MAX_NODES, Problem
from .model import AircraftParameters, checked_aircraft
from .newton import Outcome, run_newton
from .passes import relative_residual
from .reach import reachable_from
from .result import beyond_resolved_note, ClimbSolution, ClimbStatus, newton_steps, sample_times, \
    whole_feet
from .schemes import SCHEMES
from .verdict import answer, ESTIMATE_MARGIN, meets, too_coarse


class _Plan(NamedTuple):
    """One grid's solve (see ``_plan``)."""

    u: np.ndarray
    outcome: Outcome
    warm: bool
    coarse_iterations: int
    bound: tuple                # the grid's survey (``climbs.grid_bound``) or None
    companion: tuple            # (steps, u) of the converged coarser grid, or None
    error_estimate: float
    coarsest: tuple             # (steps, u) of the coarsest converged grid of the climb, or None
    uncertified: tuple          # ``climbs.uncertified``: (shift, margin) [rad] or None
    exact: dict                 # the exact survey it is checked against (``certified_against``)


def _newton(problem, nodes, initial_guess, solved, quadratic_constant):
    """Newton on ``nodes`` steps from a warm start, or the ladder seeded by ``solved``.

    Returns (u, outcome or None: a coarse grid failed, warm, coarse
    iterations, the converged grids).
    """
    if initial_guess is not None:
        quadratic_constant[0] = max(quadratic_constant[0], initial_guess.quadratic_constant)
        u = warm_start(problem, initial_guess, nodes)
        if relative_residual(problem, u) <= WARM_START_RESIDUAL:
            outcome = run_newton(problem, u, quadratic_constant)
            if outcome.status is ClimbStatus.CONVERGED:
                return u, outcome, True, 0, solved
    u, solved, coarse_converged, coarse_iterations = ladder(problem, nodes, solved,
                                                            quadratic_constant)
    outcome = run_newton(problem, u, quadratic_constant) if coarse_converged else None
    return u, outcome, False, coarse_iterations, solved


def _land(problem, nodes, u, outcome, exact, quadratic_constant):
    """Return (u, outcome, bound) of the climb asked for on ``nodes`` steps.

    Newton's (u, outcome) when it converged on that climb (``climbs.is_climb``
    against the exact survey ``exact``); otherwise the root asked for is found
    on the grid (near the exact one, or by a survey of the grid, which also
    gives ``bound``, see ``climbs.grid_bound``; not when the exact survey is
    not resolved, which makes the answer ``unresolved`` and its bound the
    exact survey's highest seen) and Newton starts again from its march
    (shooting). When that Newton cannot converge and the march's residual
    meets residual_tolerance, the march is the plan. ``outcome`` None: Newton
    did not run.
    """
    if (outcome is not None and outcome.status is ClimbStatus.CONVERGED
            and climbs.is_climb(climbs.wrapped(u[1, 0]), exact, problem.climb)):
        return u, outcome, None
    bound = None
    root = climbs.grid_root(problem, nodes, exact, problem.climb)
    if root is None:
        negative = climbs.negative_bound(problem, nodes, exact)
        if negative is not None:
            status, bound = ClimbStatus(negative[0]), negative[1]
        elif climbs.unresolved(exact):
            # The answer is unresolved whatever the grid's survey says (``verdict.answer``).
            status = ClimbStatus.UNRESOLVED
            bound = (exact['highest'], exact['fold_gamma0'], climbs.unresolved(exact))
        else:
            grid, bound = climbs.grid_bound(problem, nodes)
            root = grid[problem.climb]
            status = (ClimbStatus.UNRESOLVED if bound[2] else
                      ClimbStatus.UNREACHABLE if not problem.target <= grid['highest'] else
                      ClimbStatus.NO_SUCH_CLIMB if not math.isfinite(root) else None)
        if status is not None:
            return u, Outcome(status, outcome.iterations if outcome else 0, math.inf, math.inf,
                              outcome.history if outcome else (), -1), bound
    u = climbs.shoot(problem, nodes, root)
    shot = u.copy()
    outcome = run_newton(problem, u, quadratic_constant)
    if outcome.status in (ClimbStatus.MAX_ITERATIONS, ClimbStatus.STALLED):
        # The sweep's arithmetic cannot improve the shot (its pivots d V cos(gamma) are
        # ill-conditioned where gamma passes pi/2): the march is the plan when its residual
        # meets residual_tolerance and its gamma(0), the root to ROOT_TOLERANCE, tolerance.
        residual = relative_residual(problem, shot)
        update = resolve.ROOT_TOLERANCE / (1.0 + float(np.max(np.abs(shot[1]))))
        if residual <= problem.residual_tolerance and update <= problem.tolerance:
            return shot, Outcome(ClimbStatus.CONVERGED, outcome.iterations, residual, update,
                                 (residual,), -1), bound
    return u, outcome, bound


def _coarser(problem, u, nodes, exact, quadratic_constant):
    """Solve the climb on ``nodes`` steps from ``u`` resampled; return (u, outcome, iterations)."""
    coarse = resample(u, nodes, problem.scheme.guess_points)
    first = run_newton(problem, coarse, quadratic_constant)
    coarse, outcome, _ = _land(problem, nodes, coarse, first, exact, quadratic_constant)
    return coarse, outcome, first.iterations + (outcome.iterations if outcome is not first
                                                else 0)


def _plan(problem, nodes, initial_guess, solved, quadratic_constant, exact):
    """Solve on ``nodes`` steps the climb ``problem.climb`` (``climbs``).

    Newton from a warm start or the ladder, then ``_land`` on the climb asked
    for; the companion grid of the error estimate likewise.
    """
    u, first, warm, coarse_iterations, solved = _newton(problem, nodes, initial_guess, solved,
                                                        quadratic_constant)
    u, outcome, bound = _land(problem, nodes, u, first, exact, quadratic_constant)
    if outcome is not first:
        coarse_iterations += first.iterations if first else 0
        solved = []
    if outcome.status is not ClimbStatus.CONVERGED:
        if bound is None:
            _, bound = climbs.grid_bound(problem, nodes)
        return _Plan(u, outcome, warm, coarse_iterations, bound, None, math.nan, None, None,
                     exact)
    companion = solved[-1] if solved else None
    # A warm start, a ladder that failed or a shot: solve the companion from the plan (on
    # half the steps if N / 8 fails too).
    for coarse in sorted({companion_nodes(nodes, problem.scheme), max(nodes // 2, 1)}):
        if companion is not None:
            break
        u_coarse, landed, extra = _coarser(problem, u, coarse, exact, quadratic_constant)
        coarse_iterations += extra
        if landed.status is ClimbStatus.CONVERGED:
            companion = (coarse, u_coarse)
    distance = accuracy_module.newton_distance(outcome.update, outcome.residual)
    estimate = accuracy_module.error_estimate(u, companion, problem.scheme, distance,
                                              outcome.size)
    if companion is not None:
        def solve(start, steps):
            solved_u, landed, iterations = _coarser(problem, start, steps, exact,
                                                    quadratic_constant)
            return solved_u if landed.status is ClimbStatus.CONVERGED else None, iterations

        estimate, extra = accuracy_module.checked_estimate(u, companion, problem.scheme,
                                                           estimate, distance, solve)
        coarse_iterations += extra
    exact, uncertified = climbs.certified_against(problem, u, companion, exact)
    return _Plan(u, outcome, warm, coarse_iterations, bound, companion, estimate,
                 solved[0] if solved else companion, uncertified, exact)


#: Most doublings of a grid whose failure the exact survey contradicts (``accuracy`` mode).
CONTRADICTED_DOUBLINGS = 6


def _plan_to_accuracy(problem, accuracy, initial_guess, quadratic_constant, exact):
    """Solve on the fewest steps whose error estimate meets ``accuracy`` (``accuracy`` module).

    Returns
    -------
    (_Plan, int)
        The plan and the Newton iterations of the grids solved before it.
    """
    nodes = problem.scheme.pilot_nodes
    plan = _plan(problem, nodes, initial_guess, [], quadratic_constant, exact)
    before = rounds = doublings = 0
    while rounds < accuracy_module.ACCURACY_ROUNDS:
        exact = plan.exact                  # refined where a plan's settled grids disagree
        if too_coarse(plan, exact, problem):
            # A grid too coarse for the climb: its verdict is not the exact climb's.
            doublings += 1
            if doublings > CONTRADICTED_DOUBLINGS or 2 * nodes > MAX_NODES:
                break
            before += plan.outcome.iterations + plan.coarse_iterations
            nodes *= 2
            plan = _plan(problem, nodes, None, [], quadratic_constant, exact)
            continue
        if plan.outcome.status is not ClimbStatus.CONVERGED or (
                meets(plan, accuracy, problem.scheme) and not plan.uncertified):
            break
        rounds += 1
        # Without a companion or an estimate (a grid too coarse for the climb, rk8's bound
        # unchecked): twice the steps.
        needed = (2 * nodes if plan.companion is None or math.isnan(plan.error_estimate)
                  or plan.uncertified else
                  accuracy_module.nodes_for(accuracy, nodes, plan.error_estimate,
                                            problem.scheme))
        if needed > MAX_NODES and rounds > 1:
            break       # a later grid's estimate: the plan says inaccurate, with its estimate
        if needed > MAX_NODES:
            raise ValueError(
                f'accuracy must be met within MAX_NODES = {MAX_NODES} steps: {accuracy:g} needs '
                f'about {needed:.3g} {problem.scheme.step_name} steps'
                + ('; scheme rk4 meets it with far fewer' if problem.scheme.order == 1 else
                   '; ask for less accuracy'))
        before += plan.outcome.iterations + plan.coarse_iterations
        seed = [plan.companion, (nodes, plan.u)] if plan.companion else [(nodes, plan.u)]
        nodes = needed
        plan = _plan(problem, nodes, None, seed, quadratic_constant, exact)
    return plan, before


def solve_climb(target_altitude: float, initial_speed: float, horizon: float, *,
                initial_altitude: float = DEFAULTS['initial_altitude'],
                initial_x: float = DEFAULTS['initial_x'], nodes: int = DEFAULTS['nodes'],
                accuracy: float = DEFAULTS['accuracy'], tolerance: float = DEFAULTS['tolerance'],
                residual_tolerance: float = DEFAULTS['residual_tolerance'],
                max_iterations: int = DEFAULTS['max_iterations'],
                scheme: str = DEFAULTS['scheme'], climb: str = DEFAULTS['climb'],
                aircraft: Optional[AircraftParameters] = None,
                initial_guess: Optional[ClimbSolution] = None) -> ClimbSolution:
    """Plan a climb: solve the discrete two-point problem by damped Newton + sweep.

    Boundary conditions: h(0) = initial_altitude, V(0) = initial_speed,
    x(0) = initial_x, h(horizon) = target_altitude; gamma(0) is found.

    Parameters
    ----------
    target_altitude : float
        h at t = horizon [ft].
    initial_speed : float
        V(0) [ft/s], > 0.
    horizon : float
        t_f [s], > 0.
    initial_altitude, initial_x : float
        h(0) and x(0) [ft].
    nodes : int
        Number of time steps N, 2 <= N <= MAX_NODES (ignored when ``accuracy``
        is given).
    accuracy : float
        0 to solve on ``nodes`` steps; otherwise the largest error against the
        exact solution of the ODE the plan may have (relative max-norm, as
        ``ClimbSolution.error_estimate``), 0 < accuracy < 1: the solver
        chooses the steps (``ClimbSolution.nodes``). ValueError when that takes
        more than MAX_NODES steps (for Euler: use rk4).
    tolerance, residual_tolerance : float
        Relative max-norm bounds on the iterate's distance from the discrete
        solution (the Newton update) and on the discrete residual (``newton``), > 0.
    max_iterations : int
        Newton iterations allowed per grid, 1 <= max_iterations <= MAX_ITERATIONS_CAP.
    scheme : {'euler', 'rk4', 'rk8'}
        The paper's forward Euler (first order), classical Runge-Kutta (fourth
        order) or Dormand and Prince's eighth-order tableau (``schemes``), all
        solved by the same sweep.
    climb : {'shallow', 'steep'}
        Which of the two climbs to a target below the highest reachable
        altitude: the root gamma(0) nearest below (shallow) or above (steep)
        the gamma(0) of the highest altitude, on the plan's scheme and grid
        (``climbs``).
    aircraft : AircraftParameters, optional
        Model constants; the paper's by default.
    initial_guess : ClimbSolution, optional
        A previous plan to start from (a warm start): it is mapped onto this
        grid and boundary values (``guess.warm_start``) and used when its
        residual is at most WARM_START_RESIDUAL (a repeated or nearly repeated
        request); otherwise, or if Newton fails from it, the ladder is used.

    Returns
    -------
    ClimbSolution
        ``converged`` False with a ``status`` and ``message`` when Newton does
        not converge, meets a singular sweep, diverges or stalls, the target
        is above the highest altitude any gamma(0) reaches ('unreachable'; the
        message says which longer horizon reaches it), the climb asked for
        does not exist ('no_such_climb'), ``accuracy`` is not met
        ('inaccurate'), or the answer is not certain ('unresolved': the
        survey of h(t_f) over gamma(0) is not resolved within its budget, a
        negative verdict lies beyond the 300 s up to which surveys are held
        resolved, or the plan's grids move its gamma(0) across a good part of
        its root's monotone piece; the message says which). gamma is shifted
        by a multiple of 2 pi so that gamma(0) is in (-pi, pi].

    Raises
    ------
    ValueError
        On invalid input, naming the argument and the rule it breaks.
    """
    started = time.perf_counter()
    aircraft = checked_aircraft(aircraft)
    if initial_guess is not None and not isinstance(initial_guess, ClimbSolution):
        raise ValueError('initial_guess must be a ClimbSolution, got '
                         f'{type(initial_guess).__name__}')
    problem = Problem(
        target=check_input('target_altitude', target_altitude),
        speed=check_input('initial_speed', initial_speed),
        horizon=check_input('horizon', horizon),
        altitude=check_input('initial_altitude', initial_altitude),
        x0=check_input('initial_x', initial_x),
        scheme=SCHEMES[check_input('scheme', scheme)],
        constants=aircraft.kernel_constants(),
        tolerance=check_input('tolerance', tolerance),
        residual_tolerance=check_input('residual_tolerance', residual_tolerance),
        max_iterations=check_input('max_iterations', max_iterations),
        climb=check_input('climb', climb))
    nodes = check_input('nodes', nodes)
    accuracy = check_input('accuracy', accuracy)
    quadratic_constant = np.zeros(1)
    exact = climbs.exact_survey(problem)
    if accuracy:
        plan, before = _plan_to_accuracy(problem, accuracy, initial_guess, quadratic_constant,
                                         exact)
    else:
        plan, before = _plan(problem, nodes, initial_guess, [], quadratic_constant, exact), 0
    exact = plan.exact
    u, (_, iterations, residual, update, history, step, _) = plan.u, plan.outcome
    status, status_message, gap, bound = answer(problem, plan, exact, accuracy)
    turns = climbs.wrapped(u[1, 0]) - u[1, 0]
    gamma = u[1] + turns if turns else u[1]
    message = status_message.format(
        newton_steps=newton_steps(iterations), iterations=iterations, step=step,
        update=update, residual=residual,
        target=problem.target, horizon=problem.horizon, speed=problem.speed,
        bound=whole_feet(bound[0]) if bound else math.nan, gamma0=bound[1] if bound else math.nan,
        nodes=u.shape[1] - 1, error_estimate=plan.error_estimate, accuracy=accuracy,
        climb=problem.climb, low=gap[0] if gap else math.nan,
        spare='' if problem.scheme.bound else
        f' (an estimate: at most {accuracy / ESTIMATE_MARGIN:g}, to spare)',
        high=gap[1] if gap else math.nan, budget=shooting.MARCH_BUDGET,
        shortest=(reachable_from(problem, exact) if status is ClimbStatus.UNREACHABLE
                  else ''))
    if status in (ClimbStatus.CONVERGED, ClimbStatus.INACCURATE):
        message += beyond_resolved_note(problem.horizon, problem.climb)
    return ClimbSolution(
        t=sample_times(problem.horizon, u.shape[1]), h=u[0], gamma=gamma, V=u[2], x=u[3],
        converged=status is ClimbStatus.CONVERGED, status=status, message=message,
        iterations=iterations, residual=residual, update=update,
        residual_history=history, solve_time_s=time.perf_counter() - started,
        scheme=scheme, warm_start=plan.warm,
        coarse_iterations=before + plan.coarse_iterations,
        highest_reachable=None if bound is None else bound[0],
        quadratic_constant=float(quadratic_constant[0]),
        climb=problem.climb,
        other_climb_gamma0=(climbs.other_climb(problem, u.shape[1] - 1, gamma[0], exact,
                                               plan.coarsest)
                            if status is ClimbStatus.CONVERGED else None),
        error_estimate=(plan.error_estimate if status in (ClimbStatus.CONVERGED,
                                                          ClimbStatus.INACCURATE) else math.nan))

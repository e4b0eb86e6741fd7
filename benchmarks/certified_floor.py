"""The kernels a certified plan cannot do without, run back to back: a floor for its cost.

``kernels_alone(arguments)`` returns a function that runs, for the plan
``solve_climb(**arguments)`` of this checkout, only its compiled work:

- the resolved survey of the exact climb (one ``shooting._run`` call);
- on every grid the plan solves, the exact root marched onto the grid (a
  shot, which meets every equation but h(t_f) = target) and the Newton kernel
  from it: one or two iterations, fewer than the ladder takes;
- the other climb's root on the plan's grid.

No Python runs between the calls but the loop over them: the inputs and
every array are made once, beforehand. The floor's solution on the plan's
grid is the plan's (checked when it is made). Whatever orchestrates the plan
(validation, the ladder, the estimates, the verdict, the result) costs more;
``bench_plans.py`` prints this floor next to the plans it compares.
"""

import math

from climb_planner import solve_climb
from climb_planner.numerics import climbs, guess, newton, shooting, solver
from climb_planner.numerics.inputs import DEFAULTS
from climb_planner.numerics.model import checked_aircraft
from climb_planner.numerics.schemes import RK8, SCHEMES
import numpy as np


def _solved_grids(arguments):
    """Return the steps of every grid Newton runs on in the plan, in order."""
    grids = []

    def recording(problem, u, quadratic_constant):
        grids.append(u.shape[1] - 1)
        return newton.run_newton(problem, u, quadratic_constant)

    saved = solver.run_newton, guess.run_newton
    solver.run_newton = guess.run_newton = recording
    try:
        solution = solve_climb(**arguments)
    finally:
        solver.run_newton, guess.run_newton = saved
    return grids, solution


def kernels_alone(arguments):
    """Return a function of no arguments that runs the plan's floor (module docstring)."""
    grids, solution = _solved_grids(arguments)
    if not solution.converged:
        raise ValueError('the floor is that of a converged plan')
    given = {**DEFAULTS, **arguments}
    scheme = SCHEMES[given['scheme']].code
    constants = checked_aircraft(arguments.get('aircraft')).kernel_constants()
    h0, v0, x0 = given['initial_altitude'], given['initial_speed'], given['initial_x']
    horizon, target = given['horizon'], given['target_altitude']
    climb = given['climb']
    out = np.empty((1, len(shooting.SURVEY_FIELDS)))
    fields = {name: k for k, name in enumerate(shooting.SURVEY_FIELDS)}
    survey_nodes = climbs.proxy_nodes(horizon)
    survey_row = np.array([[h0, v0, x0, horizon / survey_nodes, survey_nodes, target,
                            math.nan, math.nan, 0.0, math.nan]])
    budget = shooting.MARCH_BUDGET
    shooting._run(shooting.SURVEY, RK8, survey_row, constants, budget, shooting._NO_PATH, out)
    root = out[0, fields[climb]]
    other = climbs.other(climb)
    other_row = np.array([[h0, v0, x0, horizon / solution.nodes, solution.nodes, target,
                           out[0, fields[other + '_low']], out[0, fields[other + '_high']],
                           1.0 if other == climbs.SHALLOW else 0.0, out[0, fields[other]]]])
    work = []
    for nodes in grids:
        shot = np.array([[h0, v0, x0, horizon / nodes, nodes, target, math.nan, math.nan, 0.0,
                          root]])
        work.append((nodes, shot, np.empty((4, nodes + 1)), np.empty((3, nodes + 1, 4)),
                     np.empty(given['max_iterations'] + 2), np.empty(4)))
    quadratic_constant = np.zeros(1)
    tolerance, residual_tolerance = given['tolerance'], given['residual_tolerance']
    max_iterations = given['max_iterations']

    def run():
        shooting._run(shooting.SURVEY, RK8, survey_row, constants, budget, shooting._NO_PATH,
                      out)
        for nodes, shot, u, scratch, history, size in work:
            shooting._run(shooting.FINALS, scheme, shot, constants, budget, u, out)
            newton._newton(scheme, u, horizon / nodes, constants, h0, v0, x0, target, tolerance,
                           residual_tolerance, max_iterations, scratch[0], scratch[1],
                           scratch[2].reshape(4, nodes + 1), history, size, quadratic_constant)
        shooting._run(shooting.ROOTS, scheme, other_row, constants, budget, shooting._NO_PATH,
                      out)

    run()
    final = next(u for nodes, _, u, *_ in work if nodes == solution.nodes)
    if not np.allclose(final, [solution.h, solution.gamma, solution.V, solution.x], rtol=1e-10,
                       atol=1e-8):
        raise AssertionError('the floor does not solve the plan: its final grid differs')
    return run, grids

"""The node's parameters: name, default, description, ranges, and the one rule each obeys.

``check`` is the rule of a value, whether it comes at start-up (``-p``, a
params file, launch) or at runtime (``ros2 param set``): the node applies it
in both places. Defaults are ``inputs.DEFAULTS`` and the paper's aircraft.
No rclpy here but its message types.

Every double parameter declares the range of its rule, so that ``ros2 param
describe`` and rqt_reconfigure show it, and each string parameter with a set
of values names them in ``additional_constraints``. ROS ranges are closed; the bounds are
the rules' exact edges among doubles: ``> 0`` starts at the least positive
double (5e-324), ``finite`` spans +-1.7976931348623157e308, and
``0 <= accuracy < 1`` is [0, 1] with 1 itself refused by the rule (the
description says so). rclpy applies a range before the node's own check, so
a value outside it is refused with rclpy's "out of range" reason.
"""

import sys

from rcl_interfaces.msg import FloatingPointRange, IntegerRange

from ..numerics import rules
from ..numerics.climbs import CLIMBS
from ..numerics.inputs import check_input, DEFAULTS, MAX_ITERATIONS_CAP, MAX_NODES
from ..numerics.model import AIRCRAFT_DESCRIPTIONS, AircraftParameters, PAPER_AIRCRAFT
from ..numerics.schemes import SCHEMES

_LARGEST = sys.float_info.max
_SMALLEST = 5e-324                  # the least positive double: x > 0 <=> x >= _SMALLEST


def _doubles(low, high):
    """Descriptor fields of a double parameter in [low, high]."""
    return {'floating_point_range': [FloatingPointRange(from_value=low, to_value=high,
                                                        step=0.0)]}


_FINITE, _POSITIVE = _doubles(-_LARGEST, _LARGEST), _doubles(_SMALLEST, _LARGEST)


def _one_of(choices):
    """Descriptor fields of a string parameter that takes one of ``choices``."""
    return {'additional_constraints': 'one of ' + ', '.join(choices)}


#: The solver settings a request may override (``solve_climb`` keywords): what each
#: is and its range; the defaults are ``inputs.DEFAULTS``.
_SOLVER_SETTINGS = {
    'nodes': ('time steps N of a plan (the trajectory has N + 1 samples)',
              {'integer_range': [IntegerRange(from_value=2, to_value=MAX_NODES, step=1)]}),
    'accuracy': ('0: plan on nodes steps; otherwise the largest error against the exact climb '
                 'a plan may have (max-norm relative to 1 + max|state|, as error_estimate): '
                 'the planner chooses the steps; 0 <= accuracy < 1', _doubles(0.0, 1.0)),
    'tolerance': ("largest distance of a plan from the discrete problem's solution (the Newton "
                  'update), in max-norm relative to 1 + max|state|, at which it has converged '
                  '(together with residual_tolerance); > 0', _POSITIVE),
    'residual_tolerance': ('largest discrete residual u(n+1) - Phi(u(n)), in max-norm relative '
                           'to 1 + max|state|, at which a plan has converged (together with '
                           'tolerance); > 0', _POSITIVE),
    'max_iterations': ("Newton iterations allowed per grid (the plan's and each coarse one)",
                       {'integer_range': [IntegerRange(from_value=1, to_value=MAX_ITERATIONS_CAP,
                                                       step=1)]}),
    'initial_altitude': ('h(0) [ft] when a request does not give it; finite', _FINITE),
    'initial_x': ('x(0) [ft] when a request does not give it; finite', _FINITE),
    'scheme': ("time stepping: 'euler' (the paper's, first order), 'rk4' (fourth order; "
               "the paper's climb to 1e-9 on 64 steps) or 'rk8' (eighth order; on 4)",
               _one_of(SCHEMES)),
    'climb': ('which of the two climbs to a target below the highest reachable altitude: '
              "'shallow' (gamma(0) below that of the highest, the paper's) or 'steep' "
              '(above it)', _one_of(CLIMBS)),
}
SOLVER_PARAMETERS = {name: (DEFAULTS[name], *rest) for name, rest in _SOLVER_SETTINGS.items()}
#: The aircraft model's constants, as parameters ``aircraft.<name>`` (paper defaults).
AIRCRAFT_PREFIX = 'aircraft.'
AIRCRAFT_PARAMETERS = {
    AIRCRAFT_PREFIX + name: (float(value), AIRCRAFT_DESCRIPTIONS[name],
                             _POSITIVE if name in AircraftParameters.POSITIVE else _FINITE)
    for name, value in PAPER_AIRCRAFT.as_dict().items()}
#: Parameters of the node's outputs.
OUTPUT_PARAMETERS = {
    'frame_id': ('map', 'header.frame_id of ~/path and its poses (positions in metres); '
                 'not empty', {}),
    'path_max_poses': (500, 'most poses in ~/path; more samples are decimated evenly, both '
                       'ends kept (~/trajectory always has every sample)',
                       {'integer_range': [IntegerRange(from_value=2, to_value=MAX_NODES + 1,
                                                       step=1)]}),
    'warm_start': (False, 'start Newton from the last plan when it is close (same scheme and '
                   'aircraft, a nearly repeated request); no faster than the default guess; '
                   "the climb is the climb parameter's either way", {}),
}

#: Every parameter the node declares: name -> (default, description, descriptor ranges).
DECLARED_PARAMETERS = {**SOLVER_PARAMETERS, **AIRCRAFT_PARAMETERS, **OUTPUT_PARAMETERS}
#: The parameters whose values are doubles: an integer given for one is taken as a double.
DOUBLE_PARAMETERS = frozenset(name for name, (default, _, _) in DECLARED_PARAMETERS.items()
                              if isinstance(default, float))


def check(name, value):
    """Return the value of the node's parameter ``name`` if it obeys its rule; else ValueError.

    The error names the parameter and the rule, e.g. ``aircraft.mass must be
    > 0, got -1.0``. rclpy checks the declared type and integer ranges first.
    """
    if name in SOLVER_PARAMETERS:
        return check_input(name, value)
    if name in AIRCRAFT_PARAMETERS:
        constant = name[len(AIRCRAFT_PREFIX):]
        try:
            return AircraftParameters.check(constant, value)
        except ValueError as error:
            raise ValueError(AIRCRAFT_PREFIX + str(error)) from None
    if name == 'path_max_poses':
        return rules.integer(name, value, 2, MAX_NODES + 1)
    if name == 'frame_id' and not value:
        raise ValueError('frame_id must not be empty')
    return value

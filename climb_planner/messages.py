"""ClimbSolution <-> ROS messages, and the ~/plan request and reason formats. Pure functions.

``~/trajectory`` (std_msgs/Float64MultiArray), row-major, data_offset 0::

    layout.dim[0] = {label: 't,h,gamma,V,x', size: 5, stride: 5 (N + 1)}
    layout.dim[1] = {label: 'sample', size: N + 1, stride: N + 1}
    data = [t_0..t_N, h_0..h_N, gamma_0..gamma_N, V_0..V_N, x_0..x_N]

in s, ft, rad, ft/s, ft. ``~/path`` (nav_msgs/Path): pose i is sample
``round(i N / (P - 1))`` with P = min(N + 1, path_max_poses) poses, position
(x, 0, h) [ft], orientation the pitch gamma (a rotation of -gamma about +y, so
a climb points the x axis up), stamp = plan stamp + t.
"""

import array
import math
import re

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
import numpy as np
from rcl_interfaces.msg import ParameterType
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from .model import STATE_NAMES
from .solver import check_input, ClimbSolution, ClimbStatus, REQUIRED_INPUTS

TRAJECTORY_LABEL = 't,' + ','.join(STATE_NAMES)
SAMPLE_LABEL = 'sample'

#: The ~/plan request fields: name -> kind (solver.REQUIRED_INPUTS are required).
REQUEST_FIELDS = {
    'target_altitude': 'double',     # ft
    'initial_speed': 'double',       # ft/s
    'horizon': 'double',             # s
    'initial_altitude': 'double',    # ft
    'initial_x': 'double',           # ft
    'nodes': 'integer',
    'tolerance': 'double',
    'residual_tolerance': 'double',
    'max_iterations': 'integer',
    'scheme': 'string',              # 'euler' or 'rk4'
}
FIELD_UNITS = {'target_altitude': 'ft', 'initial_speed': 'ft/s', 'horizon': 's',
               'initial_altitude': 'ft', 'initial_x': 'ft'}

_TYPE_NAMES = {getattr(ParameterType, name): name[len('PARAMETER_'):].lower()
               for name in dir(ParameterType) if name.startswith('PARAMETER_')}


class RequestError(ValueError):
    """A ~/plan request that cannot be planned; the message says which field and why."""


def _value_of(parameter, kind):
    """Return the Python value of a request parameter of kind 'double', 'integer' or 'string'."""
    value = parameter.value
    if value.type == ParameterType.PARAMETER_STRING and kind == 'string':
        return value.string_value
    if value.type == ParameterType.PARAMETER_INTEGER and kind != 'string':
        return value.integer_value          # accepted where a double is expected
    if value.type == ParameterType.PARAMETER_DOUBLE and kind == 'double':
        return value.double_value
    expected = {'double': 'a double or an integer', 'integer': 'an integer',
                'string': 'a string'}[kind]
    got = _TYPE_NAMES.get(value.type, f'unknown type {value.type}')
    raise RequestError(f'{parameter.name} must be {expected}, got {got}')


def parse_plan_request(parameters):
    """Turn the parameters of a ~/plan request into ``solve_climb`` keywords.

    Parameters
    ----------
    parameters : sequence of rcl_interfaces.msg.Parameter

    Returns
    -------
    dict
        The fields given, checked with the solver's rules.

    Raises
    ------
    RequestError
        For a missing, unknown, duplicated or wrongly typed field, or a value
        that breaks its rule; the message names the field.
    """
    inputs = {}
    for parameter in parameters:
        name = parameter.name
        if name not in REQUEST_FIELDS:
            raise RequestError(f'unknown field {name!r}; expected one of '
                               + ', '.join(REQUEST_FIELDS))
        if name in inputs:
            raise RequestError(f'{name} given more than once')
        try:
            inputs[name] = check_input(name, _value_of(parameter, REQUEST_FIELDS[name]))
        except ValueError as error:
            raise RequestError(str(error)) from None
    missing = [name for name in REQUIRED_INPUTS if name not in inputs]
    if missing:
        raise RequestError('missing required field(s): ' + ', '.join(
            f'{name} [{FIELD_UNITS[name]}]' for name in missing))
    return inputs


def trajectory_message(solution):
    """Pack t, h, gamma, V, x of a ClimbSolution into a Float64MultiArray."""
    samples = len(solution.t)
    message = Float64MultiArray()
    message.layout.dim = [
        MultiArrayDimension(label=TRAJECTORY_LABEL, size=5, stride=5 * samples),
        MultiArrayDimension(label=SAMPLE_LABEL, size=samples, stride=samples),
    ]
    message.layout.data_offset = 0
    rows = [solution.t] + [getattr(solution, name) for name in STATE_NAMES]
    data = array.array('d')
    data.frombytes(np.concatenate(rows).astype(float, copy=False).tobytes())
    message.data = data
    return message


def trajectory_arrays(message):
    """Unpack a ~/trajectory message: dict of t, h, gamma, V, x arrays (a copy).

    Raises ValueError when the layout is not the one ``trajectory_message`` writes.
    """
    dims = message.layout.dim
    if (len(dims) != 2 or dims[0].label != TRAJECTORY_LABEL or dims[0].size != 5
            or dims[1].label != SAMPLE_LABEL or message.layout.data_offset != 0
            or len(message.data) != 5 * dims[1].size):
        raise ValueError('not a climb_planner trajectory layout')
    data = np.array(message.data, dtype=float).reshape(5, dims[1].size)
    return dict(zip(('t',) + STATE_NAMES, data))


def path_indices(samples, max_poses):
    """Return the sample indices the ~/path poses show: evenly spaced, both ends kept."""
    count = min(samples, max_poses)
    return np.unique(np.rint(np.linspace(0, samples - 1, count)).astype(int))


def add_seconds(stamp, seconds):
    """Return the builtin_interfaces/Time ``stamp + seconds``."""
    nanoseconds = stamp.sec * 10 ** 9 + stamp.nanosec + int(round(seconds * 1e9))
    return Time(sec=nanoseconds // 10 ** 9, nanosec=nanoseconds % 10 ** 9)


def path_message(solution, stamp, frame_id, max_poses):
    """Return the climb as a nav_msgs/Path (see the module docstring for the mapping)."""
    message = Path()
    message.header.stamp = stamp
    message.header.frame_id = frame_id
    poses = []
    for index in path_indices(len(solution.t), max_poses).tolist():
        pose = PoseStamped()
        pose.header.stamp = add_seconds(stamp, float(solution.t[index]))
        pose.header.frame_id = frame_id
        pose.pose.position.x = float(solution.x[index])
        pose.pose.position.z = float(solution.h[index])
        half_pitch = 0.5 * float(solution.gamma[index])
        pose.pose.orientation.y = -math.sin(half_pitch)
        pose.pose.orientation.w = math.cos(half_pitch)
        poses.append(pose)
    message.poses = poses
    return message


def stamp_text(stamp):
    """Format a Time as 'seconds.nanoseconds' (exact)."""
    return f'{stamp.sec}.{stamp.nanosec:09d}'


def plan_reason(plan_number, stamp, solution):
    """Return the one-line ``result.reason`` of a successful plan (see ``parse_reason``)."""
    final = solution.state(-1)
    return (f'converged plan={plan_number} stamp={stamp_text(stamp)} '
            f'iterations={solution.iterations} residual={solution.residual:.3e} '
            f'update={solution.update:.3e} solve_time_s={solution.solve_time_s:.6f} '
            f'nodes={solution.nodes} scheme={solution.scheme} '
            f'warm_start={"yes" if solution.warm_start else "no"} '
            f'coarse_iterations={solution.coarse_iterations}; '
            f'final at t={float(solution.t[-1])!r} s: '
            f"gamma={final['gamma']!r} rad, V={final['V']!r} ft/s, x={final['x']!r} ft")


def failure_reason(solution):
    """Return the one-line ``result.reason`` of a solve that did not converge."""
    return f'plan failed ({solution.status.value}): {solution.message}'


_FIELD = re.compile(r'(\w+)=([^\s,;]+)')


def parse_reason(reason):
    """Return the key=value fields of a ``plan_reason`` line, as strings."""
    return dict(_FIELD.findall(reason))


def solution_from_messages(reason, trajectory):
    """Rebuild a ClimbSolution from a successful plan's reason and its trajectory message."""
    fields = parse_reason(reason)
    arrays = trajectory_arrays(trajectory)
    return ClimbSolution(
        converged=True, status=ClimbStatus.CONVERGED,
        message=f"converged in {fields['iterations']} Newton iterations",
        iterations=int(fields['iterations']), residual=float(fields['residual']),
        update=float(fields['update']), solve_time_s=float(fields['solve_time_s']),
        scheme=fields['scheme'], warm_start=fields['warm_start'] == 'yes',
        coarse_iterations=int(fields['coarse_iterations']), **arrays)


def matches(reason, trajectory):
    """Tell whether ``trajectory`` is the plan ``reason`` reports (same final state)."""
    fields = parse_reason(reason)
    try:
        arrays = trajectory_arrays(trajectory)
    except ValueError:
        return False
    return (len(arrays['t']) == int(fields['nodes']) + 1
            and all(float(fields[name]) == arrays[name][-1] for name in ('gamma', 'V', 'x')))

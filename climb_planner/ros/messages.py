"""ClimbSolution <-> ROS messages, and the ~/plan request and reason formats. Pure functions.

The node's topics are written as CDR bytes (``cdr``), the bytes rclpy would
serialise from message objects (but for zeroed padding), at array speed;
/diagnostics: ``diagnostics``.

``~/trajectory`` (std_msgs/Float64MultiArray), row-major, data_offset 0::

    layout.dim[0] = {label: 't,h,gamma,V,x', size: 5, stride: 5 (N + 1)}
    layout.dim[1] = {label: 'sample', size: N + 1, stride: N + 1}
    layout.dim[2] = {label: 'plan=<number>', size: 1, stride: 1}   (a published plan's)
    data = [t_0..t_N, h_0..h_N, gamma_0..gamma_N, V_0..V_N, x_0..x_N]

in s, ft, rad, ft/s, ft (the paper's units). ``~/path`` (nav_msgs/Path) is SI,
as REP 103 wants every geometry message: pose i is sample ``round(i N / (P - 1))``
with P = min(N + 1, path_max_poses) poses, position (x, 0, h) x 0.3048 [m],
orientation the pitch gamma (a rotation of -gamma about +y, so a climb points
the x axis up), stamp = plan stamp + t.
"""

import array
import re

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
import numpy as np
from rcl_interfaces.msg import ParameterType
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from . import cdr, poses
from ..numerics.inputs import check_input, REQUIRED_INPUTS
from ..numerics.model import STATE_NAMES
from ..numerics.result import ClimbSolution, ClimbStatus, converged_message

TRAJECTORY_LABEL = 't,' + ','.join(STATE_NAMES)
SAMPLE_LABEL = 'sample'
#: The label of ~/trajectory's third dimension (size 1): the plan's number follows it.
PLAN_LABEL = 'plan='

#: The ~/plan request fields: name -> kind (solver.REQUIRED_INPUTS are required).
REQUEST_FIELDS = {
    'target_altitude': 'double',     # ft
    'initial_speed': 'double',       # ft/s
    'horizon': 'double',             # s
    'initial_altitude': 'double',    # ft
    'initial_x': 'double',           # ft
    'nodes': 'integer',
    'accuracy': 'double',            # relative error bound; 0: use nodes
    'tolerance': 'double',
    'residual_tolerance': 'double',
    'max_iterations': 'integer',
    'scheme': 'string',              # 'euler', 'rk4' or 'rk8'
    'climb': 'string',               # 'shallow' or 'steep'
}
FIELD_UNITS = {'target_altitude': 'ft', 'initial_speed': 'ft/s', 'horizon': 's',
               'initial_altitude': 'ft', 'initial_x': 'ft'}

_TYPE_NAMES = {getattr(ParameterType, name): name[len('PARAMETER_'):].lower()
               for name in dir(ParameterType) if name.startswith('PARAMETER_')}


class RequestError(ValueError):
    """A ~/plan request that cannot be planned; the message says which field and why."""


#: ParameterValue type code -> the field that holds a value of that type.
_VALUE_FIELDS = {ParameterType.PARAMETER_BOOL: 'bool_value',
                 ParameterType.PARAMETER_INTEGER: 'integer_value',
                 ParameterType.PARAMETER_DOUBLE: 'double_value',
                 ParameterType.PARAMETER_STRING: 'string_value',
                 ParameterType.PARAMETER_BYTE_ARRAY: 'byte_array_value',
                 ParameterType.PARAMETER_BOOL_ARRAY: 'bool_array_value',
                 ParameterType.PARAMETER_INTEGER_ARRAY: 'integer_array_value',
                 ParameterType.PARAMETER_DOUBLE_ARRAY: 'double_array_value',
                 ParameterType.PARAMETER_STRING_ARRAY: 'string_array_value'}
#: Per field kind: the ParameterValue types accepted, what to call them, how to send one.
_KINDS = {
    'double': ((ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER),
               'a double or an integer',
               '{type: 3, double_value: ...} (or type: 2, integer_value)'),
    'integer': ((ParameterType.PARAMETER_INTEGER,), 'an integer',
                '{type: 2, integer_value: ...}'),
    'string': ((ParameterType.PARAMETER_STRING,), 'a string', '{type: 4, string_value: ...}'),
    'double_array': ((ParameterType.PARAMETER_DOUBLE_ARRAY, ParameterType.PARAMETER_INTEGER_ARRAY),
                     'an array of doubles or of integers',
                     '{type: 8, double_array_value: [...]} (or type: 7, integer_array_value)'),
}


def _type_label(code):
    """Return e.g. '3 (double)' for a ParameterValue type code."""
    return f'{code} ({_TYPE_NAMES.get(code, "unknown")})'


def _misplaced_value(value):
    """Return (field, content) of a field set other than the one ``value.type`` reads, or None.

    A field is set when it is not its default: every default (False, 0, 0.0, '',
    an empty array) is falsy and every other value truthy (NaN too).
    """
    own = _VALUE_FIELDS.get(value.type)
    for field in _VALUE_FIELDS.values():
        if field != own:
            held = getattr(value, field)
            if held:
                return field, held
    return None


def _value_of(parameter, kind):
    """Return the Python value of a request parameter of a kind of ``_KINDS``.

    A value left in another field than the one its ``type`` reads (``{type: 3,
    integer_value: 40}`` reads double_value, 0.0) is refused with a hint, and so
    is a missing ``type``: the caller meant something else than what would be read.
    """
    value = parameter.value
    accepted, expected, how = _KINDS[kind]
    misplaced = _misplaced_value(value)
    if value.type == ParameterType.PARAMETER_NOT_SET:
        hint = f', but {misplaced[0]} holds {misplaced[1]!r}' if misplaced else ''
        raise RequestError(f'{parameter.name}: no type given (type 0, not set){hint}; '
                           f'send {how}')
    if value.type not in accepted:
        got = _TYPE_NAMES.get(value.type, f'unknown type {value.type}')
        raise RequestError(f'{parameter.name} must be {expected}, got {got}; send {how}')
    if misplaced:
        raise RequestError(
            f'{parameter.name}: type {_type_label(value.type)} reads '
            f'{_VALUE_FIELDS[value.type]}, but {misplaced[0]} holds {misplaced[1]!r}')
    held = getattr(value, _VALUE_FIELDS[value.type])   # an integer where a double is expected
    return [float(item) for item in held] if kind == 'double_array' else held


def parse_request(parameters, fields, required, check, units):
    """Turn the parameters of a request into keywords, by the field table ``fields``.

    Parameters
    ----------
    parameters : sequence of rcl_interfaces.msg.Parameter
    fields : dict
        Field name -> kind (``_KINDS``).
    required : sequence of str
        The fields a request must give.
    check : callable
        ``check(name, value)``: the value by the field's rule, or ValueError.
    units : dict
        Field name -> unit, for the message of a missing field.

    Raises
    ------
    RequestError
        For a missing, unknown, duplicated or wrongly typed field, or a value
        that breaks its rule; the message names the field.
    """
    inputs = {}
    for parameter in parameters:
        name = parameter.name
        if name not in fields:
            raise RequestError(f'unknown field {name!r}; expected one of ' + ', '.join(fields))
        if name in inputs:
            raise RequestError(f'{name} given more than once')
        try:
            inputs[name] = check(name, _value_of(parameter, fields[name]))
        except ValueError as error:
            raise RequestError(str(error)) from None
    missing = [name for name in required if name not in inputs]
    if missing:
        raise RequestError('missing required field(s): ' + ', '.join(
            f'{name} [{units[name]}]' if name in units else name for name in missing))
    return inputs


def parse_plan_request(parameters):
    """Turn the parameters of a ~/plan request into ``solve_climb`` keywords (``parse_request``).

    The fields given, checked with the solver's rules; RequestError names a
    field that is missing, unknown, repeated, of the wrong type or breaks its rule.
    """
    return parse_request(parameters, REQUEST_FIELDS, REQUIRED_INPUTS, check_input, FIELD_UNITS)


def _trajectory_layout(solution, plan):
    """Return the ~/trajectory dims (label, size, stride) and rows of a ClimbSolution.

    A plan number adds a third dimension of size 1 labelled ``plan=<number>``:
    it changes no index (its stride is 1), and tells a subscriber which plan
    the message is (the number ``reason`` reports).
    """
    samples = len(solution.t)
    dims = ((TRAJECTORY_LABEL, 5, 5 * samples), (SAMPLE_LABEL, samples, samples))
    if plan is not None:
        dims += ((f'{PLAN_LABEL}{plan}', 1, 1),)
    return dims, [solution.t] + [getattr(solution, name) for name in STATE_NAMES]


def trajectory_bytes(solution, plan=None):
    """Return t, h, gamma, V, x of a ClimbSolution as a CDR Float64MultiArray (module doc)."""
    return cdr.float64_multi_array(*_trajectory_layout(solution, plan))


def trajectory_message(solution, plan=None):
    """Return what ``trajectory_bytes`` writes as a Float64MultiArray object."""
    dims, rows = _trajectory_layout(solution, plan)
    message = Float64MultiArray()
    message.layout.dim = [MultiArrayDimension(label=label, size=size, stride=stride)
                          for label, size, stride in dims]
    message.data = array.array('d', np.concatenate(rows).tobytes())
    return message


def trajectory_arrays(message):
    """Unpack a ~/trajectory message: dict of t, h, gamma, V, x arrays.

    ``message`` is a Float64MultiArray, or its CDR bytes (a raw subscription):
    then the arrays are read-only views into those bytes, not copies.

    Raises ValueError when the layout is not the one ``trajectory_bytes`` writes.
    """
    if isinstance(message, bytes):
        dims, data_offset, data = cdr.read_float64_multi_array(message)
    else:
        dims = [(d.label, d.size, d.stride) for d in message.layout.dim]
        data_offset, data = message.layout.data_offset, np.asarray(message.data, dtype=float)
    if (len(dims) not in (2, 3) or dims[0][:2] != (TRAJECTORY_LABEL, 5)
            or dims[1][0] != SAMPLE_LABEL or data_offset != 0 or len(data) != 5 * dims[1][1]
            or len(dims) == 3 and _plan_number(dims[2]) is None):
        raise ValueError('not a climb_planner trajectory layout')
    return dict(zip(('t',) + STATE_NAMES, data.reshape(5, dims[1][1])))


def _plan_number(dim):
    """Return the plan number of a ``plan=<number>`` dimension (label, size, stride), or None."""
    label, size, stride = dim
    number = label[len(PLAN_LABEL):]
    if label.startswith(PLAN_LABEL) and number.isdigit() and size == stride == 1:
        return int(number)
    return None


def trajectory_plan(message):
    """Return the plan number a ~/trajectory message (object or CDR bytes) carries, or None."""
    if isinstance(message, bytes):
        dims = cdr.read_float64_multi_array(message)[0]
    else:
        dims = [(d.label, d.size, d.stride) for d in message.layout.dim]
    return _plan_number(dims[2]) if len(dims) == 3 else None


def _path_poses(solution, stamp, max_poses):
    return poses.path_poses(solution.t, solution.h, solution.gamma, solution.x,
                            (stamp.sec, stamp.nanosec), max_poses)


def path_bytes(solution, stamp, frame_id, max_poses):
    """Return the climb as a CDR nav_msgs/Path (the mapping: module doc, ``poses``)."""
    return cdr.path((stamp.sec, stamp.nanosec), frame_id,
                    *_path_poses(solution, stamp, max_poses))


def path_message(solution, stamp, frame_id, max_poses):
    """Return what ``path_bytes`` writes as a nav_msgs/Path object."""
    stamps, rows = _path_poses(solution, stamp, max_poses)
    message = Path()
    message.header.stamp, message.header.frame_id = stamp, frame_id
    for (sec, nanosec), (px, py, pz, qx, qy, qz, qw) in zip(stamps.tolist(), rows.tolist()):
        pose = PoseStamped()
        pose.header.stamp, pose.header.frame_id = Time(sec=sec, nanosec=nanosec), frame_id
        position, orientation = pose.pose.position, pose.pose.orientation
        position.x, position.y, position.z = px, py, pz
        orientation.x, orientation.y, orientation.z, orientation.w = qx, qy, qz, qw
        message.poses.append(pose)
    return message


def stamp_text(stamp):
    """Format a Time as 'seconds.nanoseconds' (exact)."""
    return f'{stamp.sec}.{stamp.nanosec:09d}'


def plan_reason(plan_number, stamp, solution):
    """Return the one-line ``result.reason`` of a successful plan (see ``parse_reason``).

    Numbers are written as ``repr`` writes them: read back, they are the plan's own.
    """
    final = solution.state(-1)
    return (f'converged plan={plan_number} stamp={stamp_text(stamp)} '
            f'iterations={solution.iterations} residual={solution.residual!r} '
            f'update={solution.update!r} error_estimate={solution.error_estimate!r} '
            f'solve_time_s={solution.solve_time_s!r} '
            f'nodes={solution.nodes} scheme={solution.scheme} '
            f'warm_start={"yes" if solution.warm_start else "no"} '
            f'coarse_iterations={solution.coarse_iterations} climb={solution.climb} '
            f'other_climb_gamma0={solution.other_climb_gamma0!r} '
            f'highest_reachable={solution.highest_reachable!r}; '
            f'final at t={float(solution.t[-1])!r} s: '
            f"gamma={final['gamma']!r} rad, V={final['V']!r} ft/s, x={final['x']!r} ft")


_FIELD = re.compile(r'(\w+)=([^\s,;]+)')

#: The fields a failed plan's reason carries after its message (``failure_reason``).
FAILURE_FIELDS = ('iterations', 'nodes', 'scheme', 'climb', 'horizon', 'residual', 'update',
                  'error_estimate', 'solve_time_s', 'highest_reachable')


def failure_reason(solution):
    """Return the one-line ``result.reason`` of a solve that did not converge.

    ``plan failed (<status>): <message> [iterations=... highest_reachable=...]``:
    the solver's status and message, then ``FAILURE_FIELDS`` (numbers as ``repr``
    writes them, ``None`` for a highest reachable altitude that was not sought).
    """
    values = {'iterations': solution.iterations, 'nodes': solution.nodes,
              'scheme': solution.scheme, 'climb': solution.climb,
              'horizon': float(solution.t[-1]),
              'residual': solution.residual, 'update': solution.update,
              'error_estimate': solution.error_estimate,
              'solve_time_s': solution.solve_time_s,
              'highest_reachable': (None if solution.highest_reachable is None
                                    else float(solution.highest_reachable))}
    fields = ' '.join(f'{name}={values[name]}' if name in _WORD_FIELDS else
                      f'{name}={values[name]!r}' for name in FAILURE_FIELDS)
    return f'plan failed ({solution.status.value}): {solution.message} [{fields}]'


#: Fields written as bare words (not ``repr``).
_WORD_FIELDS = ('scheme', 'climb')
_FAILED = re.compile(r'^plan failed \((\w+)\): (.*) \[([^\[\]]*)\]$')


def parse_failure(reason):
    """Return (status, message, fields) of a ``failure_reason`` line, or None.

    ``fields`` maps each of ``FAILURE_FIELDS`` to its value: int, float, str or None.
    """
    failed = _FAILED.match(reason)
    if failed is None:
        return None
    status, message, text = failed.groups()
    fields = dict(_FIELD.findall(text))
    if set(fields) != set(FAILURE_FIELDS):
        return None
    values = {}
    for name, value in fields.items():
        if name in _WORD_FIELDS:
            values[name] = value
        elif value == 'None':
            values[name] = None
        else:
            values[name] = int(value) if name in ('iterations', 'nodes') else float(value)
    return status, message, values


def parse_reason(reason):
    """Return the key=value fields of a ``plan_reason`` line, as strings."""
    return dict(_FIELD.findall(reason))


def solution_from_messages(reason, trajectory):
    """Rebuild a ClimbSolution from a successful plan's reason and its trajectory message."""
    fields = parse_reason(reason)
    arrays = trajectory_arrays(trajectory)
    return ClimbSolution(
        converged=True, status=ClimbStatus.CONVERGED,
        message=converged_message(int(fields['iterations']), float(arrays['t'][-1]),
                                  fields['climb']),
        iterations=int(fields['iterations']), residual=float(fields['residual']),
        update=float(fields['update']), error_estimate=float(fields['error_estimate']),
        solve_time_s=float(fields['solve_time_s']),
        scheme=fields['scheme'], warm_start=fields['warm_start'] == 'yes',
        coarse_iterations=int(fields['coarse_iterations']), climb=fields['climb'],
        other_climb_gamma0=_float_or_none(fields['other_climb_gamma0']),
        highest_reachable=_float_or_none(fields['highest_reachable']), **arrays)


def _float_or_none(text):
    return None if text == 'None' else float(text)


def _with_unit(name):
    """Return a request field's name with its unit, e.g. 'horizon [s]'."""
    return f'{name} [{FIELD_UNITS[name]}]' if name in FIELD_UNITS else name

"""Hypothesis strategies for ~/plan requests and parameter values of every ParameterValue type."""

import functools

from climb_planner.ros.messages import REQUEST_FIELDS
from hypothesis import strategies as st
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue

T = ParameterType
#: Text without NUL: ROS strings are C strings, a NUL would end them in transit
#: (the node would see a shorter name or value than the test meant to send).
text = functools.partial(st.text, st.characters(codec='utf-8', exclude_characters='\x00'))
floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from([0.0, -0.0, -1.0, 1e308, -1e308, 5e-324]))
integers = st.one_of(st.integers(-2 ** 63, 2 ** 63 - 1), st.integers(-5, 3000))


def _values():
    """Any ParameterValue: NOT_SET, scalars and arrays of every type."""
    return st.one_of(
        st.just(ParameterValue(type=T.PARAMETER_NOT_SET)),
        st.builds(lambda v: ParameterValue(type=T.PARAMETER_BOOL, bool_value=v), st.booleans()),
        st.builds(lambda v: ParameterValue(type=T.PARAMETER_INTEGER, integer_value=v), integers),
        st.builds(lambda v: ParameterValue(type=T.PARAMETER_DOUBLE, double_value=v), floats),
        st.builds(lambda v: ParameterValue(type=T.PARAMETER_STRING, string_value=v),
                  st.one_of(text(max_size=40), st.sampled_from(['euler', 'rk4', 'map']))),
        st.builds(lambda v: ParameterValue(type=T.PARAMETER_BYTE_ARRAY,
                                           byte_array_value=[bytes([b]) for b in v]),
                  st.lists(st.integers(0, 255), max_size=5)),
        st.builds(lambda v: ParameterValue(type=T.PARAMETER_BOOL_ARRAY, bool_array_value=v),
                  st.lists(st.booleans(), max_size=5)),
        st.builds(lambda v: ParameterValue(type=T.PARAMETER_INTEGER_ARRAY,
                                           integer_array_value=v),
                  st.lists(st.integers(-2 ** 63, 2 ** 63 - 1), max_size=5)),
        st.builds(lambda v: ParameterValue(type=T.PARAMETER_DOUBLE_ARRAY, double_array_value=v),
                  st.lists(floats, max_size=5)),
        st.builds(lambda v: ParameterValue(type=T.PARAMETER_STRING_ARRAY, string_array_value=v),
                  st.lists(text(max_size=10), max_size=5)),
    )


def _good_value(name):
    """Return a strategy: values of the right type for a field, sometimes out of its rule."""
    kind = REQUEST_FIELDS[name]
    if kind == 'string':
        return st.builds(lambda v: ParameterValue(type=T.PARAMETER_STRING, string_value=v),
                         st.sampled_from(['euler', 'rk4', 'rk45', '', 'shallow', 'steep']))
    ranges = {
        'target_altitude': st.floats(-5000.0, 45000.0),
        'initial_speed': st.floats(-10.0, 1500.0),
        'horizon': st.floats(-1.0, 150.0),
        'initial_altitude': st.floats(-1000.0, 40000.0),
        'initial_x': st.floats(-1e5, 1e5),
        'accuracy': st.sampled_from([0.0, 1e-3, 1e-4, -1e-6, 1.0, float('nan')]),
        'tolerance': st.sampled_from([1e-10, 1e-6, 0.0, -1e-9, float('nan')]),
        'residual_tolerance': st.sampled_from([1e-10, 1e-8, 0.0, float('inf')]),
    }
    if kind == 'integer':
        bounds = {'nodes': st.one_of(st.integers(-3, 3000),
                                     st.sampled_from([1_000_001, 2 ** 63 - 1])),
                  'max_iterations': st.integers(-2, 60)}[name]
        return st.builds(lambda v: ParameterValue(type=T.PARAMETER_INTEGER, integer_value=v),
                         bounds)
    return st.one_of(
        st.builds(lambda v: ParameterValue(type=T.PARAMETER_DOUBLE, double_value=v),
                  ranges[name]),
        st.builds(lambda v: ParameterValue(type=T.PARAMETER_INTEGER, integer_value=int(v)),
                  ranges[name].filter(lambda v: v == v and abs(v) < 1e15)))


_VALUES = _values()
_GOOD = {name: _good_value(name) for name in REQUEST_FIELDS}


def values():
    """Any ParameterValue (one strategy object, built once)."""
    return _VALUES


def good_value(name):
    """Return the strategy of well-typed values for request field ``name``."""
    return _GOOD[name]


@st.composite
def plan_requests(draw):
    """Draw a list of request Parameters: mostly plausible, often broken somehow."""
    parameters = []
    for name in REQUEST_FIELDS:
        required = name in ('target_altitude', 'initial_speed', 'horizon')
        if draw(st.floats(0, 1)) < (0.9 if required else 0.3):
            value = draw(good_value(name)) if draw(st.floats(0, 1)) < 0.85 else draw(values())
            parameters.append(Parameter(name=name, value=value))
    if draw(st.floats(0, 1)) < 0.15:                    # unknown names
        for name in draw(st.lists(text(max_size=20), min_size=1, max_size=3)):
            parameters.append(Parameter(name=name, value=draw(values())))
    if parameters and draw(st.floats(0, 1)) < 0.1:      # a duplicate
        parameters.append(draw(st.sampled_from(parameters)))
    if draw(st.floats(0, 1)) < 0.03:                    # a long request
        parameters += [Parameter(name=f'extra_{i}', value=draw(values())) for i in range(300)]
    return draw(st.permutations(parameters))


#: The values each string field accepts.
STRING_CHOICES = {'scheme': ('euler', 'rk4', 'rk8'), 'climb': ('shallow', 'steep')}


def request_problems(parameters):
    """Return the field names (or reprs of unknown names) a request breaks, in order."""
    problems, seen = [], set()
    positive = {'initial_speed', 'horizon', 'tolerance', 'residual_tolerance'}
    for parameter in parameters:
        name, value = parameter.name, parameter.value
        if name not in REQUEST_FIELDS:
            problems.append(repr(name))
            continue
        if name in seen:
            problems.append(name)
            continue
        seen.add(name)
        kind = REQUEST_FIELDS[name]
        if kind == 'string':
            ok = value.type == T.PARAMETER_STRING and value.string_value in STRING_CHOICES[name]
        elif kind == 'integer':
            v = value.integer_value
            ok = value.type == T.PARAMETER_INTEGER and (
                2 <= v <= 1_000_000 if name == 'nodes' else 1 <= v <= 1000)
        else:
            v = {T.PARAMETER_DOUBLE: value.double_value,
                 T.PARAMETER_INTEGER: value.integer_value}.get(value.type)
            ok = v is not None and abs(float(v)) != float('inf') and v == v and (
                name not in positive or v > 0) and (name != 'accuracy' or 0 <= v < 1)
        if not ok:
            problems.append(name)
    for name in ('target_altitude', 'initial_speed', 'horizon'):
        if name not in seen:
            problems.append(name)
    return problems

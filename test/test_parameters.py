"""The node's parameter table: every double's declared range is its rule's edges."""

import math

from climb_planner.ros import parameters
from climb_planner.ros.parameters import DECLARED_PARAMETERS, DOUBLE_PARAMETERS
import pytest


def obeys(name, value):
    try:
        parameters.check(name, value)
    except ValueError:
        return False
    return True


@pytest.mark.parametrize('name', sorted(DOUBLE_PARAMETERS))
def test_every_double_declares_the_range_of_its_rule(name):
    default, description, ranges = DECLARED_PARAMETERS[name]
    (bounds,) = ranges['floating_point_range']
    low, high = bounds.from_value, bounds.to_value
    assert bounds.step == 0.0 and low <= default <= high
    # The edges obey the rule; the next doubles outside them do not, nor do nan and inf.
    assert obeys(name, low)
    assert not obeys(name, math.nextafter(low, -math.inf))
    assert not obeys(name, math.nextafter(high, math.inf))
    assert not obeys(name, math.nan)
    if name == 'accuracy':
        # [0, 1] in the descriptor; the rule is 0 <= accuracy < 1, as the description says.
        assert not obeys(name, high) and obeys(name, math.nextafter(high, 0.0))
        assert '< 1' in description
    else:
        assert obeys(name, high)


def test_only_doubles_and_integers_have_ranges():
    for name, (default, _, ranges) in DECLARED_PARAMETERS.items():
        kind = {float: 'floating_point_range', int: 'integer_range'}.get(type(default))
        assert set(ranges) - {'additional_constraints'} == ({kind} if kind else set()), name


@pytest.mark.parametrize('name, values', [('scheme', ['euler', 'rk4', 'rk8']),
                                          ('climb', ['shallow', 'steep'])])
def test_a_string_of_a_few_values_names_them_all(name, values):
    """``additional_constraints`` (``ros2 param describe``) lists what the rule accepts."""
    default, _, fields = DECLARED_PARAMETERS[name]
    assert fields['additional_constraints'] == 'one of ' + ', '.join(values)
    assert default in values and all(obeys(name, value) for value in values)
    assert not obeys(name, 'other') and not obeys(name, values[0].upper())
    strings = {n for n, (d, _, f) in DECLARED_PARAMETERS.items() if 'additional_constraints' in f}
    assert strings == {'scheme', 'climb'}

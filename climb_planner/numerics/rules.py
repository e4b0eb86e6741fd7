"""Input rules shared by every layer: one validator for real numbers, one for integers.

Each returns the value normalised to a Python float or int, or raises
ValueError naming the input and the rule it breaks (``initial_speed must be >
0, got -1.0``). numpy scalars are real numbers like any other; bools are not.
"""

import math
import numbers


def real(name, value):
    """Return ``value`` as a finite float."""
    if type(value) is not float:        # a float needs no check of its type's ABCs
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ValueError(f'{name} must be a real number, got {value!r}')
        value = float(value)
    if not math.isfinite(value):
        raise ValueError(f'{name} must be finite, got {value!r}')
    return value


def positive(name, value):
    """Return ``value`` as a finite float > 0."""
    value = real(name, value)
    if value <= 0.0:
        raise ValueError(f'{name} must be > 0, got {value!r}')
    return value


def integer(name, value, low, high):
    """Return ``value`` as an int in [low, high]."""
    if type(value) is not int and (isinstance(value, bool)
                                   or not isinstance(value, numbers.Integral)):
        raise ValueError(f'{name} must be an integer, got {value!r}')
    if not low <= value <= high:
        raise ValueError(f'{name} must be in [{low}, {high}], got {value!r}')
    return int(value)

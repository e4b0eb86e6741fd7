"""What ``solve_climb`` accepts: every input's rule and every default, in one place.

``solve_climb``, the node's parameters and request fields, the CLI help and
``config/climb_planner.yaml`` all read ``DEFAULTS`` and ``INPUT_RULES`` (a
test ties the YAML to them).
"""

import functools
from typing import NamedTuple

import numpy as np

from . import rules
from .climbs import CLIMBS
from .schemes import Scheme, SCHEMES

#: Largest accepted ``nodes`` (time steps): about 136 MB of working memory (u and
#: the previous iterate, the sweep coefficients m and z, and t: 17 doubles a step).
MAX_NODES = 1_000_000
#: Largest accepted ``max_iterations``.
MAX_ITERATIONS_CAP = 1000
#: Most points (speeds x horizons, e.g. 200 x 200) of one envelope map: the node's
#: ~/envelope and the CLI's ``envelope`` refuse more.
MAX_ENVELOPE_POINTS = 40_000


def _choice(name, value, choices=tuple(SCHEMES)):
    if value not in choices:
        raise ValueError(f'{name} must be one of {", ".join(choices)}, got {value!r}')
    return value


def _accuracy(name, value):
    """0 (use ``nodes``) or a relative error bound in (0, 1)."""
    value = rules.real(name, value)
    if not 0.0 <= value < 1.0:
        raise ValueError(f'{name} must be 0 (use nodes) or in (0, 1), got {value!r}')
    return value


#: The rule each input of ``solve_climb`` follows (shared with the ROS node).
INPUT_RULES = {
    'target_altitude': rules.real,
    'initial_speed': rules.positive,
    'horizon': rules.positive,
    'initial_altitude': rules.real,
    'initial_x': rules.real,
    'nodes': functools.partial(rules.integer, low=2, high=MAX_NODES),
    'accuracy': _accuracy,
    'tolerance': rules.positive,
    'residual_tolerance': rules.positive,
    'max_iterations': functools.partial(rules.integer, low=1, high=MAX_ITERATIONS_CAP),
    'scheme': _choice,
    'climb': functools.partial(_choice, choices=CLIMBS),
}

#: The inputs ``solve_climb`` cannot do without.
REQUIRED_INPUTS = ('target_altitude', 'initial_speed', 'horizon')

#: Every default of an optional input. ``accuracy`` 0 means: use ``nodes``.
DEFAULTS = {'initial_altitude': 0.0, 'initial_x': 0.0, 'nodes': 10000, 'accuracy': 0.0,
            'tolerance': 1e-10, 'residual_tolerance': 1e-10, 'max_iterations': 50,
            'scheme': 'euler', 'climb': 'shallow'}


def check_input(name, value):
    """Return ``value`` of input ``name`` normalised (float, int or str), or raise ValueError.

    The error names the input and the rule it breaks, e.g.
    ``initial_speed must be > 0, got -1.0``.
    """
    return INPUT_RULES[name](name, value)


class Problem(NamedTuple):
    """A validated request, in the units of ``solve_climb``."""

    target: float           # h_f [ft]
    speed: float            # V0 [ft/s]
    horizon: float          # t_f [s]
    altitude: float         # h0 [ft]
    x0: float               # [ft]
    scheme: Scheme
    constants: np.ndarray   # AircraftParameters.kernel_constants()
    tolerance: float
    residual_tolerance: float
    max_iterations: int
    climb: str = 'shallow'  # or 'steep' (``climbs``)

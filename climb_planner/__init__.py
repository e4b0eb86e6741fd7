"""climb_planner: Botelho's sweep-based Newton solver for an aircraft climb, served by ROS 2.

The names below load their modules on first use (PEP 562), so that importing a
submodule (e.g. the nodes' light entry point, ``climb_planner.ros.entry``) does not
import numpy and numba first.
"""

import importlib

#: Public name -> the module that defines it.
_EXPORTS = {'AircraftParameters': 'numerics.model', 'PAPER_AIRCRAFT': 'numerics.model',
            'ClimbSolution': 'numerics.result', 'ClimbStatus': 'numerics.result',
            'MAX_NODES': 'numerics.inputs', 'solve_climb': 'numerics.solver',
            'reachable_band': 'numerics.reach', 'shortest_horizon': 'numerics.reach',
            'envelope': 'numerics.reach'}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name not in _EXPORTS:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    return getattr(importlib.import_module(f'.{_EXPORTS[name]}', __name__), name)


def __dir__():
    return sorted(list(globals()) + __all__)

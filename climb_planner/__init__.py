"""climb_planner: Botelho's sweep-based Newton solver for an aircraft climb, served by ROS 2.

The names below load their modules on first use (PEP 562), so that importing a
submodule (e.g. the node's light entry point, ``climb_planner.entry``) does not
import numpy and numba first.
"""

import importlib

#: Public name -> the module that defines it.
_EXPORTS = {'AircraftParameters': 'model', 'PAPER_AIRCRAFT': 'model',
            'ClimbSolution': 'result', 'ClimbStatus': 'result', 'MAX_NODES': 'inputs',
            'solve_climb': 'solver', 'reachable_band': 'reach', 'shortest_horizon': 'reach',
            'envelope': 'reach'}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name not in _EXPORTS:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    return getattr(importlib.import_module(f'.{_EXPORTS[name]}', __name__), name)


def __dir__():
    return sorted(list(globals()) + __all__)

"""climb_planner: the Botelho sweep-based Newton solver for an aircraft climb, served over ROS 2."""

from .model import PAPER_AIRCRAFT, AircraftParameters
from .solver import MAX_NODES, ClimbSolution, ClimbStatus, solve_climb

__all__ = ['AircraftParameters', 'ClimbSolution', 'ClimbStatus', 'MAX_NODES',
           'PAPER_AIRCRAFT', 'solve_climb']

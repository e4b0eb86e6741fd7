"""climb_planner: Botelho's sweep-based Newton solver for an aircraft climb, served by ROS 2."""

from .model import AircraftParameters, PAPER_AIRCRAFT
from .solver import ClimbSolution, ClimbStatus, MAX_NODES, solve_climb

__all__ = ['AircraftParameters', 'ClimbSolution', 'ClimbStatus', 'MAX_NODES',
           'PAPER_AIRCRAFT', 'solve_climb']

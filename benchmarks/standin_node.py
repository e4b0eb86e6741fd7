"""The planner node with its per-plan work cut to the solve: a baseline for bench_service.

The same node (executor, callback groups, QoS, parameters, memory settings,
start and stop) whose ~/plan callback only solves the paper case and publishes
~/trajectory and ~/path bytes built once at start, with a reason made by
replacing ``solve_time_s`` in one built once: no request parsing, no message
building, no /diagnostics, no settings. What bench_service measures of it is
what DDS, rclpy, the two topics and the solve's after-effects (cold caches)
cost alone; the planner's overhead minus this one's is the node's own work.

Run: python benchmarks/standin_node.py [--ros-args -p path_max_poses:=10001]
"""

import sys

from builtin_interfaces.msg import Time
from climb_planner import solve_climb
from climb_planner.ros import entry, messages, node, run
from rcl_interfaces.msg import SetParametersResult

PAPER = {'target_altitude': 35000.0, 'initial_speed': 960.0, 'horizon': 40.0}
#: The field of the reason replaced with each plan's solve time.
SOLVE_TIME = 'solve_time_s=0.0'


class StandIn(node.ClimbPlannerNode):
    """ClimbPlannerNode whose plans only solve and publish bytes built at start."""

    def make_ready(self):
        super().make_ready()
        plan = solve_climb(**PAPER)
        stamp = Time(sec=1)
        poses = self.get_parameter('path_max_poses').value
        self._messages = (messages.trajectory_bytes(plan, 1),
                          messages.path_bytes(plan, stamp, 'map', poses))
        self._reason = messages.plan_reason(
            1, stamp, plan).replace(f'solve_time_s={plan.solve_time_s!r}', SOLVE_TIME)

    def _plan_now(self, request, response):
        solution = solve_climb(**PAPER)
        trajectory, path = self._messages
        self._trajectory.publish(trajectory)
        self._path.publish(path)
        response.result = SetParametersResult(successful=True, reason=self._reason.replace(
            SOLVE_TIME, f'solve_time_s={solution.solve_time_s!r}'))
        return response


if __name__ == '__main__':
    run.ClimbPlannerNode = StandIn          # what run.main starts
    sys.exit(entry.node())

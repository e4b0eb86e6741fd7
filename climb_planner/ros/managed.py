"""``climb_planner_lifecycle_node``: the planner as a managed (lifecycle) node.

The same planner, parameters, services and topics as ``climb_planner_node``
(``node``), taken through the ROS 2 lifecycle by ``ros2 lifecycle set``,
launch_ros's ``LifecycleNode`` or nav2's lifecycle_manager:

- *unconfigured*, at start: the parameters are declared and their services
  answer. A start-up value that breaks its rule is logged, the default kept,
  and ``configure`` fails until the parameter is set.
- ``configure``: every kernel is made ready (compiled or loaded; a stop while
  compiling ends the process at once, as for the unmanaged node), and
  ``~/plan``, ``~/reach``, ``~/envelope`` and the /diagnostics timer are
  created: *inactive*. Requests are refused with a reason naming the state.
- ``activate``: the latched publishers are enabled and requests served:
  *active* (the ``ready: <service>`` line).
- ``deactivate`` waits for a plan in flight, then refuses requests again, as
  ``cleanup`` (back to unconfigured) and ``shutdown`` (from any primary
  state, to *finalized*, where the process stays until SIGINT or SIGTERM, as
  rclcpp's lifecycle nodes do) do. The services, once created, stay until
  the node is destroyed: one destroyed under a spinning executor breaks
  rclpy's wait set.
- SIGINT or SIGTERM in any state take the node to finalized (``on_shutdown``)
  and the process exits 0.

The lifecycle services run in callback groups of their own: ``change_state``
in one that runs a transition at a time, the others (``get_state``, what
``ros2 lifecycle get`` calls, the available states and transitions, the
graph) in a reentrant one, so they answer while a ``configure`` compiles
(``configuring``), as the parameter services and /diagnostics do. Bond
(nav2's heartbeat) is not offered: run nav2's lifecycle_manager with
``bond_timeout: 0.0``.
"""

import sys
import weakref

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.lifecycle import LifecycleNodeMixin, TransitionCallbackReturn

from .node import ClimbPlannerNode
from .run import _abandon_start, main as run_node

SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE


class ManagedClimbPlannerNode(LifecycleNodeMixin, ClimbPlannerNode):
    """The planner node whose start and stop are lifecycle transitions (module docstring)."""

    def __init__(self, signals, **kwargs):
        ClimbPlannerNode.__init__(self, managed=True, **kwargs)
        transitions = MutuallyExclusiveCallbackGroup()
        LifecycleNodeMixin.__init__(self, callback_group=transitions)
        queries = ReentrantCallbackGroup()      # they only read the state machine
        for service in (self._service_get_state, self._service_get_available_states,
                        self._service_get_available_transitions,
                        self._service_get_transition_graph):
            transitions.entities.discard(weakref.ref(service))
            service.callback_group = queries
            queries.add_entity(service)
        for publisher in (self._trajectory, self._path, self._envelope):
            self.add_managed_entity(publisher)      # enabled while active
        self._signals = signals
        self.get_logger().info('unconfigured: configure, then activate, to serve '
                               f'{self.resolve_service_name("~/plan")}')

    def _state(self):
        return self._state_machine.current_state[1]

    def on_configure(self, state):
        """Refuse while a start-up value stands refused; make the kernels ready; open."""
        if self._refusals:
            for reason in self._refusals.values():
                self.get_logger().error(f'configure failed: {reason}')
            return FAILURE
        if not self._signals.phase(_abandon_start(self)):
            return FAILURE
        self._prepare()
        if not self._signals.phase(None):
            return FAILURE
        if not self._interfaces:
            self._open()
        self.get_logger().info('configured: activate to serve '
                               f'{self.resolve_service_name("~/plan")}')
        return super().on_configure(state)

    def on_activate(self, state):
        """Enable the publishers, then serve."""
        result = super().on_activate(state)
        self._serving = result == SUCCESS
        if self._serving:
            self.get_logger().info(f'ready: {self.resolve_service_name("~/plan")}')
        return result

    def on_deactivate(self, state):
        """Refuse new requests, let the one in flight publish, disable the publishers."""
        self._quiesce()
        return super().on_deactivate(state)

    def on_cleanup(self, state):
        self._quiesce()
        return super().on_cleanup(state)

    def on_shutdown(self, state):
        self._quiesce()
        return super().on_shutdown(state)

    def _quiesce(self):
        """Stop serving; wait until no callback of the node runs."""
        with self._idle:
            self._serving = False
            self._idle.wait_for(lambda: self._busy == 0)

    def finish(self):
        """Take the node to finalized after a stop (nothing spins it any more)."""
        if self._state() in ('unconfigured', 'inactive', 'active'):
            try:
                self.trigger_shutdown()
            except _rclpy.RCLError as error:  # a transition of the executor's still in flight
                self.get_logger().warning(f'not finalized: {error}')


def main(args=None, signals=None):
    """Run the managed planner until SIGINT or SIGTERM; return the exit status."""
    return run_node(args, signals, make=ManagedClimbPlannerNode)


if __name__ == '__main__':
    sys.exit(main())

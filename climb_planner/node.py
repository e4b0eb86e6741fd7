"""The climb_planner ROS 2 node: ~/plan service, latched ~/trajectory and ~/path, parameters.

Plans run one at a time in their own callback group; the parameter services
(what ``ros2 param`` calls) run in the default group on other executor threads,
so they answer during a long solve (the solver releases the GIL).

The node keeps its last converged plan and, with the ``warm_start`` parameter
(off by default: since the ladder's guess leaves one Newton iteration it no
longer saves time), offers it to the solver as a warm start when the scheme and
aircraft are unchanged; the solver uses it when it is close enough (a repeated
request).

A plan publishes ~/trajectory and ~/path, then answers: both are written as
CDR bytes by numpy (``cdr``), so a subscriber that reacts to the answer finds
them already latched; /diagnostics too. The parameters are read once after
each change, not in every plan.
"""

import contextlib
import os
import sys
import threading
import traceback
from typing import NamedTuple

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor, SetParametersResult
from rcl_interfaces.srv import SetParametersAtomically
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from std_msgs.msg import Float64MultiArray

from . import messages
from .entry import StopSignals
from .inputs import check_input, DEFAULTS, MAX_ITERATIONS_CAP, MAX_NODES
from .memory import keep_freed_memory
from .model import AIRCRAFT_DESCRIPTIONS, AircraftParameters, PAPER_AIRCRAFT
from .precompile import precompile
from .solver import solve_climb

#: Reliable, transient-local, depth 1: late subscribers (RViz, Foxglove) get the last plan.
LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: ~/plan keeps every request until it is served (the default keeps the last 10,
#: so a burst of requests would lose some).
REQUESTS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)

#: The solver settings a request may override (``solve_climb`` keywords): what each
#: is and its range; the defaults are ``solver.DEFAULTS``.
_SOLVER_SETTINGS = {
    'nodes': ('time steps N of a plan (the trajectory has N + 1 samples)',
              {'integer_range': [IntegerRange(from_value=2, to_value=MAX_NODES, step=1)]}),
    'accuracy': ('0: plan on nodes steps; otherwise the largest error against the exact climb '
                 'a plan may have (max-norm relative to 1 + max|state|, as error_estimate): '
                 'the planner chooses the steps; 0 <= accuracy < 1', {}),
    'tolerance': ("largest distance of a plan from the discrete problem's solution (the Newton "
                  'update), in max-norm relative to 1 + max|state|, at which it has converged '
                  '(together with residual_tolerance); > 0', {}),
    'residual_tolerance': ('largest discrete residual u(n+1) - Phi(u(n)), in max-norm relative '
                           'to 1 + max|state|, at which a plan has converged (together with '
                           'tolerance); > 0', {}),
    'max_iterations': ("Newton iterations allowed per grid (the plan's and each coarse one)",
                       {'integer_range': [IntegerRange(from_value=1, to_value=MAX_ITERATIONS_CAP,
                                                       step=1)]}),
    'initial_altitude': ('h(0) [ft] when a request does not give it; finite', {}),
    'initial_x': ('x(0) [ft] when a request does not give it; finite', {}),
    'scheme': ("time stepping: 'euler' (the paper's, first order), 'rk4' (fourth order; "
               "the paper's climb to 1e-9 on 64 steps) or 'rk8' (eighth order; on 4)", {}),
}
SOLVER_PARAMETERS = {name: (DEFAULTS[name], *rest) for name, rest in _SOLVER_SETTINGS.items()}
#: The aircraft model's constants, as parameters ``aircraft.<name>`` (paper defaults).
AIRCRAFT_PREFIX = 'aircraft.'
AIRCRAFT_PARAMETERS = {AIRCRAFT_PREFIX + name: (float(value), AIRCRAFT_DESCRIPTIONS[name], {})
                       for name, value in PAPER_AIRCRAFT.as_dict().items()}
#: Parameters of the node's outputs.
OUTPUT_PARAMETERS = {
    'frame_id': ('map', 'header.frame_id of ~/path and its poses (positions in metres); '
                 'not empty', {}),
    'path_max_poses': (500, 'most poses in ~/path; more samples are decimated evenly, both '
                       'ends kept (~/trajectory always has every sample)',
                       {'integer_range': [IntegerRange(from_value=2, to_value=MAX_NODES + 1,
                                                       step=1)]}),
    'warm_start': (False, 'start Newton from the last plan when it is close (same scheme and '
                   'aircraft, a nearly repeated request): keeps a repeated plan on its branch; '
                   'no faster than the default guess', {}),
}


DECLARED_PARAMETERS = {**SOLVER_PARAMETERS, **AIRCRAFT_PARAMETERS, **OUTPUT_PARAMETERS}

#: Seconds a stopping node lets a plan in flight finish before it leaves anyway.
STOP_TIMEOUT = 1.5
#: Seconds between two /diagnostics messages (one more follows every request).
DIAGNOSTICS_PERIOD = 1.0


class _Settings(NamedTuple):
    """The node's parameters as a plan uses them."""

    solver: dict                    # solve_climb keywords (SOLVER_PARAMETERS)
    aircraft: AircraftParameters
    frame_id: str
    path_max_poses: int
    warm_start: bool


class _Closing(Exception):
    """The node is stopping: a callback that has not started does nothing."""


class ClimbPlannerNode(Node):
    """Serve climb plans: ``~/plan`` in, ``~/trajectory`` and ``~/path`` out."""

    def __init__(self, **kwargs):
        super().__init__('climb_planner', **kwargs)
        for name, (default, description, ranges) in DECLARED_PARAMETERS.items():
            self.declare_parameter(name, default,
                                   ParameterDescriptor(description=description, **ranges))
        # qos_overrides.<topic>.publisher.{depth,history,reliability} at start-up.
        overrides = QoSOverridingOptions.with_default_policies()
        self._trajectory = self.create_publisher(Float64MultiArray, '~/trajectory', LATCHED,
                                                 qos_overriding_options=overrides)
        self._path = self.create_publisher(Path, '~/path', LATCHED,
                                           qos_overriding_options=overrides)
        # After every declaration: from here on a name not yet declared is an error.
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._parameters_changed)
        self._changes = 0               # parameter changes so far
        self._settings = None           # (changes, _Settings) as read after that many
        self._diagnostics = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._health = messages.PlannerHealth()
        self._health_lock = threading.Lock()
        self._plans = 0
        self._last_plan = None         # (solution, aircraft) of the last converged plan
        self._busy = 0                 # callbacks of this node running now
        self._closing = False
        self._idle = threading.Condition()
        # Every kernel a request can reach, compiled or loaded now, not in a request.
        seconds = precompile()
        self.get_logger().debug(f'kernels ready in {seconds:.2f} s')
        self.create_service(SetParametersAtomically, '~/plan', self._plan, qos_profile=REQUESTS,
                            callback_group=MutuallyExclusiveCallbackGroup())
        # A steady clock: diagnostics go on at 1 Hz under use_sim_time with no /clock too.
        self.create_timer(DIAGNOSTICS_PERIOD, self._tick,
                          callback_group=MutuallyExclusiveCallbackGroup(),
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'ready: {self.resolve_service_name("~/plan")}')

    def _parameters_changed(self, parameters):
        """Count a change of parameters: the next plan reads them again."""
        self._changes += 1

    def _current_settings(self):
        """Return the _Settings of the parameters, read again only after they changed.

        (Reading them costs ~50 us a plan.) A change while they are read bumps
        the count again, so the next plan reads them afresh.
        """
        changes = self._changes
        if self._settings is None or self._settings[0] != changes:
            self._settings = (changes, _Settings(
                {name: self.get_parameter(name).value for name in SOLVER_PARAMETERS},
                self._aircraft(), self.get_parameter('frame_id').value,
                self.get_parameter('path_max_poses').value,
                self.get_parameter('warm_start').value))
        return self._settings[1]

    def _aircraft(self, changes=None):
        """Return the AircraftParameters of the aircraft.* parameters, with ``changes``."""
        values = {name[len(AIRCRAFT_PREFIX):]: self.get_parameter(name).value
                  for name in AIRCRAFT_PARAMETERS}
        values.update(changes or {})
        return AircraftParameters(**values)

    def _check_parameters(self, parameters):
        """Refuse a value of this node's own parameters that breaks its rule.

        rclpy checks declared types and ranges, refuses undeclared names (all
        but the empty one, which slips through its check: refused here), and
        rules on its own parameters (use_sim_time, qos_overrides.*, ...).
        """
        aircraft_changes = {}
        try:
            for parameter in parameters:
                if parameter.name not in DECLARED_PARAMETERS:
                    if not self.has_parameter(parameter.name):
                        raise ValueError(f'undeclared parameter {parameter.name!r}')
                    continue
                if parameter.type_ == Parameter.Type.NOT_SET:
                    raise ValueError(f'{parameter.name} cannot be unset')
                if parameter.name in SOLVER_PARAMETERS:
                    check_input(parameter.name, parameter.value)
                elif parameter.name in AIRCRAFT_PARAMETERS:
                    aircraft_changes[parameter.name[len(AIRCRAFT_PREFIX):]] = parameter.value
                elif parameter.name == 'frame_id' and not parameter.value:
                    raise ValueError('frame_id must not be empty')
            if aircraft_changes:
                try:
                    self._aircraft(aircraft_changes)
                except ValueError as error:
                    raise ValueError(AIRCRAFT_PREFIX + str(error)) from None
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    @contextlib.contextmanager
    def _work(self):
        """Count a callback as running; raise _Closing once ``close`` was called."""
        with self._idle:
            if self._closing:
                raise _Closing
            self._busy += 1
        try:
            yield
        finally:
            with self._idle:
                self._busy -= 1
                self._idle.notify_all()

    @property
    def stopping(self):
        """Whether ``close`` was called: callbacks that start now do nothing."""
        return self._closing

    def close(self, timeout):
        """Start no more callbacks; wait up to ``timeout`` s for running ones; True if none."""
        with self._idle:
            self._closing = True
            return self._idle.wait_for(lambda: self._busy == 0, timeout)

    def _plan(self, request, response):
        """Answer one ~/plan request (nothing once the node is stopping)."""
        try:
            with self._work():
                return self._plan_now(request, response)
        except _Closing:
            return self._answer(response, False, 'node is shutting down')

    def _plan_now(self, request, response):
        """Plan; publish only a converged plan; report the outcome on /diagnostics."""
        settings = solution = None
        try:
            current = self._current_settings()
            settings = {**current.solver, **messages.parse_plan_request(request.parameters)}
            aircraft = current.aircraft
            guess = None
            if current.warm_start and self._last_plan is not None:
                last, last_aircraft = self._last_plan
                if last.scheme == settings['scheme'] and last_aircraft == aircraft:
                    guess = last
            try:
                solution = solve_climb(**settings, aircraft=aircraft, initial_guess=guess)
            except ValueError as error:     # e.g. an accuracy that needs > MAX_NODES steps
                raise messages.RequestError(str(error)) from None
            if not solution.converged:
                self._record(settings, solution, None)
                return self._answer(response, False, messages.failure_reason(solution))
            stamp = self.get_clock().now().to_msg()
            trajectory = messages.trajectory_bytes(solution)
            path = messages.path_bytes(solution, stamp, current.frame_id,
                                       current.path_max_poses)
        except messages.RequestError as error:
            self._record(None, None, None)
            return self._answer(response, False, f'invalid request: {error}')
        except Exception as error:  # the node answers, whatever happened
            self.get_logger().error(traceback.format_exc())
            reason = f'internal error: {type(error).__name__}: {error}'
            self._record(settings, solution, None, error=reason)
            return self._answer(response, False, reason)
        self._plans += 1
        self._last_plan = (solution, aircraft)
        self._trajectory.publish(trajectory)
        self._path.publish(path)
        self._record(settings, solution, (self._plans, stamp))
        return self._answer(response, True, messages.plan_reason(self._plans, stamp, solution))

    def _record(self, settings, solution, plan, error=None):
        """Note a request's outcome in the health record and publish /diagnostics now.

        (Publishing it from a callback of its own, after the answer, was measured
        slower: that callback then competes for the GIL with the next request.)
        """
        with self._health_lock:
            self._health.record(settings, solution, plan, error)
        self._publish_health()

    def _tick(self):
        """Publish /diagnostics (timer callback)."""
        with contextlib.suppress(_Closing), self._work():
            self._publish_health()

    def _publish_health(self):
        """Publish the planner's DiagnosticStatus (1 Hz timer, and after every request).

        A failure here is logged, never raised: it must not take the planner down.
        """
        try:
            with self._health_lock:
                self._diagnostics.publish(messages.diagnostics_bytes(
                    self.get_clock().now().to_msg(),
                    [self._health.fields(f'{self.get_name()}: planner',
                                         self.get_fully_qualified_name())]))
        except Exception:
            self.get_logger().error(traceback.format_exc())

    def _answer(self, response, successful, reason):
        """Fill in the response; log a refusal as a warning, a plan at debug level.

        (rclpy's logging costs ~0.1 ms a line, as much as the rest of a plan's overhead.)
        """
        if successful:
            self.get_logger().debug(reason)
        else:
            self.get_logger().warning(reason)
        response.result = SetParametersResult(successful=successful, reason=reason)
        return response


def serve(node, stop):
    """Spin ``node`` until ``stop`` is set, then stop it in order.

    ``stop`` has ``wait()`` and ``set()``: an ``entry.StopSignals`` or a
    ``threading.Event``.

    The executor spins in a thread of its own; the calling thread only waits on
    ``stop``, so a signal handler (which runs in the main thread) is never held
    up by rcl_wait. Stopping: no new callbacks are dispatched, the callbacks of
    the node still running (a plan) get up to STOP_TIMEOUT s to finish, then
    the executor is shut down. The caller destroys the node afterwards: never
    while an executor thread may still use it.

    Returns
    -------
    (int, bool)
        Exit status (1 when the executor failed) and whether the node was idle
        when it stopped.
    """
    executor = MultiThreadedExecutor(num_threads=4)   # plan, path, parameters, spare
    executor.add_node(node)
    stopped = Future()
    failed = []

    def spin():
        try:
            executor.spin_until_future_complete(stopped)
        except BaseException:       # a broken executor must stop the process, not hang it
            node.get_logger().fatal(traceback.format_exc())
            failed.append(True)
        stop.set()                  # also when rclpy was shut down from outside

    spinner = threading.Thread(target=spin, name='executor')
    spinner.start()
    try:
        stop.wait()
    finally:
        stopped.set_result(None)
        spinner.join()
        idle = node.close(STOP_TIMEOUT)
        executor.shutdown()
    return (1 if failed else 0), idle


def main(args=None, signals=None):
    """Run the node until SIGINT or SIGTERM; return the exit status (0 after a signal).

    ``signals`` is the ``entry.StopSignals`` the console script installed first
    thing (one is installed here otherwise). The long part of a start, loading
    or compiling the kernels, comes first, before rclpy and the node exist: a
    signal then abandons it at once and leaves nothing to clean up. From then
    on a signal only wakes ``serve``, which stops the node in order.
    """
    signals = signals or StopSignals()
    keep_freed_memory()     # made already by the console script, before any thread existed
    try:
        precompile()
    except KeyboardInterrupt:       # a signal during start-up
        return 0
    finally:
        signals.starting = False
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    status, idle = 0, True
    try:
        node = ClimbPlannerNode()
        status, idle = serve(node, signals)
    finally:
        if node is not None:
            if not idle:
                node.get_logger().warning(
                    f'stopping with a plan still running after {STOP_TIMEOUT:g} s')
            node.destroy_node()
        rclpy.try_shutdown()
    if not idle:
        # A worker thread is still solving; its result has nowhere to go, and
        # waiting for it would hold up the exit.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    return status


if __name__ == '__main__':
    sys.exit(main())

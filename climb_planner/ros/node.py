"""The climb_planner ROS 2 node: ~/plan service, latched ~/trajectory and ~/path, parameters.

Plans run one at a time in their own callback group; the parameter services
(what ``ros2 param`` calls) run in the default group on other executor threads,
so they answer during a long solve (the solver releases the GIL).

A start has three steps: the node and its parameters (every start-up value
checked by the rule a runtime change obeys: ``parameters.check``), then the
kernels (compiled or loaded: no request ever waits for the compiler), then
``make_ready``: the services, the timer and the ``ready`` line.

The node keeps its last converged plan and, with the ``warm_start`` parameter
(off by default), offers it to the solver as a warm start when the scheme and
aircraft are unchanged; the solver uses it when it is close enough (a repeated
request).

A plan publishes ~/trajectory and ~/path, then answers, so a subscriber that
reacts to the answer finds them already latched; /diagnostics too. All three
are written as CDR bytes (``cdr``) when the active RMW reads those as their
message objects (checked in ``make_ready``), else published as message
objects. The parameters are read once after each change, not in every plan.
"""

import contextlib
import threading
import time
import traceback

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path
from rcl_interfaces.msg import SetParametersResult
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle.publisher import LifecyclePublisher
from rclpy.node import Node
from rclpy.parameter_service import ParameterService
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions
from std_msgs.msg import Float64MultiArray

from . import diagnostics, feasibility, messages
from .node_parameters import PlannerParameters
from .. import precompile
from .._jit import INTERPRETED_BECAUSE, numba
from ..numerics.solver import solve_climb

#: Reliable, transient-local, depth 1: late subscribers (RViz, Foxglove) get the last plan.
LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: ~/plan keeps every request until it is served (the default keeps the last 10,
#: so a burst of requests would lose some).
REQUESTS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)

#: Seconds a stopping node lets a plan in flight finish before it leaves anyway.
STOP_TIMEOUT = 1.5
#: Seconds between two /diagnostics messages (one more follows every request).
DIAGNOSTICS_PERIOD = 1.0
#: Seconds between two refusal warnings; the refusals between them are counted.
REFUSAL_LOG_PERIOD = 1.0


class _Closing(Exception):
    """The node is stopping, or not serving: a callback that has not started does nothing."""


class _RefusalLog:
    """Log refusals at WARN at most once every REFUSAL_LOG_PERIOD s, counting those skipped.

    A client that floods the node with bad requests gets one line a second,
    each saying how many were refused since the last one; the skipped ones
    are logged at DEBUG.
    """

    def __init__(self, logger):
        self._logger = logger
        self._last = -float('inf')
        self._skipped = 0

    def __call__(self, reason):
        now = time.monotonic()
        if now - self._last < REFUSAL_LOG_PERIOD:
            self._skipped += 1
            self._logger.debug(reason)
            return
        more = f' ({self._skipped} more refused since the last warning)' if self._skipped else ''
        self._logger.warning(reason + more)
        self._last, self._skipped = now, 0


class ClimbPlannerNode(PlannerParameters, Node):
    """Serve climb plans: ``~/plan`` in, ``~/trajectory`` and ``~/path`` out.

    Made in two steps: the constructor declares the parameters (raising
    StartupError for a start-up value that breaks its rule); ``make_ready``
    makes the kernels ready, then serves. The managed node (``managed``) takes
    the same steps as lifecycle transitions.
    """

    def __init__(self, managed=False, **kwargs):
        # Unmanaged, the parameter services start in ``make_ready``: a `ros2 param` call
        # before then would wait for a node that is not spinning yet. A managed node
        # spins from its start.
        super().__init__('climb_planner', start_parameter_services=managed, **kwargs)
        self._managed = managed
        self._refusals = {}             # managed: start-up refusals by parameter name
        self._interfaces = []           # the services and the timer (``_open``), once made
        self._serving = not managed     # whether plans are served (managed: when active)
        self._create_publishers(LifecyclePublisher if managed else Publisher)
        self.add_pre_set_parameters_callback(self._as_doubles)
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._parameters_changed)
        self._changes = 0               # parameter changes so far
        self._settings = None           # (changes, _Settings) as read after that many
        try:
            self._declare_parameters()
        except BaseException:
            self.destroy_node()
            raise
        self._health = diagnostics.PlannerHealth()
        self._health_lock = threading.Lock()
        self._refused = _RefusalLog(self.get_logger())
        self._plans = 0
        self._last_plan = None          # (solution, aircraft) of the last converged plan
        self._busy = 0                  # callbacks of this node running now
        self._closing = False
        self._idle = threading.Condition()
        self._as_bytes = True           # publish CDR bytes (False: message objects)

    def _create_publishers(self, kind):
        """Create the publishers, the latched ones of class ``kind`` (managed: lifecycle ones).

        ``qos_overrides.<topic>.publisher.{depth,history,reliability}`` are
        read at start-up (declared here, before the parameter callbacks).
        /diagnostics is a plain publisher: health is news in every state.
        """
        overrides = QoSOverridingOptions.with_default_policies()
        self._trajectory, self._path, self._envelope = (
            self.create_publisher(message, topic, LATCHED, qos_overriding_options=overrides,
                                  publisher_class=kind)
            for message, topic in ((Float64MultiArray, '~/trajectory'), (Path, '~/path'),
                                   (Float64MultiArray, '~/envelope')))
        self._diagnostics = self.create_publisher(DiagnosticArray, '/diagnostics', 10)

    def make_ready(self):
        """Make every kernel ready, check the bytes, then serve (services, timer): 'ready'."""
        self._prepare()
        self._parameter_service = ParameterService(self)
        self._open()
        self.get_logger().info(f'ready: {self.resolve_service_name("~/plan")}')

    def _prepare(self):
        """Make every kernel ready (compiled or loaded), check the bytes written for topics."""
        seconds = precompile.precompile(log=self.get_logger().info)
        self.get_logger().debug(f'kernels ready in {seconds:.2f} s')
        mismatches = diagnostics.cdr_mismatches()
        if mismatches:
            self._as_bytes = False
            self.get_logger().warning(
                f'the bytes written for {", ".join(mismatches)} are not what this RMW reads '
                'as their messages: publishing message objects instead (slower)')
        if INTERPRETED_BECAUSE:
            kernels = f'plain Python ({INTERPRETED_BECAUSE}): plans a few hundred times slower'
            self.get_logger().warning(f'kernels run as {kernels}; install numba for speed')
        else:
            kernels = f'compiled (numba {numba.__version__})'
        self._health.notes.update({'kernels': kernels, 'messages': (
            'CDR bytes' if self._as_bytes else 'message objects (' + ', '.join(mismatches)
            + ': bytes not read by this RMW)')})

    def _open(self):
        """Create ~/plan, ~/reach, ~/envelope and the /diagnostics timer."""
        self._interfaces = [self.create_service(
            SetParametersAtomically, '~/plan', self._plan, qos_profile=REQUESTS,
            callback_group=MutuallyExclusiveCallbackGroup())]
        # The feasibility questions in a group of their own: a map does not hold up a plan.
        questions = MutuallyExclusiveCallbackGroup()
        for name, answer in (('~/reach', self._reach), ('~/envelope', self._map)):
            self._interfaces.append(self.create_service(
                SetParametersAtomically, name, answer, qos_profile=REQUESTS,
                callback_group=questions))
        # A steady clock: diagnostics go on at 1 Hz under use_sim_time with no /clock too.
        self._interfaces.append(self.create_timer(
            DIAGNOSTICS_PERIOD, self._tick, callback_group=MutuallyExclusiveCallbackGroup(),
            clock=Clock(clock_type=ClockType.STEADY_TIME)))

    @contextlib.contextmanager
    def _work(self, request=True):
        """Count a callback as running; raise _Closing once ``close`` was called.

        A ``request`` also raises _Closing while plans are not served (a
        managed node that is not active), with the reason to answer.
        """
        with self._idle:
            if self._closing or (request and not self._serving):
                raise _Closing(self._closing_reason())
            self._busy += 1
        try:
            yield
        finally:
            with self._idle:
                self._busy -= 1
                self._idle.notify_all()

    def finish(self):
        """Do what a stopped node does before it is destroyed (a managed one: finalize)."""

    def _closing_reason(self):
        """Return why a request is refused now: the node stops, or (managed) is not active."""
        if self._closing:
            return 'node is shutting down'
        return f'planner is {self._state()}: plans are served in the active state only'

    def _state(self):
        """Return the lifecycle state's label ('active' for the unmanaged node)."""
        return 'active'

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
        except _Closing as closing:
            return self._answer(response, False, str(closing))

    def _plan_now(self, request, response):
        """Plan; publish only a converged plan; report the outcome on /diagnostics.

        An empty request is a client's probe of its response path
        (``client.PlannerClient``'s): refused as any request missing its
        fields, but neither logged as a warning nor counted as a refusal.
        """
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
            if self._as_bytes:
                trajectory = messages.trajectory_bytes(solution, self._plans + 1)
                path = messages.path_bytes(solution, stamp, current.frame_id,
                                           current.path_max_poses)
            else:
                trajectory = messages.trajectory_message(solution, self._plans + 1)
                path = messages.path_message(solution, stamp, current.frame_id,
                                             current.path_max_poses)
        except messages.RequestError as error:
            reason = f'invalid request: {error}'
            if not request.parameters:
                self.get_logger().debug(f'probe answered: {reason}')
                return self._answer(response, False, reason, log=False)
            self._record(None, None, None)
            return self._answer(response, False, reason)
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

    def _reach(self, request, response):
        """Answer one ~/reach request: the band and/or the shortest horizon (``feasibility``)."""
        return self._question(request, response, lambda current: feasibility.answer_reach(
            request.parameters, current.solver, current.aircraft))

    def _map(self, request, response):
        """Answer one ~/envelope request: compute the map, publish it latched on ~/envelope."""
        def answer(current):
            result, reason = feasibility.answer_envelope(request.parameters, current.solver,
                                                         current.aircraft)
            self._envelope.publish(feasibility.envelope_message(result))
            return reason
        return self._question(request, response, answer)

    def _question(self, request, response, answer):
        """Answer a feasibility request with ``answer(settings)``; refuse bad input as ~/plan.

        An empty request is a probe, as on ~/plan: refused, logged at DEBUG only.
        """
        try:
            with self._work():
                try:
                    return self._answer(response, True, answer(self._current_settings()))
                except messages.RequestError as error:
                    return self._answer(response, False, f'invalid request: {error}',
                                        log=bool(request.parameters))
                except Exception as error:  # the node answers, whatever happened
                    self.get_logger().error(traceback.format_exc())
                    return self._answer(response, False,
                                        f'internal error: {type(error).__name__}: {error}')
        except _Closing as closing:
            return self._answer(response, False, str(closing))

    def _record(self, settings, solution, plan, error=None):
        """Note a request's outcome in the health record and publish /diagnostics now.

        (Publishing it from a callback of its own, after the answer, is slower:
        that callback then competes for the GIL with the next request.)
        """
        with self._health_lock:
            self._health.record(settings, solution, plan, error)
        self._publish_health()

    def _tick(self):
        """Publish /diagnostics (timer callback)."""
        with contextlib.suppress(_Closing), self._work(request=False):
            self._publish_health()

    def _publish_health(self):
        """Publish the planner's DiagnosticStatus (1 Hz timer, and after every request).

        Its name is ``<fully qualified node name>: planner``, unique among
        planners in namespaces. A failure here is logged, never raised: it must
        not take the planner down.
        """
        try:
            with self._health_lock:
                name = self.get_fully_qualified_name()
                statuses = [self._health.fields(f'{name}: planner', name)]
                stamp = self.get_clock().now().to_msg()
                self._diagnostics.publish(diagnostics.diagnostics_message(stamp, statuses))
        except Exception:
            self.get_logger().error(traceback.format_exc())

    def _answer(self, response, successful, reason, log=True):
        """Fill in the response; log a refusal as a (throttled) warning, a plan at debug level.

        (rclpy's logging costs ~0.1 ms a line, as much as the rest of a plan's overhead.)
        """
        if successful or not log:
            self.get_logger().debug(reason)
        else:
            self._refused(reason)
        response.result = SetParametersResult(successful=successful, reason=reason)
        return response

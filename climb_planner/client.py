"""Call a running climb_planner node as any other ROS 2 node would: PlannerClient, call_planner."""

import collections
import os
import sys
import threading
import time
from typing import Optional, Sequence

from lifecycle_msgs.srv import GetState
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParametersAtomically
import rclpy
from rclpy import executors
from rclpy.callback_groups import CallbackGroup, ReentrantCallbackGroup
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.task import Future
from std_msgs.msg import Float64MultiArray

from .numerics.result import ClimbSolution
from .ros import messages
from .ros.answers import CallError, failed_plan, refusal
from .ros.feasibility import envelope_arrays, parse_reach
from .ros.node import LATCHED, REQUESTS


class BlockingCallError(RuntimeError):
    """A blocking call made where nothing can deliver its answer (``PlannerClient``)."""


def plan_request(inputs):
    """Return a SetParametersAtomically request carrying ``inputs``.

    Values: int, float, str, or a list of floats (a double array).
    """
    request = SetParametersAtomically.Request()
    for name, value in inputs.items():
        if isinstance(value, (list, tuple)):
            parameter_value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                                             double_array_value=[float(v) for v in value])
        elif isinstance(value, str):
            parameter_value = ParameterValue(type=ParameterType.PARAMETER_STRING,
                                             string_value=value)
        elif isinstance(value, int):
            parameter_value = ParameterValue(type=ParameterType.PARAMETER_INTEGER,
                                             integer_value=value)
        else:
            parameter_value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                             double_value=float(value))
        request.parameters.append(Parameter(name=name, value=parameter_value))
    return request


class PlannerClient:
    """A client of a running planner inside an application's own node.

    It uses the application's node and whatever executor spins it, and never
    calls ``rclpy.init`` or ``rclpy.shutdown``. ``plan_async`` returns an
    rclpy Future that completes with the ClimbSolution once the answer *and*
    the plan's own ``~/trajectory`` (the one whose ``plan=<number>``
    dimension is the number the answer reports) have arrived. A plan that
    does not converge is a ClimbSolution too (``answers.FailedPlan``:
    ``converged`` False, the solve's status, message and numbers, no arrays);
    an invalid request is a ValueError naming the field and its rule, no
    planner or no answer in time a CallError.

    ``plan``, ``reach`` and ``envelope`` block: when the node is in an
    executor, they wait for it to run the client's callbacks; when it is in
    none, they spin it themselves, in an executor of their own, until done.
    From inside a callback of the app's node they work when another thread
    of the executor can run the client's callbacks: a MultiThreadedExecutor,
    with the client's entities in a group that is not the caller's (the
    default: a ReentrantCallbackGroup of the client's own). Where nothing can
    run them (a SingleThreadedExecutor, which is busy running the caller; or
    the caller's own mutually exclusive group), a blocking call raises
    BlockingCallError at once: use ``plan_async`` there.

    Parameters
    ----------
    node : rclpy.node.Node
        The application's node; its clients and subscriptions are created on it.
    planner : str
        Fully qualified name of the planner node.
    callback_group : rclpy.callback_groups.CallbackGroup, optional
        The group of the client's clients and subscriptions (default: a
        ReentrantCallbackGroup of its own).
    """

    #: Trajectories kept, while plans of this client are in flight, until their answer
    #: arrives (a trajectory is published first); none are kept otherwise.
    KEPT = 4

    def __init__(self, node: Node, planner: str = '/climb_planner',
                 callback_group: Optional[CallbackGroup] = None):
        self.node = node
        self.planner = planner
        group = ReentrantCallbackGroup() if callback_group is None else callback_group
        self.callback_group = group
        self._clients = {name: node.create_client(SetParametersAtomically, f'{planner}/{name}',
                                                  qos_profile=REQUESTS, callback_group=group)
                         for name in ('plan', 'reach', 'envelope')}
        self._lifecycle = node.create_client(GetState, f'{planner}/get_state',
                                             callback_group=group)
        self._lock = threading.Lock()
        self._received = collections.OrderedDict()     # plan number -> trajectory bytes
        self._waiting = {}                              # plan number -> (reason, Future)
        self._in_flight = 0                             # plans asked for, not answered
        self._maps = None                               # ~/envelope messages, while asked for
        self._answering = set()                         # services that answered this client
        # Raw: the CDR bytes as they come, read by numpy (messages.trajectory_arrays).
        # Deeper than the planner's 1: a plan that follows ours cannot push ours out.
        deep = QoSProfile(depth=self.KEPT, history=LATCHED.history,
                          reliability=LATCHED.reliability, durability=LATCHED.durability)
        self._subscriptions = [
            node.create_subscription(Float64MultiArray, f'{planner}/trajectory',
                                     self._trajectory, deep, raw=True, callback_group=group),
            node.create_subscription(Float64MultiArray, f'{planner}/envelope',
                                     self._map, deep, callback_group=group)]

    def destroy(self) -> None:
        """Destroy the clients and subscriptions this client made on the node."""
        for client in (*self._clients.values(), self._lifecycle):
            self.node.destroy_client(client)
        for subscription in self._subscriptions:
            self.node.destroy_subscription(subscription)

    def wait_for_planner(self, timeout: float = 30.0) -> bool:
        """Block until the planner's services answer this client; False after ``timeout`` s."""
        return all(self._wait_answering(name, timeout) for name in self._clients)

    def plan_async(self, target_altitude: Optional[float] = None,
                   initial_speed: Optional[float] = None, horizon: Optional[float] = None,
                   **fields) -> Future:
        """Request a plan; return a Future of its ClimbSolution (converged or not).

        target_altitude [ft], initial_speed [ft/s], horizon [s]; ``fields`` are
        the other request fields (``messages.REQUEST_FIELDS``: initial_altitude
        [ft], nodes, accuracy, scheme, climb, ...). A field left None is not
        sent (the planner refuses a request without a required one, naming
        it). Call ``wait_for_planner`` once first: a request sent before the
        planner has matched this client's response reader can go unanswered.
        The Future holds a ValueError for an invalid request, a CallError for a
        planner that does not serve now.
        """
        given = {'target_altitude': target_altitude, 'initial_speed': initial_speed,
                 'horizon': horizon}
        inputs = {**{name: value for name, value in given.items() if value is not None},
                  **fields}
        result = Future()
        with self._lock:
            self._in_flight += 1
        answer = self._clients['plan'].call_async(plan_request(inputs))
        answer.add_done_callback(lambda done: self._answered(done.result().result, result))
        return result

    def plan(self, target_altitude: Optional[float] = None,
             initial_speed: Optional[float] = None, horizon: Optional[float] = None, *,
             timeout: float = 30.0, **fields) -> ClimbSolution:
        """Request a plan and wait for it; return its ClimbSolution, converged or not.

        ``timeout`` [s] bounds the wait for the service, the answer and the
        trajectory together. Raises ValueError for an invalid request (the
        field and its rule), CallError for no planner or no answer in time,
        BlockingCallError where the wait cannot end (class docstring).
        """
        deadline = time.monotonic() + timeout
        self._require('plan', timeout)
        future = self.plan_async(target_altitude, initial_speed, horizon, **fields)
        return self._outcome(future, deadline - time.monotonic(), 'plan')

    def reach(self, initial_speed: float, *, timeout: float = 30.0, **fields) -> dict:
        """Ask ~/reach about the band (horizon=) and/or the shortest horizon (target_altitude=).

        Returns its parsed answer, ``{'band': {...}, 'shortest': {...}}``
        (``feasibility.parse_reach``).
        """
        reason = self._question('reach', {'initial_speed': initial_speed, **fields}, timeout)
        return parse_reach(reason)

    def envelope(self, speeds: Sequence[float], horizons: Sequence[float], *,
                 timeout: float = 120.0, **fields) -> tuple:
        """Ask ~/envelope; return (speeds [ft/s], horizons [s], highest [ft], S lists of H).

        The map is the one the planner published latched on ~/envelope for this
        request (its axes are the ones asked for).
        """
        with self._lock:
            self._maps = []
        try:
            deadline = time.monotonic() + timeout
            self._question('envelope', {'speeds': list(speeds), 'horizons': list(horizons),
                                        **fields}, timeout)
            wanted = ([float(v) for v in speeds], [float(v) for v in horizons])

            def found():
                return next((arrays for arrays in map(envelope_arrays, list(self._maps))
                             if (arrays[0], arrays[1]) == wanted), None)
            if not self._spin(lambda: found() is not None, deadline - time.monotonic()):
                raise CallError(f'no matching {self.planner}/envelope within {timeout:g} s')
            return found()
        finally:
            with self._lock:
                self._maps = None

    def _map(self, message):
        """Keep an ~/envelope message while ``envelope`` waits for one (subscription callback)."""
        with self._lock:
            if self._maps is not None:
                self._maps.append(message)

    def _trajectory(self, message):
        """Keep a trajectory (subscription callback); complete the plan waiting for it."""
        number = messages.trajectory_plan(message)
        with self._lock:
            waiting = self._waiting.pop(number, None)
            if waiting is None and self._in_flight:
                self._received[number] = message
                while len(self._received) > self.KEPT:
                    self._received.popitem(last=False)
        if waiting is not None and not waiting[1].cancelled():
            reason, result = waiting
            result.set_result(messages.solution_from_messages(reason, message))

    def _answered(self, answer, result):
        """Complete ``result`` with the plan, now or when its trajectory comes; or fail it."""
        number = int(messages.parse_reason(answer.reason)['plan']) if answer.successful else None
        failed = None if answer.successful else failed_plan(answer.reason)
        with self._lock:
            message = None if number is None else self._received.pop(number, None)
            if number is not None and message is None:
                # (A plan whose caller gave up waiting leaves no entry behind.)
                self._waiting = {n: w for n, w in self._waiting.items() if not w[1].cancelled()}
                self._waiting[number] = (answer.reason, result)
            self._in_flight -= 1
            if not self._in_flight:
                self._received.clear()
        if failed is not None:
            result.set_result(failed)
        elif number is None:
            result.set_exception(refusal(answer.reason))
        elif message is not None:
            result.set_result(messages.solution_from_messages(answer.reason, message))

    def _question(self, name, inputs, timeout):
        """Call ~/<name> with ``inputs`` and wait; return the reason, or raise (``refusal``)."""
        deadline = time.monotonic() + timeout
        self._require(name, timeout)
        future = self._clients[name].call_async(plan_request(inputs))
        answer = self._outcome(future, deadline - time.monotonic(), name).result
        if not answer.successful:
            raise refusal(answer.reason)
        return answer.reason

    def _require(self, name, timeout):
        if not self._wait_answering(name, timeout):
            raise CallError(f'service {self.planner}/{name} not available after {timeout:g} s'
                            + self._lifecycle_state())

    def _lifecycle_state(self):
        """Return '; <planner> is a managed node in state ...' when its get_state answers, or ''.

        (A managed planner creates its services in ``configure``.)
        """
        if not self._spin(self._lifecycle.service_is_ready, 1.0):
            return ''
        future = self._lifecycle.call_async(GetState.Request())
        if not self._spin(future.done, 1.0):
            future.cancel()
            return ''
        state = future.result().current_state.label
        return (f'; {self.planner} is a managed (lifecycle) node in state {state}: it plans '
                f'in the active state only (ros2 lifecycle set {self.planner} configure, '
                'then activate)')

    def _wait_answering(self, name, timeout):
        """Probe ~/<name> with empty requests until one is answered.

        ``wait_for_service`` returns once this client has discovered the server; the
        server may not yet have discovered this client's response reader, and Fast DDS
        then drops the response (it waits only 100 ms for that match). So an empty
        request, which the node refuses at once, is sent until an answer comes back.
        """
        if name in self._answering:
            return True
        client, deadline = self._clients[name], time.monotonic() + timeout
        while time.monotonic() < deadline:
            if client.service_is_ready():
                probe = client.call_async(SetParametersAtomically.Request())
                if self._spin(probe.done, min(1.0, deadline - time.monotonic())):
                    self._answering.add(name)
                    return True
            else:
                self._spin(client.service_is_ready, min(0.1, deadline - time.monotonic()))
        return False

    def _outcome(self, future, timeout, name):
        """Wait for ``future``; return its result, or raise its CallError or a timeout's."""
        if not self._spin(future.done, timeout):
            future.cancel()
            raise CallError(f'no answer from {self.planner}/{name} in time')
        return future.result()

    def _cannot_wait(self, executor):
        """Return why nothing can run this client's callbacks while this thread waits, or ''.

        Read from the calling thread's stack: a frame of rclpy's executors
        tells which executor runs the caller, and which entity's callback
        group. Called from the thread that spins ``executor`` itself (a
        SingleThreadedExecutor's callback, or the caller of its ``spin_once``),
        or from a callback of this client's group when that group runs one
        callback at a time, the wait could only end at its timeout.
        """
        frame = sys._getframe(1)
        while frame is not None:
            if frame.f_code.co_filename == executors.__file__:
                name, local = frame.f_code.co_name, frame.f_locals
                if name == '_spin_once_impl' and local.get('self') is executor:
                    return (f'a callback its {type(executor).__name__} runs in the thread it '
                            'spins in, which is busy with the caller')
                if (name == 'handler' and getattr(local.get('entity'), 'callback_group', None)
                        is self.callback_group
                        and not isinstance(self.callback_group, ReentrantCallbackGroup)):
                    return ("a callback of the client's own callback group, which runs one "
                            'callback at a time')
            frame = frame.f_back
        return ''

    def _spin(self, done, timeout):
        """Let callbacks run until ``done()`` or ``timeout`` s; return ``done()``.

        A node in an executor is spun by it (in another thread): this waits,
        unless nothing can run the callbacks waited for (``_cannot_wait``).
        A node in none is spun here, by an executor of this call's own.
        """
        deadline = time.monotonic() + max(0.0, timeout)
        if self.node.executor is not None:
            cause = self._cannot_wait(self.node.executor)
            if cause:
                raise BlockingCallError(
                    f'a blocking call to {self.planner} from {cause}: its answer could never '
                    'be delivered. Use plan_async (and a done callback), or spin the node in a '
                    "MultiThreadedExecutor with this client's callback_group other than the "
                    "caller's (the default: a ReentrantCallbackGroup of its own)")
            while not done() and time.monotonic() < deadline:
                time.sleep(0.005)
            return done()
        executor = SingleThreadedExecutor(context=self.node.context)
        executor.add_node(self.node)
        try:
            while not done() and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=min(0.05, max(0.0, deadline - time.monotonic())))
        finally:
            executor.remove_node(self.node)
            self.node.executor = None
            executor.shutdown()
        return done()


def call_planner(inputs, node='/climb_planner', timeout=30.0):
    """Plan through ``node``'s ~/plan (``PlannerClient.plan``) in a process of its own.

    rclpy is initialised here and shut down after (for an application's own
    node, use PlannerClient). ``inputs``: the request fields
    (``messages.REQUEST_FIELDS``); ``timeout`` [s] bounds the wait for the
    service, the answer and the trajectory. Returns the ClimbSolution,
    converged or not; raises ValueError for an invalid request, CallError
    for no planner or no answer in time.
    """
    rclpy.init(args=[])
    client_node = rclpy.create_node(f'climb_planner_call_{os.getpid()}')
    try:
        return PlannerClient(client_node, node).plan(timeout=timeout, **inputs)
    finally:
        client_node.destroy_node()
        rclpy.try_shutdown()

"""Call a running climb_planner node as any other ROS 2 node would (``climb_planner call``)."""

import os
import time

from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParametersAtomically
import rclpy
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import Float64MultiArray

from . import messages
from .node import LATCHED, REQUESTS


class CallError(RuntimeError):
    """The call did not produce a plan; ``kind`` says why.

    ``'invalid'``: the node refused the request (``message`` names the field and
    the rule); ``'failed'``: it planned, and the plan did not converge
    (``status`` and ``message`` are the solver's, e.g. 'unreachable', and
    ``fields`` the plan's ``messages.FAILURE_FIELDS``); ``'unavailable'``: no
    node, no answer in time, or an internal error of the node.
    """

    _INVALID = 'invalid request: '

    def __init__(self, reason, kind='unavailable'):
        super().__init__(reason)
        self.kind = kind
        self.status, self.message, self.fields = None, reason, {}
        failed = messages.parse_failure(reason)
        if failed:
            self.status, self.message, self.fields = failed
        elif reason.startswith(self._INVALID):
            self.message = reason[len(self._INVALID):]

    @classmethod
    def refused(cls, reason):
        """Return the CallError of a ~/plan answer with ``successful`` false."""
        if reason.startswith(cls._INVALID):
            return cls(reason, 'invalid')
        return cls(reason, 'failed' if messages.parse_failure(reason) else 'unavailable')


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


def wait_until_answering(executor, client, timeout):
    """Wait until ``client``'s ~/plan server is up and its answers reach this client.

    ``wait_for_service`` returns once this client has discovered the server;
    the server may not yet have discovered this client's response reader, and
    Fast DDS then drops the response (it waits only 100 ms for that match). So
    an empty request, which the node refuses at once, is sent until an answer
    comes back. Returns False when none came within ``timeout`` s.
    """
    deadline = time.monotonic() + timeout
    if not client.wait_for_service(timeout_sec=timeout):
        return False
    while time.monotonic() < deadline:
        probe = client.call_async(SetParametersAtomically.Request())
        executor.spin_until_future_complete(
            probe, timeout_sec=min(1.0, max(0.0, deadline - time.monotonic())))
        if probe.done():
            return True
    return False


def call_planner(inputs, node='/climb_planner', timeout=30.0):
    """Plan through a node's ~/plan service and wait for the matching ~/trajectory.

    Parameters
    ----------
    inputs : dict
        Request fields (``messages.REQUEST_FIELDS``).
    node : str
        Fully qualified name of the planner node.
    timeout : float
        Seconds to wait for the service, the response and the trajectory.

    Returns
    -------
    ClimbSolution

    Raises
    ------
    CallError
        When the service is not there, times out, or refuses the request.
    """
    rclpy.init(args=[])
    client_node = rclpy.create_node(f'climb_planner_call_{os.getpid()}')
    executor = SingleThreadedExecutor()
    executor.add_node(client_node)
    try:
        received = []
        # Raw: the CDR bytes as they come, read by numpy (messages.trajectory_arrays).
        client_node.create_subscription(Float64MultiArray, f'{node}/trajectory',
                                        received.append, LATCHED, raw=True)
        client = client_node.create_client(SetParametersAtomically, f'{node}/plan',
                                           qos_profile=REQUESTS)
        deadline = time.monotonic() + timeout
        if not wait_until_answering(executor, client, timeout):
            raise CallError(f'service {node}/plan not available after {timeout:g} s')
        future = client.call_async(plan_request(inputs))
        executor.spin_until_future_complete(future,
                                            timeout_sec=max(0.0, deadline - time.monotonic()))
        if not future.done():
            raise CallError(f'no response from {node}/plan within {timeout:g} s')
        result = future.result().result
        if not result.successful:
            raise CallError.refused(result.reason)
        while time.monotonic() < deadline:
            for message in received:
                if messages.matches(result.reason, message):
                    return messages.solution_from_messages(result.reason, message)
            executor.spin_once(timeout_sec=0.05)
        raise CallError(f'planned ({result.reason}) but no matching {node}/trajectory '
                        f'within {timeout:g} s')
    finally:
        executor.shutdown()         # stop spinning before the node goes
        client_node.destroy_node()
        rclpy.try_shutdown()

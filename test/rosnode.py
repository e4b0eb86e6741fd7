"""Helpers for end-to-end tests: a planner node process and a test node talking to it."""

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

from climb_planner.client import plan_request
from climb_planner.ros import messages
from climb_planner.ros.node import LATCHED, REQUESTS
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParametersAtomically
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter_client import AsyncParameterClient
from std_msgs.msg import Float64MultiArray


def node_command(*ros_args, program=None):
    """Return the command that starts the planner with ``ros_args``.

    The planner is its console script, or ``python -m`` when that is not on
    PATH; ``program`` (a command as a list, e.g. a benchmark's stand-in node)
    replaces it.
    """
    if program is None:
        script = shutil.which('climb_planner_node')
        program = [script] if script else [sys.executable, '-m', 'climb_planner.ros.entry']
    return program + (['--ros-args', *ros_args] if ros_args else [])


def lifecycle_command():
    """Return the managed planner: its console script, or ``python -c`` calling its entry."""
    script = shutil.which('climb_planner_lifecycle_node')
    return [script] if script else [
        sys.executable, '-c', 'import sys; from climb_planner.ros.entry import lifecycle_node; '
        'sys.exit(lifecycle_node())']


def tool_command():
    """Return the ``climb_planner`` command line tool: its console script, or ``python -m``."""
    script = shutil.which('climb_planner')
    return [script] if script else [sys.executable, '-m', 'climb_planner.cli']


class PlannerProcess:
    """``climb_planner_node`` running as a process of its own.

    Its output goes to files, not pipes: the node logs a line per plan, and a
    pipe nobody reads fills up and blocks it.
    """

    def __init__(self, *ros_args, program=None, env=None):
        self.out = tempfile.TemporaryFile('w+')
        self.err = tempfile.TemporaryFile('w+')
        self.process = subprocess.Popen(node_command(*ros_args, program=program), stdout=self.out,
                                        stderr=self.err, text=True,
                                        env={**os.environ, **(env or {})})

    def output(self):
        """Return (stdout, stderr) so far."""
        texts = []
        for stream in (self.out, self.err):
            stream.seek(0)
            texts.append(stream.read())
        return tuple(texts)

    def resident_mib(self):
        """Return the node's resident set size (VmRSS) [MiB], from /proc."""
        with open(f'/proc/{self.process.pid}/status') as status:
            for line in status:
                if line.startswith('VmRSS:'):
                    return int(line.split()[1]) / 1024
        raise RuntimeError('no VmRSS')

    def minor_faults(self):
        """Return the page faults the node has taken so far (minflt), from /proc."""
        with open(f'/proc/{self.process.pid}/stat') as stat:
            return int(stat.read().rsplit(')', 1)[1].split()[7])

    def wait_for_output(self, text, timeout=120.0):
        """Block until ``text`` is in the node's output (True) or it exits or times out."""
        deadline = time.monotonic() + timeout
        while text not in ''.join(self.output()):
            if self.process.poll() is not None or time.monotonic() > deadline:
                return text in ''.join(self.output())
            time.sleep(0.02)
        return True

    def signal(self, number, timeout=20.0):
        """Send signal ``number``, wait for the exit; return (exit status, stdout, stderr)."""
        self.process.send_signal(number)
        self.process.wait(timeout=timeout)
        return (self.process.returncode, *self.output())

    def interrupt(self, timeout=20.0):
        """Send SIGINT, wait; return (exit status, stdout, stderr)."""
        return self.signal(signal.SIGINT, timeout)

    def kill(self):
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()

    def stop(self, timeout=20.0):
        """Stop the node as a terminal does (SIGINT) and wait; kill it only if it hangs.

        A killed node leaves its Fast DDS shared-memory segment in /dev/shm for
        good (0.5 MB, measured; 1800 files had piled up here): the tests stop
        every node they start this way, except the ones that test a crash.
        """
        if self.process.poll() is None:
            try:
                self.interrupt(timeout)
            except subprocess.TimeoutExpired:
                self.kill()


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


class RecordingClient:
    """A test node: calls ~/plan, records ~/trajectory and ~/path, sets parameters."""

    def __init__(self, planner='/climb_planner', raw=False, diagnostics=True, topics=True):
        self.raw = raw                  # receive the topics as CDR bytes (no Python objects)
        self.with_diagnostics = diagnostics
        self.with_topics = topics
        self.node = rclpy.create_node(f'tester_{os.getpid()}_{time.monotonic_ns()}')
        # An executor of its own, shut down before the node is destroyed (``close``).
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.planner = planner
        self.client = self.plan_client()
        self.parameters = AsyncParameterClient(self.node, planner)
        self.trajectories = []
        self.paths = []
        self.subscribe()

    def plan_client(self):
        """Create a ~/plan client that keeps every response (many may be in flight)."""
        return self.node.create_client(SetParametersAtomically, f'{self.planner}/plan',
                                       qos_profile=REQUESTS)

    def subscribe(self):
        """(Re)subscribe to the latched topics, forgetting what was received."""
        for subscription in list(self.node.subscriptions):
            self.node.destroy_subscription(subscription)
        self.trajectories, self.paths, self.diagnostics = [], [], []
        if self.with_topics:
            self.node.create_subscription(Float64MultiArray, f'{self.planner}/trajectory',
                                          self.trajectories.append, LATCHED, raw=self.raw)
            self.node.create_subscription(Path, f'{self.planner}/path', self.paths.append,
                                          LATCHED, raw=self.raw)
        if self.with_diagnostics:
            self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                          self.diagnostics.append, 10)

    def health(self, predicate=lambda values: True, timeout=20.0):
        """Wait for this planner's DiagnosticStatus whose key/values satisfy ``predicate``."""
        name = f'{self.planner}: planner'

        def found():
            for array in reversed(self.diagnostics):
                for status in array.status:
                    values = {kv.key: kv.value for kv in status.values}
                    if (status.name == name and status.hardware_id == self.planner
                            and predicate(values)):
                        return status, values
            return None
        assert self.spin_until(found, timeout), f'no {name} diagnostics'
        return found()

    def spin_until(self, predicate, timeout=20.0):
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.05)
        return True

    def close(self):
        """Stop spinning, then destroy the node (never the other way round)."""
        self.executor.shutdown()
        self.node.destroy_node()

    def wait_for_planner(self, timeout=30.0):
        """Wait until the planner's services are up *and* their answers reach this client.

        See ``wait_until_answering``; the parameter services are asked
        for a value until one answer arrives, for the same reason.
        """
        assert wait_until_answering(self.executor, self.client, timeout), 'no planner'
        assert self.parameters.wait_for_services(timeout_sec=timeout)
        for _ in range(int(timeout)):
            if self.spin_until(self.parameters.get_parameters(['nodes']).done, timeout=1.0):
                return
        raise AssertionError('the parameter services never answered')

    def call_async(self, request):
        return self.client.call_async(request)

    def wait(self, future, timeout=60.0):
        assert self.spin_until(future.done, timeout), 'no answer in time'
        return future.result()

    def plan(self, inputs=None, parameters=None, timeout=60.0):
        """Call ~/plan with ``inputs`` (dict) or raw ``parameters``; return the result."""
        request = plan_request(inputs) if parameters is None else \
            SetParametersAtomically.Request(parameters=parameters)
        return self.wait(self.call_async(request), timeout).result

    def set_parameter(self, parameter):
        return self.wait(self.parameters.set_parameters([parameter])).results[0]

    def get_parameter(self, name):
        return self.wait(self.parameters.get_parameters([name])).values[0]


@contextlib.contextmanager
def running_planner(*ros_args, planner='/climb_planner', program=None, env=None,
                    **client_options):
    """Start a planner process (``node_command``) and a client for it; yield both, stop both."""
    process = PlannerProcess(*ros_args, program=program, env=env)
    client = RecordingClient(planner=planner, **client_options)
    try:
        client.wait_for_planner()
        yield process, client
    finally:
        process.stop()
        client.close()


def matches(reason, trajectory):
    """Tell whether ``trajectory`` is the plan ``reason`` reports (the same plan number)."""
    fields = messages.parse_reason(reason)
    return 'plan' in fields and messages.trajectory_plan(trajectory) == int(fields['plan'])


def raw_parameter(name, kind, **values):
    """Build an rcl_interfaces Parameter of ParameterType ``kind`` with the given values."""
    return Parameter(name=name, value=ParameterValue(type=kind, **values))


PAPER = {'target_altitude': 35000.0, 'initial_speed': 960.0, 'horizon': 40.0}
DOUBLE, INTEGER = ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER
STRING, BOOL = ParameterType.PARAMETER_STRING, ParameterType.PARAMETER_BOOL

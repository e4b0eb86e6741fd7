"""The managed planner (``climb_planner_lifecycle_node``) through lifecycle_msgs services.

What ``ros2 lifecycle set`` and nav2's lifecycle_manager call: ~/change_state
and ~/get_state, here with rclpy clients. The node runs as its own process;
every wait blocks on an answer or on the node's own lines.
"""

import signal
import subprocess
import time

from climb_planner import solve_climb
from climb_planner.precompile import KERNELS
from climb_planner.ros import messages
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from nav_msgs.msg import Path
import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosnode import DOUBLE, lifecycle_command, PAPER, PlannerProcess, RecordingClient
from rosnode import raw_parameter, tool_command
from std_msgs.msg import Float64MultiArray
from test_lifecycle import FAULTS, processes_with


class Managed:
    """A managed planner process and a test node that drives its lifecycle."""

    def __init__(self, *ros_args, env=None):
        self.process = PlannerProcess(*ros_args, program=lifecycle_command(), env=env)
        self.tester = RecordingClient()
        node = self.tester.node
        self.get = node.create_client(GetState, '/climb_planner/get_state')
        self.change = node.create_client(ChangeState, '/climb_planner/change_state')
        assert self.get.wait_for_service(timeout_sec=60.0), self.process.output()
        # The parameter services answer from the start, before any transition.
        assert self.tester.parameters.wait_for_services(timeout_sec=60.0)

    def state(self):
        return self.tester.wait(self.get.call_async(GetState.Request())).current_state.label

    def transition(self, label):
        request = ChangeState.Request(transition=Transition(label=label))
        return self.tester.wait(self.change.call_async(request), timeout=300.0).success

    def close(self):
        self.process.stop()
        self.tester.close()


@pytest.fixture
def managed(ros):
    planner = Managed()
    yield planner
    planner.close()


def test_a_plan_is_served_in_the_active_state_only(managed):
    tester = managed.tester
    assert managed.state() == 'unconfigured'
    assert tester.get_parameter('nodes').integer_value == 10000
    assert managed.transition('configure') and managed.state() == 'inactive'
    assert tester.client.wait_for_service(timeout_sec=30.0)
    # Every message on the topics, from a queue that keeps them all, matched with the
    # node's writers before the refused request: a message for it arrives before plan 1's.
    received = {'trajectory': [], 'path': []}
    kept = QoSProfile(depth=100, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
    readers = [tester.node.create_subscription(kind, f'/climb_planner/{name}',
                                               received[name].append, kept)
               for kind, name in ((Float64MultiArray, 'trajectory'), (Path, 'path'))]
    assert tester.spin_until(lambda: all(r.get_publisher_count() for r in readers))
    refused = tester.plan(PAPER)
    assert not refused.successful and 'planner is inactive' in refused.reason
    assert managed.transition('activate') and managed.state() == 'active'
    assert managed.process.wait_for_output('ready: /climb_planner/plan')
    result = tester.plan(PAPER)
    assert result.successful, result.reason
    number = int(messages.parse_reason(result.reason)['plan'])
    assert tester.spin_until(lambda: any(messages.trajectory_plan(m) == number
                                         for m in tester.trajectories))
    trajectory = next(m for m in tester.trajectories if messages.trajectory_plan(m) == number)
    published = messages.solution_from_messages(result.reason, trajectory)
    np.testing.assert_array_equal(published.gamma, solve_climb(**PAPER).gamma)
    # Nothing was published for the refused request: once plan 1's messages are here, they
    # are all there is.
    assert tester.spin_until(lambda: any(messages.trajectory_plan(m) == number
                                         for m in received['trajectory']) and received['path'])
    assert [messages.trajectory_plan(m) for m in received['trajectory']] == [number]
    assert len(received['path']) == 1
    assert number == 1
    assert managed.transition('deactivate') and managed.state() == 'inactive'
    assert 'planner is inactive' in tester.plan(PAPER).reason
    assert managed.transition('cleanup') and managed.state() == 'unconfigured'
    assert 'planner is unconfigured' in tester.plan(PAPER).reason
    # Configured and active again: it plans again (the kernels are ready already).
    assert managed.transition('configure') and managed.transition('activate')
    again = tester.plan(PAPER)
    assert again.successful and messages.parse_reason(again.reason)['plan'] == '2'
    assert managed.transition('shutdown') and managed.state() == 'finalized'
    assert 'planner is finalized' in tester.plan(PAPER).reason
    status, _, err = managed.process.signal(signal.SIGTERM)
    assert status == 0 and 'Traceback' not in err and 'exception' not in err, err


def test_a_transition_that_does_not_exist_is_refused(managed):
    assert not managed.transition('activate')       # unconfigured: no activate
    assert managed.state() == 'unconfigured'
    # A call meanwhile finds no ~/plan (made in configure) and says why, from ~/get_state.
    called = subprocess.run(tool_command() + ['call', '--target-altitude', '35000',
                                              '--initial-speed', '960', '--horizon', '40',
                                              '--timeout', '3'],
                            capture_output=True, text=True, timeout=120)
    assert called.returncode == 3, called
    assert ('not available after 3 s; /climb_planner is a managed (lifecycle) node in state '
            'unconfigured') in called.stderr, called.stderr


def test_a_refused_start_up_value_fails_configure_until_it_is_set(ros):
    planner = Managed('-p', 'tolerance:=-1.0')
    try:
        assert planner.state() == 'unconfigured'
        assert planner.process.wait_for_output('parameter tolerance: tolerance must be > 0')
        assert not planner.transition('configure') and planner.state() == 'unconfigured'
        _, err = planner.process.output()
        assert 'configure failed: parameter tolerance' in err, err
        # The default stands meanwhile; a good value lifts the refusal.
        assert planner.tester.get_parameter('tolerance').double_value == 1e-10
        assert planner.tester.set_parameter(raw_parameter('tolerance', DOUBLE,
                                                          double_value=1e-9)).successful
        assert planner.transition('configure') and planner.state() == 'inactive'
    finally:
        planner.close()


@pytest.mark.parametrize('steps, number', [
    ((), signal.SIGINT),
    (('configure',), signal.SIGTERM),
    (('configure', 'activate'), signal.SIGINT),
    (('configure', 'activate'), signal.SIGTERM),
    (('configure', 'activate', 'shutdown'), signal.SIGINT),
])
def test_a_stop_in_any_state_exits_0(ros, steps, number):
    planner = Managed()
    try:
        for step in steps:
            assert planner.transition(step), step
        if 'activate' in steps and 'shutdown' not in steps:
            assert planner.tester.plan(PAPER).successful
        status, out, err = planner.process.signal(number)
        assert status == 0 and 'Traceback' not in err and 'exception' not in err, err
    finally:
        planner.close()


def test_a_stop_while_configure_compiles_ends_the_process(ros, tmp_path):
    """While ``configure`` compiles into an empty cache: get_state answers; SIGTERM: exit 0."""
    cache = str(tmp_path / 'cache')
    planner = Managed(env={'NUMBA_CACHE_DIR': cache})     # empty: wins over a built cache
    try:
        planner.change.call_async(ChangeState.Request(transition=Transition(label='configure')))
        # The compiling helper is up: it has the node's cache in its environment too.
        deadline = time.monotonic() + 60.0
        while len(processes_with(cache)) < 2:
            assert time.monotonic() < deadline and planner.process.process.poll() is None
            time.sleep(0.01)
        # ~/get_state (ros2 lifecycle get) answers meanwhile, from a group of its own.
        assert planner.state() == 'configuring'
        status, out, err = planner.process.signal(signal.SIGTERM)
        assert status == 0 and not any(fault in out + err for fault in FAULTS), err
        assert ': configured:' not in err     # it ended inside configure
        assert f'compiling {len(KERNELS)} kernels into {cache}' in err   # said first, at INFO
        deadline = time.monotonic() + 10.0
        while processes_with(cache) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert processes_with(cache) == []
    finally:
        planner.close()

"""Hostile requests, hostile parameters and faults, against the node over Fast DDS."""

import os
import signal
import subprocess
import sys

from climb_planner.client import plan_request
from climb_planner.ros import messages
from hypothesis import given, HealthCheck, settings, strategies as st
import pytest
from rcl_interfaces.msg import Parameter
from rcl_interfaces.srv import SetParametersAtomically
import rclpy
from rosnode import DOUBLE, INTEGER, matches, PAPER, PlannerProcess, raw_parameter
from rosnode import running_planner
from strategies import plan_requests, request_problems, text, values

FUZZ = settings(max_examples=80, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])


@pytest.fixture
def planner(ros):
    with running_planner() as running:
        yield running


def assert_published_only_successes(client, reasons):
    """Every trajectory received matches a successful reason; at most one per success.

    A marker plan sent last is waited for: its trajectory comes after every
    earlier one (one publisher, a reliable topic), so all have arrived by then.
    """
    marker = client.plan({**PAPER, 'nodes': 123})
    assert marker.successful, marker.reason
    assert client.spin_until(lambda: client.trajectories and matches(
        marker.reason, client.trajectories[-1]))
    earlier = client.trajectories[:-1]
    for trajectory in earlier:
        assert any(matches(reason, trajectory) for reason in reasons)
    assert len(earlier) <= len(reasons)


def test_fuzzed_requests_are_all_answered_and_nothing_invalid_is_published(planner):
    process, client = planner
    successes = []

    @FUZZ
    @given(plan_requests())
    def check(parameters):
        result = client.plan(parameters=parameters, timeout=60)
        problems = request_problems(parameters)
        assert result.reason and '\n' not in result.reason
        if problems:
            assert not result.successful
            assert result.reason.startswith('invalid request: ')
            assert problems[0] in result.reason, (problems, result.reason)
        elif result.successful:
            successes.append(result.reason)
        else:
            assert result.reason.startswith('plan failed ('), result.reason
    check()
    assert process.process.poll() is None, 'the node died'
    assert_published_only_successes(client, successes)
    assert client.plan(PAPER).successful           # and it still plans


DECLARED = ['nodes', 'tolerance', 'residual_tolerance', 'max_iterations', 'initial_altitude',
            'initial_x', 'scheme', 'frame_id', 'path_max_poses', 'warm_start', 'aircraft.mass',
            'aircraft.wing_area', 'aircraft.gravity', 'aircraft.density_scale_height',
            'aircraft.lift_a0', 'aircraft.thrust_angle']


def test_fuzzed_parameter_sets_keep_old_values_when_refused(planner):
    process, client = planner

    @FUZZ
    @given(st.one_of(st.sampled_from(DECLARED), text(max_size=15)), values())
    def check(name, value):
        before = client.wait(client.parameters.get_parameters([name])).values
        result = client.set_parameter(Parameter(name=name, value=value))
        after = client.wait(client.parameters.get_parameters([name])).values
        if result.successful and name not in DECLARED:
            # rclpy's own rule: unsetting a name that is not declared changes nothing.
            assert value.type == 0 and after == before      # 0: PARAMETER_NOT_SET
        elif result.successful:
            assert value.type != 0                          # the node's own: never unset
            if value.type == INTEGER and before[0].type == DOUBLE:
                # An integer for a double parameter is taken as that double.
                assert (after[0].type, after[0].double_value) == (DOUBLE, value.integer_value)
            else:
                assert after[0] == value
            # Put it back so the next example starts from a working node.
            assert client.set_parameter(Parameter(name=name, value=before[0])).successful
        else:
            assert result.reason
            assert after == before
    check()
    assert process.process.poll() is None, 'the node died'
    assert client.plan(PAPER).successful


CLIENT_SCRIPT = """
import sys, time, rclpy
sys.path.insert(0, {test!r})
from climb_planner.client import plan_request
from rcl_interfaces.srv import SetParametersAtomically
rclpy.init()
node = rclpy.create_node('doomed_client')
client = node.create_client(SetParametersAtomically, '/climb_planner/plan')
client.wait_for_service(timeout_sec=30)
client.call_async(plan_request({inputs!r}))
rclpy.spin_once(node, timeout_sec=0.2)
print('sent', flush=True)
time.sleep(60)
"""


def test_client_killed_mid_call_does_not_hurt_the_node(planner):
    process, client = planner
    script = CLIENT_SCRIPT.format(test=os.path.dirname(__file__),
                                  inputs={**PAPER, 'nodes': 1_000_000})
    doomed = subprocess.Popen([sys.executable, '-c', script], stdout=subprocess.PIPE, text=True)
    assert doomed.stdout.readline().strip() == 'sent'
    doomed.send_signal(signal.SIGKILL)
    doomed.wait()
    result = client.plan({**PAPER, 'nodes': 500}, timeout=60)
    assert result.successful, result.reason
    assert process.process.poll() is None


def test_client_that_never_reads_its_response(planner):
    process, client = planner
    deaf = rclpy.create_node('deaf_client')
    deaf_client = deaf.create_client(SetParametersAtomically, '/climb_planner/plan')
    assert deaf_client.wait_for_service(timeout_sec=30)
    for _ in range(5):
        deaf_client.call_async(plan_request({**PAPER, 'nodes': 500}))   # never spun
    result = client.plan({**PAPER, 'nodes': 600}, timeout=60)
    deaf.destroy_node()
    assert result.successful and messages.parse_reason(result.reason)['nodes'] == '600'
    assert client.plan({**PAPER, 'nodes': 700}).successful
    assert process.process.poll() is None


def test_parameter_changes_racing_with_plans(planner):
    _, client = planner
    plans, sets = [], []
    for round_ in range(4):      # rounds of 5: rclpy's parameter client keeps 10 responses
        for i in range(5):
            plans.append(client.call_async(plan_request(PAPER)))
            sets.append(client.parameters.set_parameters(
                [raw_parameter('nodes', INTEGER, integer_value=500 + 200 * (i % 2))]))
        assert client.spin_until(lambda: all(f.done() for f in plans + sets), timeout=120)
    assert all(f.result().results[0].successful for f in sets)
    reasons = [f.result().result.reason for f in plans]
    assert all(f.result().result.successful for f in plans), reasons
    # Each plan used one whole value of `nodes`, the one in force when it started.
    assert {messages.parse_reason(r)['nodes'] for r in reasons} <= {'10000', '500', '700'}
    numbers = [int(messages.parse_reason(r)['plan']) for r in reasons]
    assert numbers == sorted(numbers) and len(set(numbers)) == len(numbers)
    assert_published_only_successes(client, reasons)
    final = client.get_parameter('nodes').integer_value
    assert final == 500                                      # the last value set


def test_restart_under_load(planner):
    process, client = planner
    assert client.plan(PAPER).successful
    process.process.send_signal(signal.SIGKILL)
    process.process.wait()
    # While the node is down: a call times out cleanly, no exception, no answer.
    pending = client.call_async(plan_request(PAPER))
    assert not client.spin_until(pending.done, timeout=2.0)
    client.node.destroy_client(client.client)
    client.client = client.plan_client()
    restarted = PlannerProcess()
    try:
        client.wait_for_planner()
        client.subscribe()
        # The dead node's endpoints linger in discovery until their lease ends, so
        # a request can go to it and be lost: a client retries after a timeout.
        # Attempt k asks for 900 + k nodes, so each trajectory tells its request.
        for attempt in range(10):
            future = client.call_async(plan_request({**PAPER, 'nodes': 900 + attempt}))
            if client.spin_until(future.done, timeout=3.0):
                break
        result = future.result().result
        assert result.successful, result.reason
        assert client.spin_until(lambda: any(matches(result.reason, m)
                                             for m in client.trajectories))
        # Nothing of the dead node's (its latched plan had 10001 samples) arrived:
        # the new node publishes only what it planned.
        samples = {m.layout.dim[1].size for m in client.trajectories}
        assert samples <= {901 + k for k in range(attempt + 1)}, samples
    finally:
        restarted.stop()


def test_oversized_plan_is_refused_before_solving(planner):
    _, client = planner
    result = client.plan({**PAPER, 'nodes': 1_000_001})
    assert result.reason == 'invalid request: nodes must be in [2, 1000000], got 1000001'
    assert client.set_parameter(raw_parameter('nodes', INTEGER,
                                              integer_value=1_000_001)).successful is False
    assert client.set_parameter(raw_parameter('tolerance', DOUBLE,
                                              double_value=0.0)).successful is False


def test_a_burst_over_dds_is_answered_in_full_and_in_order(planner):
    """40 plans in flight at once to the node's own process (the ROS default keeps 10)."""
    _, client = planner
    futures = [client.call_async(plan_request({**PAPER, 'nodes': 200 + i})) for i in range(40)]
    assert client.spin_until(lambda: all(f.done() for f in futures), timeout=300)
    fields = [messages.parse_reason(f.result().result.reason) for f in futures]
    assert [int(f['nodes']) for f in fields] == [200 + i for i in range(40)]
    numbers = [int(f['plan']) for f in fields]
    assert numbers == sorted(numbers) and len(set(numbers)) == 40

"""The node's executor in this process, its solver held on a test-only event.

With every solve blocked until the test releases it, what must answer while a
plan runs (the parameter services) and what must queue (further plans, a burst
of them well past the ROS default queue of 10) is decided by the node's
structure alone, not by how fast this machine solves: no timing in here.
"""

import contextlib
import threading
import tracemalloc

from climb_planner.client import plan_request
from climb_planner.ros import messages, node as node_module, run
from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
import pytest
from rclpy.clock import Clock, ClockType
import references
from rosnode import PAPER, RecordingClient

NAMESPACE = '/held'


@contextlib.contextmanager
def holding(monkeypatch, module, name, namespace):
    """Serve a planner by ``run.serve`` in a thread, ``module.name`` held on an event.

    Yields (client, planner, started, release): ``started`` is set when the
    held function is called; it returns only after ``release``.
    """
    started, release = threading.Event(), threading.Event()
    function = getattr(module, name)

    def held(*args, **kwargs):
        started.set()
        assert release.wait(120), 'the test never released the call'
        return function(*args, **kwargs)

    monkeypatch.setattr(module, name, held)
    planner = node_module.ClimbPlannerNode(namespace=namespace)
    planner.make_ready()
    stop = threading.Event()
    outcome = []
    server = threading.Thread(target=lambda: outcome.append(run.serve(planner, stop)))
    server.start()
    client = RecordingClient(planner=f'{namespace}/climb_planner')
    try:
        client.wait_for_planner()
        yield client, planner, started, release
    finally:
        release.set()
        client.close()
        stop.set()
        server.join()
        planner.destroy_node()
    assert outcome == [(0, True)]       # stopped cleanly, nothing left running


@pytest.fixture
def held_planner(ros, monkeypatch):
    """Serve a planner whose every solve waits for ``release`` (``holding``)."""
    with holding(monkeypatch, node_module, 'solve_climb', NAMESPACE) as held:
        yield held


def test_parameter_services_answer_while_a_plan_runs(held_planner):
    client, _, started, release = held_planner
    plan = client.call_async(plan_request({**PAPER, 'nodes': 500}))
    assert client.spin_until(started.is_set, timeout=60)
    answer = client.parameters.get_parameters(['nodes'])
    assert client.spin_until(answer.done, timeout=60), 'get_parameters waited for the plan'
    assert answer.result().values[0].integer_value == 10000
    assert not plan.done()                      # the solve is still held
    release.set()
    assert client.wait(plan).result.successful


def test_a_map_holds_up_neither_plans_nor_parameters(ros, monkeypatch):
    """~/envelope runs in a group of its own.

    While a map is held, ~/plan and the parameter services answer.
    """
    from climb_planner.ros import feasibility
    from rcl_interfaces.srv import SetParametersAtomically
    with holding(monkeypatch, feasibility, 'envelope', '/mapping') as held:
        client, _, started, release = held
        maps = client.node.create_client(SetParametersAtomically, '/mapping/climb_planner/'
                                         'envelope', qos_profile=node_module.REQUESTS)
        assert maps.wait_for_service(timeout_sec=30)
        mapping = maps.call_async(plan_request({'speeds': [900.0], 'horizons': [40.0]}))
        assert client.spin_until(started.is_set, timeout=60)
        assert client.plan(PAPER).successful
        answer = client.parameters.get_parameters(['nodes'])
        assert client.spin_until(answer.done, timeout=60)
        assert not mapping.done()                       # the map is still held
        release.set()
        assert client.wait(mapping).result.successful


def test_a_burst_of_requests_is_queued_and_answered_in_order(held_planner):
    """60 plans in flight at once (the ROS default request queue keeps 10)."""
    client, _, started, release = held_planner
    futures = [client.call_async(plan_request({**PAPER, 'nodes': 300 + i})) for i in range(60)]
    assert client.spin_until(started.is_set, timeout=60)
    release.set()
    assert client.spin_until(lambda: all(f.done() for f in futures), timeout=300)
    reasons = [f.result().result.reason for f in futures]
    assert all(f.result().result.successful for f in futures), reasons
    fields = [messages.parse_reason(reason) for reason in reasons]
    assert [int(f['nodes']) for f in fields] == [300 + i for i in range(60)]
    assert [int(f['plan']) for f in fields] == list(range(1, 61))


def test_stopping_refuses_plans_that_have_not_started(held_planner):
    """After ``close`` a queued request is answered 'shutting down', not planned."""
    client, planner, started, release = held_planner
    first = client.call_async(plan_request({**PAPER, 'nodes': 500}))
    assert client.spin_until(started.is_set, timeout=60)
    closing = threading.Thread(target=planner.close, args=(60,))
    closing.start()
    assert client.spin_until(lambda: planner._closing, timeout=60)     # close() began
    second = client.call_async(plan_request({**PAPER, 'nodes': 600}))
    release.set()
    assert client.wait(first).result.successful
    closing.join()
    assert client.wait(second).result.reason == 'node is shutting down'


def test_an_internal_error_is_answered_reported_and_survived(held_planner, monkeypatch):
    client, _, _, release = held_planner
    release.set()
    solve = node_module.solve_climb
    failures = [RuntimeError('boom')]

    def fails_once(**kwargs):
        if failures:
            raise failures.pop()
        return solve(**kwargs)

    monkeypatch.setattr(node_module, 'solve_climb', fails_once)
    client.subscribe()
    result = client.plan({**PAPER, 'nodes': 500})
    assert not result.successful and result.reason == 'internal error: RuntimeError: boom'
    # The record of the request that met it: its settings, no solution.
    status, values = client.health(lambda v: v.get('nodes') == '500' and 'status' not in v)
    assert status.level == DiagnosticStatus.ERROR and status.message == result.reason
    assert client.plan({**PAPER, 'nodes': 500}).successful
    assert client.health(lambda v: v['plans served'] == '1')[0].level == DiagnosticStatus.OK


def test_the_executor_keeps_nothing_per_wake(ros):
    """Thousands of executor wakes (a 1 kHz timer) leave no memory behind in rclpy.

    ``spin_until_future_complete`` on a future that stays pending (rclpy 7.1)
    adds a done-callback to it at every wake: ~140 bytes a wake, for a node's
    whole life. Measured with tracemalloc over what rclpy's own files allocate,
    but for the planner's own callbacks (its 1 Hz /diagnostics: what rclpy
    holds of a published message object is bounded, 30-80 kB whatever the
    count, and the soak benchmark measures the node whole). The control: the
    next 1500 wakes of the same executor, each adding a done-callback to a
    pending future as that bug did. Every snapshot is taken with the timer's
    callback held, so no wake is half done in it.
    """
    from rclpy.task import Future
    planner = node_module.ClimbPlannerNode(namespace='/wakes')
    planner.make_ready()
    marks = (300, 1800, 3300)
    wakes, pending = [0], Future()
    reached = {mark: threading.Event() for mark in marks}
    resume = {mark: threading.Event() for mark in marks}

    def tick():
        wakes[0] += 1
        if wakes[0] > marks[1]:
            pending.add_done_callback(lambda future: None)      # the control: the bug's leak
        if wakes[0] in reached:
            reached[wakes[0]].set()
            resume[wakes[0]].wait(120)

    planner.create_timer(0.001, tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
    stop = threading.Event()
    tracemalloc.start(32)                # frames enough to tell whose callback allocated
    server = threading.Thread(target=run.serve, args=(planner, stop))
    server.start()
    snapshots = []
    try:
        for mark in marks:
            assert reached[mark].wait(120)
            snapshots.append(tracemalloc.take_snapshot())
            resume[mark].set()
    finally:
        for event in resume.values():
            event.set()
        stop.set()
        server.join()
        tracemalloc.stop()
        planner.destroy_node()
    rclpy_files = [tracemalloc.Filter(True, '*/rclpy/*', all_frames=True),
                   tracemalloc.Filter(False, '*/climb_planner/ros/node.py', all_frames=True)]
    before, after, leaked = (snapshot.filter_traces(rclpy_files) for snapshot in snapshots)
    growth = sum(stat.size_diff for stat in after.compare_to(before, 'filename'))
    control = sum(stat.size_diff for stat in leaked.compare_to(after, 'filename'))
    assert control >= 1500 * 100, f'the control kept {control} bytes over 1500 wakes'
    assert growth < control / 10, f'{growth} bytes kept over 1500 wakes; the leak kept {control}'


def test_refusal_warnings_are_throttled_and_count_the_rest(monkeypatch):
    """At most one WARN a REFUSAL_LOG_PERIOD; the next one says how many came between."""
    clock = [100.0]
    monkeypatch.setattr(node_module.time, 'monotonic', lambda: clock[0])
    lines = []

    class Logger:
        def warning(self, text):
            lines.append(('WARN', text))

        def debug(self, text):
            lines.append(('DEBUG', text))
    log = node_module._RefusalLog(Logger())
    for k in range(5):
        log(f'refused {k}')
        clock[0] += 0.1
    clock[0] += node_module.REFUSAL_LOG_PERIOD
    log('refused 5')
    assert [line for line in lines if line[0] == 'WARN'] == [
        ('WARN', 'refused 0'), ('WARN', 'refused 5 (4 more refused since the last warning)')]
    assert [text for level, text in lines if level == 'DEBUG'] == [
        f'refused {k}' for k in range(1, 5)]


def test_bytes_an_rmw_would_not_read_fall_back_to_message_objects(ros, monkeypatch):
    """Forced: every topic's bytes 'mismatch'; the node warns and publishes message objects."""
    monkeypatch.setattr(node_module.diagnostics, 'cdr_mismatches',
                        lambda: ['~/trajectory', '~/path'])
    planner = node_module.ClimbPlannerNode(namespace='/objects')
    planner.make_ready()
    stop = threading.Event()
    server = threading.Thread(target=run.serve, args=(planner, stop))
    server.start()
    client = RecordingClient(planner='/objects/climb_planner')
    try:
        client.wait_for_planner()
        result = client.plan({**PAPER, 'nodes': 500})
        assert result.successful, result.reason
        assert client.spin_until(lambda: client.trajectories and client.paths)
        _, values = client.health(lambda v: v.get('nodes') == '500')
    finally:
        client.close()
        stop.set()
        server.join()
        planner.destroy_node()
    local = node_module.solve_climb(**PAPER, nodes=500)
    arrays = messages.trajectory_arrays(client.trajectories[-1])
    for name in ('t', 'h', 'gamma', 'V', 'x'):
        np.testing.assert_array_equal(arrays[name], getattr(local, name))
    path = client.paths[-1]
    expected = references.path_message(local.t, local.h, local.gamma, local.x, path.header.stamp,
                                       'map', 500)
    assert path == expected
    assert values['messages'].startswith('message objects (~/trajectory, ~/path')

"""The node's executor in this process, its solver held on a test-only event.

With every solve blocked until the test releases it, what must answer while a
plan runs (the parameter services) and what must queue (further plans, a burst
of them well past the ROS default queue of 10) is decided by the node's
structure alone, not by how fast this machine solves: no timing in here.
"""

import threading

from climb_planner import messages, node as node_module
from climb_planner.client import plan_request
from diagnostic_msgs.msg import DiagnosticStatus
import pytest
from rosnode import PAPER, PlannerClient

NAMESPACE = '/held'


@pytest.fixture
def held_planner(ros, monkeypatch):
    """Serve a planner by ``node.serve`` in a thread; yield (client, planner, started, release).

    ``started`` is set when a solve begins; no solve returns before ``release``.
    """
    started, release = threading.Event(), threading.Event()
    solve = node_module.solve_climb

    def held_solve(**kwargs):
        started.set()
        assert release.wait(120), 'the test never released the solve'
        return solve(**kwargs)

    monkeypatch.setattr(node_module, 'solve_climb', held_solve)
    planner = node_module.ClimbPlannerNode(namespace=NAMESPACE)
    planner.open()
    stop = threading.Event()
    outcome = []
    server = threading.Thread(target=lambda: outcome.append(node_module.serve(planner, stop)))
    server.start()
    client = PlannerClient(planner=f'{NAMESPACE}/climb_planner')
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
    assert client.spin_until(lambda: planner.stopping, timeout=60)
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

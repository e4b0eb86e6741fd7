"""PlannerClient inside a process that owns rclpy: the app's node, its executor, its context.

The planner runs as its own process; this test process is the application:
rclpy is initialised once for the module (``ros``), the client lives on the
app's node, and after every call the context is still the app's, usable.
"""

import math
import threading

from climb_planner import envelope, reachable_band, solve_climb
from climb_planner.client import BlockingCallError, CallError, PlannerClient
import numpy as np
import pytest
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rosnode import PAPER, PlannerProcess
from std_msgs.msg import String

FIELDS = ('t', 'h', 'gamma', 'V', 'x')


@pytest.fixture(scope='module')
def planner(ros):
    process = PlannerProcess()
    yield process
    process.stop()


@pytest.fixture
def app(planner):
    """Yield the application's node, in no executor."""
    node = rclpy.create_node('climb_app')
    yield node
    node.destroy_node()
    assert rclpy.ok()               # nothing shut the app's context down


def same_plan(result, expected):
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(result, name), getattr(expected, name))
    for name in ('converged', 'status', 'message', 'iterations', 'residual', 'update',
                 'error_estimate', 'nodes', 'scheme', 'climb', 'other_climb_gamma0',
                 'highest_reachable', 'warm_start', 'coarse_iterations'):
        assert getattr(result, name) == getattr(expected, name), name


def test_plan_spins_a_node_in_no_executor_and_leaves_the_context_usable(app):
    client = PlannerClient(app)
    assert client.wait_for_planner(timeout=120.0)
    result = client.plan(**PAPER, timeout=60.0)
    same_plan(result, solve_climb(**PAPER))
    steep = client.plan(**PAPER, climb='steep', nodes=2000)
    same_plan(steep, solve_climb(**PAPER, climb='steep', nodes=2000))
    # Shot onto the root on its own grid (Newton from the ladder stalls there).
    slow = {'target_altitude': 6267.3, 'initial_speed': 300.0, 'horizon': 120.0}
    same_plan(client.plan(**slow), solve_climb(**slow))
    assert app.executor is None     # the client's own executor is gone again
    # The app goes on with its node and context.
    publisher = app.create_publisher(String, 'still_mine', 1)
    publisher.publish(String(data='ok'))
    client.destroy()


def test_plans_in_flight_together_each_get_their_own_trajectory(app):
    executor = MultiThreadedExecutor(num_threads=2)
    executor.add_node(app)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        client = PlannerClient(app)
        assert client.wait_for_planner(timeout=120.0)
        targets = [33000.0, 34000.0, 35000.0, 36000.0]
        futures = [client.plan_async(target, 960.0, 40.0, nodes=3000) for target in targets]
        done = threading.Event()
        remaining = [len(futures)]

        def count(_):
            remaining[0] -= 1
            if remaining[0] == 0:
                done.set()
        for future in futures:
            future.add_done_callback(count)
        assert done.wait(timeout=120.0)
        for target, future in zip(targets, futures):
            same_plan(future.result(), solve_climb(target, 960.0, 40.0, nodes=3000))
        # Nothing is kept once its plans are answered, nor for another client's plans.
        other = PlannerClient(app)
        assert other.wait_for_planner(timeout=120.0)
        other.plan(**PAPER, nodes=2000)
        assert not client._received and not client._waiting and not other._received
        other.destroy()
        # The blocking calls wait for the app's executor instead of spinning the node.
        band = client.reach(960.0, horizon=40.0)['band']
        expected = reachable_band(960.0, 40.0)
        assert band['highest'] == expected.highest and band['gamma0'] == expected.gamma0
        speeds, horizons, highest = client.envelope([800.0, 960.0], [30.0, 40.0, 50.0])
        reference = envelope([800.0, 960.0], [30.0, 40.0, 50.0])
        assert (speeds, horizons) == ([800.0, 960.0], [30.0, 40.0, 50.0])
        np.testing.assert_array_equal(np.array(highest), reference.highest)
        assert client._maps is None         # maps are kept only while one is asked for
        client.destroy()
    finally:
        executor.shutdown()
        spinner.join(timeout=10.0)
        executor.remove_node(app)


def test_an_invalid_request_raises_what_solve_climb_raises(app):
    client = PlannerClient(app)
    with pytest.raises(ValueError) as local:
        solve_climb(**{**PAPER, 'initial_speed': -960.0})
    with pytest.raises(ValueError) as raised:
        client.plan(**{**PAPER, 'initial_speed': -960.0}, timeout=60.0)
    assert str(raised.value) == str(local.value) == 'initial_speed must be > 0, got -960.0'
    with pytest.raises(ValueError, match=r'missing required field\(s\): horizon \[s\]'):
        client.plan(**{**PAPER, 'horizon': None})
    client.destroy()


@pytest.mark.parametrize('fields', [{'target_altitude': 90000.0},
                                    {'max_iterations': 1, 'tolerance': 1e-300, 'nodes': 500}])
def test_a_failed_plan_comes_back_as_solve_climb_gives_it(app, fields):
    client = PlannerClient(app)
    failed = client.plan(**{**PAPER, **fields}, timeout=60.0)
    local = solve_climb(**{**PAPER, **fields})
    assert not failed.converged and not local.converged
    for name in ('status', 'message', 'iterations', 'nodes', 'scheme', 'climb',
                 'highest_reachable'):
        assert getattr(failed, name) == getattr(local, name), name
    for name in ('residual', 'update', 'error_estimate'):
        assert repr(getattr(failed, name)) == repr(float(getattr(local, name))), name
    assert failed.horizon == PAPER['horizon'] and math.isfinite(failed.solve_time_s)
    assert all(len(getattr(failed, name)) == 0 for name in FIELDS)   # only plans are published
    client.destroy()


@pytest.mark.parametrize('kind, shared', [('multi', False), ('single', False), ('multi', True)])
def test_a_blocking_call_from_a_callback_works_or_says_why_at_once(app, kind, shared):
    """A timer of the app's node plans: MultiThreadedExecutor, the client's own group: works.

    With a SingleThreadedExecutor, or the client's entities in the timer's own
    mutually exclusive group, nothing could deliver the answer: the call
    raises BlockingCallError (a wait to the timeout would be a CallError).
    """
    group = MutuallyExclusiveCallbackGroup()
    client = PlannerClient(app, callback_group=group if shared else None)
    outcome, done = [], threading.Event()

    def tick():
        timer.cancel()
        try:
            outcome.append(client.plan(**PAPER, nodes=2000, timeout=60.0))
        except Exception as error:      # the outcome under test
            outcome.append(error)
        done.set()
    timer = app.create_timer(0.01, tick, callback_group=group if shared else None)
    executor = MultiThreadedExecutor(num_threads=2) if kind == 'multi' else \
        SingleThreadedExecutor()
    executor.add_node(app)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        assert done.wait(timeout=120.0)
    finally:
        executor.shutdown()
        spinner.join(timeout=10.0)
        app.destroy_timer(timer)
        client.destroy()
    if kind == 'multi' and not shared:
        same_plan(outcome[0], solve_climb(**PAPER, nodes=2000))
    else:
        assert isinstance(outcome[0], BlockingCallError), outcome
        assert 'plan_async' in str(outcome[0]) and ('SingleThreadedExecutor' in str(outcome[0])
                                                    if kind == 'single' else
                                                    'callback group' in str(outcome[0]))


def test_probes_are_quiet_on_every_service(app, planner):
    client = PlannerClient(app)
    assert client.wait_for_planner(timeout=120.0)
    client.reach(960.0, horizon=40.0)
    client.envelope([900.0, 960.0], [40.0])
    client.destroy()
    _, err = planner.output()
    for probed in ('target_altitude [ft], initial_speed', 'initial_speed [ft/s]', 'speeds'):
        assert f'missing required field(s): {probed}' not in err, err


def test_no_planner_is_a_call_error_in_time(app):
    client = PlannerClient(app, planner='/nobody_here')
    with pytest.raises(CallError, match='not available'):
        client.plan(**PAPER, timeout=1.0)

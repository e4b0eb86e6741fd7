"""~/reach, ~/envelope and the climb field, end to end over Fast DDS on loopback."""

import math

from climb_planner import envelope, reachable_band, shortest_horizon
from climb_planner import solve_climb
from climb_planner.client import plan_request
from climb_planner.ros import feasibility, messages
from climb_planner.ros.node import LATCHED, REQUESTS
import pytest
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
import references
from rosnode import DOUBLE, PAPER, raw_parameter, running_planner, STRING
from std_msgs.msg import Float64MultiArray


@pytest.fixture(scope='module')
def planner(ros):
    with running_planner() as (process, tester):
        tester.maps = []
        # LATCHED, but keeping every map: none is dropped for a later one before it is read.
        maps = tester.node.create_subscription(Float64MultiArray, '/climb_planner/envelope',
                                               tester.maps.append, KEPT)
        assert tester.spin_until(lambda: maps.get_publisher_count() > 0)     # matched
        tester.questions = {name: tester.node.create_client(
            SetParametersAtomically, f'/climb_planner/{name}', qos_profile=REQUESTS)
            for name in ('reach', 'envelope')}
        for client in tester.questions.values():
            assert client.wait_for_service(timeout_sec=30.0)
        yield process, tester


KEPT = QoSProfile(depth=100, history=LATCHED.history, reliability=LATCHED.reliability,
                  durability=LATCHED.durability)


def ask(tester, name, inputs=None, parameters=None):
    request = plan_request(inputs) if parameters is None else \
        SetParametersAtomically.Request(parameters=parameters)
    return tester.wait(tester.questions[name].call_async(request), 60.0).result


def test_reach_answers_the_band_and_the_shortest_horizon(planner):
    _, tester = planner
    result = ask(tester, 'reach', {'initial_speed': 960.0, 'horizon': 40.0,
                                   'target_altitude': 35000.0})
    assert result.successful, result.reason
    answer = feasibility.parse_reach(result.reason)
    band, soonest = reachable_band(960.0, 40.0), shortest_horizon(35000.0, 960.0)
    assert answer['band'] == {'horizon': 40.0, 'highest': band.highest, 'gamma0': band.gamma0,
                              'lowest': band.lowest, 'lowest_gamma0': band.lowest_gamma0,
                              'error': band.error}
    assert answer['shortest'] == {'target_altitude': 35000.0, 'horizon': soonest.horizon,
                                  'gamma0': soonest.gamma0, 'limit': soonest.limit}
    truth, _ = references.highest(lambda g0: references.continuous_final_state(
        g0, 0.0, 960.0, 0.0, 40.0)[0])
    assert abs(answer['band']['highest'] - truth) <= 1e-6 * (1.0 + truth)


def test_reach_takes_the_nodes_initial_altitude(planner):
    _, tester = planner
    assert tester.set_parameter(Parameter('initial_altitude', value=5000.0).to_parameter_msg()
                                ).successful
    try:
        answer = feasibility.parse_reach(ask(tester, 'reach', {'initial_speed': 800.0,
                                                               'horizon': 30.0}).reason)
        assert answer['band']['highest'] == reachable_band(800.0, 30.0,
                                                           initial_altitude=5000.0).highest
    finally:
        tester.set_parameter(Parameter('initial_altitude', value=0.0).to_parameter_msg())


def test_unreachable_in_the_limit_is_nan(planner):
    _, tester = planner
    result = ask(tester, 'reach', {'initial_speed': 960.0, 'target_altitude': 900000.0})
    assert result.successful
    assert math.isnan(feasibility.parse_reach(result.reason)['shortest']['horizon'])


def test_envelope_publishes_the_map_latched(planner):
    _, tester = planner
    speeds, horizons = [400.0, 700.0, 1000.0, 1300.0], [10.0, 40.0, 80.0]
    request = SetParametersAtomically.Request(parameters=[
        raw_parameter('speeds', 8, double_array_value=speeds),
        raw_parameter('horizons', 8, double_array_value=horizons),
        raw_parameter('initial_altitude', DOUBLE, double_value=1000.0)])
    before = len(tester.maps)
    result = tester.wait(tester.questions['envelope'].call_async(request), 60.0).result
    assert result.successful, result.reason
    assert tester.spin_until(lambda: len(tester.maps) > before)
    got_speeds, got_horizons, highest = feasibility.envelope_arrays(tester.maps[-1])
    local = envelope(speeds, horizons, initial_altitude=1000.0)
    assert (got_speeds, got_horizons) == (speeds, horizons)
    assert highest == local.highest.tolist()
    assert result.reason.startswith('envelope speeds=4 horizons=3 ')
    # A late subscriber gets the last map.
    late = []
    tester.node.create_subscription(Float64MultiArray, '/climb_planner/envelope', late.append,
                                    LATCHED)
    assert tester.spin_until(lambda: late)
    assert feasibility.envelope_arrays(late[-1])[2] == highest


@pytest.mark.parametrize('name, parameters, rule', [
    ('reach', [raw_parameter('initial_speed', DOUBLE, double_value=-5.0),
               raw_parameter('horizon', DOUBLE, double_value=40.0)],
     'initial_speed must be > 0'),
    ('reach', [raw_parameter('initial_speed', DOUBLE, double_value=900.0)],
     'give horizon'),
    ('reach', [raw_parameter('initial_speed', STRING, string_value='fast')],
     'initial_speed must be a double or an integer'),
    ('reach', [raw_parameter('speed', DOUBLE, double_value=900.0)], "unknown field 'speed'"),
    ('envelope', [raw_parameter('speeds', 8, double_array_value=[900.0])],
     r'missing required field\(s\): horizons \[s\]'),
    ('envelope', [raw_parameter('speeds', 8, double_array_value=[900.0, -1.0]),
                  raw_parameter('horizons', 8, double_array_value=[40.0])],
     'initial_speed must be > 0'),
    ('envelope', [raw_parameter('speeds', DOUBLE, double_value=900.0),
                  raw_parameter('horizons', 8, double_array_value=[40.0])],
     'speeds must be an array of doubles'),
])
def test_bad_questions_are_refused_and_publish_nothing(planner, name, parameters, rule):
    _, tester = planner
    before = len(tester.maps)
    result = ask(tester, name, parameters=parameters)
    assert not result.successful
    assert result.reason.startswith('invalid request: ')
    assert __import__('re').search(rule, result.reason), result.reason
    # A good map after it: one writer, reliable, in order: once it is here, any map the
    # refused question published is here too.
    good = ask(tester, 'envelope', {'speeds': [900.0], 'horizons': [20.0]})
    assert good.successful, good.reason
    assert tester.spin_until(lambda: len(tester.maps) > before and feasibility.envelope_arrays(
        tester.maps[-1])[:2] == ([900.0], [20.0]))
    assert len(tester.maps) == before + 1


def test_the_climb_field_and_parameter(planner):
    _, tester = planner
    steep = tester.plan({**PAPER, 'climb': 'steep'})
    assert steep.successful, steep.reason
    fields = messages.parse_reason(steep.reason)
    local = solve_climb(35000.0, 960.0, 40.0, climb='steep')
    assert fields['climb'] == 'steep'
    assert float(fields['other_climb_gamma0']) == local.other_climb_gamma0
    assert tester.set_parameter(Parameter('climb', value='steep').to_parameter_msg()).successful
    try:
        again = messages.parse_reason(tester.plan(PAPER).reason)
        assert again['climb'] == 'steep'
        refused = tester.set_parameter(Parameter('climb', value='level').to_parameter_msg())
        assert not refused.successful and 'climb must be one of shallow, steep' in refused.reason
    finally:
        tester.set_parameter(Parameter('climb', value='shallow').to_parameter_msg())
    bad = tester.plan({**PAPER, 'climb': 'level'})
    assert not bad.successful and 'climb must be one of shallow, steep' in bad.reason

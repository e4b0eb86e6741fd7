"""Pure conversions between ClimbSolution, requests and ROS messages (no DDS)."""

import hashlib
import math
import os
import pathlib
import subprocess
import sys
import types

from builtin_interfaces.msg import Time
from climb_planner import ClimbSolution, ClimbStatus, solve_climb
from climb_planner.ros import diagnostics, feasibility, messages, poses
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Path
import numpy as np
import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rclpy.serialization import deserialize_message, serialize_message
import references
from std_msgs.msg import Float64MultiArray

HERE = pathlib.Path(__file__).resolve().parent


@pytest.fixture(scope='module')
def solution():
    return solve_climb(35000.0, 960.0, 40.0, nodes=2500)


def parameter(name, value=None, kind=None):
    """Build a request Parameter; its type follows the value unless ``kind`` is given."""
    if kind is None:
        kind = {bool: 'bool', int: 'integer', float: 'double', str: 'string'}[type(value)]
    field = {'bool': 'bool_value', 'integer': 'integer_value', 'double': 'double_value',
             'string': 'string_value', 'double_array': 'double_array_value',
             'not_set': None}[kind]
    parameter_value = ParameterValue(type=getattr(ParameterType, 'PARAMETER_' + kind.upper()))
    if field:
        setattr(parameter_value, field, value)
    return Parameter(name=name, value=parameter_value)


PAPER_REQUEST = [parameter('target_altitude', 35000.0), parameter('initial_speed', 960),
                 parameter('horizon', 40.0)]


def test_request_with_integers_for_doubles():
    inputs = messages.parse_plan_request(PAPER_REQUEST + [parameter('nodes', 500)])
    assert inputs == {'target_altitude': 35000.0, 'initial_speed': 960.0, 'horizon': 40.0,
                      'nodes': 500}
    assert isinstance(inputs['initial_speed'], float)


@pytest.mark.parametrize('extra, reason', [
    ([parameter('colour', 1.0)], "unknown field 'colour'"),
    ([parameter('horizon', 20.0)], 'horizon given more than once'),
    ([parameter('nodes', 100.0)], 'nodes must be an integer, got double'),
    ([parameter('tolerance', '1e-9')], 'tolerance must be a double or an integer, got string'),
    ([parameter('initial_x', True)], 'initial_x must be a double or an integer, got bool'),
    ([parameter('initial_x', None, 'not_set')], r'initial_x: no type given \(type 0, not set\); '
                                                r'send \{type: 3, double_value'),
    ([parameter('initial_x', [1.0], 'double_array')], 'got double_array'),
    ([parameter('nodes', 1)], r'nodes must be in \[2, 1000000\]'),
    ([parameter('max_iterations', 0)], r'max_iterations must be in \[1, 1000\]'),
    ([parameter('tolerance', -1.0)], 'tolerance must be > 0'),
    ([parameter('initial_altitude', math.nan)], 'initial_altitude must be finite'),
])
def test_bad_requests_name_the_field(extra, reason):
    with pytest.raises(messages.RequestError, match=reason):
        messages.parse_plan_request(PAPER_REQUEST + extra)


def test_missing_fields_are_listed_with_units():
    expected = r'missing required field\(s\): initial_speed \[ft/s\], horizon \[s\]'
    with pytest.raises(messages.RequestError, match=expected):
        messages.parse_plan_request(PAPER_REQUEST[:1])


@pytest.mark.parametrize('value', [math.inf, -math.inf, -5.0, 0.0])
def test_bad_speed_values_are_refused(value):
    with pytest.raises(messages.RequestError, match='initial_speed must be'):
        messages.parse_plan_request([PAPER_REQUEST[0], parameter('initial_speed', value),
                                     PAPER_REQUEST[2]])


def trajectory(solution, plan=None):
    """Return the node's ~/trajectory bytes of ``solution`` read back as a message object."""
    return deserialize_message(messages.trajectory_bytes(solution, plan), Float64MultiArray)


def path(solution, stamp, frame_id, max_poses):
    """Return the node's ~/path bytes read back as a message object."""
    return deserialize_message(messages.path_bytes(solution, stamp, frame_id, max_poses), Path)


def test_trajectory_layout_and_round_trip(solution):
    message = trajectory(solution)
    samples = solution.nodes + 1
    first, second = message.layout.dim
    assert (first.label, first.size, first.stride) == ('t,h,gamma,V,x', 5, 5 * samples)
    assert (second.label, second.size, second.stride) == ('sample', samples, samples)
    assert message.layout.data_offset == 0
    assert len(message.data) == 5 * samples
    data = np.asarray(message.data)
    for row, name in enumerate(('t', 'h', 'gamma', 'V', 'x')):
        np.testing.assert_array_equal(data[row * samples:(row + 1) * samples],
                                      getattr(solution, name))
    for source in (message, messages.trajectory_bytes(solution)):     # object or raw bytes
        arrays = messages.trajectory_arrays(source)
        for name in ('t', 'h', 'gamma', 'V', 'x'):
            np.testing.assert_array_equal(arrays[name], getattr(solution, name))


def test_foreign_layout_is_refused(solution):
    message = trajectory(solution)
    message.layout.dim[0].label = 'something else'
    with pytest.raises(ValueError, match='layout'):
        messages.trajectory_arrays(message)


@pytest.mark.parametrize('samples, max_poses', [(10001, 1000), (11, 1000), (5, 2), (1001, 1000)])
def test_path_indices_are_even_and_keep_both_ends(samples, max_poses):
    indices = poses.path_indices(samples, max_poses)
    assert len(indices) == min(samples, max_poses)
    assert indices[0] == 0 and indices[-1] == samples - 1
    steps = np.diff(indices)
    assert steps.min() >= 1 and steps.max() - steps.min() <= 1


def test_path_matches_the_solution(solution):
    stamp = Time(sec=100, nanosec=999_000_000)
    message = path(solution, stamp, 'map', 100)
    indices = poses.path_indices(solution.nodes + 1, 100)
    assert message.header.frame_id == 'map' and message.header.stamp == stamp
    assert len(message.poses) == 100
    for pose, index in zip(message.poses, indices):
        assert pose.header.frame_id == 'map'
        assert pose.pose.position.x == solution.x[index] * 0.3048      # metres (REP 103)
        assert pose.pose.position.y == 0.0
        assert pose.pose.position.z == solution.h[index] * 0.3048
        q = pose.pose.orientation
        assert (q.x, q.z) == (0.0, 0.0)
        assert math.isclose(q.y ** 2 + q.w ** 2, 1.0, rel_tol=1e-15)
        assert -2 * math.atan2(q.y, q.w) == pytest.approx(solution.gamma[index], abs=1e-15)
        t = pose.header.stamp.sec - 100 + (pose.header.stamp.nanosec - 999_000_000) * 1e-9
        assert t == pytest.approx(solution.t[index], abs=1e-9)


def test_pose_stamps_carry_into_seconds(solution):
    message = path(solution, Time(sec=1, nanosec=900_000_000), 'map', 5)   # t = 0, 10, ... 40
    assert [(p.header.stamp.sec, p.header.stamp.nanosec) for p in message.poses] == [
        (1, 900_000_000), (11, 900_000_000), (21, 900_000_000), (31, 900_000_000),
        (41, 900_000_000)]


def test_reason_round_trip_and_matching(solution):
    stamp = Time(sec=12, nanosec=3)
    reason = messages.plan_reason(7, stamp, solution)
    assert '\n' not in reason
    fields = messages.parse_reason(reason)
    assert fields['plan'] == '7' and fields['stamp'] == '12.000000003'
    assert int(fields['iterations']) == solution.iterations
    assert float(fields['gamma']) == solution.gamma[-1]
    assert float(fields['x']) == solution.x[-1]
    for message in (trajectory(solution, 7), messages.trajectory_bytes(solution, 7)):
        assert messages.trajectory_plan(message) == int(fields['plan']) == 7
        rebuilt = messages.solution_from_messages(reason, message)
        np.testing.assert_array_equal(rebuilt.h, solution.h)
        assert rebuilt.converged and rebuilt.iterations == solution.iterations
    # The plan number tells, not the values: the same plan under another number is another.
    for number in (None, 6, 70):
        assert messages.trajectory_plan(messages.trajectory_bytes(solution, number)) == number
    third = trajectory(solution, 7).layout.dim[2]
    assert (third.label, third.size, third.stride) == ('plan=7', 1, 1)


@pytest.mark.parametrize('horizon', [300.0, 301.0])
def test_the_rebuilt_message_is_the_plans_own(horizon):
    """Beyond t_f = 300 s a converged plan says its climb rests on a survey not held resolved.

    The message is not in the reason: the subscriber rebuilds it, from the
    iterations, the climb and the trajectory's t_f, the same as the solver's.
    """
    solution = solve_climb(30000.0, 960.0, horizon)
    assert solution.converged, solution.message
    assert ('not held resolved' in solution.message) == (horizon > 300.0)
    reason = messages.plan_reason(1, Time(sec=1, nanosec=2), solution)
    rebuilt = messages.solution_from_messages(reason, trajectory(solution, 1))
    assert rebuilt.message == solution.message


def value(**fields):
    """Build a request Parameter named 'horizon' with these ParameterValue fields."""
    return Parameter(name='horizon', value=ParameterValue(**fields))


@pytest.mark.parametrize('horizon, reason', [
    (value(type=3, integer_value=40),
     r'^horizon: type 3 \(double\) reads double_value, but integer_value holds 40$'),
    (value(type=2, integer_value=40, double_value=40.0),
     r'^horizon: type 2 \(integer\) reads integer_value, but double_value holds 40.0$'),
    (value(integer_value=40), r'^horizon: no type given \(type 0, not set\), but integer_value '
                              r'holds 40; send \{type: 3, double_value: ...\}'),
    (value(), r'^horizon: no type given \(type 0, not set\); send \{type: 3'),
    (value(type=4, string_value='40'), r'^horizon must be a double or an integer, got string; '
                                       r'send \{type: 3, double_value: ...\} \(or type: 2'),
])
def test_misfiled_values_get_a_hint_naming_the_field(horizon, reason):
    with pytest.raises(messages.RequestError, match=reason):
        messages.parse_plan_request(PAPER_REQUEST[:2] + [horizon])


def test_the_last_pose_is_the_final_state_in_metres(solution):
    last = path(solution, Time(sec=1), 'map', 100).poses[-1].pose.position
    assert (last.x, last.y, last.z) == (solution.x[-1] * 0.3048, 0.0, 35000.0 * 0.3048)
    assert last.z == pytest.approx(10668.0, abs=1e-9)                 # 35000 ft


def test_health_levels_and_values(solution):
    health = diagnostics.PlannerHealth()
    status = health.status('climb_planner: planner', '/climb_planner')
    assert (status.level, status.message) == (DiagnosticStatus.OK, 'no plan yet')
    settings = {'target_altitude': 35000.0, 'initial_speed': 960.0, 'horizon': 40.0,
                'nodes': 2500, 'scheme': 'euler'}
    health.record(settings, solution, (1, Time(sec=5, nanosec=7)))
    values = {kv.key: kv.value for kv in health.status('n: planner', 'n').values}
    assert values['plan'] == '1' and values['stamp'] == '5.000000007'
    assert values['target_altitude [ft]'] == '35000.0' and values['horizon [s]'] == '40.0'
    assert float(values['gamma(0) [rad]']) == solution.gamma[0]
    assert values['plans served'] == '1' and values['status'] == 'converged'
    health.record(None, None, None)                                    # invalid: level kept
    assert health.status('n', 'n').level == DiagnosticStatus.OK
    failed = solve_climb(60000.0, 960.0, 40.0, nodes=500)
    health.record({**settings, 'target_altitude': 60000.0}, failed, None)
    status = health.status('n', 'n')
    values = {kv.key: kv.value for kv in status.values}
    assert status.level == DiagnosticStatus.WARN and 'unreachable' in status.message
    assert values['plans refused'] == '2' and values['plan'] == '1'    # the last good plan
    health.record(settings, None, None, error='internal error: boom')
    assert health.status('n', 'n').level == DiagnosticStatus.ERROR


def synthetic(samples, seed=0):
    """Return a ClimbSolution of random samples (the bytes do not care what they mean)."""
    rng = np.random.default_rng(seed)
    h, gamma, v, x = rng.normal(size=(4, samples)) * [[30000.0], [1.0], [900.0], [1e4]]
    return ClimbSolution(t=np.linspace(0.0, 40.0 + rng.random(), samples), h=h, gamma=gamma,
                         V=v, x=x, converged=True, status=ClimbStatus.CONVERGED, message='',
                         iterations=1, residual=0.0, update=0.0)


def assert_same_cdr(ours, reference):
    """Assert that ``ours`` are the bytes rclpy serialises from the message ``reference``.

    Byte for byte, but for padding: rclpy leaves the bytes it skips to align a
    field uninitialised (whatever was in memory). So a byte may differ only
    inside padding: a run of under 8 bytes that are zero in ours up to an
    aligned offset (4 after a string, 8 before doubles, counted after the header).
    """
    theirs = serialize_message(reference)
    assert len(ours) == len(theirs)
    assert deserialize_message(ours, type(reference)) == reference
    different = np.flatnonzero(np.frombuffer(ours, np.uint8) != np.frombuffer(theirs, np.uint8))
    runs = np.split(different, np.flatnonzero(np.diff(different) > 1) + 1) if len(
        different) else []
    for run in runs:
        aligned = 4 + -(-(run[-1] + 1 - 4) // 4) * 4        # the next 4-aligned offset
        assert aligned - run[0] < 8 and ours[run[0]:aligned] == bytes(aligned - run[0]), run


@pytest.mark.parametrize('samples', [3, 4, 8, 1001, 100_001])
@pytest.mark.parametrize('plan', [None, 1, 123456789])
def test_trajectory_bytes_are_what_rclpy_serialises(samples, plan):
    s = synthetic(samples)
    reference = references.trajectory_message(s.t, s.h, s.gamma, s.V, s.x, plan)
    assert_same_cdr(messages.trajectory_bytes(s, plan), reference)


@pytest.mark.parametrize('frame_length', range(1, 41))
def test_path_bytes_are_what_rclpy_serialises_for_every_frame_length(frame_length):
    """Every alignment of the first pose and of the rest (string lengths 1-40)."""
    s = synthetic(37, seed=frame_length)
    frame_id = 'abcdefghij' * 4
    stamp = Time(sec=1_797_000_000 + frame_length, nanosec=999_999_999 - frame_length)
    for max_poses in (2, 5, 37, 1000):
        reference = references.path_message(s.t, s.h, s.gamma, s.x, stamp,
                                            frame_id[:frame_length], max_poses)
        assert_same_cdr(messages.path_bytes(s, stamp, frame_id[:frame_length], max_poses),
                        reference)


@pytest.mark.parametrize('samples, max_poses', [
    (3, 500), (1001, 1001), (10_001, 500), (100_001, 500),
    pytest.param(100_001, 100_001, marks=pytest.mark.slow)])
def test_path_bytes_decimated_and_full(samples, max_poses):
    s = synthetic(samples)
    stamp = Time(sec=12, nanosec=345)
    reference = references.path_message(s.t, s.h, s.gamma, s.x, stamp, 'map', max_poses)
    assert_same_cdr(messages.path_bytes(s, stamp, 'map', max_poses), reference)


def path_digest():
    """Return a SHA-256 of ~/path bytes over decimations, frame_id alignments and stamps."""
    digest = hashlib.sha256()
    for samples, max_poses in ((2, 500), (37, 5), (1001, 1001), (10_001, 500)):
        s = synthetic(samples, seed=samples)
        for frame_id in ('m', 'map', 'odom_1', 'a_rather_long_frame_name'):
            digest.update(messages.path_bytes(s, Time(sec=samples, nanosec=999_999_000),
                                              frame_id, max_poses))
    return digest.hexdigest()


def test_path_bytes_are_the_same_without_numba():
    """NUMBA_DISABLE_JIT=1 runs the ~/path kernels as plain Python: the same bytes."""
    code = f'import sys; sys.path.insert(0, {str(HERE)!r}); import test_messages as t; ' \
        'print(t.path_digest())'
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          env=dict(os.environ, NUMBA_DISABLE_JIT='1'), timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == path_digest()


@pytest.mark.parametrize('seed', range(3))
def test_the_diagnostics_message_carries_the_health_record(solution, seed):
    """Every field of PlannerHealth.fields, through rclpy's own serialisation and back."""
    health = diagnostics.PlannerHealth()
    health.record({'target_altitude': 35000.0, 'nodes': 2500}, solution,
                  (seed + 1, Time(sec=5, nanosec=7)))
    fields = health.fields('climb_planner: planner', '/climb_planner')
    stamp = Time(sec=1_797_000_000 + seed, nanosec=999_999_999 - seed)
    message = diagnostics.diagnostics_message(stamp, [fields, fields])
    sent = deserialize_message(serialize_message(message), DiagnosticArray)
    assert sent.header.stamp == stamp and len(sent.status) == 2
    for status in sent.status:
        assert status == health.status('climb_planner: planner', '/climb_planner')
        assert (status.level, status.name, status.message, status.hardware_id) == (
            bytes((fields[0],)), *fields[1:4])
        assert [(kv.key, kv.value) for kv in status.values] == fields[4]
    assert fields[4][:2] == [('plans served', '1'), ('plans refused', '0')]


@pytest.mark.parametrize('frame_id', ['carte_\u00e9', '\u5730\u56f3', 'odom_\U0001f6e9',
                                      '\u00e9' * 7])
def test_non_ascii_frame_ids_are_utf8_as_rclpy_writes_them(frame_id):
    s = synthetic(41, seed=len(frame_id.encode()))
    stamp = Time(sec=1_797_000_123, nanosec=456)
    for max_poses in (2, 7, 41):
        reference = references.path_message(s.t, s.h, s.gamma, s.x, stamp, frame_id, max_poses)
        assert_same_cdr(messages.path_bytes(s, stamp, frame_id, max_poses), reference)


def test_the_bytes_self_check_passes_here_and_catches_a_wrong_layout(monkeypatch):
    assert diagnostics.cdr_mismatches() == []
    right = messages.trajectory_bytes
    monkeypatch.setattr(messages, 'trajectory_bytes',
                        lambda solution, plan: b'\x00\x00' + right(solution, plan)[2:])
    assert diagnostics.cdr_mismatches() == ['~/trajectory']


@pytest.mark.parametrize('target, extra', [
    (40000.0, {}), (35000.0, {'max_iterations': 1, 'tolerance': 1e-300}),
    (35000.0, {'nodes': 2, 'max_iterations': 1, 'tolerance': 1e-300, 'climb': 'steep'})])
def test_a_failed_plan_reason_carries_every_field_exactly(target, extra):
    failed = solve_climb(target, 960.0, 40.0, **{'nodes': 500, **extra})
    assert not failed.converged
    status, message, fields = messages.parse_failure(messages.failure_reason(failed))
    assert (status, message) == (failed.status.value, failed.message)
    assert fields == {'iterations': failed.iterations, 'nodes': failed.nodes,
                      'scheme': failed.scheme, 'climb': failed.climb, 'horizon': 40.0,
                      'solve_time_s': failed.solve_time_s,
                      'highest_reachable': failed.highest_reachable,
                      **{name: pytest.approx(getattr(failed, name), nan_ok=True)
                         for name in ('residual', 'update', 'error_estimate')}}
    for name in ('residual', 'update', 'error_estimate'):
        assert repr(fields[name]) == repr(float(getattr(failed, name)))


def test_the_envelope_message_is_three_planes_its_dims_describe_whole():
    """~/envelope: data_offset 0 (MultiArray's padding), the axes in planes of their own."""
    result = types.SimpleNamespace(speeds=np.array([800.0, 960.0]),
                                   horizons=np.array([30.0, 40.0, 50.0]),
                                   highest=np.arange(6.0).reshape(2, 3) * 1000.0)
    message = feasibility.envelope_message(result)
    layout = message.layout
    assert layout.data_offset == 0
    assert [(d.label, d.size, d.stride) for d in layout.dim] == [
        ('speed,horizon,highest', 3, 18), ('speeds', 2, 6), ('horizons', 3, 3)]
    data = np.array(message.data)
    assert len(data) == layout.dim[0].stride
    for i, speed in enumerate(result.speeds):
        for j, horizon in enumerate(result.horizons):
            at = [k * 6 + i * 3 + j for k in range(3)]
            assert data[at].tolist() == [speed, horizon, result.highest[i, j]]
    assert feasibility.envelope_arrays(message) == (
        [800.0, 960.0], [30.0, 40.0, 50.0], result.highest.tolist())
    message.layout.data_offset = 5
    with pytest.raises(ValueError, match='does not match its layout'):
        feasibility.envelope_arrays(message)

"""The node end to end: its own process, called over Fast DDS on loopback by a test node."""

import os
import pathlib
import subprocess
import sys

from climb_planner import solve_climb
from climb_planner.client import plan_request
from climb_planner.ros import messages, poses
from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
import pytest
from rcl_interfaces.msg import Parameter
import references
from rosnode import BOOL, DOUBLE, INTEGER, matches, PAPER, raw_parameter, running_planner
from rosnode import STRING, tool_command


@pytest.fixture(scope='module')
def planner(ros):
    with running_planner() as running:
        yield running


@pytest.fixture(scope='module')
def paper_plan(planner):
    """Plan the paper case once; return the result and what was published."""
    _, tester = planner
    result = tester.plan(PAPER)
    assert result.successful, result.reason
    assert tester.spin_until(lambda: any(matches(result.reason, m)
                                         for m in tester.trajectories) and tester.paths)
    trajectory = next(m for m in tester.trajectories if matches(result.reason, m))
    return result, trajectory, tester.paths[-1]


def test_paper_case_trajectory(paper_plan):
    result, trajectory, _ = paper_plan
    arrays = messages.trajectory_arrays(trajectory)
    assert trajectory.layout.dim[0].label == 't,h,gamma,V,x'
    assert trajectory.layout.dim[1].size == 10001
    assert trajectory.layout.dim[0].stride == 5 * 10001
    assert len(trajectory.data) == 5 * 10001
    assert (arrays['t'][0], arrays['t'][-1]) == (0.0, 40.0)
    assert (arrays['h'][0], arrays['V'][0], arrays['x'][0], arrays['h'][-1]) == (
        0.0, 960.0, 0.0, 35000.0)
    local = solve_climb(35000.0, 960.0, 40.0)
    for name in ('t', 'h', 'gamma', 'V', 'x'):
        np.testing.assert_array_equal(arrays[name], getattr(local, name))
    gamma0, final = references.euler_shooting(35000.0, 960.0, 40.0, 10000)
    assert abs(arrays['gamma'][0] - gamma0) <= 1e-8
    np.testing.assert_allclose([arrays[k][-1] for k in ('h', 'gamma', 'V', 'x')], final,
                               rtol=1e-8)


def test_reason_reports_the_plan(paper_plan):
    result, trajectory, path = paper_plan
    fields = messages.parse_reason(result.reason)
    assert result.reason.startswith('converged plan=')
    assert int(fields['iterations']) >= 1 and float(fields['residual']) <= 1e-10
    assert float(fields['solve_time_s']) > 0
    assert fields['stamp'] == messages.stamp_text(path.header.stamp)
    assert float(fields['gamma']) == messages.trajectory_arrays(trajectory)['gamma'][-1]


def test_path_matches_the_arrays(paper_plan):
    _, trajectory, path = paper_plan
    arrays = messages.trajectory_arrays(trajectory)
    indices = poses.path_indices(10001, 500)
    assert path.header.frame_id == 'map'
    assert len(path.poses) == len(indices) == 500
    # Metres (REP 103); ~/trajectory stays in the paper's feet.
    np.testing.assert_array_equal([p.pose.position.x for p in path.poses],
                                  arrays['x'][indices] * 0.3048)
    np.testing.assert_array_equal([p.pose.position.z for p in path.poses],
                                  arrays['h'][indices] * 0.3048)
    assert path.poses[-1].pose.position.z == pytest.approx(35000 * 0.3048, abs=1e-9)
    pitch = [-2 * np.arctan2(p.pose.orientation.y, p.pose.orientation.w) for p in path.poses]
    np.testing.assert_allclose(pitch, arrays['gamma'][indices], atol=1e-15)
    start = path.header.stamp.sec + path.header.stamp.nanosec * 1e-9
    last = path.poses[-1].header.stamp
    assert last.sec + last.nanosec * 1e-9 - start == pytest.approx(40.0, abs=1e-6)


def test_late_subscriber_gets_the_last_plan(paper_plan, planner):
    result, _, _ = paper_plan
    _, tester = planner
    tester.subscribe()
    assert tester.spin_until(lambda: tester.trajectories and tester.paths)
    assert matches(result.reason, tester.trajectories[-1])


def assert_refused_and_nothing_published(tester, parameters, start):
    """Send a request that must fail; check that nothing was published for it.

    Whatever plan was latched stays latched; and a marker plan sent after the
    refused one is the next trajectory to arrive (one publisher, a reliable
    topic: had the refused request published, its trajectory would come first).
    """
    tester.subscribe()
    assert tester.spin_until(lambda: tester.trajectories)           # the latched plan
    latched = tester.trajectories[0]
    answer = tester.plan(parameters=parameters)
    assert not answer.successful and answer.reason.startswith(start), answer.reason
    tester.subscribe()                                              # still the last good plan
    assert tester.spin_until(lambda: tester.trajectories)
    assert list(tester.trajectories[0].data) == list(latched.data)
    marker = tester.plan({**PAPER, 'nodes': 123})
    assert marker.successful
    assert tester.spin_until(lambda: len(tester.trajectories) >= 2)
    assert matches(marker.reason, tester.trajectories[1])
    return answer


@pytest.mark.parametrize('parameters, field', [
    ([raw_parameter('target_altitude', DOUBLE, double_value=35000.0)], 'initial_speed'),
    ([*[raw_parameter(n, DOUBLE, double_value=v) for n, v in PAPER.items()],
      raw_parameter('wind', DOUBLE, double_value=1.0)], "'wind'"),
    ([*[raw_parameter(n, DOUBLE, double_value=v) for n, v in PAPER.items()],
      raw_parameter('horizon', DOUBLE, double_value=30.0)], 'horizon given more than once'),
    ([raw_parameter('target_altitude', DOUBLE, double_value=35000.0),
      raw_parameter('initial_speed', STRING, string_value='fast'),
      raw_parameter('horizon', DOUBLE, double_value=40.0)], 'initial_speed must be a double'),
    ([raw_parameter('target_altitude', DOUBLE, double_value=float('nan')),
      raw_parameter('initial_speed', DOUBLE, double_value=960.0),
      raw_parameter('horizon', DOUBLE, double_value=40.0)], 'target_altitude must be finite'),
    ([raw_parameter('target_altitude', DOUBLE, double_value=35000.0),
      raw_parameter('initial_speed', DOUBLE, double_value=960.0),
      raw_parameter('horizon', DOUBLE, double_value=-40.0)], 'horizon must be > 0'),
    ([*[raw_parameter(n, DOUBLE, double_value=v) for n, v in PAPER.items()],
      raw_parameter('nodes', INTEGER, integer_value=10 ** 9)], 'nodes must be in'),
])
def test_bad_requests_are_refused_and_publish_nothing(paper_plan, planner, parameters, field):
    _, tester = planner
    answer = assert_refused_and_nothing_published(tester, parameters, 'invalid request: ')
    assert field in answer.reason


def test_failed_solve_is_refused_and_publishes_nothing(paper_plan, planner):
    _, tester = planner
    request = plan_request({**PAPER, 'target_altitude': 60000.0, 'nodes': 2000})
    assert_refused_and_nothing_published(tester, request.parameters, 'plan failed (')


def test_parameters_take_effect_on_the_next_plan(paper_plan, planner):
    _, tester = planner
    assert tester.set_parameter(raw_parameter('nodes', INTEGER, integer_value=777)).successful
    assert tester.set_parameter(raw_parameter('frame_id', STRING, string_value='earth')).successful
    try:
        result = tester.plan(PAPER)
        assert result.successful, result.reason
        assert tester.spin_until(lambda: any(matches(result.reason, m)
                                             for m in tester.trajectories))
        assert tester.trajectories[-1].layout.dim[1].size == 778
        assert tester.spin_until(lambda: tester.paths and
                                 tester.paths[-1].header.frame_id == 'earth')
        # A per-request override wins over the parameter, for that request only.
        result = tester.plan({**PAPER, 'nodes': 500})
        assert messages.parse_reason(result.reason)['nodes'] == '500'
        assert tester.get_parameter('nodes').integer_value == 777
    finally:
        tester.set_parameter(raw_parameter('nodes', INTEGER, integer_value=10000))
        tester.set_parameter(raw_parameter('frame_id', STRING, string_value='map'))


@pytest.mark.parametrize('parameter', [
    raw_parameter('nodes', INTEGER, integer_value=0),                  # descriptor range
    raw_parameter('nodes', INTEGER, integer_value=10 ** 7),
    raw_parameter('nodes', DOUBLE, double_value=100.0),                # declared type
    raw_parameter('tolerance', DOUBLE, double_value=-1e-9),            # solver rule
    raw_parameter('residual_tolerance', DOUBLE, double_value=float('nan')),
    raw_parameter('initial_altitude', DOUBLE, double_value=float('inf')),
    raw_parameter('max_iterations', INTEGER, integer_value=0),
    raw_parameter('frame_id', STRING, string_value=''),
    raw_parameter('tolerance', STRING, string_value='small'),         # not a number's text
    raw_parameter('tolerance', STRING, string_value='-1e-9'),          # a number, refused
])
def test_invalid_parameter_values_are_refused(planner, parameter):
    _, tester = planner
    before = tester.get_parameter(parameter.name)
    result = tester.set_parameter(parameter)
    assert not result.successful and result.reason
    assert tester.get_parameter(parameter.name) == before


def test_remapping_namespace_and_params_file(ros, tmp_path):
    params = tmp_path / 'params.yaml'
    params.write_text('/**:\n  ros__parameters:\n    nodes: 321\n    frame_id: odom\n')
    depth = 'qos_overrides./fleet/planner_a/path.publisher.depth'
    with running_planner('-r', '__ns:=/fleet', '-r', '__node:=planner_a', '--params-file',
                         str(params), '-p', f'{depth}:=3',
                         planner='/fleet/planner_a') as (process, tester):
        assert tester.get_parameter('nodes').integer_value == 321
        assert tester.get_parameter(depth).integer_value == 3     # a QoS override was taken
        result = tester.plan(PAPER)
        assert result.successful, result.reason
        assert tester.spin_until(lambda: tester.paths and tester.trajectories)
        assert tester.trajectories[-1].layout.dim[1].size == 322
        assert tester.paths[-1].header.frame_id == 'odom'
        status, _, err = process.interrupt()
        assert status == 0 and 'Traceback' not in err, err


def test_scheme_parameter_and_override(planner):
    _, tester = planner
    result = tester.plan({**PAPER, 'nodes': 200, 'scheme': 'rk4'})
    assert result.successful, result.reason
    assert messages.parse_reason(result.reason)['scheme'] == 'rk4'
    assert tester.spin_until(lambda: any(matches(result.reason, m)
                                         for m in tester.trajectories))
    trajectory = next(m for m in tester.trajectories if matches(result.reason, m))
    local = solve_climb(35000.0, 960.0, 40.0, nodes=200, scheme='rk4')
    np.testing.assert_array_equal(messages.trajectory_arrays(trajectory)['gamma'], local.gamma)
    small = tester.plan({**PAPER, 'scheme': 'rk8', 'accuracy': 1e-9})
    assert small.successful, small.reason
    assert tester.spin_until(lambda: any(matches(small.reason, m)
                                         for m in tester.trajectories))
    trajectory = next(m for m in tester.trajectories if matches(small.reason, m))
    local = solve_climb(35000.0, 960.0, 40.0, accuracy=1e-9, scheme='rk8')
    assert local.nodes == 4 and messages.parse_reason(small.reason)['nodes'] == '4'
    np.testing.assert_array_equal(messages.trajectory_arrays(trajectory)['gamma'], local.gamma)
    refused = tester.plan({**PAPER, 'scheme': 'rk45'})
    assert not refused.successful and 'scheme must be one of euler, rk4, rk8' in refused.reason
    assert tester.set_parameter(raw_parameter('scheme', STRING, string_value='rk4')).successful
    try:
        result = tester.plan({**PAPER, 'nodes': 200})
        assert messages.parse_reason(result.reason)['scheme'] == 'rk4'
        assert not tester.set_parameter(raw_parameter('scheme', STRING,
                                                      string_value='midpoint')).successful
    finally:
        tester.set_parameter(raw_parameter('scheme', STRING, string_value='euler'))


def test_aircraft_parameters_move_the_answer(planner):
    _, tester = planner
    before = messages.parse_reason(tester.plan({**PAPER, 'nodes': 2000}).reason)
    area = tester.get_parameter('aircraft.wing_area').double_value
    assert area == pytest.approx(2662.4)
    assert tester.set_parameter(raw_parameter('aircraft.wing_area', DOUBLE,
                                              double_value=1.2 * area)).successful
    try:
        after = messages.parse_reason(tester.plan({**PAPER, 'nodes': 2000}).reason)
        # More wing area, more drag: the climb ends slower than before.
        assert float(after['V']) < float(before['V'])
        refused = tester.set_parameter(raw_parameter('aircraft.mass', DOUBLE, double_value=-1.0))
        # rclpy applies the declared range (the rule's edges) before the node's check.
        assert not refused.successful and 'aircraft.mass out of range' in refused.reason
        assert 'Min: 5e-324' in refused.reason
        assert tester.get_parameter('aircraft.mass').double_value == 264000.0
    finally:
        tester.set_parameter(raw_parameter('aircraft.wing_area', DOUBLE, double_value=area))


def test_repeated_request_is_warm_started(planner):
    _, tester = planner
    bool_type = 1   # ParameterType.PARAMETER_BOOL
    off = raw_parameter('warm_start', bool_type, bool_value=False)
    on = raw_parameter('warm_start', bool_type, bool_value=True)
    assert tester.get_parameter('warm_start').bool_value is False      # the default
    cold = messages.parse_reason(tester.plan(PAPER).reason)
    assert tester.set_parameter(on).successful
    try:
        warm = messages.parse_reason(tester.plan(PAPER).reason)
    finally:
        assert tester.set_parameter(off).successful
    assert cold['warm_start'] == 'no' and warm['warm_start'] == 'yes'
    assert int(warm['iterations']) <= int(cold['iterations'])
    # No ladder: the only coarse grid is the error estimate's companion, solved from the plan.
    assert int(warm['coarse_iterations']) < int(cold['coarse_iterations'])
    assert float(warm['gamma']) == pytest.approx(float(cold['gamma']), rel=1e-12)


def test_accuracy_field_and_parameter_choose_the_steps(planner):
    """Ask accuracy in a request, then as a parameter; the reason reports the error estimate."""
    _, tester = planner
    local = solve_climb(35000.0, 960.0, 40.0, accuracy=1e-9, scheme='rk4')
    result = tester.plan({**PAPER, 'accuracy': 1e-9, 'scheme': 'rk4'})
    assert result.successful, result.reason
    fields = messages.parse_reason(result.reason)
    assert int(fields['nodes']) == local.nodes and fields['scheme'] == 'rk4'
    assert float(fields['error_estimate']) == pytest.approx(local.error_estimate, rel=1e-3)
    assert float(fields['error_estimate']) <= 1e-9
    assert tester.spin_until(lambda: any(matches(result.reason, m)
                                         for m in tester.trajectories))
    refused = tester.plan({**PAPER, 'accuracy': 1e-9})             # Euler: too many steps
    assert not refused.successful
    assert refused.reason.startswith('invalid request: accuracy must be met within MAX_NODES')
    assert 'scheme rk4' in refused.reason
    assert tester.set_parameter(raw_parameter('accuracy', DOUBLE, double_value=1e-4)).successful
    try:
        fields = messages.parse_reason(tester.plan(PAPER).reason)
        assert int(fields['nodes']) == solve_climb(35000.0, 960.0, 40.0, accuracy=1e-4).nodes
        assert float(fields['error_estimate']) <= 1e-4
        assert not tester.set_parameter(raw_parameter('accuracy', DOUBLE,
                                                      double_value=-1.0)).successful
        # accuracy 0 in a request: plan on nodes steps.
        assert messages.parse_reason(
            tester.plan({**PAPER, 'accuracy': 0.0, 'nodes': 500}).reason)['nodes'] == '500'
    finally:
        tester.set_parameter(raw_parameter('accuracy', DOUBLE, double_value=0.0))


def test_diagnostics_report_every_plan(planner):
    _, tester = planner
    tester.subscribe()
    result = tester.plan(PAPER)
    assert tester.spin_until(lambda: any(matches(result.reason, m)
                                         for m in tester.trajectories))
    trajectory = next(m for m in tester.trajectories if matches(result.reason, m))
    fields = messages.parse_reason(result.reason)
    status, values = tester.health(lambda v: v.get('plan') == fields['plan'])
    assert status.level == DiagnosticStatus.OK
    assert values['stamp'] == fields['stamp'] and values['status'] == 'converged'
    assert values['iterations'] == fields['iterations']
    assert float(values['gamma(0) [rad]']) == messages.trajectory_arrays(trajectory)['gamma'][0]
    assert (values['target_altitude [ft]'], values['horizon [s]']) == ('35000.0', '40.0')
    assert values['nodes'] == '10000' and values['scheme'] == 'euler'
    assert values['steps used'] == '10000' and values['accuracy'] == '0.0'
    assert values['error_estimate'] == fields['error_estimate']
    served = int(values['plans served'])
    # A plan that fails: WARN, counted as refused; the last good plan is still named.
    refused = int(values['plans refused'])
    tester.plan({**PAPER, 'target_altitude': 60000.0, 'nodes': 500})
    status, values = tester.health(lambda v: int(v['plans refused']) > refused)
    assert status.level == DiagnosticStatus.WARN and 'unreachable' in status.message
    assert values['target_altitude [ft]'] == '60000.0' and int(values['plans served']) >= served
    assert tester.plan(PAPER).successful                  # and back to OK
    assert tester.health(lambda v: int(v['plans served']) > served)[0].level == DiagnosticStatus.OK


def test_use_sim_time_can_be_set_at_runtime_and_takes_effect(planner):
    """The node's parameter check lets rclpy's own parameters through; stamps follow it."""
    _, tester = planner
    on = raw_parameter('use_sim_time', BOOL, bool_value=True)
    assert tester.set_parameter(on).successful
    try:
        result = tester.plan({**PAPER, 'nodes': 300})
        # No /clock is published: simulated time is still 0.
        assert messages.parse_reason(result.reason)['stamp'] == '0.000000000'
    finally:
        assert tester.set_parameter(raw_parameter('use_sim_time', BOOL,
                                                  bool_value=False)).successful
    stamp = messages.parse_reason(tester.plan({**PAPER, 'nodes': 300}).reason)['stamp']
    assert float(stamp) > 1e9                               # wall time again
    unknown = tester.set_parameter(raw_parameter('no_such_thing', BOOL, bool_value=True))
    assert not unknown.successful        # rclpy refuses undeclared names itself


BENCHMARKS = pathlib.Path(__file__).resolve().parents[1] / 'benchmarks'
STANDIN = [sys.executable, str(BENCHMARKS / 'standin_node.py')]


def test_the_benchmark_stand_in_publishes_what_the_planner_does(ros):
    """bench_service's baseline: the planner's node, its plans cut to a solve and fixed bytes."""
    with running_planner(program=STANDIN, raw=True) as (_, tester):
        result = tester.plan(PAPER)
        assert result.successful
        assert float(messages.parse_reason(result.reason)['solve_time_s']) > 0
        assert tester.spin_until(lambda: tester.trajectories and tester.paths)
        assert matches(result.reason, tester.trajectories[-1])
        expected = solve_climb(**PAPER)
        np.testing.assert_array_equal(messages.trajectory_arrays(tester.trajectories[-1])['gamma'],
                                      expected.gamma)


def test_big_plans_fault_no_memory_in(planner):
    """A repeated plan of N = 10^6 takes its memory from the last one's: no page faults.

    The console script makes the malloc settings before any thread exists:
    measured 0-7 faults a plan, ~10,200 when they came after numpy's import.
    The reference is what fresh memory would cost: a plan's trajectory alone
    (5 x (N + 1) doubles) spans that many pages. A thread's first big plan can
    fault a little in (~570 faults, measured), and which thread takes which
    plan is the executor's choice: hence the median, and the total below one
    trajectory.
    """
    process, tester = planner
    request = {**PAPER, 'nodes': 1_000_000}
    for _ in range(2):                                      # the first touches
        assert tester.plan(request, timeout=300).successful
    faults = []
    for _ in range(5):
        before = process.minor_faults()
        assert tester.plan(request, timeout=300).successful
        faults.append(process.minor_faults() - before)
    pages = 5 * (request['nodes'] + 1) * 8 // os.sysconf('SC_PAGE_SIZE')
    assert sorted(faults)[2] < pages / 10 and sum(faults) < pages, (faults, pages)


FAULTS_SCRIPT = '''
import queue, resource, sys, threading
from climb_planner.malloc import keep_freed_memory
kept = keep_freed_memory() if sys.argv[1] == 'kept' else None     # before numpy's threads

import numpy as np
from builtin_interfaces.msg import Time
from climb_planner import solve_climb
from climb_planner.ros import cdr, messages

solution = solve_climb(35000.0, 960.0, 40.0)
DIMS = (('t,h,gamma,V,x', 5, 5_000_005), ('sample', 1_000_001, 1_000_001))


def paper_plan():
    """The messages of a paper-case plan with a full-resolution path."""
    messages.trajectory_bytes(solution)
    messages.path_bytes(solution, Time(sec=1), 'map', 10001)


def big_plan():
    """What a plan of N = 10^6 allocates: its state, Newton's work, its 40 MB trajectory."""
    u = np.ones((5, 1_000_001))
    work = np.ones(12_000_000)          # 96 bytes a sample
    cdr.float64_multi_array(DIMS, u)
    del work


class Pool:
    """Four threads taking turns, as the executor's threads take a node's plans."""

    def __init__(self):
        self.inbox = [queue.SimpleQueue() for _ in range(4)]
        self.outbox = queue.SimpleQueue()
        for inbox in self.inbox:
            threading.Thread(target=self.serve, args=(inbox,), daemon=True).start()

    def serve(self, inbox):
        while True:
            build = inbox.get()
            before = resource.getrusage(resource.RUSAGE_THREAD).ru_minflt
            build()
            self.outbox.put(resource.getrusage(resource.RUSAGE_THREAD).ru_minflt - before)

    def faults(self, build, count):
        """Page faults of ``count`` calls of build(), thread after thread."""
        total = 0
        for call in range(count):
            self.inbox[call % 4].put(build)
            total += self.outbox.get()
        return total


pool = Pool()
pool.faults(paper_plan, 4), pool.faults(big_plan, 4)          # each thread's first touch
print(kept, pool.faults(paper_plan, 20), pool.faults(big_plan, 8))
'''


def plan_faults(settings):
    """Return (whether glibc took the settings, faults of 20 paper plans, of 8 big ones)."""
    done = subprocess.run([sys.executable, '-c', FAULTS_SCRIPT, settings], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    kept, paper, big = done.stdout.split()
    return kept, int(paper), int(big)


def test_the_node_process_reuses_the_memory_plans_free():
    """Plans on the executor's threads take turns: with the settings no plan faults memory in.

    By default a block above 32 MiB comes from a fresh mmap, and every thread
    has an arena of its own, whose heaps glibc gives back when wholly free:
    measured ~10,000 faults a plan of N = 10^6 (its 40 MB trajectory alone is
    9,766 pages of 4 kB; ~20 where transparent huge pages are always on), and
    as many with the first two settings alone, without M_ARENA_MAX 1.
    """
    kept, paper, big = plan_faults('kept')
    if kept != 'True':
        pytest.skip('not glibc: mallopt is not there')
    assert paper < 20 and big < 8                   # under one a plan
    assert plan_faults('default')[2] > 8 * 10


def test_a_probe_is_not_a_refusal_and_refusals_are_warned(ros):
    """The empty request clients send to learn their responses arrive: no WARN, not counted."""
    with running_planner('-r', '__node:=probed', planner='/probed') as (process, tester):
        # The tester's wait_for_planner probed already.
        called = subprocess.run(tool_command() + ['call', '--target-altitude', '35000',
                                                  '--initial-speed', '960', '--horizon', '40',
                                                  '--nodes', '500', '--node', '/probed',
                                                  '--timeout', '60'],
                                capture_output=True, text=True, timeout=120)
        assert called.returncode == 0, called.stderr
        tester.subscribe()
        _, values = tester.health(lambda v: v['plans served'] == '1')
        assert values['plans refused'] == '0'
        assert 'WARN' not in ''.join(process.output())
        assert not tester.plan({**PAPER, 'nodes': 1}).successful
        _, values = tester.health(lambda v: v['plans refused'] == '1')
        _, err = process.output()
        assert err.count('[WARN]') == 1 and 'invalid request: nodes must be in' in err


def test_namespaced_planners_report_under_their_own_names(planner):
    """Two planners at once, /climb_planner and /fleet/climb_planner: two statuses."""
    _, tester = planner
    with running_planner('-r', '__ns:=/fleet', planner='/fleet/climb_planner') as (_, fleet):
        assert fleet.plan({**PAPER, 'nodes': 700}).successful
        assert tester.plan({**PAPER, 'nodes': 800}).successful
        ours, _ = fleet.health(lambda v: v.get('nodes') == '700')
        theirs, _ = tester.health(lambda v: v.get('nodes') == '800')
    assert (ours.name, ours.hardware_id) == ('/fleet/climb_planner: planner',
                                             '/fleet/climb_planner')
    assert (theirs.name, theirs.hardware_id) == ('/climb_planner: planner', '/climb_planner')


def test_kernels_that_run_as_plain_python_are_reported(ros):
    """Without numba (here: NUMBA_DISABLE_JIT) the node warns once and /diagnostics says so."""
    with running_planner('-r', '__node:=interpreted', planner='/interpreted',
                         env={'NUMBA_DISABLE_JIT': '1'}) as (process, tester):
        assert tester.plan({**PAPER, 'nodes': 300}).successful
        _, values = tester.health(lambda v: 'kernels' in v)
        _, err = process.output()
    assert values['kernels'].startswith('plain Python (NUMBA_DISABLE_JIT is set)')
    assert err.count('kernels run as plain Python (NUMBA_DISABLE_JIT is set)') == 1
    assert values['messages'] == 'CDR bytes'


@pytest.mark.parametrize('name, text', [('tolerance', '1e-9'), ('residual_tolerance', '1.0e-10'),
                                        ('initial_altitude', '1000')])
def test_a_double_given_as_text_is_taken_as_that_double(planner, name, text):
    """What ``ros2 param set ... 1e-9`` and ``ros2 param load`` send (ros2/ros2cli#834)."""
    _, tester = planner
    before = tester.get_parameter(name)
    try:
        assert tester.set_parameter(raw_parameter(name, STRING, string_value=text)).successful
        value = tester.get_parameter(name)
        assert value.type == DOUBLE and value.double_value == float(text)
    finally:
        tester.set_parameter(raw_parameter(name, DOUBLE, double_value=before.double_value))


def test_a_dump_loaded_back_fails_on_the_read_only_parameters_only(planner):
    """What ``ros2 param dump`` then ``load`` do: every value set back as it was read.

    Ten are read-only at runtime (docs/operations.md): rclpy's
    ``start_type_description_service`` and the nine ``qos_overrides.*``.
    """
    _, tester = planner
    names = tester.wait(tester.parameters.list_parameters()).result.names
    values = tester.wait(tester.parameters.get_parameters(names)).values
    described = tester.wait(tester.parameters.describe_parameters(names)).descriptors
    read_only = {d.name for d in described if d.read_only}
    results = tester.wait(tester.parameters.set_parameters(
        [Parameter(name=name, value=value) for name, value in zip(names, values)])).results
    refused = {name for name, result in zip(names, results) if not result.successful}
    assert refused == read_only and len(read_only) == 10
    assert {name for name in read_only if name.startswith('qos_overrides.')} == {
        f'qos_overrides./climb_planner/{topic}.publisher.{policy}'
        for topic in ('trajectory', 'path', 'envelope')
        for policy in ('depth', 'history', 'reliability')}
    assert 'start_type_description_service' in read_only

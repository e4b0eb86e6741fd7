"""The climb_planner command line: solve offline, and call a running node."""

import csv
import dataclasses
import json
import os
import re
import shlex
import shutil
import subprocess
import sys

from climb_planner import PAPER_AIRCRAFT, solve_climb
from climb_planner.cli import EXIT_INVALID
import numpy as np
import pytest
from rosnode import PlannerProcess, tool_command

PAPER_ARGS = ['--target-altitude', '35000', '--initial-speed', '960', '--horizon', '40']


def strict_json(text):
    """Parse JSON, refusing NaN and Infinity (not JSON, though Python writes them)."""
    def refuse(constant):
        raise ValueError(f'not JSON: {constant}')
    return json.loads(text, parse_constant=refuse)


def run(*args):
    script = shutil.which('climb_planner')
    command = [script] if script else [sys.executable, '-m', 'climb_planner.cli']
    return subprocess.run(command + list(args), capture_output=True, text=True, timeout=120)


def test_solve_json_paper_case():
    done = run('solve', *PAPER_ARGS, '--json')
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    local = solve_climb(35000, 960, 40)
    assert summary['converged'] is True and summary['status'] == 'converged'
    assert summary['nodes'] == 10000 and summary['iterations'] == local.iterations
    assert summary['initial'] == local.state(0) and summary['final'] == local.state(-1)
    assert summary['units'] == {'t': 's', 'h': 'ft', 'gamma': 'rad', 'V': 'ft/s', 'x': 'ft'}
    for key in ('message', 'residual', 'solve_time_s'):
        assert key in summary
    assert summary['error_estimate'] == local.error_estimate


@pytest.mark.parametrize('scheme', ['rk4', 'rk8'])
def test_solve_with_accuracy_reports_the_steps_and_the_estimate(scheme):
    done = run('solve', *PAPER_ARGS, '--accuracy', '1e-9', '--scheme', scheme)
    assert done.returncode == 0, done.stderr
    local = solve_climb(35000, 960, 40, accuracy=1e-9, scheme=scheme)
    assert f'error estimate {local.error_estimate:.2e}' in done.stdout
    assert f'N = {local.nodes})' in done.stdout
    refused = run('solve', *PAPER_ARGS, '--accuracy', '1e-9')
    assert refused.returncode == 2
    assert refused.stderr.startswith('climb_planner: error: accuracy must be met within')
    assert refused.stderr.count('\n') == 1


def test_solve_writes_csv_and_plot(tmp_path):
    csv_path, png_path = tmp_path / 'climb.csv', tmp_path / 'climb.png'
    done = run('solve', *PAPER_ARGS, '--nodes', '400', '--initial-altitude', '1000',
               '--csv', str(csv_path), '--plot', str(png_path))
    assert done.returncode == 0, done.stderr
    assert 'gamma(0) =' in done.stdout
    with open(csv_path) as stream:
        rows = list(csv.reader(stream))
    assert rows[0] == ['t', 'h', 'gamma', 'V', 'x']
    table = np.array(rows[1:], dtype=float)
    local = solve_climb(35000, 960, 40, nodes=400, initial_altitude=1000.0)
    np.testing.assert_array_equal(table, np.column_stack(
        [local.t, local.h, local.gamma, local.V, local.x]))
    assert png_path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_not_converged_exits_1():
    done = run('solve', *PAPER_ARGS, '--nodes', '500', '--max-iterations', '2', '--tolerance',
               '1e-300', '--json')
    assert done.returncode == 1
    assert json.loads(done.stdout)['status'] == 'max_iterations'


@pytest.mark.parametrize('args, message', [
    (['solve', '--target-altitude', '35000', '--initial-speed', '-1', '--horizon', '40'],
     'initial_speed must be > 0'),
    (['solve', '--target-altitude', '35000', '--horizon', '40'], '--initial-speed'),
    (['solve', *PAPER_ARGS, '--nodes', 'many'], "invalid int value: 'many'"),
    (['solve', *PAPER_ARGS, '--nodes', '1'], r'nodes must be in [2, 1000000]'),
    (['solve', *PAPER_ARGS, '--tolerance', 'nan'], 'tolerance must be finite'),
    (['fly'], 'invalid choice'),
])
def test_invalid_input_exits_2_with_one_line(args, message):
    done = run(*args)
    assert done.returncode == 2
    assert done.stdout == ''
    assert done.stderr.count('\n') == 1 and message in done.stderr, done.stderr
    assert done.stderr.startswith('climb_planner: error: ')


def test_call_a_running_node(tmp_path):
    process = PlannerProcess()
    try:
        done = run('call', *PAPER_ARGS, '--nodes', '2000', '--json', '--csv',
                   str(tmp_path / 'c.csv'), '--timeout', '60')
        assert done.returncode == 0, done.stderr
        summary = json.loads(done.stdout)
        local = solve_climb(35000, 960, 40, nodes=2000)
        assert summary['final'] == local.state(-1) and summary['nodes'] == 2000
        assert summary['error_estimate'] == pytest.approx(local.error_estimate, rel=1e-3)
        chosen = strict_json(run('call', *PAPER_ARGS, '--accuracy', '1e-4', '--json',
                                 '--timeout', '60').stdout)
        assert chosen['nodes'] == solve_climb(35000, 960, 40, accuracy=1e-4).nodes
        assert chosen['error_estimate'] <= 1e-4
        table = np.loadtxt(tmp_path / 'c.csv', delimiter=',', skiprows=1)
        np.testing.assert_array_equal(table[:, 2], local.gamma)

        refused = run('call', *PAPER_ARGS, '--horizon', '-3', '--timeout', '60')
        assert refused.returncode == 2
        assert 'horizon must be > 0' in refused.stderr
        # A plan that fails: the same outputs as `solve` gives for it, files refused.
        failed = run('call', '--target-altitude', '40000', '--initial-speed', '960',
                     '--horizon', '40', '--nodes', '2000', '--json', '--csv',
                     str(tmp_path / 'no.csv'), '--timeout', '60')
        assert failed.returncode == 1, failed.stderr
        summary = strict_json(failed.stdout)
        assert summary['converged'] is False and summary['status'] == 'unreachable'
        assert summary['final'] is None and 'highest reachable ~ 3' in summary['message']
        assert not (tmp_path / 'no.csv').exists() and 'not writing --csv' in failed.stderr
    finally:
        process.stop()


def test_call_without_a_node_is_an_environment_problem():
    done = run('call', *PAPER_ARGS, '--node', '/nobody_here', '--timeout', '1')
    assert done.returncode == 3
    assert done.stderr.count('\n') == 1 and 'not available after 1 s' in done.stderr


def test_solve_with_rk4_and_another_aircraft():
    done = run('solve', *PAPER_ARGS, '--scheme', 'rk4', '--nodes', '200',
               '--aircraft', 'wing_area=3000', '--aircraft', 'mass=250000', '--json')
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    local = solve_climb(35000, 960, 40, scheme='rk4', nodes=200, aircraft=dataclasses.replace(
        PAPER_AIRCRAFT, wing_area=3000.0, mass=250000.0))
    assert summary['scheme'] == 'rk4' and summary['final'] == local.state(-1)


@pytest.mark.parametrize('args, message', [
    (['--aircraft', 'wingspan=3'], "unknown constant 'wingspan'"),
    (['--aircraft', 'mass=heavy'], "--aircraft mass: not a number: 'heavy'"),
    (['--aircraft', 'mass=-1'], '--aircraft mass must be > 0'),
    (['--scheme', 'rk45'], 'scheme must be one of euler, rk4, rk8'),
])
def test_bad_aircraft_and_scheme_exit_2(args, message):
    done = run('solve', *PAPER_ARGS, *args)
    assert done.returncode == 2 and message in done.stderr, done.stderr


UNREACHABLE = ['--target-altitude', '40000', '--initial-speed', '960', '--horizon', '40']


def test_unreachable_prints_the_bound_never_a_final_state(tmp_path):
    text = run('solve', *UNREACHABLE, '--nodes', '2000')
    assert text.returncode == 1
    lines = text.stdout.splitlines()
    assert lines[0].startswith('unreachable: target 40000 ft is not reachable')
    assert 'scheme euler' in lines[0] and 'N = 2000' in lines[0]
    assert lines[1].startswith('highest reachable h(t_f) ~ 3763')
    assert len(lines) == 2 and 't_f =' not in text.stdout        # no 'final state'
    done = run('solve', *UNREACHABLE, '--nodes', '2000', '--json', '--csv',
               str(tmp_path / 'x.csv'), '--plot', str(tmp_path / 'x.png'))
    assert done.returncode == 1
    summary = strict_json(done.stdout)
    local = solve_climb(40000, 960, 40, nodes=2000)
    assert summary['status'] == 'unreachable' and summary['residual'] is None
    assert summary['highest_reachable'] == local.highest_reachable
    assert summary['initial'] is None and summary['final'] is None
    assert not list(tmp_path.iterdir())                  # nothing written for a failed plan
    assert done.stderr.count('not writing') == 2


@pytest.mark.parametrize('args, status, message', [
    (['--csv', '/nonexistent/dir/x.csv'], 3, 'No such file or directory'),
    (['--csv', '.'], 3, 'Is a directory'),
    (['--plot', 'x.xyz'], 2, "unknown format 'xyz'"),
    (['--plot', 'x'], 2, "unknown format ''"),
])
def test_output_problems_are_one_line_with_their_status(args, status, message):
    done = run('solve', *PAPER_ARGS, '--nodes', '300', *args)
    assert done.returncode == status
    assert done.stderr.count('\n') == 1 and message in done.stderr, done.stderr
    assert 'Traceback' not in done.stderr


@pytest.mark.parametrize('extension', ['pdf', 'svg', 'jpg'])
def test_plot_formats_follow_the_extension(tmp_path, extension):
    path = tmp_path / f'climb.{extension}'
    assert run('solve', *PAPER_ARGS, '--nodes', '300', '--plot', str(path)).returncode == 0
    magic = {'pdf': b'%PDF', 'svg': b'<?xml', 'jpg': b'\xff\xd8\xff'}[extension]
    assert path.read_bytes().startswith(magic)


@pytest.mark.parametrize('timeout', ['-1', '0', 'nan', 'inf'])
def test_call_timeout_must_be_positive(timeout):
    done = run('call', *PAPER_ARGS, '--timeout', timeout)
    assert done.returncode == 2 and '--timeout must be a finite number of seconds > 0' in (
        done.stderr)


def test_call_without_ros_is_an_environment_problem(tmp_path):
    """An install without ROS 2: rclpy cannot be imported."""
    (tmp_path / 'rclpy').mkdir()
    (tmp_path / 'rclpy' / '__init__.py').write_text('raise ImportError("no rclpy here")\n')
    done = subprocess.run([sys.executable, '-m', 'climb_planner.cli', 'call', *PAPER_ARGS],
                          capture_output=True, text=True, timeout=120,
                          env={**os.environ, 'PYTHONPATH': str(tmp_path)})
    assert done.returncode == 3
    assert done.stderr == 'climb_planner: error: call needs ROS 2 (rclpy and the common ' \
        'interfaces): no rclpy here\n'


def test_version_usage_and_help_tell_the_truth():
    version = run('--version')
    assert version.returncode == 0 and version.stdout.startswith('climb_planner 0.1.0')
    bare = run()
    assert bare.returncode == 2 and bare.stdout.startswith('usage: climb_planner')
    assert bare.stderr.count('\n') == 1 and 'choose a command' in bare.stderr
    solve_help = ' '.join(run('solve', '--help').stdout.split())
    call_help = ' '.join(run('call', '--help').stdout.split())
    from climb_planner.numerics.inputs import DEFAULTS
    assert f"(default {DEFAULTS['nodes']})" in solve_help
    assert "(default: the node's nodes parameter)" in call_help
    assert 'default 10000' not in call_help
    for text in (solve_help, call_help):
        assert 'required: --target-altitude TARGET_ALTITUDE' in text


#: A negative verdict beyond the 300 s up to which surveys are held resolved.
UNRESOLVED = ['--target-altitude', '4000000', '--initial-speed', '960', '--horizon', '400',
              '--nodes', '2000']


def test_an_unresolved_verdict_says_so_and_exits_1():
    done = run('solve', *UNRESOLVED)
    assert done.returncode == 1
    assert done.stdout.startswith('unresolved: the survey says unreachable for 4000000 ft')
    assert 'held resolved up to t_f = 300 s only' in done.stdout
    summary = strict_json(run('solve', *UNRESOLVED, '--json').stdout)
    assert summary['status'] == 'unresolved' and summary['converged'] is False


def test_too_few_iterations_are_reported():
    done = run('solve', *PAPER_ARGS, '--nodes', '500', '--max-iterations', '1', '--tolerance',
               '1e-300')
    assert done.returncode == 1 and 'after 1 Newton iteration (' in done.stdout


@pytest.mark.parametrize('args', [
    [*PAPER_ARGS, '--nodes', '2000'],
    ['--target-altitude', '40000', '--initial-speed', '960', '--horizon', '40', '--nodes', '2000'],
    [*PAPER_ARGS, '--nodes', '500', '--max-iterations', '1', '--tolerance', '1e-300'],
    [*PAPER_ARGS, '--horizon', '-3'],
    [*PAPER_ARGS, '--climb', 'steep'],
    UNRESOLVED,
], ids=['converged', 'unreachable', 'max_iterations', 'invalid', 'steep', 'unresolved'])
def test_call_and_solve_tell_the_same_truth(args, shared_node):
    """The same exit status, text, errors and JSON (every number to the last digit)."""
    def masked(text):
        return re.sub(r'solve [0-9.]+ ms', 'solve * ms', text)
    for json_flag in ([], ['--json']):
        solved = run('solve', *args, *json_flag)
        called = run('call', *args, *json_flag, '--timeout', '60')
        assert (called.returncode, called.stderr) == (solved.returncode, solved.stderr)
        if json_flag and solved.returncode != EXIT_INVALID:
            ours, theirs = strict_json(solved.stdout), strict_json(called.stdout)
            assert isinstance(theirs.pop('solve_time_s'), float)
            ours.pop('solve_time_s')
            assert theirs == ours
        else:
            assert masked(called.stdout) == masked(solved.stdout)


@pytest.fixture(scope='module')
def shared_node():
    process = PlannerProcess()
    try:
        yield process
    finally:
        process.stop()


@pytest.mark.parametrize('unbuffered', [False, True])
@pytest.mark.parametrize('reader', ['head -1', 'true'])
def test_a_closed_output_ends_quietly(tmp_path, reader, unbuffered):
    """As a Unix tool: nothing on stderr, status 0 (all written in time) or 141 (SIGPIPE's)."""
    tool = shlex.join(tool_command())
    env = dict(os.environ)
    env.pop('PYTHONUNBUFFERED', None)
    if unbuffered:
        env['PYTHONUNBUFFERED'] = '1'
    done = subprocess.run(['bash', '-c', f'{tool} solve {shlex.join(PAPER_ARGS)} '
                           f'--csv /dev/stdout --nodes 100000 2> err.txt | {reader} > /dev/null; '
                           'echo "status=${PIPESTATUS[0]}"; cat err.txt'],
                          capture_output=True, text=True, timeout=300, env=env, cwd=tmp_path)
    assert done.stdout in ('status=0\n', 'status=141\n'), done


def test_reach_prints_the_band_and_the_shortest_horizon():
    from climb_planner import reachable_band, shortest_horizon
    done = run('reach', '--initial-speed', '960', '--horizon', '40', '--target-altitude',
               '35000', '--json')
    assert done.returncode == 0, done.stderr
    summary = strict_json(done.stdout)
    band, soonest = reachable_band(960.0, 40.0), shortest_horizon(35000.0, 960.0)
    assert summary['band']['highest'] == band.highest
    assert summary['band']['lowest_gamma0'] == band.lowest_gamma0
    assert summary['shortest']['horizon'] == soonest.horizon
    text = run('reach', '--initial-speed', '960', '--target-altitude', '35000')
    assert text.returncode == 0 and f'reachable from t_f = {soonest.horizon:.6f} s' in text.stdout


def test_reach_of_the_unreachable_exits_1_with_null():
    done = run('reach', '--initial-speed', '960', '--target-altitude', '900000', '--json')
    assert done.returncode == 1
    assert strict_json(done.stdout)['shortest']['horizon'] is None


@pytest.mark.parametrize('args, message', [
    (['reach', '--initial-speed', '960'], 'give --horizon'),
    (['reach', '--initial-speed', '-960', '--horizon', '40'], 'initial_speed must be > 0'),
    (['envelope', '--speeds', '400:1300', '--horizons', '10:20:5'], 'START:STOP:STEP'),
    (['envelope', '--speeds', '400:300:50', '--horizons', '10:20:5'], 'STOP >= START'),
    (['envelope', '--speeds', '500', '--horizons', '0'], 'horizon must be > 0'),
    (['envelope', '--speeds', '500', '--horizons', '10', '--plot', 'map.xyz'],
     "unknown format 'xyz'"),
])
def test_bad_feasibility_questions_exit_2(args, message):
    done = run(*args)
    assert done.returncode == EXIT_INVALID
    assert message in done.stderr and done.stdout.count('\n') <= 1


def test_envelope_writes_json_csv_and_a_figure(tmp_path):
    from climb_planner import envelope
    table, figure = tmp_path / 'map.csv', tmp_path / 'map.png'
    done = run('envelope', '--speeds', '400:1300:300', '--horizons', '10,40,120', '--json',
               '--csv', str(table), '--plot', str(figure), '--altitudes', '20000')
    assert done.returncode == 0, done.stderr
    summary = strict_json(done.stdout)
    local = envelope([400.0, 700.0, 1000.0, 1300.0], [10.0, 40.0, 120.0], altitudes=[20000.0])
    assert summary['speeds'] == [400.0, 700.0, 1000.0, 1300.0]
    assert summary['highest'] == local.highest.tolist()
    assert summary['shortest'] == local.shortest.tolist()
    with open(table) as stream:
        rows = list(csv.reader(stream))
    assert rows[0] == ['initial_speed', 'horizon', 'highest', 'gamma0', 'error']
    assert len(rows) == 1 + 4 * 3
    assert float(rows[1 + 3 * 1 + 2][2]) == local.highest[1, 2]
    assert figure.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_solve_the_steep_climb():
    done = run('solve', *PAPER_ARGS, '--climb', 'steep', '--json')
    assert done.returncode == 0, done.stderr
    summary = strict_json(done.stdout)
    local = solve_climb(35000.0, 960.0, 40.0, climb='steep')
    assert summary['climb'] == 'steep'
    assert summary['initial']['gamma'] == local.gamma[0]
    assert summary['other_climb_gamma0'] == local.other_climb_gamma0

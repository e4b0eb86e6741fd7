"""The climb_planner command line: solve offline, and call a running node."""

import csv
import dataclasses
import json
import os
import pty
import re
import select
import shlex
import shutil
import subprocess
import sys

from climb_planner import cli, PAPER_AIRCRAFT, solve_climb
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


def _unwritable_folder(tmp_path):
    """Return a folder this process cannot create a file in: read-only, or /proc/self (root)."""
    folder = tmp_path / 'read_only'
    folder.mkdir()
    folder.chmod(0o555)
    for candidate in (folder, '/proc/self'):
        try:
            open(os.path.join(candidate, 'probe.csv'), 'w').close()
        except OSError:
            return str(candidate)
    pytest.skip('no folder here refuses a new file')


@pytest.mark.parametrize('command', ['solve', 'call', 'envelope'])
@pytest.mark.parametrize('case', ['missing folder', 'a folder', 'under a file', 'empty',
                                  'not writable', 'plot format', 'no plot format'])
def test_output_paths_are_refused_before_anything_is_solved(tmp_path, command, case):
    """One line naming the option and the rule, status 2, nothing printed or asked of a node."""
    (tmp_path / 'file.txt').write_text('')
    flag, path, rule = {
        'missing folder': ('--csv', f'{tmp_path}/missing/x.csv',
                           f'the folder {tmp_path}/missing does not exist'),
        'a folder': ('--csv', str(tmp_path), 'is a folder; the path must name a file'),
        'under a file': ('--plot', f'{tmp_path}/file.txt/x.png',
                         f'{tmp_path}/file.txt is not a folder'),
        'empty': ('--csv', '', 'the path is empty'),
        'not writable': ('--plot', None, 'is not writable'),
        'plot format': ('--plot', f'{tmp_path}/x.xyz', "unknown format 'xyz'; the extension "
                        'must be one of'),
        'no plot format': ('--plot', f'{tmp_path}/x', "unknown format ''"),
    }[case]
    if path is None:
        path = os.path.join(_unwritable_folder(tmp_path), 'x.png')
    problem = {'solve': ['solve', *PAPER_ARGS],
               'call': ['call', *PAPER_ARGS, '--node', '/nobody_here', '--timeout', '1'],
               'envelope': ['envelope', '--speeds', '500', '--horizons', '10']}[command]
    done = run(*problem, flag, path)
    assert done.returncode == EXIT_INVALID
    assert done.stdout == ''                            # no plan, no map
    shown = path or "''"
    assert done.stderr.startswith(f'climb_planner: error: {flag} {shown}: '), done.stderr
    assert rule in done.stderr and done.stderr.count('\n') == 1, done.stderr
    assert not list(tmp_path.glob('**/x*'))


def test_a_file_whose_writing_fails_is_an_environment_problem():
    """/dev/full passes every check and fails the write: status 3, after the plan is printed."""
    done = run('solve', *PAPER_ARGS, '--nodes', '300', '--csv', '/dev/full')
    assert done.returncode == 3
    assert done.stdout.startswith('converged:')
    assert done.stderr.splitlines()[-1] == ('climb_planner: error: --csv /dev/full: No space '
                                            'left on device')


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


def test_huge_numbers_print_as_g_and_ordinary_ones_keep_their_digits():
    huge = run('solve', '--target-altitude', '1e300', '--initial-speed', '960', '--horizon',
               '40', '--nodes', '2000')
    assert huge.returncode == 1
    assert huge.stdout.startswith('unreachable: target 1e+300 ft is not reachable in 40 s')
    assert not re.search(r'\d{16}', huge.stdout), huge.stdout
    summary = strict_json(run('solve', '--target-altitude', '1e300', '--initial-speed', '960',
                              '--horizon', '40', '--nodes', '2000', '--json').stdout)
    assert summary['message'].startswith('target 1e+300 ft is not reachable')
    far = run('solve', *PAPER_ARGS, '--nodes', '300', '--initial-x', '1e300')
    assert far.returncode == 0, far.stderr
    local = solve_climb(35000.0, 960.0, 40.0, nodes=300, initial_x=1e300)
    assert far.stdout.splitlines()[-1] == (
        f't_f = 40 s: h = {local.h[-1]:.3f} ft, gamma = {local.gamma[-1]:.10f} rad, '
        f'V = {local.V[-1]:.6f} ft/s, x = {local.x[-1]:g} ft')
    assert far.stdout.splitlines()[-1].endswith(' x = 1e+300 ft')
    # The README's digits for an ordinary plan: h 3 decimals, gamma 10, V and x 6.
    ordinary = run('solve', *PAPER_ARGS, '--nodes', '300')
    local = solve_climb(35000.0, 960.0, 40.0, nodes=300)
    assert ordinary.stdout.splitlines()[-1] == (
        f't_f = 40 s: h = {local.h[-1]:.3f} ft, gamma = {local.gamma[-1]:.10f} rad, '
        f'V = {local.V[-1]:.6f} ft/s, x = {local.x[-1]:.6f} ft')
    from climb_planner import reachable_band
    band = reachable_band(960.0, 40.0, initial_altitude=1e300)
    high = run('reach', '--initial-speed', '960', '--horizon', '40', '--initial-altitude',
               '1e300')
    assert high.returncode == 0, high.stderr
    assert high.stdout.startswith(f'in 40 s from 960 ft/s at 1e+300 ft: h(t_f) from '
                                  f'{band.lowest:g} ft (gamma(0) = {band.lowest_gamma0:.6f} rad)'
                                  f' to {band.highest:g} ft'), high.stdout
    assert not re.search(r'\d{16}', high.stdout)
    mapped = run('envelope', '--speeds', '960', '--horizons', '40', '--initial-altitude', '1e300')
    assert mapped.returncode == 0, mapped.stderr
    assert mapped.stdout.startswith(f'1 speeds x 1 horizons: highest {band.highest:g} ft at '
                                    'V(0) = 960 ft/s')


def test_a_map_is_capped_as_the_node_caps_it():
    from climb_planner.numerics.inputs import MAX_ENVELOPE_POINTS
    from climb_planner.ros import feasibility
    assert feasibility.MAX_ENVELOPE_POINTS is MAX_ENVELOPE_POINTS        # one constant
    for speeds, count in (('1:100000:1', 100000), (f'1:{MAX_ENVELOPE_POINTS + 1}:1',
                                                   MAX_ENVELOPE_POINTS + 1)):
        done = run('envelope', '--speeds', speeds, '--horizons', '10')
        assert done.returncode == EXIT_INVALID and done.stdout == ''
        assert done.stderr == (f'climb_planner: error: --speeds x --horizons must be at most '
                               f'{MAX_ENVELOPE_POINTS} points, got {count} x 1 = {count}\n')
    # At the cap: accepted, and refused by the next rule (horizons from 3601 s: at most 3600).
    wide = run('envelope', '--speeds', '400,500', '--horizons',
               f'3601:{3601 + 2 * (MAX_ENVELOPE_POINTS // 2 - 1)}:2')
    assert wide.returncode == EXIT_INVALID
    assert wide.stderr.endswith('climb_planner: error: horizon must be at most 3600 s, '
                                'got 3601.0\n'), wide.stderr


@pytest.mark.parametrize('spelling', ['separate', 'joined'])
def test_negative_values_in_either_spelling(spelling):
    def option(flag, value):
        return [flag, value] if spelling == 'separate' else [f'{flag}={value}']
    speeds = run('envelope', *option('--speeds', '-100,400'), '--horizons', '10')
    assert speeds.returncode == EXIT_INVALID and speeds.stdout == ''
    assert speeds.stderr == ('climb_planner: error: --speeds: initial_speed must be > 0, '
                             'got -100.0\n')
    from climb_planner import envelope
    mapped = run('envelope', '--speeds', '400', *option('--horizons', '10'),
                 *option('--altitudes', '-1000:2000:1500'), '--json')
    assert mapped.returncode == 0, mapped.stderr
    local = envelope([400.0], [10.0], altitudes=[-1000.0, 500.0, 2000.0])
    summary = strict_json(mapped.stdout)
    assert summary['altitudes'] == [-1000.0, 500.0, 2000.0]
    assert summary['shortest'] == local.shortest.tolist()
    away = run('solve', *PAPER_ARGS, '--nodes', '300', *option('--initial-x', '-1e4'), '--json')
    assert away.returncode == 0, away.stderr
    assert strict_json(away.stdout)['final'] == solve_climb(
        35000.0, 960.0, 40.0, nodes=300, initial_x=-1e4).state(-1)
    # A descent below sea level, the target as a negative number in exponent form.
    down = run('solve', *option('--target-altitude', '-2e3'), '--initial-speed', '960',
               '--horizon', '40', '--nodes', '500', '--json')
    assert down.returncode == 0, down.stderr
    assert strict_json(down.stdout)['final'] == solve_climb(-2000.0, 960.0, 40.0,
                                                            nodes=500).state(-1)
    infinite = run('solve', *option('--target-altitude', '-inf'), '--initial-speed', '960',
                   '--horizon', '40')
    assert infinite.returncode == EXIT_INVALID
    assert infinite.stderr == 'climb_planner: error: target_altitude must be finite, got -inf\n'


def test_a_negative_word_that_is_no_number_is_still_refused():
    done = run('solve', *PAPER_ARGS, '--nodes', '-5x')
    assert done.returncode == EXIT_INVALID
    assert done.stderr == "climb_planner: error: argument --nodes: invalid int value: '-5x'\n"


ENVELOPE = ['envelope', '--speeds', '400,700,1000', '--horizons', '10,40', '--altitudes',
            '20000', '--json']


def _terminal_line(text):
    """Return what a terminal's last line shows after ``text`` (carriage returns overwrite)."""
    line, cursor = [], 0
    for piece in re.split('(\r)', text.replace('\r\n', '\n').split('\n')[-1]):
        if piece == '\r':
            cursor = 0
        else:
            line[cursor:cursor + len(piece)] = piece
            cursor += len(piece)
    return ''.join(line)


def _pty_stderr(monkeypatch):
    """Point sys.stderr at a new pseudo-terminal; return (its master fd, the stream)."""
    master, slave = pty.openpty()
    stream = open(slave, 'w')
    monkeypatch.setattr(sys, 'stderr', stream)
    return master, stream


def _read_all(master):
    chunks = []
    while select.select([master], [], [], 0)[0]:
        chunks.append(os.read(master, 65536))
    return b''.join(chunks).decode()


def test_a_long_map_shows_its_progress_on_a_terminal(monkeypatch, capsys):
    """Each block's count, in order, on one line rewritten in place; blank at the end."""
    from climb_planner import envelope, reach_cli
    monkeypatch.setattr(reach_cli, 'PROGRESS_AFTER_S', 0.0)     # every map counts as long
    monkeypatch.setattr(reach_cli, 'BLOCK_POINTS', 2)           # one speed a block
    master, stream = _pty_stderr(monkeypatch)
    try:
        assert cli.main(ENVELOPE) == 0
        shown = _read_all(master)
    finally:
        stream.close()
        os.close(master)
    counts = re.findall(r'\renvelope: (\d) of 6 points \((\d+)%\)', shown)
    assert counts == [('0', '0'), ('2', '33'), ('4', '66'), ('6', '100')], repr(shown)
    assert _terminal_line(shown).strip() == ''                  # cleared
    assert shown.endswith('\r')
    local = envelope([400.0, 700.0, 1000.0], [10.0, 40.0], altitudes=[20000.0])
    summary = strict_json(capsys.readouterr().out)
    assert summary['highest'] == local.highest.tolist()         # the blocks: one map
    assert summary['error'] == local.error.tolist()
    assert summary['shortest'] == local.shortest.tolist()


def test_no_progress_off_a_terminal(monkeypatch, capsys):
    """The same long map with stderr a pipe (pytest's capture): not a character of it."""
    from climb_planner import reach_cli
    monkeypatch.setattr(reach_cli, 'PROGRESS_AFTER_S', 0.0)
    monkeypatch.setattr(reach_cli, 'BLOCK_POINTS', 2)
    assert not sys.stderr.isatty()
    assert cli.main(ENVELOPE) == 0
    out, err = capsys.readouterr()
    assert '\r' not in err and 'points' not in err, err
    done = run(*ENVELOPE)                                       # a subprocess, stderr a pipe
    assert done.returncode == 0 and strict_json(done.stdout) == strict_json(out)
    assert '\r' not in done.stderr and 'points' not in done.stderr


def test_progress_waits_for_a_map_to_run_long(monkeypatch):
    """Nothing before PROGRESS_AFTER_S on the clock, the counts from then on."""
    from climb_planner import reach_cli
    times = iter([0.0, 0.0, reach_cli.PROGRESS_AFTER_S / 2, reach_cli.PROGRESS_AFTER_S + 1])
    master, stream = _pty_stderr(monkeypatch)
    try:
        progress = reach_cli.Progress(stream, clock=lambda: next(times))
        progress(0, 10)
        progress(4, 10)
        assert _read_all(master) == ''
        progress(10, 10)
        progress.clear()
        shown = _read_all(master)
    finally:
        stream.close()
        os.close(master)
    assert re.findall(r'envelope: \d+ of 10', shown) == ['envelope: 10 of 10']
    assert _terminal_line(shown).strip() == ''


@pytest.mark.parametrize('climb', ['shallow', 'steep'])
def test_a_plot_is_titled_with_its_climb(tmp_path, climb):
    import matplotlib
    path = tmp_path / 'climb.svg'
    with matplotlib.rc_context({'svg.fonttype': 'none'}):      # text as text
        assert cli.main(['solve', *PAPER_ARGS, '--nodes', '300', '--climb', climb,
                         '--plot', str(path)]) == 0
    local = solve_climb(35000.0, 960.0, 40.0, nodes=300, climb=climb)
    title = f'{climb} climb to h = {local.h[-1]:g} ft in 40 s from V = 960 ft/s'
    assert title in path.read_text()


def _synopsis_options(text, command):
    """Return the options of ``command``'s lines in a ``climb_planner ...`` synopsis block."""
    block, options = [], set()
    for line in text.splitlines():
        if line.startswith('climb_planner '):
            block = line.split()[1:2]
        elif not line.startswith(' '):                  # not a continuation line
            block = []
        if block == [command]:
            options.update(re.findall(r'--[a-z][a-z-]*', line))
    return options


@pytest.mark.parametrize('command', ['solve', 'reach', 'envelope'])
def test_the_synopses_list_what_help_offers(command):
    """docs/library.md lists every option of each command; the README every envelope one."""
    offered = set(re.findall(r'--[a-z][a-z-]*', run(command, '--help').stdout)) - {'--help'}
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with open(os.path.join(root, 'docs', 'library.md')) as stream:
        library = stream.read()
    assert _synopsis_options(library, command) == offered
    if command == 'envelope':
        with open(os.path.join(root, 'README.md')) as stream:
            assert _synopsis_options(stream.read(), command) == offered

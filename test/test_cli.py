"""The climb_planner command line: solve offline, and call a running node."""

import csv
import dataclasses
import json
import shutil
import subprocess
import sys

from climb_planner import PAPER_AIRCRAFT, solve_climb
import numpy as np
import pytest
from rosnode import PlannerProcess

PAPER_ARGS = ['--target-altitude', '35000', '--initial-speed', '960', '--horizon', '40']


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
    done = run('solve', *PAPER_ARGS, '--nodes', '500', '--max-iterations', '1', '--json')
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
        table = np.loadtxt(tmp_path / 'c.csv', delimiter=',', skiprows=1)
        np.testing.assert_array_equal(table[:, 2], local.gamma)

        refused = run('call', *PAPER_ARGS, '--horizon', '-3', '--timeout', '60')
        assert refused.returncode == 2
        assert 'horizon must be > 0' in refused.stderr
    finally:
        process.kill()


def test_call_without_a_node_times_out_cleanly():
    done = run('call', *PAPER_ARGS, '--node', '/nobody_here', '--timeout', '1')
    assert done.returncode == 1
    assert 'not available' in done.stderr and 'Traceback' not in done.stderr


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
    (['--scheme', 'rk45'], 'scheme must be one of euler, rk4'),
])
def test_bad_aircraft_and_scheme_exit_2(args, message):
    done = run('solve', *PAPER_ARGS, *args)
    assert done.returncode == 2 and message in done.stderr, done.stderr

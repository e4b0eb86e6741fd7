"""Start-up parameter values obey the rules runtime changes obey; a refused start is one line.

Each refused start runs the node's process with an empty kernel cache and
checks that it ended before compiling anything: exit status 2, one line on
its output naming the parameter, the rule and the value, no traceback.
"""

import os
import subprocess

import pytest
from rosnode import DOUBLE, INTEGER, node_command, PAPER, raw_parameter, running_planner

ORIGIN = 'given at start-up (-p, --params-file or launch)'


def start(tmp_path, *ros_args):
    """Run the node with ``ros_args`` and an empty kernel cache; return (process, cache)."""
    cache = tmp_path / 'cache'
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))      # wins over a built cache
    done = subprocess.run(node_command(*ros_args), capture_output=True, text=True, timeout=120,
                          env=env)
    return done, cache


@pytest.mark.parametrize('ros_args, says', [
    (['-p', 'scheme:=foo'], "parameter scheme: scheme must be one of euler, rk4, rk8, got 'foo'"),
    (['-p', 'accuracy:=5.0'], 'parameter accuracy: accuracy must be 0 (use nodes) or in (0, 1), '
     'got 5.0'),
    (['-p', 'aircraft.mass:=-1.0'], 'parameter aircraft.mass: aircraft.mass must be > 0, '
     'got -1.0'),
    (['-p', 'nodes:=1'], 'parameter nodes: nodes must be in [2, 1000000], got 1'),
    (['-p', 'path_max_poses:=1'], 'parameter path_max_poses: path_max_poses must be in '
     '[2, 1000001], got 1'),
    (['-p', 'nodes:=many'], "parameter nodes must be of type integer, got 'many' (string)"),
    (['-p', 'frame_id:=""'], 'parameter frame_id: frame_id must not be empty'),
    (['-p', 'initial_x:=.inf'], 'parameter initial_x: initial_x must be finite, got inf'),
    (['-p', 'use_sim_time:=5'], "Trying to set parameter 'use_sim_time' to '5'"),   # rclpy's
])
def test_a_start_up_value_that_breaks_its_rule_ends_the_start(tmp_path, ros_args, says):
    done, cache = start(tmp_path, *ros_args)
    output = done.stdout + done.stderr
    assert done.returncode == 2, output
    assert output.count('\n') == 1 and 'Traceback' not in output, output
    assert 'start refused: ' in output and says in output, output
    if 'use_sim_time' not in says:
        assert ORIGIN in output
    assert not list(cache.rglob('*.nbi'))              # nothing compiled


def test_a_params_file_is_checked_as_the_command_line_is(tmp_path):
    params = tmp_path / 'params.yaml'
    params.write_text('/**:\n  ros__parameters:\n    tolerance: -1.0\n')
    done, _ = start(tmp_path, '--params-file', str(params))
    assert done.returncode == 2
    assert f'parameter tolerance: tolerance must be > 0, got -1.0, {ORIGIN}' in done.stderr
    missing = start(tmp_path, '--params-file', str(tmp_path / 'nowhere.yaml'))[0]
    assert missing.returncode == 2 and 'Traceback' not in missing.stderr
    assert "start refused: failed to initialize rcl: Couldn't parse params file" in \
        missing.stderr


def test_an_integer_for_a_double_is_that_double_at_start_up_and_at_runtime(ros, tmp_path):
    params = tmp_path / 'params.yaml'
    params.write_text('/**:\n  ros__parameters:\n    initial_x: 250\n    tolerancee: 1.0\n')
    with running_planner('-p', 'initial_altitude:=1000', '--params-file', str(params)) as (
            process, tester):
        value = tester.get_parameter('initial_altitude')
        assert (value.type, value.double_value) == (DOUBLE, 1000.0)
        assert tester.get_parameter('initial_x').double_value == 250.0
        result = tester.plan({**PAPER, 'nodes': 500})
        assert result.successful, result.reason
        assert tester.spin_until(lambda: tester.trajectories)
        assert tester.trajectories[-1].data[501] == 1000.0      # h(0)
        changed = tester.set_parameter(raw_parameter('initial_altitude', INTEGER,
                                                     integer_value=2000))
        assert changed.successful, changed.reason
        value = tester.get_parameter('initial_altitude')
        assert (value.type, value.double_value) == (DOUBLE, 2000.0)
        _, err = process.output()
        assert "start-up parameter 'tolerancee' is not a parameter of this node" in err

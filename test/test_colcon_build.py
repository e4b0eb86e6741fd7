"""The package builds with colcon as on a ROS machine, and installs what `ros2 run` needs."""

import json
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope='module')
def install(tmp_path_factory):
    colcon = shutil.which('colcon', path=os.path.dirname(sys.executable)) or shutil.which('colcon')
    if colcon is None:
        pytest.skip('colcon is not installed (pip install colcon-common-extensions)')
    workspace = tmp_path_factory.mktemp('ws')
    (workspace / 'src').mkdir()
    shutil.copytree(ROOT, workspace / 'src' / 'climb_planner',
                    ignore=shutil.ignore_patterns('.git', '.venv', 'build', 'install', 'log',
                                                  '__pycache__', '*.egg-info'))
    done = subprocess.run([colcon, 'build', '--packages-select', 'climb_planner'],
                          cwd=workspace, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    return workspace / 'install' / 'climb_planner'


def test_installed_files(install):
    assert (install / 'share/ament_index/resource_index/packages/climb_planner').is_file()
    assert (install / 'share/climb_planner/package.xml').read_text() == (
        ROOT / 'package.xml').read_text()
    assert (install / 'share/climb_planner/config/climb_planner.yaml').read_text() == (
        ROOT / 'config/climb_planner.yaml').read_text()
    for executable in ('climb_planner_node', 'climb_planner'):
        assert os.access(install / 'lib/climb_planner' / executable, os.X_OK), executable


def test_installed_cli_solves(install):
    site = next(install.glob('lib/python3*/site-packages'))
    env = dict(os.environ, PYTHONPATH=str(site))
    done = subprocess.run(
        [sys.executable, str(install / 'lib/climb_planner/climb_planner'), 'solve',
         '--target-altitude', '35000', '--initial-speed', '960', '--horizon', '40',
         '--nodes', '300', '--json'], capture_output=True, text=True, env=env, timeout=300,
        cwd=install)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)['converged'] is True
    # The installed copy, not the checkout, did the work.
    probe = subprocess.run(
        [sys.executable, '-c', 'import climb_planner; print(climb_planner.__file__)'],
        capture_output=True, text=True, env=env, cwd=install)
    assert probe.stdout.startswith(str(site))


def test_yaml_lists_every_parameter_with_its_default():
    from climb_planner.node import AIRCRAFT_PARAMETERS, OUTPUT_PARAMETERS, SOLVER_PARAMETERS
    import yaml

    def flatten(tree, prefix=''):
        for key, value in tree.items():
            if isinstance(value, dict):
                yield from flatten(value, prefix + key + '.')
            else:
                yield prefix + key, value
    listed = dict(flatten(yaml.safe_load((ROOT / 'config/climb_planner.yaml').read_text())
                          ['/**']['ros__parameters']))
    declared = {name: default for name, (default, _, _) in
                {**SOLVER_PARAMETERS, **AIRCRAFT_PARAMETERS, **OUTPUT_PARAMETERS}.items()}
    assert listed == declared

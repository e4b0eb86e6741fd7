"""The package builds and tests with colcon as on a ROS machine; pip's quick start holds too."""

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
    colcon = colcon_command()
    workspace = tmp_path_factory.mktemp('ws')
    (workspace / 'src').mkdir()
    shutil.copytree(ROOT, workspace / 'src' / 'climb_planner',
                    ignore=shutil.ignore_patterns('.git', '.venv', 'build', 'install', 'log',
                                                  '__pycache__', '*.egg-info', '_kernels'))
    done = subprocess.run([colcon, 'build', '--packages-select', 'climb_planner'],
                          cwd=workspace, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    return workspace / 'install' / 'climb_planner'


def colcon_command():
    """Return the colcon executable; skip without it, but fail in CI (a skip hides a break)."""
    colcon = shutil.which('colcon', path=os.path.dirname(sys.executable)) or shutil.which('colcon')
    if colcon is None:
        if os.environ.get('CI'):
            pytest.fail('colcon is not installed, and CI must build with it')
        pytest.skip('colcon is not installed (pip install colcon-common-extensions)')
    return colcon


def test_colcon_test_runs_the_suite(install):
    """`colcon test` runs pytest on the package's tests and `colcon test-result` counts them."""
    workspace = install.parents[1]
    colcon = colcon_command()
    done = subprocess.run([colcon, 'test', '--packages-select', 'climb_planner',
                           '--pytest-args', 'test/test_model.py'],
                          cwd=workspace, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    result = subprocess.run([colcon, 'test-result', '--all'], cwd=workspace,
                            capture_output=True, text=True, timeout=60)
    collected = subprocess.run([sys.executable, '-m', 'pytest', '--collect-only', '-q',
                                'test/test_model.py'], cwd=ROOT, capture_output=True,
                               text=True, timeout=120)
    count = sum('::' in line for line in collected.stdout.splitlines())
    assert count > 0
    assert f'Summary: {count} tests, 0 errors, 0 failures, 0 skipped' in result.stdout, (
        result.stdout + result.stderr)


def test_installed_files(install):
    assert (install / 'share/ament_index/resource_index/packages/climb_planner').is_file()
    assert (install / 'share/climb_planner/package.xml').read_text() == (
        ROOT / 'package.xml').read_text()
    assert (install / 'share/climb_planner/config/climb_planner.yaml').read_text() == (
        ROOT / 'config/climb_planner.yaml').read_text()
    assert (install / 'share/climb_planner/LICENSE').read_text() == (ROOT / 'LICENSE').read_text()
    assert (install / 'share/climb_planner/launch/climb_planner.launch.py').read_text() == (
        ROOT / 'launch/climb_planner.launch.py').read_text()
    for executable in ('climb_planner_node', 'climb_planner'):
        assert os.access(install / 'lib/climb_planner' / executable, os.X_OK), executable


def test_installed_cli_solves(install, tmp_path):
    """The installed CLI solves, with the kernels ``colcon build`` compiled: none compiles now."""
    site = next(install.glob('lib/python3*/site-packages'))
    assert list(site.glob('climb_planner/_kernels/*/complete-*'))
    user = tmp_path / 'cache'
    env = dict(os.environ, PYTHONPATH=str(site), XDG_CACHE_HOME=str(user))
    env.pop('NUMBA_CACHE_DIR', None)
    done = subprocess.run(
        [sys.executable, str(install / 'lib/climb_planner/climb_planner'), 'solve',
         '--target-altitude', '35000', '--initial-speed', '960', '--horizon', '40',
         '--nodes', '300', '--json'], capture_output=True, text=True, env=env, timeout=300,
        cwd=install)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)['converged'] is True
    assert 'compiling' not in done.stderr and not list(user.rglob('*.nbi'))
    # The installed copy, not the checkout, did the work.
    probe = subprocess.run(
        [sys.executable, '-c', 'import climb_planner; print(climb_planner.__file__)'],
        capture_output=True, text=True, env=env, cwd=install)
    assert probe.stdout.startswith(str(site))


def test_yaml_lists_every_parameter_with_its_default():
    from climb_planner.ros.parameters import DECLARED_PARAMETERS
    import yaml

    def flatten(tree, prefix=''):
        for key, value in tree.items():
            if isinstance(value, dict):
                yield from flatten(value, prefix + key + '.')
            else:
                yield prefix + key, value
    listed = dict(flatten(yaml.safe_load((ROOT / 'config/climb_planner.yaml').read_text())
                          ['/**']['ros__parameters']))
    declared = {name: default for name, (default, _, _) in DECLARED_PARAMETERS.items()}
    assert listed == declared
    # Each integer range its comment states is the declared one.
    for line in (ROOT / 'config/climb_planner.yaml').read_text().splitlines():
        name, _, comment = line.strip().partition(':')
        ranges = DECLARED_PARAMETERS.get(name, (None, None, {}))[2].get('integer_range')
        if ranges:
            assert f'({ranges[0].from_value} .. {ranges[0].to_value})' in comment, line


QUICK_START_SOLVE = ('from climb_planner import solve_climb; '
                     's = solve_climb(35000.0, 960.0, 40.0, nodes=300); print(s.converged)')


def test_quick_start_commands_in_order_in_one_clone(tmp_path):
    """README command 1 (pip install ., a solve), then command 2 (pip install -e .).

    Both in one clone, as a newcomer runs them; afterwards the library imports
    from any folder. (Dependencies come from this environment, so that only the
    package itself is installed: the part that broke.)
    """
    clone = tmp_path / 'clone'
    shutil.copytree(ROOT, clone, ignore=shutil.ignore_patterns(
        '.git', '.venv', 'build', 'install', 'log', '__pycache__', '*.egg-info', '_kernels'))
    venv = tmp_path / 'venv'
    subprocess.run([sys.executable, '-m', 'venv', str(venv)], check=True, timeout=300)
    python = str(venv / 'bin' / 'python')
    site = subprocess.run([python, '-c', 'import sysconfig; print(sysconfig.get_path("purelib"))'],
                          capture_output=True, text=True, check=True).stdout.strip()
    ours = subprocess.run([sys.executable, '-c', 'import numpy, os; '
                           'print(os.path.dirname(os.path.dirname(numpy.__file__)))'],
                          capture_output=True, text=True, check=True).stdout.strip()
    pathlib.Path(site, 'dependencies.pth').write_text(ours + '\n')
    elsewhere = tmp_path / 'elsewhere'
    elsewhere.mkdir()
    env = {**os.environ, 'XDG_CACHE_HOME': str(tmp_path / 'cache')}
    for name in ('NUMBA_CACHE_DIR', 'PYTHONPATH'):      # a newcomer's shell has neither
        env.pop(name, None)

    def run(*args, cwd=clone):
        done = subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=600,
                              env=env)
        assert done.returncode == 0, done.stdout + done.stderr
        return done.stdout.strip()

    pip = [python, '-m', 'pip', 'install', '-q', '--no-deps']
    # Each install compiles the kernels into the package (setup.py): the solves load them.
    user_cache = tmp_path / 'cache'
    run(*pip, '.')
    assert list(pathlib.Path(site).glob('climb_planner/_kernels/*/complete-*'))
    assert run(python, '-c', QUICK_START_SOLVE, cwd=elsewhere) == 'True'
    run(*pip, '-e', '.')
    assert not pathlib.Path(site, 'climb_planner').exists()     # nothing left behind
    assert list(clone.glob('climb_planner/_kernels/*/complete-*'))
    assert run(python, '-c', QUICK_START_SOLVE, cwd=elsewhere) == 'True'
    assert not list(user_cache.rglob('*.nbi'))
    where = run(python, '-c', 'import climb_planner; print(climb_planner.__file__)',
                cwd=elsewhere)
    assert where == str(clone / 'climb_planner' / '__init__.py')


class _Recorded:
    """Stands in for a launch / launch_ros class: records what it was built with."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def _launch_file(install, monkeypatch):
    """Execute the installed launch file against stand-ins for launch and launch_ros.

    (Neither is on the package index; a real ``ros2 launch`` runs it from outside.)
    Returns its namespace: ``generate_launch_description`` and ``node_actions``.
    """
    import types
    share = install / 'share'
    actions = ('DeclareLaunchArgument', 'EmitEvent', 'OpaqueFunction', 'RegisterEventHandler')
    modules = {
        'ament_index_python': types.ModuleType('ament_index_python'),
        'ament_index_python.packages': types.SimpleNamespace(
            get_package_share_directory=lambda package: str(share / package)),
        'launch': types.SimpleNamespace(LaunchDescription=_Recorded),
        'launch.actions': types.SimpleNamespace(**{name: _Recorded for name in actions}),
        'launch.events': types.SimpleNamespace(matches_action=_Recorded),
        'launch.substitutions': types.SimpleNamespace(LaunchConfiguration=_Recorded),
        'launch_ros': types.ModuleType('launch_ros'),
        'launch_ros.actions': types.SimpleNamespace(Node=_Recorded, LifecycleNode=_Recorded),
        'launch_ros.event_handlers': types.SimpleNamespace(OnStateTransition=_Recorded),
        'launch_ros.events.lifecycle': types.SimpleNamespace(ChangeState=_Recorded),
    }
    for name, module in modules.items():
        monkeypatch.setitem(sys.modules, name, module)
    path = share / 'climb_planner/launch/climb_planner.launch.py'
    namespace = {}
    exec(compile(path.read_text(), str(path), 'exec'), namespace)
    return namespace


def test_launch_file_declares_its_arguments_with_descriptions(install, monkeypatch):
    launch = _launch_file(install, monkeypatch)
    description = launch['generate_launch_description']()
    *declared, opaque = description.args[0]
    arguments = {a.args[0]: a.kwargs['default_value'] for a in declared}
    assert arguments == {
        'namespace': '', 'node_name': 'climb_planner', 'use_sim_time': 'false',
        'log_level': 'info', 'managed': 'false', 'autostart': 'false',
        'params_file': str(install / 'share/climb_planner/config/climb_planner.yaml')}
    assert all(a.kwargs['description'] for a in declared)
    assert os.path.isfile(arguments['params_file'])
    assert callable(opaque.kwargs['function'])


def test_launch_file_starts_the_node_the_arguments_describe(install, monkeypatch):
    launch = _launch_file(install, monkeypatch)
    params = str(install / 'share/climb_planner/config/climb_planner.yaml')
    values = {'namespace': 'fleet', 'node_name': 'planner_a', 'params_file': params,
              'use_sim_time': 'true', 'log_level': 'debug', 'managed': 'false',
              'autostart': 'false'}
    (node,) = launch['node_actions'](values)
    assert (node.kwargs['package'], node.kwargs['executable']) == ('climb_planner',
                                                                   'climb_planner_node')
    assert (node.kwargs['name'], node.kwargs['namespace']) == ('planner_a', 'fleet')
    assert node.kwargs['parameters'] == [params, {'use_sim_time': True}]
    assert node.kwargs['arguments'] == ['--ros-args', '--log-level', 'debug']
    assert os.access(install / 'lib/climb_planner' / node.kwargs['executable'], os.X_OK)
    (managed,) = launch['node_actions']({**values, 'managed': 'true'})
    assert managed.kwargs['executable'] == 'climb_planner_lifecycle_node'
    assert os.access(install / 'lib/climb_planner' / managed.kwargs['executable'], os.X_OK)
    # autostart: configure at once, activate on reaching inactive.
    started, handler, configure = launch['node_actions'](
        {**values, 'managed': 'true', 'autostart': 'true'})
    from lifecycle_msgs.msg import Transition
    assert configure.kwargs['event'].kwargs['transition_id'] == Transition.TRANSITION_CONFIGURE
    on_inactive = handler.args[0].kwargs
    assert on_inactive['goal_state'] == 'inactive' and on_inactive['target_lifecycle_node'] is (
        started)
    assert on_inactive['handle_once']       # a later deactivate stays
    (activate,) = on_inactive['entities']
    assert activate.kwargs['event'].kwargs['transition_id'] == Transition.TRANSITION_ACTIVATE
    with pytest.raises(FileNotFoundError, match='params_file'):
        launch['node_actions']({**values, 'params_file': '/my/params.yaml'})
    with pytest.raises(ValueError, match='true or false'):
        launch['node_actions']({**values, 'managed': 'yes'})

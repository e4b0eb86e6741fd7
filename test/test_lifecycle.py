"""Start and stop the node as scripts, terminals, containers and launch do; assert every exit.

Each run is a bash script, as a user would write it: ``climb_planner_node &``
(a background job of a non-interactive shell: SIGINT is ignored at exec), wait
for the node's ``ready`` line, maybe plan with ``climb_planner call``, then
signal it and ``wait`` for its exit status. Nothing here waits for a fixed
time: the script blocks on what the node prints and on its exit; the test's
timeout only turns a hang into a failure.
"""

import os
import pathlib
import shlex
import signal
import subprocess
import sys

import pytest
from rosnode import node_command, PlannerProcess, tool_command

#: Waits for the node's 'ready' line (or its death), as a script would.
SCRIPT = """
set -u
log={log}
{node} > "$log" 2>&1 &
pid=$!
until grep -q 'ready' "$log"; do kill -0 $pid 2>/dev/null || break; sleep 0.02; done
{action}
echo signalled
wait $pid
echo "exit=$?"
kill $(jobs -p) 2> /dev/null   # a client still waiting for the stopped node
wait
"""

PLAN = ('{call} call --target-altitude 35000 --initial-speed 960 --horizon 40 --nodes {nodes} '
        '--node /{name} --timeout 60 > /dev/null')

#: mode -> (runs, what the script does once the node is ready)
MODES = {
    'sigint': (4, 'kill -INT $pid'),
    'plan then sigint': (4, PLAN + '\nkill -INT $pid'),
    'sigterm': (3, 'kill -TERM $pid'),
    'plan then sigterm': (3, PLAN + '\nkill -TERM $pid'),
    'two sigints': (3, 'kill -INT $pid; kill -INT $pid'),
    # A handler interrupted by the next signal must not deadlock (one did, in Event.set).
    'a volley of signals': (3, 'for i in 1 2 3 4 5 6 7 8 9 10; do kill -INT $pid; '
                               'kill -TERM $pid; done 2> /dev/null'),
    'sigint with a long plan in flight': (
        3, PLAN.replace('> /dev/null', '> /dev/null 2>&1 &').replace('{nodes}', '1000000')
        + '\nkill -INT $pid'),
}
RUNS = [(mode, k) for mode, (count, _) in MODES.items() for k in range(count)]


def run_script(tmp_path, name, action, env=None):
    """Run one start-and-stop script; return (its stdout, the node's log)."""
    log = tmp_path / f'{name}.log'
    node = shlex.join(node_command('-r', f'__node:={name}'))
    script = SCRIPT.format(log=shlex.quote(str(log)), node=node, action=action.format(
        call=shlex.join(tool_command()), name=name, nodes=500))
    try:
        done = subprocess.run(['bash', '-c', script], capture_output=True, text=True,
                              timeout=120, env=env)
    except subprocess.TimeoutExpired as hung:
        pytest.fail(f'the script hung: {hung.stdout!r}; node log: {log.read_text()!r}')
    return done, log.read_text()


@pytest.mark.parametrize('mode, k', RUNS, ids=[f'{m}-{k}' for m, k in RUNS])
def test_script_started_node_stops_cleanly(tmp_path, mode, k):
    name = f'stop_{mode.replace(" ", "_")}_{k}_{os.getpid()}'
    done, log = run_script(tmp_path, name, MODES[mode][1])
    assert 'ready' in log, log
    assert done.returncode == 0 and done.stdout.strip().endswith('exit=0'), (done, log)
    for sign in ('Traceback', 'Segmentation', 'core dumped', 'RCLError', 'Error'):
        assert sign not in log + done.stderr, log + done.stderr


@pytest.mark.parametrize('number', [signal.SIGINT, signal.SIGTERM])
def test_foreground_node_stops_cleanly(ros, number):
    """Started directly (SIGINT not ignored, as from a terminal or launch)."""
    process = PlannerProcess()
    try:
        assert process.wait_for_output('ready'), process.output()
        status, out, err = process.signal(number)
    finally:
        process.stop()
    assert status == 0 and 'Traceback' not in out + err, err


def test_stop_during_a_cold_start(tmp_path):
    """SIGTERM while the kernels compile (empty cache): out at once, helper gone too."""
    cache = tmp_path / 'cache'
    env = dict(os.environ, XDG_CACHE_HOME=str(cache))
    env.pop('NUMBA_CACHE_DIR', None)
    # Signal once the first compiled kernel is in the cache: start-up is under way.
    action = ('until [ -n "$(find {cache} -name \'*.nbi\' 2> /dev/null)" ]; do '
              'kill -0 $pid 2>/dev/null || break; sleep 0.02; done\nkill -TERM $pid')
    script = SCRIPT.replace("until grep -q 'ready' \"$log\"", 'until true')
    log = tmp_path / 'cold.log'
    done = subprocess.run(['bash', '-c', script.format(
        log=shlex.quote(str(log)), node=shlex.join(node_command()),
        action=action.format(cache=shlex.quote(str(cache))))],
        capture_output=True, text=True, timeout=120, env=env)
    text = log.read_text()
    assert done.stdout.strip().endswith('exit=0') and 'Traceback' not in text, (done, text)
    assert 'ready' not in text                  # it stopped before it was ready
    helpers = subprocess.run(['pgrep', '-f', 'climb_planner.precompile import _helper'],
                             capture_output=True, text=True)
    assert str(cache) not in helpers.stdout


def test_console_script_is_the_light_entry_point():
    """The installed command installs its signal handlers before importing rclpy or numba."""
    probe = subprocess.run(
        [sys.executable, '-c', 'import sys, climb_planner.entry; '
         'print(sorted(m for m in ("rclpy", "numpy", "numba") if m in sys.modules))'],
        capture_output=True, text=True, timeout=60)
    assert probe.stdout.strip() == '[]', probe
    setup = (pathlib.Path(__file__).resolve().parents[1] / 'setup.py').read_text()
    assert "'climb_planner_node = climb_planner.entry:node'" in setup

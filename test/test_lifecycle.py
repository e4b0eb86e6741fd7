"""Start and stop the node as scripts, terminals, containers and launch do; assert every exit.

Each run is a bash script, as a user would write it: ``climb_planner_node &``
(a background job of a non-interactive shell: SIGINT is ignored at exec), wait
for the node's ``ready`` line, maybe plan with ``climb_planner call``, then
signal it and ``wait`` for its exit status. Nothing here waits for a fixed
time: the script blocks on what the node prints and on its exit; the test's
timeout only turns a hang into a failure.
"""

import contextlib
import os
import pathlib
import random
import shlex
import signal
import subprocess
import sys
import time

from climb_planner import solve_climb
from climb_planner.ros import messages
import pytest
from rosnode import lifecycle_command, node_command, PAPER, PlannerProcess, running_planner
from rosnode import tool_command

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
    text = log + done.stderr
    assert not any(fault in text for fault in FAULTS + ('RCLError',)), text
    # ROS's ERROR and FATAL lines; Fast DDS's own lines ('[RTPS_TRANSPORT_SHM Error] ...',
    # from its shared memory) are no fault of the node's.
    assert not [line for line in text.splitlines()
                if '[ERROR] [' in line or '[FATAL] [' in line], text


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


#: (executable, the second signal, the gap [s] between the two): a second signal during the
#: stop, at real gaps (back to back, two signals merge into one).
SECOND_SIGNALS = [('node', signal.SIGINT, 0.05), ('node', signal.SIGTERM, 0.2),
                  ('node', signal.SIGINT, 0.5), ('lifecycle', signal.SIGTERM, 0.05),
                  ('lifecycle', signal.SIGINT, 0.2)]


@pytest.mark.parametrize('program, number, gap', SECOND_SIGNALS)
def test_a_second_signal_during_the_stop_changes_nothing(program, number, gap):
    """SIGINT, then SIGINT or SIGTERM ``gap`` s later: exit 0, no traceback, either executable.

    The first signal goes once the node has said it is up; the gap counts from
    the node's ``stopping`` line, the second signal's moment then falls in the
    stop's teardown or after the exit, as the machine goes: both must end with 0.
    """
    managed = program == 'lifecycle'
    process = PlannerProcess(program=lifecycle_command() if managed else None)
    try:
        assert process.wait_for_output('unconfigured' if managed else 'ready'), process.output()
        process.process.send_signal(signal.SIGINT)
        assert process.wait_for_output('stopping'), process.output()
        time.sleep(gap)
        status, out, err = process.signal(number)
    finally:
        process.stop()
    assert status == 0 and not any(fault in out + err for fault in FAULTS), (status, err)


#: Cold starts stopped at a random moment each, SIGINT and SIGTERM alternating, the ways of
#: sending them alternating too (a new seed each run: benchmarks/stress_stops.py runs 300).
RANDOM_STOPS = int(os.environ.get('CLIMB_PLANNER_RANDOM_STOPS', '8'))
#: What must never be in the output of a node that was stopped.
FAULTS = ('Traceback', 'Exception ignored', 'Fatal Python error', 'Segmentation', 'core dumped')


def handlers_installed(pid):
    """Tell whether process ``pid`` catches SIGTERM yet (``StopSignals``: its first act).

    Before that the interpreter is still starting (twice: the ROS wheels'
    ``.pth`` re-executes it), and no program can decide what a signal does.
    """
    try:
        with open(f'/proc/{pid}/status') as status:
            caught = next(line for line in status if line.startswith('SigCgt:'))
    except (OSError, StopIteration):
        return False
    return bool(int(caught.split()[1], 16) & (1 << (signal.SIGTERM - 1)))


def processes_with(text):
    """Return the pids of processes whose environment contains ``text``."""
    found = []
    for entry in pathlib.Path('/proc').iterdir():
        try:
            if entry.name.isdigit() and text.encode() in (entry / 'environ').read_bytes():
                found.append(int(entry.name))
        except OSError:
            pass
    return found


def start_cold(cache, log):
    """Start the node (a process group of its own) with its kernel cache in ``cache``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))      # wins over a built cache
    with open(log, 'w') as stream:
        process = subprocess.Popen(node_command(), stdout=stream, stderr=subprocess.STDOUT,
                                   env=env, start_new_session=True)
    while not handlers_installed(process.pid):
        assert process.poll() is None, log.read_text()
        time.sleep(0.001)
    return process


def test_a_stop_at_any_moment_of_a_cold_start(tmp_path, ros):
    """SIGINT or SIGTERM at a random moment of a cold start: exit 0 and nothing left behind.

    The moments are drawn over the whole start (imports, rclpy and the
    parameters, compiling in the node and in its helper, discovery, 'ready')
    as long as a cold start takes here, from the moment the node's handlers
    exist. Even runs compile into an empty cache; odd runs share one, left
    as the stops before left it (interrupted mid-write, maybe): a last start
    on it must plan the paper case exactly as this process does.
    """
    seed = random.SystemRandom().randrange(10 ** 6)
    rng = random.Random(seed)
    started = time.monotonic()
    first = start_cold(tmp_path / 'measure', tmp_path / 'measure.log')
    while 'ready' not in (tmp_path / 'measure.log').read_text():
        assert first.poll() is None, (tmp_path / 'measure.log').read_text()
        time.sleep(0.01)
    cold = time.monotonic() - started
    first.send_signal(signal.SIGINT)
    assert first.wait(60) == 0
    shared = tmp_path / 'shared'
    stops = []
    for k in range(RANDOM_STOPS):
        cache = shared if k % 2 else tmp_path / f'cache{k}'
        log = tmp_path / f'run{k}.log'
        number = (signal.SIGINT, signal.SIGTERM)[k // 2 % 2]
        moment = rng.uniform(0.0, 1.1 * cold)
        process = start_cold(cache, log)
        time.sleep(moment)
        sent = time.monotonic()
        if k % 4 < 2:
            process.send_signal(number)         # as launch, kill or a container stops it
        else:
            os.killpg(process.pid, number)      # as a terminal's Ctrl-C: its whole group
        try:
            status = process.wait(60)
        except subprocess.TimeoutExpired:
            process.kill()
            pytest.fail(f'run {k} (seed {seed}) hung after {number!r} at {moment:.2f} s: '
                        + log.read_text())
        stops.append(time.monotonic() - sent)
        text = log.read_text()
        context = f'run {k} (seed {seed}), {number!r} at {moment:.2f} s: {text!r}'
        assert status == 0 and not any(fault in text for fault in FAULTS), context
        # The helper too: killed by the node, or (started in the very instant of the
        # stop) ending on its own as soon as it reads that its stdin closed.
        deadline = time.monotonic() + 10.0
        while processes_with(str(cache)) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert processes_with(str(cache)) == [], context
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, 0)
            pytest.fail(f'a process is left in the group: {context}')
    print(f'cold start {cold:.2f} s; {RANDOM_STOPS} stops (seed {seed}): exit after the '
          f'signal in at most {max(stops):.3f} s, median {sorted(stops)[len(stops) // 2]:.3f} s')
    with running_planner(env={'NUMBA_CACHE_DIR': str(shared)}) as (process, client):
        result = client.plan({**PAPER, 'nodes': 2000, 'scheme': 'rk8'})
        assert result.successful, result.reason
        local = solve_climb(**PAPER, nodes=2000, scheme='rk8')
        final = messages.parse_reason(result.reason)
        assert [float(final[name]) for name in ('gamma', 'V', 'x')] == [
            local.state(-1)[name] for name in ('gamma', 'V', 'x')]


def test_console_script_is_the_light_entry_point():
    """The installed command installs its signal handlers before importing rclpy or numba."""
    probe = subprocess.run(
        [sys.executable, '-c', 'import sys, climb_planner.ros.entry; '
         'print(sorted(m for m in ("rclpy", "numpy", "numba") if m in sys.modules))'],
        capture_output=True, text=True, timeout=60)
    assert probe.stdout.strip() == '[]', probe
    setup = (pathlib.Path(__file__).resolve().parents[1] / 'setup.py').read_text()
    assert "'climb_planner_node = climb_planner.ros.entry:node'" in setup

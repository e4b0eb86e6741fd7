"""The README's and the docs' examples are what the code prints: they cannot go stale.

Only what varies from run to run is masked: solve times and stamps.
"""

import pathlib
import re
import shlex
import subprocess

from builtin_interfaces.msg import Time
from climb_planner import solve_climb
from climb_planner.ros import messages
import pytest
from rcl_interfaces.msg import Parameter, ParameterValue
from rosnode import PAPER, tool_command

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: The README, then the interface reference (the service's examples).
README = '\n'.join((ROOT / page).read_text() for page in ('README.md', 'docs/interface.md'))


def block_after(marker):
    """Return the first fenced code block after ``marker`` in the README or the docs."""
    start = README.index(marker)
    opening = README.index('```', start)
    body = README.index('\n', opening) + 1
    return README[body:README.index('```', body)]


def mask(text):
    """Blank out what differs between runs: solve times and stamps."""
    text = re.sub(r'solve [0-9.]+ ms', 'solve * ms', text)
    text = re.sub(r'solve_time_s=[0-9.]+', 'solve_time_s=*', text)
    return re.sub(r'stamp=[0-9.]+', 'stamp=*', text)


def test_quick_start_prints_what_the_readme_shows(tmp_path):
    command = next(line for line in block_after('## Quick start').split('&&')
                   if 'climb_planner solve' in line)
    args = shlex.split(command.replace('climb.png', str(tmp_path / 'climb.png')))
    done = subprocess.run(tool_command() + args[1:], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    assert mask(done.stdout) == mask(block_after('Output of the first'))
    assert (tmp_path / 'climb.png').read_bytes()[:4] == b'\x89PNG'


def test_the_reason_shown_is_the_reason_given():
    shown = block_after('On success it carries').strip()
    reason = messages.plan_reason(1, Time(sec=1, nanosec=2), solve_climb(**PAPER))
    assert mask(shown) == mask(reason)


def field(name, **value):
    return Parameter(name=name, value=ParameterValue(**value))


SPEED = field('initial_speed', type=3, double_value=960.0)
TARGET = field('target_altitude', type=3, double_value=35000.0)


@pytest.mark.parametrize('parameters', [
    [TARGET],
    [TARGET, SPEED, field('horizon', type=3, double_value=40.0),
     field('horizon', type=3, double_value=30.0)],
    [TARGET, field('initial_speed', type=4, string_value='fast'),
     field('horizon', type=3, double_value=40.0)],
    [TARGET, SPEED, field('horizon', type=3, double_value=0.0)],
    [TARGET, SPEED, field('horizon', type=3, integer_value=40)],
    [TARGET, SPEED, field('horizon')],
])
def test_the_refusals_shown_are_the_refusals_given(parameters):
    with pytest.raises(messages.RequestError) as refused:
        messages.parse_plan_request(parameters)
    assert f'invalid request: {refused.value}\n' in block_after('On failure it says')


def test_the_failed_plan_shown_is_the_one_given():
    failed = solve_climb(40000.0, 960.0, 40.0)
    assert mask(messages.failure_reason(failed) + '\n') in mask(block_after('On failure it says'))

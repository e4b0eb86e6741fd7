"""docs/interface.md against the code's tables: a field, parameter or key without its row fails.

And the links between the README, CONTRIBUTING and docs/ lead to pages that exist.
"""

import pathlib
import re

from builtin_interfaces.msg import Time
from climb_planner import solve_climb
from climb_planner.numerics.inputs import DEFAULTS
from climb_planner.ros import diagnostics, messages
from climb_planner.ros.feasibility import ENVELOPE_FIELDS, REACH_FIELDS
from climb_planner.ros.parameters import AIRCRAFT_PARAMETERS, AIRCRAFT_PREFIX, DECLARED_PARAMETERS
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
INTERFACE = (ROOT / 'docs/interface.md').read_text()


def section(title):
    """Return the text of the '## <title>...' section of docs/interface.md."""
    start = INTERFACE.index(f'\n## {title}')
    end = INTERFACE.find('\n## ', start + 1)
    return INTERFACE[start:end if end >= 0 else None]


def shown(value):
    """Return how the parameter table writes a default."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return f'`{value}`'
    return repr(value)


@pytest.mark.parametrize('name', sorted(n for n in DECLARED_PARAMETERS
                                        if not n.startswith(AIRCRAFT_PREFIX)))
def test_every_parameter_has_its_row_with_its_default(name):
    default = DECLARED_PARAMETERS[name][0]
    row = re.search(rf'^\| `{re.escape(name)}` \| ([^|]+) \|', section('Parameters'), re.M)
    assert row, f'no row for parameter {name} in docs/interface.md'
    assert row.group(1).strip() == shown(default), (name, row.group(1))


def test_every_aircraft_constant_is_named():
    text = section('Parameters')
    for name in AIRCRAFT_PARAMETERS:
        assert f'`{name[len(AIRCRAFT_PREFIX):]}`' in text, name


@pytest.mark.parametrize('name', sorted(messages.REQUEST_FIELDS))
def test_every_plan_request_field_has_its_row(name):
    table = section('Service `~/plan`')
    assert re.search(rf'^\|[^|\n]*`{name}`', table, re.M), name
    if name in DEFAULTS:
        assert name in section('Parameters')      # its default is a parameter's


@pytest.mark.parametrize('name', sorted(set(REACH_FIELDS) | set(ENVELOPE_FIELDS)))
def test_every_feasibility_field_is_named(name):
    assert f'`{name}`' in section('Services `~/reach` and `~/envelope`'), name


def test_every_diagnostics_key_is_named():
    health = diagnostics.PlannerHealth()
    health.notes.update({'kernels': 'compiled', 'messages': 'CDR bytes'})
    solution = solve_climb(35000.0, 960.0, 40.0, nodes=200)
    settings = {**DEFAULTS, 'target_altitude': 35000.0, 'initial_speed': 960.0,
                'horizon': 40.0, 'nodes': 200}
    health.record(settings, solution, (1, Time(sec=1)))
    _, _, _, _, values = health.fields('/climb_planner: planner', '/climb_planner')
    text = section('Diagnostics')
    missing = [key for key, _ in values if f'`{key}`' not in text]
    assert not missing, f'diagnostics keys without their description: {missing}'


def test_the_trajectory_layout_is_the_one_written():
    text = section('Topics')
    for label, _, _ in messages._trajectory_layout(solve_climb(35000.0, 960.0, 40.0, nodes=4),
                                                   7)[0]:
        assert f'label: "{label.replace("7", "<number>")}"' in text, label


@pytest.mark.parametrize('page', ['README.md', 'CONTRIBUTING.md', *(
    str(p.relative_to(ROOT)) for p in sorted((ROOT / 'docs').glob('*.md')))])
def test_links_lead_to_pages_that_exist(page):
    path = ROOT / page
    for target in re.findall(r'\]\(([^)#]+\.md)(?:#[^)]*)?\)', path.read_text()):
        assert (path.parent / target).is_file(), f'{page} links to a missing {target}'

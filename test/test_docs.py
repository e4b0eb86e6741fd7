"""docs/interface.md against the code's tables: a field, parameter or key without its row fails.

And the links between the README, CONTRIBUTING and docs/ lead to pages and headings that exist.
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


PAGES = ['README.md', 'CONTRIBUTING.md',
         *(str(p.relative_to(ROOT)) for p in sorted((ROOT / 'docs').glob('*.md')))]


def prose(text):
    """Return ``text`` without its fenced code blocks (no links or headings there)."""
    return re.sub(r'^```.*?^```[^\n]*$', '', text, flags=re.M | re.S)


def anchors(path):
    """Return the anchors GitHub gives the headings of the markdown page ``path``.

    Lowercase, punctuation other than '-' and '_' dropped, spaces to '-'; a
    repeated anchor gets '-1', '-2', ... as GitHub numbers them.
    """
    seen = {}
    for title in re.findall(r'^#{1,6} +(.+?) *#* *$', prose(path.read_text()), re.M):
        title = re.sub(r'\[([^]]*)\]\([^)]*\)', r'\1', title)      # a link: its text
        anchor = re.sub(r'[^\w\- ]', '', title.lower()).replace(' ', '-')
        count = seen.get(anchor, 0)
        seen[anchor] = count + 1
        yield anchor if count == 0 else f'{anchor}-{count}'


@pytest.mark.parametrize('page', PAGES)
def test_links_lead_to_pages_and_headings_that_exist(page):
    path = ROOT / page
    for target in re.findall(r'\]\(([^)\s]+)\)', prose(path.read_text())):
        if re.match(r'[a-z]+:', target):
            continue                                    # https:, mailto: ...
        name, _, anchor = target.partition('#')
        linked = (path.parent / name).resolve() if name else path
        assert linked.exists(), f'{page} links to a missing {name}'
        if anchor:
            assert anchor in set(anchors(linked)), f'{page} links to a missing #{anchor} of {name}'


@pytest.mark.parametrize('page', PAGES)
def test_other_sections_are_named_by_links(page):
    """A section of another page is a link to it, not a title in quotes."""
    quoted = re.findall(r'\(see "[^"]+"[^)]*\)', prose((ROOT / page).read_text()))
    assert not quoted, f'{page} names sections without linking them: {quoted}'


def test_anchors_are_made_as_github_makes_them(tmp_path):
    page = tmp_path / 'page.md'
    page.write_text('# Title\n\n## Install and first start: `python b/c.py --rounds 4 ../base`\n'
                    '```sh\n# not a heading\n```\n## Services `~/reach` and `~/envelope`\n'
                    '## Title\n')
    assert list(anchors(page)) == [
        'title', 'install-and-first-start-python-bcpy---rounds-4-base',
        'services-reach-and-envelope', 'title-1']

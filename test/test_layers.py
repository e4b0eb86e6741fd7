"""The package's shape: layers in folders, no import cycle, no file over 400 lines.

Read from the sources (every import, also those inside functions): the
numerics import neither the ROS adapters nor rclpy; no module imports one that
imports it back, however indirectly.
"""

import ast
import pathlib
import re

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / 'climb_planner'
MAX_LINES = 400
#: What the numerics may import from the package outside their folder.
NUMERICS_MAY_USE = {'climb_planner._jit'}
ROS_PACKAGES = ('rclpy', 'rcl_interfaces', 'std_msgs', 'nav_msgs', 'geometry_msgs',
                'diagnostic_msgs', 'builtin_interfaces', 'lifecycle_msgs')


def module_name(path):
    parts = path.relative_to(PACKAGE.parent).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


MODULES = {module_name(path): path for path in PACKAGE.rglob('*.py')}


def imports(name):
    """Return the modules ``name`` imports: package modules resolved, others as written."""
    path = MODULES[name]
    package = name if path.name == '__init__.py' else name.rpartition('.')[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                anchor = package.split('.')[:len(package.split('.')) - node.level + 1]
                base = '.'.join(anchor + ([base] if base else []))
            for alias in node.names:
                candidate = f'{base}.{alias.name}'
                found.add(candidate if candidate in MODULES else base)
    return found


GRAPH = {name: {m for m in imports(name) if m in MODULES and m != name} for name in MODULES}


def test_no_file_is_over_the_limit():
    long = {name: len(path.read_text().splitlines()) for name, path in MODULES.items()}
    assert not {name: n for name, n in long.items() if n > MAX_LINES}


def test_the_numerics_know_nothing_of_ros():
    for name in MODULES:
        if name.startswith('climb_planner.numerics'):
            outside = {m for m in GRAPH[name] if not m.startswith('climb_planner.numerics')}
            assert outside <= NUMERICS_MAY_USE | {'climb_planner'}, (name, outside)
            ros = {m for m in imports(name) if m.split('.')[0] in ROS_PACKAGES}
            assert not ros, (name, ros)


def test_no_import_cycle():
    state = {}

    def visit(name, trail):
        state[name] = 'open'
        for other in sorted(GRAPH[name]):
            if state.get(other) == 'open':
                raise AssertionError('import cycle: ' + ' -> '.join(trail + [name, other]))
            if other not in state:
                visit(other, trail + [name])
        state[name] = 'done'
    for name in sorted(MODULES):
        if name not in state:
            visit(name, [])


def test_the_graph_is_read():
    """The checks above see the imports (a parser that saw none would pass them)."""
    assert 'climb_planner.numerics.sweep' in GRAPH['climb_planner.numerics.newton']
    assert 'climb_planner.ros.signals' in GRAPH['climb_planner.ros.entry']
    assert 'climb_planner.ros.run' in GRAPH['climb_planner.ros.entry']      # inside a function
    assert 'climb_planner._jit' in GRAPH['climb_planner.numerics.sweep']


def test_package_xml_names_every_ros_package_the_code_imports():
    """Every ROS package the package or its launch file imports is an exec_depend."""
    root = PACKAGE.parent
    declared = set(re.findall(r'<exec_depend>(\w+)</exec_depend>',
                              (root / 'package.xml').read_text()))
    used = {module.split('.')[0] for name in MODULES for module in imports(name)}
    for node in ast.walk(ast.parse((root / 'launch/climb_planner.launch.py').read_text())):
        if isinstance(node, ast.ImportFrom) and not node.level:
            used.add(node.module.split('.')[0])
        elif isinstance(node, ast.Import):
            used.update(alias.name.split('.')[0] for alias in node.names)
    ros = used & (set(ROS_PACKAGES) | {'launch', 'launch_ros', 'ament_index_python'})
    assert {'rclpy', 'lifecycle_msgs', 'launch_ros'} <= ros      # the imports are read
    assert ros <= declared, ros - declared

"""ament_flake8 over the package, tests and benchmarks (what `colcon test` runs)."""

from ament_flake8.main import main_with_errors
import pytest


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    rc, errors = main_with_errors(argv=['climb_planner', 'test', 'benchmarks', 'launch',
                                        'setup.py'])
    assert rc == 0, 'Found %d code style errors / warnings:\n' % len(errors) + '\n'.join(errors)

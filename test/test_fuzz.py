"""Hostile input, in process: request parsing, solve_climb and the command line never fall over."""

import math

from climb_planner import cli, solve_climb
from climb_planner.numerics.result import ClimbSolution
from climb_planner.ros import messages
from hypothesis import given, HealthCheck, settings, strategies as st
import pytest
from strategies import plan_requests, request_problems

NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.integers(-10 ** 20, 10 ** 20), st.booleans(), st.none(),
                    st.text(max_size=8), st.just([1.0]))


@settings(max_examples=300, deadline=None)
@given(plan_requests())
def test_request_parsing_never_fails_silently(parameters):
    problems = request_problems(parameters)
    try:
        inputs = messages.parse_plan_request(parameters)
    except messages.RequestError as error:
        assert problems, f'refused a valid request: {error}'
        assert str(error) and '\n' not in str(error)
        assert problems[0] in str(error), (problems, str(error))
    else:
        assert not problems, f'accepted {problems}'
        assert set(inputs) >= {'target_altitude', 'initial_speed', 'horizon'}


@settings(max_examples=200, deadline=None)
@given(st.fixed_dictionaries({}, optional={
    'target_altitude': NUMBERS, 'initial_speed': NUMBERS, 'horizon': NUMBERS,
    'initial_altitude': NUMBERS, 'initial_x': NUMBERS,
    'nodes': st.one_of(st.integers(-3, 400), st.sampled_from([10 ** 7, 2 ** 70]), NUMBERS),
    'accuracy': st.one_of(st.sampled_from([0.0, 1e-3, 1e-5, 1e-9, 1.0, -1e-6]), NUMBERS),
    'tolerance': NUMBERS, 'residual_tolerance': NUMBERS,
    'max_iterations': st.one_of(st.integers(-2, 30), NUMBERS),
    'scheme': st.one_of(st.sampled_from(['euler', 'rk4', 'rk8']), NUMBERS),
    'climb': st.one_of(st.sampled_from(['shallow', 'steep', 'level']), NUMBERS)}))
def test_solve_climb_returns_or_raises_value_error(kwargs):
    arguments = {'target_altitude': 30000.0, 'initial_speed': 900.0, 'horizon': 40.0,
                 'nodes': 200}
    arguments.update(kwargs)
    try:
        solution = solve_climb(**arguments)
    except ValueError as error:
        message = str(error)
        assert message and '\n' not in message
        assert any(message.startswith(name + ' must') for name in arguments), message
        return
    assert isinstance(solution, ClimbSolution)
    if solution.converged:
        assert all(math.isfinite(v) for v in solution.state(0).values())
        assert all(math.isfinite(v) for v in solution.state(-1).values())
    else:
        assert solution.message


FLAGS = ['--target-altitude', '--initial-speed', '--horizon', '--initial-altitude', '--initial-x',
         '--nodes', '--tolerance', '--residual-tolerance', '--max-iterations', '--scheme',
         '--aircraft', '--json', '--bogus']
WORDS = st.one_of(st.sampled_from(['35000', '960', '40', '-1', 'nan', 'inf', '1e400', '0', '300',
                                   'rk4', 'mass=-1', 'wing_area=3000', 'x', '']),
                  st.text(max_size=6))


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.sampled_from(FLAGS), WORDS), max_size=8))
def test_cli_exits_0_1_or_2_with_one_line(capsys, pairs):
    argv = ['solve', '--nodes', '300']
    for flag, word in pairs:
        argv += [flag] if flag == '--json' else [flag, word]
    status = cli.main(argv)
    out, err = capsys.readouterr()
    assert status in (0, 1, 2)
    if status == 2:
        assert err.startswith('climb_planner: error: ') and err.count('\n') == 1, err
        assert out == ''
    else:
        assert err == '' and out


def test_memory_cap_refuses_before_allocating():
    import tracemalloc
    tracemalloc.start()
    with pytest.raises(ValueError, match='nodes must be in'):
        solve_climb(35000.0, 960.0, 40.0, nodes=10 ** 9)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 1 << 20

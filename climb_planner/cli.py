"""Command line: ``climb_planner solve`` (offline) and ``climb_planner call`` (a running node).

Exit status (``EXIT_*``): 0 converged; 1 solved but not converged (or the
target is unreachable); 2 invalid input (an output path that cannot be written
included: paths are checked before anything is solved); 3 an I/O or environment
problem (a file whose writing fails, ROS 2 not installed, no node answering).
Every error is one line on stderr, never a traceback; a closed standard output
(``| head -1``) ends it quietly with status 141, as SIGPIPE ends a Unix tool.
"""

import argparse
import dataclasses
import importlib.metadata
import json
import math
import os
import re
import sys

from . import cli_files, reach_cli
from .numerics.inputs import DEFAULTS, MAX_ITERATIONS_CAP, MAX_NODES, REQUIRED_INPUTS
from .numerics.model import AIRCRAFT_DESCRIPTIONS, PAPER_AIRCRAFT, STATE_NAMES, STATE_UNITS
from .numerics.solver import solve_climb
from .precompile import precompile

EXIT_CONVERGED, EXIT_NOT_CONVERGED, EXIT_INVALID, EXIT_ENVIRONMENT = 0, 1, 2, 3
#: Standard output closed by its reader: the status of a process killed by SIGPIPE.
EXIT_CLOSED_OUTPUT = 128 + 13

#: Options shared by both commands: (flag, type, help). They map to
#: ``solve_climb`` keyword arguments and to the node's request fields; the
#: defaults named in the help are ``solver.DEFAULTS`` (``call``: the node's).
PROBLEM_OPTIONS = (
    ('--target-altitude', float, 'h(t_f) [ft]'),
    ('--initial-speed', float, 'V(0) [ft/s], > 0'),
    ('--horizon', float, 't_f [s], > 0'),
    ('--initial-altitude', float, 'h(0) [ft]'),
    ('--initial-x', float, 'x(0) [ft]'),
    ('--nodes', int, f'time steps N, 2 ... {MAX_NODES}'),
    ('--accuracy', float, 'largest error against the exact climb (relative max-norm, as the '
     'error estimate), 0 <= accuracy < 1: the steps are chosen to meet it; 0 uses --nodes'),
    ('--tolerance', float, "bound on the plan's distance from the discrete solution (the "
     'Newton update), relative max-norm, > 0'),
    ('--residual-tolerance', float, 'relative residual bound, > 0'),
    ('--max-iterations', int, f'Newton iterations allowed per grid, 1 ... {MAX_ITERATIONS_CAP}'),
    ('--scheme', str, "'euler' (the paper's), 'rk4' or 'rk8' (eighth order: few steps; an "
     'error bound, not an estimate)'),
    ('--climb', str, "'shallow' (the root gamma(0) below that of the highest reachable "
     "altitude) or 'steep' (above it)"),
)
UNITS = dict(zip(('t',) + STATE_NAMES, ('s',) + STATE_UNITS))


class UsageError(Exception):
    """Invalid command line or input: exit status 2 with a one-line message."""


class EnvironmentProblem(Exception):
    """A file cannot be written, ROS 2 is missing, no node answers: exit status 3."""


#: What a word after an option must look like to be its value, not an option:
#: '-100', '-1e300', '-.5', '-inf', '-100,400' (a list), '-100:400:50' (a range).
#: argparse's own pattern takes '-100' and '-.5' only. No option here starts so.
NEGATIVE_VALUE = re.compile(r'^-(?:\.?\d|inf|nan)', re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    """argparse with errors as UsageError and words like NEGATIVE_VALUE as values."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_VALUE     # what _parse_optional reads

    def error(self, message):
        raise UsageError(message)


def _version():
    try:
        return importlib.metadata.version('climb_planner')
    except importlib.metadata.PackageNotFoundError:
        return 'unknown (not installed)'


def _option_name(flag):
    return flag[2:].replace('-', '_')


def build_parser():
    """Return the ``climb_planner`` argument parser."""
    parser = _Parser(prog='climb_planner', description='Plan an aircraft climb (Botelho sweep '
                     'and Newton). Units: ft, rad, ft/s, s. Exit status: 0 converged, 1 not '
                     'converged or unreachable, 2 invalid input, 3 I/O or environment problem.')
    parser.add_argument('--version', action='version', version=f'climb_planner {_version()}')
    commands = parser.add_subparsers(dest='command', metavar='{solve,call,reach,envelope}')
    solve = commands.add_parser('solve', help='solve in this process')
    call = commands.add_parser('call', help="call a running node's ~/plan service")
    for command, defaults in ((solve, 'solve'), (call, 'call')):
        required = command.add_argument_group('required')
        optional = command.add_argument_group('problem and solver (optional)')
        for flag, kind, text in PROBLEM_OPTIONS:
            name = _option_name(flag)
            if name in REQUIRED_INPUTS:
                required.add_argument(flag, type=kind, required=True, help=text)
            elif defaults == 'solve':
                optional.add_argument(flag, type=kind, help=f'{text} (default {DEFAULTS[name]})')
            else:
                optional.add_argument(flag, type=kind,
                                      help=f"{text} (default: the node's {name} parameter)")
        output = command.add_argument_group('output')
        output.add_argument('--json', action='store_true',
                            help='print one JSON object (strict JSON: null for what is unknown)')
        output.add_argument('--csv', metavar='PATH',
                            help='write columns t,h,gamma,V,x [s, ft, rad, ft/s, ft] to PATH '
                            '(a converged plan only)')
        output.add_argument('--plot', metavar='PATH',
                            help='write a figure of h, gamma, V, x against t; the format '
                            'follows the extension (png, pdf, svg, jpg, ...; a converged plan '
                            'only; needs matplotlib)')
    _add_aircraft(solve)
    call.add_argument('--timeout', type=float, default=30.0,
                      help='seconds to wait for the service and the trajectory, > 0 '
                      '(default 30)')
    call.add_argument('--node', default='/climb_planner',
                      help='fully qualified node name (default /climb_planner)')
    for command in reach_cli.add_commands(commands, _add_reach_accuracy):
        _add_aircraft(command)
    return parser


def _add_reach_accuracy(command):
    command.add_argument('--accuracy', type=float, help='relative error of the altitudes '
                         '(over 1 + |h|), 0 < accuracy < 1 (default '
                         f'{reach_cli.DEFAULT_ACCURACY:g})')


def _add_aircraft(command):
    command.add_argument('--aircraft', metavar='NAME=VALUE', action='append', default=[],
                         help="change a constant of the paper's aircraft (repeatable): "
                         + '; '.join(f'{name} = {value:g}: {AIRCRAFT_DESCRIPTIONS[name]}'
                                     for name, value in PAPER_AIRCRAFT.as_dict().items()))


def problem_arguments(args):
    """Return the problem options given on the command line as ``solve_climb`` keywords."""
    given = {_option_name(flag): getattr(args, _option_name(flag))
             for flag, _, _ in PROBLEM_OPTIONS}
    return {name: value for name, value in given.items() if value is not None}


def aircraft_argument(assignments):
    """Return the AircraftParameters of ``--aircraft NAME=VALUE`` options (None: the paper's)."""
    if not assignments:
        return None
    changes = {}
    for assignment in assignments:
        name, _, value = assignment.partition('=')
        if name not in AIRCRAFT_DESCRIPTIONS:
            raise UsageError(f'--aircraft: unknown constant {name!r}; expected one of '
                             + ', '.join(AIRCRAFT_DESCRIPTIONS))
        try:
            changes[name] = float(value)
        except ValueError:
            raise UsageError(f'--aircraft {name}: not a number: {value!r}') from None
    try:
        return dataclasses.replace(PAPER_AIRCRAFT, **changes)
    except ValueError as error:
        raise UsageError(f'--aircraft {error}') from None


def _summary(converged, status, message, values, initial=None, final=None):
    """Return the JSON-ready summary of a plan (``summary``'s keys, units in ``units``)."""
    return {
        'converged': converged, 'status': status, 'message': message,
        'highest_reachable': reach_cli.finite(values['highest_reachable']),
        'iterations': values['iterations'],
        'residual': reach_cli.finite(values['residual']),
        'update': reach_cli.finite(values['update']),
        'error_estimate': reach_cli.finite(values['error_estimate']),
        'solve_time_s': values['solve_time_s'],
        'nodes': values['nodes'], 'scheme': values['scheme'], 'horizon': values['horizon'],
        'climb': values['climb'],
        'other_climb_gamma0': (reach_cli.finite(values['other_climb_gamma0'])
                               if values.get('other_climb_gamma0') is not None else None),
        'initial': initial, 'final': final, 'units': UNITS,
    }


def summary(solution):
    """Return the JSON-ready summary of a ClimbSolution (units in ``units``).

    A solve that did not converge has no result: ``initial`` and ``final`` are
    null (the arrays hold the last Newton iterate, which is not a climb).
    """
    converged = solution.converged
    values = {name: getattr(solution, name) for name in (
        'highest_reachable', 'iterations', 'residual', 'update', 'error_estimate',
        'solve_time_s', 'nodes', 'scheme', 'climb', 'other_climb_gamma0')}
    values['horizon'] = float(solution.t[-1])
    return _summary(converged, solution.status.value, solution.message, values,
                    solution.state(0) if converged else None,
                    solution.state(-1) if converged else None)


def failure_summary(failed):
    """Return the summary of a plan the node answered as failed (``answers.FailedPlan``)."""
    values = {name: getattr(failed, name) for name in (
        'highest_reachable', 'iterations', 'residual', 'update', 'error_estimate',
        'solve_time_s', 'nodes', 'scheme', 'climb', 'horizon')}
    return _summary(False, failed.status.value, failed.message, values)


def describe(summary_):
    """Return a few human-readable lines about a summary (``summary``)."""
    head = f"{summary_['status']}: {summary_['message']}"
    details = [f"scheme {summary_['scheme']}", f"N = {summary_['nodes']}"]
    if summary_['solve_time_s'] is not None:
        details.insert(0, f"solve {summary_['solve_time_s'] * 1e3:.2f} ms")
    if summary_['error_estimate'] is not None:
        details.insert(0, f"error estimate {summary_['error_estimate']:.2e}")
    if summary_['residual'] is not None:
        details.insert(0, f"residual {summary_['residual']:.2e}")
    lines = [f"{head} ({', '.join(details)})"]
    if not summary_['converged']:
        if summary_['highest_reachable'] is not None:
            lines.append('highest reachable h(t_f) ~ '
                         f"{reach_cli.number(summary_['highest_reachable'], '.3f')} ft")
        return '\n'.join(lines)
    initial, final = summary_['initial'], summary_['final']
    other = summary_['other_climb_gamma0']
    elsewhere = ('no other climb to this target' if other is None else
                 f'the other starts at gamma(0) = {other:.10f} rad')
    lines.append(f"gamma(0) = {initial['gamma']:.10f} rad, the {summary_['climb']} climb "
                 f'({elsewhere})')
    number = reach_cli.number
    lines.append(f"t_f = {summary_['horizon']:g} s: h = {number(final['h'], '.3f')} ft, "
                 f"gamma = {final['gamma']:.10f} rad, V = {number(final['V'], '.6f')} ft/s, "
                 f"x = {number(final['x'], '.6f')} ft")
    return '\n'.join(lines)


def check_options(args):
    """Refuse options that cannot work, before any solving (UsageError: exit status 2)."""
    try:
        for flag in ('csv', 'plot'):                    # reach has neither
            if getattr(args, flag, None) is not None:
                cli_files.check_output(flag, getattr(args, flag))
        if args.command == 'envelope':
            reach_cli.check_envelope(args)
    except ValueError as error:
        raise UsageError(str(error)) from None
    timeout = getattr(args, 'timeout', None)            # call only
    if timeout is not None and not (math.isfinite(timeout) and timeout > 0):
        raise UsageError(f'--timeout must be a finite number of seconds > 0, got {timeout!r}')


def report(summary_, solution, args):
    """Print a summary as the options ask, write the files of a converged plan; exit status."""
    print(json.dumps(summary_, allow_nan=False) if args.json else describe(summary_))
    if not summary_['converged']:
        for flag in ('csv', 'plot'):
            if getattr(args, flag):
                print(f'climb_planner: not writing --{flag} {getattr(args, flag)}: the plan did '
                      f"not converge ({summary_['status']})", file=sys.stderr)
        return EXIT_NOT_CONVERGED
    _write(solution, args, cli_files.write_csv, cli_files.write_plot)
    return EXIT_CONVERGED


def _write(result, args, write_csv, write_plot):
    """Write ``--csv`` and ``--plot`` of a result (paths checked by ``check_options``)."""
    for flag, write in (('csv', write_csv), ('plot', write_plot)):
        path = getattr(args, flag)
        if path is not None:
            try:
                write(result, path)
            except BrokenPipeError:         # a pipe's reader went away: as for stdout (main)
                raise
            except OSError as error:
                raise EnvironmentProblem(f'--{flag} {path}: {error.strerror or error}') from None


def _say(line):
    """Print a progress line (the kernels compiling) on stderr: stdout is the answer's."""
    print(line, file=sys.stderr, flush=True)


def _solve(args):
    keywords = problem_arguments(args)
    aircraft = aircraft_argument(args.aircraft)
    precompile(log=_say)    # load the kernels first: the solve time reported is the solve's
    try:
        solution = solve_climb(**keywords, aircraft=aircraft)
    except ValueError as error:
        raise UsageError(str(error)) from None
    return report(summary(solution), solution, args)


def _call(args):
    try:
        from .client import CallError, call_planner   # imports rclpy: only for this command
    except ImportError as error:
        raise EnvironmentProblem(f'call needs ROS 2 (rclpy and the common interfaces): '
                                 f'{error}') from None
    inputs = problem_arguments(args)
    try:
        solution = call_planner(inputs, node=args.node, timeout=args.timeout)
    except ValueError as error:
        raise UsageError(str(error)) from None          # as ``solve`` says it
    except CallError as error:
        raise EnvironmentProblem(str(error)) from None
    if not solution.converged:
        return report(failure_summary(solution), None, args)
    return report(summary(solution), solution, args)


def _answer(compute, args):
    """Run a feasibility question on the paper's aircraft or ``--aircraft``'s."""
    aircraft = aircraft_argument(args.aircraft)
    precompile(log=_say)
    try:
        return compute(args, aircraft)
    except ValueError as error:
        raise UsageError(str(error)) from None


def _reach(args):
    summary_, reachable = _answer(reach_cli.reach_summary, args)
    print(json.dumps(summary_, allow_nan=False) if args.json
          else reach_cli.describe_reach(summary_))
    return EXIT_CONVERGED if reachable else EXIT_NOT_CONVERGED


def _envelope(args):
    progress = reach_cli.Progress(sys.stderr)   # a line on a terminal for a long map
    try:
        result = _answer(lambda args_, aircraft: reach_cli.envelope_result(
            args_, aircraft, progress), args)
    finally:
        progress.clear()
    print(json.dumps(reach_cli.envelope_summary(result), allow_nan=False) if args.json
          else reach_cli.describe_envelope(result))
    _write(result, args, cli_files.write_envelope_csv, cli_files.write_envelope_plot)
    return EXIT_CONVERGED


def main(argv=None):
    """Entry point of the ``climb_planner`` console script; return the exit status.

    A reader that goes away (``| head -1``, ``| true``) ends the command quietly
    with status EXIT_CLOSED_OUTPUT, as a Unix tool killed by SIGPIPE ends.
    """
    try:
        status = _run(argv)
        sys.stdout.flush()
    except BrokenPipeError:
        # Python would try to flush stdout again at exit, and report that failure.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_CLOSED_OUTPUT
    return status


def _run(argv):
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()                           # usage on stdout, the error below
            raise UsageError('choose a command: solve (in this process), call (a running '
                             'node), reach or envelope (what a climb can reach); '
                             'climb_planner COMMAND --help tells more')
        check_options(args)
        return {'solve': _solve, 'call': _call, 'reach': _reach,
                'envelope': _envelope}[args.command](args)
    except UsageError as error:
        _error(error)
        return EXIT_INVALID
    except EnvironmentProblem as error:
        _error(error)
        return EXIT_ENVIRONMENT


def _error(error):
    # One line, whatever the input held (an argument may contain newlines).
    print('climb_planner: error: ' + ' '.join(str(error).split()), file=sys.stderr)


if __name__ == '__main__':
    sys.exit(main())

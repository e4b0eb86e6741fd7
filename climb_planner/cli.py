"""Command line: ``climb_planner solve`` (offline) and ``climb_planner call`` (a running node).

Exit status: 0 when the plan converged, 1 when it did not, 2 on invalid input
(with a one-line error on stderr).
"""

import argparse
import csv
import dataclasses
import json
import sys

from .model import AIRCRAFT_DESCRIPTIONS, PAPER_AIRCRAFT, STATE_NAMES, STATE_UNITS
from .solver import REQUIRED_INPUTS, solve_climb

#: Options shared by both commands: (flag, type, help). They map to
#: ``solve_climb`` keyword arguments and to the node's request fields.
PROBLEM_OPTIONS = (
    ('--target-altitude', float, 'h(t_f) [ft] (required)'),
    ('--initial-speed', float, 'V(0) [ft/s] (required)'),
    ('--horizon', float, 't_f [s] (required)'),
    ('--initial-altitude', float, 'h(0) [ft] (default 0)'),
    ('--initial-x', float, 'x(0) [ft] (default 0)'),
    ('--nodes', int, 'Euler steps N (default 10000)'),
    ('--tolerance', float, 'relative Newton update bound (default 1e-10)'),
    ('--residual-tolerance', float, 'relative residual bound (default 1e-10)'),
    ('--max-iterations', int, 'Newton steps allowed (default 50)'),
    ('--scheme', str, "'euler' (the paper's, default) or 'rk4'"),
)


class UsageError(Exception):
    """Invalid command line or input: exit status 2 with a one-line message."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def build_parser():
    """Return the ``climb_planner`` argument parser."""
    parser = _Parser(prog='climb_planner', description='Plan an aircraft climb (Botelho sweep '
                     'and Newton). Units: ft, rad, ft/s, s. CSV columns: t,h,gamma,V,x.')
    commands = parser.add_subparsers(dest='command', required=True)
    solve = commands.add_parser('solve', help='solve in this process')
    call = commands.add_parser('call', help="call a running node's ~/plan service")
    for command in (solve, call):
        for flag, kind, text in PROBLEM_OPTIONS:
            command.add_argument(flag, type=kind, help=text)
        command.add_argument('--json', action='store_true',
                             help='print one JSON object instead of text')
        command.add_argument('--csv', metavar='PATH', help='write t,h,gamma,V,x to PATH')
        command.add_argument('--plot', metavar='PATH', help='write a PNG of h, gamma, V, x vs t')
    solve.add_argument('--aircraft', metavar='NAME=VALUE', action='append', default=[],
                       help="change a constant of the paper's aircraft (repeatable): "
                       + '; '.join(f'{name} = {value:g}: {AIRCRAFT_DESCRIPTIONS[name]}'
                                   for name, value in PAPER_AIRCRAFT.as_dict().items()))
    call.add_argument('--timeout', type=float, default=30.0,
                      help='seconds to wait for the service and the trajectory (default 30)')
    call.add_argument('--node', default='/climb_planner',
                      help='fully qualified node name (default /climb_planner)')
    return parser


def problem_arguments(args):
    """Return the problem options given on the command line as ``solve_climb`` keywords."""
    given = {flag[2:].replace('-', '_'): getattr(args, flag[2:].replace('-', '_'))
             for flag, _, _ in PROBLEM_OPTIONS}
    missing = [name for name in REQUIRED_INPUTS if given[name] is None]
    if missing:
        raise UsageError('missing required option(s): '
                         + ', '.join('--' + name.replace('_', '-') for name in missing))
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


def summary(solution):
    """Return the JSON-ready summary of a ClimbSolution (units in ``units``)."""
    return {
        'converged': solution.converged,
        'status': solution.status.value,
        'message': solution.message,
        'iterations': solution.iterations,
        'residual': solution.residual,
        'update': solution.update,
        'solve_time_s': solution.solve_time_s,
        'nodes': solution.nodes,
        'scheme': solution.scheme,
        'horizon': float(solution.t[-1]),
        'initial': solution.state(0),
        'final': solution.state(-1),
        'units': dict(zip(('t',) + STATE_NAMES, ('s',) + STATE_UNITS)),
    }


def describe(solution):
    """Return a few human-readable lines about a ClimbSolution."""
    final = solution.state(-1)
    return '\n'.join([
        f'{solution.status.value}: {solution.message} '
        f'(residual {solution.residual:.2e}, solve {solution.solve_time_s * 1e3:.2f} ms, '
        f'N = {solution.nodes})',
        f'gamma(0) = {solution.gamma[0]:.10f} rad',
        f"t_f = {solution.t[-1]:g} s: h = {final['h']:.3f} ft, gamma = {final['gamma']:.10f} rad, "
        f"V = {final['V']:.6f} ft/s, x = {final['x']:.6f} ft",
    ])


def write_csv(solution, path):
    """Write columns t,h,gamma,V,x (s, ft, rad, ft/s, ft) with a header line."""
    columns = [solution.t] + [getattr(solution, name) for name in STATE_NAMES]
    with open(path, 'w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(('t',) + STATE_NAMES)
        writer.writerows(zip(*(column.tolist() for column in columns)))


def write_plot(solution, path):
    """Write a PNG with h, gamma, V and x against t (the paper's Figures 1-4)."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot

    figure, axes = pyplot.subplots(2, 2, figsize=(10, 7), sharex=True)
    for axis, name, unit in zip(axes.flat, STATE_NAMES, STATE_UNITS):
        axis.plot(solution.t, getattr(solution, name))
        axis.set_ylabel(f'{name} [{unit}]')
        axis.grid(True)
    for axis in axes[1]:
        axis.set_xlabel('t [s]')
    figure.suptitle(f'climb to h = {solution.h[-1]:g} ft in {solution.t[-1]:g} s '
                    f'from V = {solution.V[0]:g} ft/s ({solution.status.value}, '
                    f'N = {solution.nodes})')
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    pyplot.close(figure)


def report(solution, args):
    """Print and save a solution as the options ask; return the exit status."""
    print(json.dumps(summary(solution)) if args.json else describe(solution))
    if args.csv:
        write_csv(solution, args.csv)
    if args.plot:
        write_plot(solution, args.plot)
    return 0 if solution.converged else 1


def _solve(args):
    try:
        solution = solve_climb(**problem_arguments(args),
                               aircraft=aircraft_argument(args.aircraft))
    except ValueError as error:
        raise UsageError(str(error)) from None
    return report(solution, args)


def _call(args):
    from .client import CallError, call_planner   # imports rclpy: only for this command
    try:
        solution = call_planner(problem_arguments(args), node=args.node, timeout=args.timeout)
    except CallError as error:
        if error.invalid:
            raise UsageError(str(error)) from None
        print(f'climb_planner: {error}', file=sys.stderr)
        return 1
    return report(solution, args)


def main(argv=None):
    """Entry point of the ``climb_planner`` console script."""
    try:
        args = build_parser().parse_args(argv)
        if args.plot:
            try:
                import matplotlib  # noqa: F401
            except ImportError:
                raise UsageError('--plot needs matplotlib (pip install matplotlib)') from None
        return {'solve': _solve, 'call': _call}[args.command](args)
    except UsageError as error:
        # One line, whatever the input held (an argument may contain newlines).
        print('climb_planner: error: ' + ' '.join(str(error).split()), file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())

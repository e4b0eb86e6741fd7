"""``climb_planner reach`` and ``climb_planner envelope``: what a climb can reach, offline.

``reach --initial-speed V0 --horizon T`` prints the band of final altitudes;
``--target-altitude H`` the shortest horizon to it (both may be given).
``envelope --speeds A:B:STEP --horizons A:B:STEP`` maps the highest reachable
altitude over V0 x t_f (``--plot``: a contour figure with the shortest-horizon
curves of ``--altitudes``; ``--csv``; ``--json``). Units: ft, ft/s, s, rad.
Errors are ValueError (invalid input) or OSError (a file); ``cli`` reports them.
"""

import argparse
import math

import numpy as np

from .numerics.reach import DEFAULT_ACCURACY, envelope, reachable_band, shortest_horizon

#: Altitudes [ft] of the shortest-horizon curves a plot draws when none are given.
PLOT_ALTITUDES = (10000.0, 30000.0, 50000.0)
UNITS = {'initial_speed': 'ft/s', 'horizon': 's', 'altitude': 'ft', 'gamma0': 'rad'}


def values_argument(text):
    """Return the floats of 'A:B:STEP' (A, A + STEP, ... up to B inclusive) or 'a,b,c'.

    argparse.ArgumentTypeError (argparse shows its message) when the text is neither.
    """
    try:
        return _values(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _values(text):
    if ':' in text:
        parts = text.split(':')
        if len(parts) != 3:
            raise ValueError(f'{text!r}: expected START:STOP:STEP or a comma-separated list')
        start, stop, step = (float(part) for part in parts)
        if not (math.isfinite(start) and math.isfinite(stop) and step > 0 and stop >= start):
            raise ValueError(f'{text!r}: START:STOP:STEP needs STOP >= START and STEP > 0')
        count = math.floor((stop - start) / step + 1e-9) + 1
        if count > 100_000:
            raise ValueError(f'{text!r}: {count} values, at most 100000')
        return (start + step * np.arange(count)).tolist()
    return [float(part) for part in text.split(',') if part.strip()]


def add_commands(commands, add_accuracy):
    """Add the ``reach`` and ``envelope`` subcommands to an argparse subparsers object."""
    reach = commands.add_parser('reach', help='the band of final altitudes of a horizon, '
                                'and the shortest horizon to a target')
    reach.add_argument('--initial-speed', type=float, required=True, help='V(0) [ft/s], > 0')
    reach.add_argument('--horizon', type=float, help='t_f [s]: print the band of h(t_f)')
    reach.add_argument('--target-altitude', type=float,
                       help='h_f [ft]: print the least t_f at which it is reachable')
    envelope_ = commands.add_parser('envelope', help='map the highest reachable altitude over '
                                    'initial speeds x horizons')
    envelope_.add_argument('--speeds', type=values_argument, required=True,
                           help='V(0) [ft/s]: START:STOP:STEP or a comma-separated list')
    envelope_.add_argument('--horizons', type=values_argument, required=True,
                           help='t_f [s]: START:STOP:STEP or a comma-separated list')
    envelope_.add_argument('--altitudes', type=values_argument,
                           help='h_f [ft] whose shortest-horizon curves to compute (default '
                           f'with --plot: {", ".join(f"{a:g}" for a in PLOT_ALTITUDES)})')
    envelope_.add_argument('--plot', metavar='PATH', help='write a contour figure (png, pdf, '
                           'svg, ...; needs matplotlib)')
    envelope_.add_argument('--csv', metavar='PATH', help='write rows initial_speed,horizon,'
                           'highest,gamma0,error [ft/s, s, ft, rad, ft] to PATH')
    for command in (reach, envelope_):
        command.add_argument('--initial-altitude', type=float, default=0.0,
                             help='h(0) [ft] (default 0)')
        command.add_argument('--initial-x', type=float, default=0.0, help='x(0) [ft] (default 0)')
        add_accuracy(command)
        command.add_argument('--json', action='store_true',
                             help='print one JSON object (strict JSON: null for none)')
    return reach, envelope_


def finite(value):
    """Return a number as a float, or None for inf, nan or None: JSON has no inf or nan."""
    return float(value) if value is not None and math.isfinite(value) else None


def reach_summary(args, aircraft=None):
    """Answer ``reach``: return (summary dict, whether every target is reachable)."""
    if args.horizon is None and args.target_altitude is None:
        raise ValueError('give --horizon (the band), --target-altitude (the shortest '
                         'horizon), or both')
    common = {'initial_altitude': args.initial_altitude, 'initial_x': args.initial_x,
              'accuracy': args.accuracy if args.accuracy is not None else DEFAULT_ACCURACY,
              'aircraft': aircraft}
    summary = {'initial_speed': args.initial_speed, 'initial_altitude': args.initial_altitude,
               'band': None, 'shortest': None, 'units': UNITS}
    reachable = True
    if args.horizon is not None:
        band = reachable_band(args.initial_speed, args.horizon, **common)
        summary['band'] = {'horizon': args.horizon, **{
            name: finite(getattr(band, name)) for name in (
                'highest', 'gamma0', 'lowest', 'lowest_gamma0', 'error')}}
    if args.target_altitude is not None:
        soonest = shortest_horizon(args.target_altitude, args.initial_speed, **common)
        summary['shortest'] = {'target_altitude': args.target_altitude,
                               'horizon': finite(soonest.horizon),
                               'gamma0': finite(soonest.gamma0), 'limit': soonest.limit}
        reachable = math.isfinite(soonest.horizon)
    return summary, reachable


def describe_reach(summary):
    """Return the lines ``reach`` prints."""
    lines = []
    band, soonest = summary['band'], summary['shortest']
    start = f"from {summary['initial_speed']:g} ft/s at {summary['initial_altitude']:g} ft"
    if band:
        lines.append(f"in {band['horizon']:g} s {start}: h(t_f) from {band['lowest']:.3f} ft "
                     f"(gamma(0) = {band['lowest_gamma0']:.6f} rad) to {band['highest']:.3f} ft "
                     f"(gamma(0) = {band['gamma0']:.6f} rad), error <= {band['error']:.2g} ft")
    if soonest:
        if soonest['horizon'] is None:
            lines.append(f"{soonest['target_altitude']:g} ft {start}: not reachable with "
                         f"t_f <= {soonest['limit']:g} s")
        else:
            lines.append(f"{soonest['target_altitude']:g} ft {start}: reachable from t_f = "
                         f"{soonest['horizon']:.6f} s (gamma(0) = {soonest['gamma0']:.6f} rad)")
    return '\n'.join(lines)


def envelope_result(args, aircraft=None):
    """Compute ``envelope``'s map (``reach.Envelope``)."""
    altitudes = args.altitudes
    if altitudes is None:
        altitudes = list(PLOT_ALTITUDES) if args.plot else []
    return envelope(args.speeds, args.horizons, initial_altitude=args.initial_altitude,
                    initial_x=args.initial_x, altitudes=altitudes, aircraft=aircraft,
                    accuracy=args.accuracy if args.accuracy is not None else DEFAULT_ACCURACY)


def envelope_summary(result):
    """Return the JSON-ready summary of an envelope (nan as None)."""
    def rows(array):
        return [[finite(value) for value in row] for row in array]
    return {'speeds': result.speeds.tolist(), 'horizons': result.horizons.tolist(),
            'highest': rows(result.highest), 'gamma0': rows(result.gamma0),
            'error': rows(result.error), 'altitudes': result.altitudes.tolist(),
            'shortest': rows(result.shortest),
            'units': {'speeds': 'ft/s', 'horizons': 's', 'highest': 'ft', 'gamma0': 'rad',
                      'error': 'ft', 'altitudes': 'ft', 'shortest': 's'}}


def describe_envelope(result):
    """Return the lines ``envelope`` prints."""
    top = np.unravel_index(np.argmax(result.highest), result.highest.shape)
    lines = [f'{len(result.speeds)} speeds x {len(result.horizons)} horizons: highest '
             f'{result.highest[top]:.1f} ft at V(0) = {result.speeds[top[0]]:g} ft/s, '
             f't_f = {result.horizons[top[1]]:g} s (error <= {result.error.max():.2g} ft)']
    for altitude, row in zip(result.altitudes, result.shortest):
        reached = [(speed, horizon) for speed, horizon in zip(result.speeds, row)
                   if math.isfinite(horizon)]
        lines.append(f'{altitude:g} ft: ' + (', '.join(
            f'{horizon:.2f} s from {speed:g} ft/s' for speed, horizon in
            (reached[0], reached[-1])) if reached else 'not reachable from these speeds'))
    return '\n'.join(lines)

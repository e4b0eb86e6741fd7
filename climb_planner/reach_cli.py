"""``climb_planner reach`` and ``climb_planner envelope``: what a climb can reach, offline.

``reach --initial-speed V0 --horizon T`` prints the band of final altitudes;
``--target-altitude H`` the shortest horizon to it (both may be given).
``envelope --speeds A:B:STEP --horizons A:B:STEP`` maps the highest reachable
altitude over V0 x t_f (``--plot``: a contour figure with the shortest-horizon
curves of ``--altitudes``; ``--csv``; ``--json``), at most MAX_ENVELOPE_POINTS
points, in blocks whose progress a terminal sees (``Progress``). Units: ft,
ft/s, s, rad. Errors are ValueError (invalid input) or OSError (a file); ``cli``
reports them.
"""

import argparse
import math
import time

import numpy as np

from .numerics.inputs import check_input, MAX_ENVELOPE_POINTS
from .numerics.reach import (DEFAULT_ACCURACY, Envelope, envelope, reachable_band,
                             shortest_horizon)

#: Altitudes [ft] of the shortest-horizon curves a plot draws when none are given.
PLOT_ALTITUDES = (10000.0, 30000.0, 50000.0)
UNITS = {'initial_speed': 'ft/s', 'horizon': 's', 'altitude': 'ft', 'gamma0': 'rad'}
#: Most values of one START:STOP:STEP list.
MAX_VALUES = 100_000
#: From this magnitude on, a fixed-point format writes more digits than a double holds
#: (16 and more before the point): such numbers are printed as %g (1e300: '1e+300').
HUGE = 1e15
#: Points of a map computed in one call of ``envelope``: one step of its progress line
#: (each point is one survey; each speed's shortest horizons come with its first block).
BLOCK_POINTS = 400
#: Seconds a map runs before its progress line shows (on a terminal only).
PROGRESS_AFTER_S = 2.0


def number(value, spec):
    """Return ``format(value, spec)``, or ``'%g' % value`` when abs(value) >= HUGE."""
    return f'{value:g}' if abs(value) >= HUGE else format(value, spec)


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
        span = (stop - start) / step + 1e-9         # inf when STOP - START overflows
        count = math.floor(span) + 1 if span < MAX_VALUES else span + 1
        if count > MAX_VALUES:
            raise ValueError(f'{text!r}: {count:g} values, at most {MAX_VALUES}')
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
                           help='t_f [s]: START:STOP:STEP or a comma-separated list; '
                           f'speeds x horizons at most {MAX_ENVELOPE_POINTS} points')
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
        lines.append(f"in {band['horizon']:g} s {start}: h(t_f) from "
                     f"{number(band['lowest'], '.3f')} ft (gamma(0) = "
                     f"{band['lowest_gamma0']:.6f} rad) to {number(band['highest'], '.3f')} ft "
                     f"(gamma(0) = {band['gamma0']:.6f} rad), error <= {band['error']:.2g} ft")
    if soonest:
        if soonest['horizon'] is None:
            lines.append(f"{soonest['target_altitude']:g} ft {start}: not reachable with "
                         f"t_f <= {soonest['limit']:g} s")
        else:
            lines.append(f"{soonest['target_altitude']:g} ft {start}: reachable from t_f = "
                         f"{soonest['horizon']:.6f} s (gamma(0) = {soonest['gamma0']:.6f} rad)")
    return '\n'.join(lines)


def check_envelope(args):
    """Refuse, before anything is computed, a bad speed or a map that is too large.

    A map has at most MAX_ENVELOPE_POINTS points, as the node's ~/envelope;
    ValueError names the option and the rule.
    """
    speeds, horizons = len(args.speeds), len(args.horizons)
    if speeds * horizons > MAX_ENVELOPE_POINTS:
        raise ValueError(f'--speeds x --horizons must be at most {MAX_ENVELOPE_POINTS} points, '
                         f'got {speeds} x {horizons} = {speeds * horizons}')
    for speed in args.speeds:
        try:
            check_input('initial_speed', speed)
        except ValueError as error:
            raise ValueError(f'--speeds: {error}') from None


def envelope_result(args, aircraft=None, progress=None):
    """Compute ``envelope``'s map (``reach.Envelope``) in blocks of about BLOCK_POINTS points.

    ``progress(done, total)`` (points) is called before the first block and
    after each. Every point of a map is surveyed on its own, so the blocks
    give the map of one ``envelope`` call to the last digit.
    """
    altitudes = args.altitudes
    if altitudes is None:
        altitudes = list(PLOT_ALTITUDES) if args.plot else []
    keywords = {'initial_altitude': args.initial_altitude, 'initial_x': args.initial_x,
                'aircraft': aircraft,
                'accuracy': args.accuracy if args.accuracy is not None else DEFAULT_ACCURACY}
    speeds, horizons = np.asarray(args.speeds, float), np.asarray(args.horizons, float)
    if speeds.size == 0 or horizons.size == 0:
        return envelope(speeds, horizons, altitudes=altitudes, **keywords)     # its error
    progress = progress or (lambda done, total: None)
    highest, gamma0, error = (np.empty((speeds.size, horizons.size)) for _ in range(3))
    shortest = np.empty((len(altitudes), speeds.size))
    rows, columns = max(1, BLOCK_POINTS // horizons.size), min(horizons.size, BLOCK_POINTS)
    done = 0
    progress(done, highest.size)
    for i in range(0, speeds.size, rows):
        for j in range(0, horizons.size, columns):
            block = envelope(speeds[i:i + rows], horizons[j:j + columns],
                             altitudes=altitudes if j == 0 else (), **keywords)
            for whole, part in ((highest, block.highest), (gamma0, block.gamma0),
                                (error, block.error)):
                whole[i:i + rows, j:j + columns] = part
            if j == 0:                      # each speed's shortest horizons, once
                shortest[:, i:i + rows] = block.shortest
            done += block.highest.size
            progress(done, highest.size)
    return Envelope(speeds, horizons, highest, gamma0, error,
                    np.asarray(altitudes, float).reshape(-1), shortest)


class Progress:
    """A map's progress: one line on a terminal's ``stream``, rewritten in place.

    Called as ``progress(done, total)`` (points); it writes only when ``stream``
    is a terminal and PROGRESS_AFTER_S seconds (``clock``) have passed since
    its first call, so that a pipe, a file or a quick map never sees it.
    ``clear`` blanks the line it wrote.
    """

    def __init__(self, stream, clock=time.monotonic):
        """Write on ``stream`` (sys.stderr), timing with ``clock`` (seconds)."""
        self.stream, self.clock = stream, clock
        self.terminal = stream is not None and stream.isatty()
        self.start = None
        self.width = 0                      # of the line on the terminal; 0: none

    def __call__(self, done, total):
        """Show ``done`` of ``total`` points, once the map has run PROGRESS_AFTER_S seconds."""
        if self.start is None:
            self.start = self.clock()
        if not self.terminal or self.clock() - self.start < PROGRESS_AFTER_S:
            return
        line = f'envelope: {done} of {total} points ({100 * done // total}%)'
        self.stream.write('\r' + line.ljust(self.width))
        self.stream.flush()
        self.width = len(line)

    def clear(self):
        """Blank the progress line, if one shows, and put the cursor at its start."""
        if self.width:
            self.stream.write('\r' + ' ' * self.width + '\r')
            self.stream.flush()
            self.width = 0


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
             f"{number(result.highest[top], '.1f')} ft at V(0) = {result.speeds[top[0]]:g} ft/s, "
             f't_f = {result.horizons[top[1]]:g} s (error <= {result.error.max():.2g} ft)']
    for altitude, row in zip(result.altitudes, result.shortest):
        reached = [(speed, horizon) for speed, horizon in zip(result.speeds, row)
                   if math.isfinite(horizon)]
        lines.append(f'{altitude:g} ft: ' + (', '.join(
            f'{horizon:.2f} s from {speed:g} ft/s' for speed, horizon in
            (reached[0], reached[-1])) if reached else 'not reachable from these speeds'))
    return '\n'.join(lines)

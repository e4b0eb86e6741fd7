"""The ~/reach and ~/envelope requests, their answers and the ~/envelope message. Pure functions.

Both services take ``rcl_interfaces/srv/SetParametersAtomically`` requests, as
~/plan does (fields as parameters), and answer in ``result.reason``:

- ~/reach: ``initial_speed`` [ft/s] with ``horizon`` [s] (the band of final
  altitudes) and/or ``target_altitude`` [ft] (the shortest horizon);
  ``initial_altitude`` and ``initial_x`` [ft] default to the node's parameters,
  ``accuracy`` to ``reach.DEFAULT_ACCURACY``. The reason: ``reach band
  horizon=... highest=... gamma0=... lowest=... lowest_gamma0=... error=...``
  and/or ``shortest target_altitude=... horizon=... gamma0=...`` (numbers as
  ``repr`` writes them, ``nan``: not reachable within ``limit=`` s), joined by ``; ``.
- ~/envelope: ``speeds`` [ft/s] and ``horizons`` [s] (double arrays),
  optionally ``altitudes`` [ft], ``initial_altitude``, ``initial_x``,
  ``accuracy``. The map is published latched on ~/envelope
  (``envelope_message``); the reason says its size and highest altitude.
"""

import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from .messages import parse_request, RequestError
from ..numerics.inputs import MAX_ENVELOPE_POINTS
from ..numerics.reach import DEFAULT_ACCURACY, envelope, reachable_band, shortest_horizon

REACH_FIELDS = {'initial_speed': 'double', 'horizon': 'double', 'target_altitude': 'double',
                'initial_altitude': 'double', 'initial_x': 'double', 'accuracy': 'double'}
ENVELOPE_FIELDS = {'speeds': 'double_array', 'horizons': 'double_array',
                   'altitudes': 'double_array', 'initial_altitude': 'double',
                   'initial_x': 'double', 'accuracy': 'double'}
UNITS = {'initial_speed': 'ft/s', 'horizon': 's', 'target_altitude': 'ft',
         'initial_altitude': 'ft', 'initial_x': 'ft', 'speeds': 'ft/s', 'horizons': 's'}
#: Labels of the ~/envelope message's dimensions (``envelope_message``).
ENVELOPE_LABELS = ('speed,horizon,highest', 'speeds', 'horizons')


def _as_given(name, value):
    return value


def _starts(inputs, defaults):
    return {name: inputs.get(name, defaults[name]) for name in ('initial_altitude', 'initial_x')}


def _library(call, *args, **keywords):
    """Call the library; its ValueError (a field and its rule) is the request's error."""
    try:
        return call(*args, **keywords)
    except ValueError as error:
        raise RequestError(str(error)) from None


def answer_reach(parameters, defaults, aircraft):
    """Answer a ~/reach request (module docstring); ``defaults``: the node's solver settings."""
    inputs = parse_request(parameters, REACH_FIELDS, ('initial_speed',), _as_given, UNITS)
    if 'horizon' not in inputs and 'target_altitude' not in inputs:
        raise RequestError('give horizon [s] (the band of final altitudes), target_altitude '
                           '[ft] (the shortest horizon), or both')
    common = {**_starts(inputs, defaults), 'aircraft': aircraft,
              'accuracy': inputs.get('accuracy', DEFAULT_ACCURACY)}
    parts = []
    if 'horizon' in inputs:
        band = _library(reachable_band, inputs['initial_speed'], inputs['horizon'], **common)
        parts.append(f"reach band horizon={inputs['horizon']!r} highest={band.highest!r} "
                     f'gamma0={band.gamma0!r} lowest={band.lowest!r} '
                     f'lowest_gamma0={band.lowest_gamma0!r} error={band.error!r}')
    if 'target_altitude' in inputs:
        soonest = _library(shortest_horizon, inputs['target_altitude'], inputs['initial_speed'],
                           **common)
        parts.append(f"shortest target_altitude={inputs['target_altitude']!r} "
                     f'horizon={soonest.horizon!r} gamma0={soonest.gamma0!r} '
                     f'limit={soonest.limit!r}')
    return '; '.join(parts)


def parse_reach(reason):
    """Return {'band': {...}, 'shortest': {...}} (floats) of a ~/reach reason (parts given)."""
    answer = {}
    for part in reason.split('; '):
        words = part.split()
        if words and words[0] == 'reach':
            words = words[1:]
        if words and words[0] in ('band', 'shortest'):
            answer[words[0]] = {key: float(value) for key, value in
                                (word.split('=', 1) for word in words[1:])}
    return answer


def answer_envelope(parameters, defaults, aircraft):
    """Compute the map of a ~/envelope request; return (``reach.Envelope``, reason)."""
    inputs = parse_request(parameters, ENVELOPE_FIELDS, ('speeds', 'horizons'), _as_given,
                           UNITS)
    points = len(inputs['speeds']) * len(inputs['horizons'])
    if points > MAX_ENVELOPE_POINTS:
        raise RequestError(f'speeds x horizons must be at most {MAX_ENVELOPE_POINTS} points, '
                           f'got {points}')
    result = _library(envelope, inputs['speeds'], inputs['horizons'],
                      altitudes=inputs.get('altitudes', ()), aircraft=aircraft,
                      accuracy=inputs.get('accuracy', DEFAULT_ACCURACY),
                      **_starts(inputs, defaults))
    top = float(result.highest.max())
    return result, (f'envelope speeds={len(result.speeds)} horizons={len(result.horizons)} '
                    f'highest_max={top!r} error_max={float(result.error.max())!r}')


def envelope_message(result):
    """Return the ~/envelope Float64MultiArray of a ``reach.Envelope``.

    Three planes of S x H values, row-major, ``data_offset`` 0 (as
    ~/trajectory's rows): dim[0] 'speed,horizon,highest' (size 3, stride
    3 S H), dim[1] 'speeds' (size S, stride S H), dim[2] 'horizons' (size H,
    stride H). Plane k, point (i, j) is data[k S H + i H + j]: the speed [ft/s]
    speeds[i], the horizon [s] horizons[j], and the highest altitude [ft]
    reached from speeds[i] in horizons[j].
    """
    speeds, horizons = np.meshgrid(result.speeds, result.horizons, indexing='ij')
    size = speeds.size
    message = Float64MultiArray()
    message.layout.dim = [
        MultiArrayDimension(label=ENVELOPE_LABELS[0], size=3, stride=3 * size),
        MultiArrayDimension(label=ENVELOPE_LABELS[1], size=len(result.speeds), stride=size),
        MultiArrayDimension(label=ENVELOPE_LABELS[2], size=len(result.horizons),
                            stride=len(result.horizons))]
    message.data = np.concatenate([speeds.ravel(), horizons.ravel(),
                                   np.asarray(result.highest, dtype=float).ravel()]).tolist()
    return message


def envelope_arrays(message):
    """Return (speeds, horizons, highest as S lists of H) of an ~/envelope message."""
    labels = tuple(dim.label for dim in message.layout.dim)
    if labels != ENVELOPE_LABELS:
        raise ValueError(f'not an ~/envelope message: dimensions {labels}')
    speeds, horizons = message.layout.dim[1].size, message.layout.dim[2].size
    data = np.asarray(message.data, dtype=float)
    if message.layout.data_offset != 0 or len(data) != 3 * speeds * horizons:
        raise ValueError('~/envelope message: data does not match its layout')
    planes = data.reshape(3, speeds, horizons)
    return planes[0, :, 0].tolist(), planes[1, 0, :].tolist(), planes[2].tolist()

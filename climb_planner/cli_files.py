"""The files the command line writes: a plan's and an envelope's CSV and plot.

CSV numbers are written as ``repr`` writes them; plots take their format from
the path's extension (matplotlib, imported only here). ``unwritable`` says,
before anything is solved, why a path cannot be written.
"""

import csv
import os

import numpy as np

from .numerics.model import STATE_NAMES, STATE_UNITS


def unwritable(path):
    """Return why a file cannot be written at ``path`` (a phrase), or None when it can.

    What can be known without writing: the path is not empty and not a folder;
    an existing file is writable; else its folder exists, is a folder and is
    writable (``os.access``, as ``test -w``).
    """
    if not path:
        return 'the path is empty'
    if os.path.isdir(path):
        return 'is a folder; the path must name a file'
    if os.path.exists(path):
        return None if os.access(path, os.W_OK) else 'the file is not writable'
    folder = os.path.dirname(path) or os.curdir
    if not os.path.exists(folder):
        return f'the folder {folder} does not exist'
    if not os.path.isdir(folder):
        return f'{folder} is not a folder'
    if not os.access(folder, os.W_OK | os.X_OK):
        return f'the folder {folder} is not writable'
    return None


def plot_formats():
    """Return the file formats matplotlib writes, {extension: name}; ValueError without it."""
    try:
        import matplotlib
    except ImportError:
        raise ValueError('--plot needs matplotlib (pip install matplotlib)') from None
    matplotlib.use('Agg')
    from matplotlib.figure import Figure
    return Figure().canvas.get_supported_filetypes()


def check_output(flag, path):
    """Raise ValueError (``--flag``, the path, the rule) when ``path`` cannot be written.

    ``flag`` is 'csv' or 'plot'; a plot's extension must be a format matplotlib writes.
    """
    problem = unwritable(path)
    if problem:
        raise ValueError(f'--{flag} {path or repr(path)}: {problem}')
    if flag == 'plot':
        extension = path.rpartition('.')[2].lower() if '.' in path else ''
        formats = plot_formats()
        if extension not in formats:
            raise ValueError(f'--plot {path}: unknown format {extension!r}; the extension '
                             f'must be one of {", ".join(sorted(formats))}')


def write_csv(solution, path):
    """Write columns t,h,gamma,V,x (s, ft, rad, ft/s, ft) with a header line."""
    columns = [solution.t] + [getattr(solution, name) for name in STATE_NAMES]
    with open(path, 'w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(('t',) + STATE_NAMES)
        writer.writerows(zip(*(column.tolist() for column in columns)))


def write_plot(solution, path):
    """Write h, gamma, V and x against t (the paper's Figures 1-4); format from the extension.

    The title names the climb (shallow or steep), the target, the horizon and the start.
    """
    from matplotlib import pyplot

    figure, axes = pyplot.subplots(2, 2, figsize=(10, 7), sharex=True)
    for axis, name, unit in zip(axes.flat, STATE_NAMES, STATE_UNITS):
        axis.plot(solution.t, getattr(solution, name))
        axis.set_ylabel(f'{name} [{unit}]')
        axis.grid(True)
    for axis in axes[1]:
        axis.set_xlabel('t [s]')
    figure.suptitle(f'{solution.climb} climb to h = {solution.h[-1]:g} ft in '
                    f'{solution.t[-1]:g} s from V = {solution.V[0]:g} ft/s ({solution.scheme}, '
                    f'N = {solution.nodes})')
    figure.tight_layout()
    try:
        figure.savefig(path, dpi=100)
    finally:
        pyplot.close(figure)


def write_envelope_csv(result, path):
    """Write one row per (speed, horizon): initial_speed,horizon,highest,gamma0,error."""
    with open(path, 'w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(('initial_speed', 'horizon', 'highest', 'gamma0', 'error'))
        for i, speed in enumerate(result.speeds):
            for j, horizon in enumerate(result.horizons):
                writer.writerow((repr(float(speed)), repr(float(horizon)),
                                 repr(float(result.highest[i, j])),
                                 repr(float(result.gamma0[i, j])),
                                 repr(float(result.error[i, j]))))


def write_envelope_plot(result, path):
    """Contour the highest reachable altitude over t_f x V(0), with the shortest-horizon curves."""
    from matplotlib import pyplot

    figure, axis = pyplot.subplots(figsize=(9, 6))
    if len(result.speeds) > 1 and len(result.horizons) > 1:
        filled = axis.contourf(result.horizons, result.speeds, result.highest / 1000.0,
                               levels=20, cmap='viridis')
        figure.colorbar(filled, ax=axis, label='highest reachable h(t_f) [1000 ft]')
    for altitude, row in zip(result.altitudes, result.shortest):
        axis.plot(row, result.speeds, 'w--', linewidth=1.5)
        shown = np.flatnonzero((row >= result.horizons[0]) & (row <= result.horizons[-1]))
        if shown.size:              # the label at the middle of the part in view
            middle = shown[shown.size // 2]
            axis.annotate(f'{altitude:g} ft', (row[middle], result.speeds[middle]),
                          color='white', fontsize=9, xytext=(4, 4), textcoords='offset points')
    axis.set_xlim(result.horizons[0], result.horizons[-1])
    axis.set_xlabel('horizon t_f [s]')
    axis.set_ylabel('initial speed V(0) [ft/s]')
    axis.set_title('highest reachable altitude; dashed: shortest horizon to an altitude')
    figure.tight_layout()
    try:
        figure.savefig(path, dpi=100)
    finally:
        pyplot.close(figure)

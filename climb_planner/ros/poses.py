"""The ~/path poses of a plan as arrays: which samples, their stamps, positions and pitch.

With P = min(N + 1, path_max_poses) poses, pose i shows sample
``round(i N / (P - 1))`` (evenly spaced, both ends kept); its stamp is the plan
stamp + t, to the nanosecond; its position (x, 0, h) x 0.3048 [m] (SI, as
REP 103 wants) and its orientation the pitch gamma: a rotation of -gamma about
+y, the quaternion (0, -sin(gamma / 2), 0, cos(gamma / 2)), so a climb points
the pose's x axis up. ``cdr.path`` writes them as a nav_msgs/Path.

Kernels (``_jit``): one pass over the poses, not a dozen array operations
(docs/benchmarks.md). No ROS here.
"""

import math

import numpy as np

from .._jit import kernel

#: ~/path positions are metres (REP 103); the solver's are feet.
METRES_PER_FOOT = 0.3048
NANOSECONDS = 1_000_000_000


@kernel
def _fill_indices(indices, samples):
    """``indices[i]`` = round(i (samples - 1) / (P - 1)): the sample pose i of P shows."""
    count = indices.shape[0]
    for i in range(count):
        indices[i] = np.rint(i * (samples - 1) / (count - 1)) if count > 1 else 0


def path_indices(samples, max_poses):
    """Return the indices of the samples the poses show (int64, min(samples, max_poses)).

    The step (samples - 1) / (P - 1) is at least 1, so they are distinct and
    increasing; a full path (max_poses >= samples) shows every sample.
    """
    indices = np.empty(min(samples, max_poses), np.int64)
    _fill_indices(indices, samples)
    return indices


@kernel
def _fill_poses(t, x, h, gamma, indices, stamp, stamps, rows):
    """Fill ``stamps`` (P, 2: sec, nanosec) and ``rows`` (P, 7: position, quaternion)."""
    for i in range(indices.shape[0]):
        k = indices[i]
        total = stamp + np.int64(np.rint(t[k] * 1e9))
        stamps[i, 0] = total // NANOSECONDS
        stamps[i, 1] = total % NANOSECONDS
        half_pitch = 0.5 * gamma[k]
        rows[i, 0] = x[k] * METRES_PER_FOOT
        rows[i, 2] = h[k] * METRES_PER_FOOT
        rows[i, 4] = -math.sin(half_pitch)
        rows[i, 6] = math.cos(half_pitch)


def path_poses(t, h, gamma, x, stamp, max_poses):
    """Return the poses of a climb's ~/path (module doc).

    Parameters
    ----------
    t, h, gamma, x : ndarray of float64, shape (N + 1,)
        The plan's samples [s, ft, rad, ft].
    stamp : (int, int)
        The plan's stamp as (sec, nanosec).
    max_poses : int
        Most poses (``path_max_poses``).

    Returns
    -------
    stamps : ndarray of int64, shape (P, 2)
        Each pose's stamp as (sec, nanosec).
    rows : ndarray of float64, shape (P, 7)
        Each pose's position x, y, z [m] and orientation x, y, z, w.
    """
    indices = path_indices(len(t), max_poses)
    stamps = np.empty((len(indices), 2), np.int64)
    rows = np.zeros((len(indices), 7))
    _fill_poses(t, x, h, gamma, indices, stamp[0] * NANOSECONDS + stamp[1], stamps, rows)
    return stamps, rows

"""The highest altitude a climb can reach: what an unreachable target is told."""

import math

import numpy as np

from .schemes import MARCHES

#: gamma(0) [rad] range and resolution of the search for the highest reachable altitude.
REACH_SEARCH = (-1.5, 1.5)
REACH_SAMPLES = 31
REACH_TOLERANCE = 1e-9


def highest_reachable(problem, nodes):
    """Return the highest h(t_f) [ft] of the discrete climb over gamma(0), and that gamma(0).

    h(t_f) as a function of gamma(0) (a forward march of the scheme from h0,
    V0, x0) rises to one maximum and falls: sampled on REACH_SAMPLES points of
    REACH_SEARCH, then refined by golden-section search around the best sample
    to REACH_TOLERANCE rad.
    """
    d = problem.horizon / nodes

    march = MARCHES[problem.scheme]

    def final_altitude(gamma0):
        return march(gamma0, problem.altitude, problem.speed, problem.x0, d, nodes,
                     problem.constants)

    grid = np.linspace(*REACH_SEARCH, REACH_SAMPLES)
    best = int(np.argmax([final_altitude(g0) for g0 in grid]))
    low, high = grid[max(best - 1, 0)], grid[min(best + 1, REACH_SAMPLES - 1)]
    inverse_golden = (math.sqrt(5.0) - 1.0) / 2.0
    left, right = high - inverse_golden * (high - low), low + inverse_golden * (high - low)
    f_left, f_right = final_altitude(left), final_altitude(right)
    while high - low > REACH_TOLERANCE:
        if f_left < f_right:
            low, left, f_left = left, right, f_right
            right = low + inverse_golden * (high - low)
            f_right = final_altitude(right)
        else:
            high, right, f_right = right, left, f_left
            left = high - inverse_golden * (high - low)
            f_left = final_altitude(left)
    gamma0 = 0.5 * (low + high)
    return final_altitude(gamma0), gamma0

"""Time grids and resampling between them: linear against numpy.interp, cubic and quintic exact."""

from climb_planner.numerics.guess import resample, straight_line_guess
import numpy as np
import pytest


@pytest.mark.parametrize('nodes', [1, 2, 3, 7, 8, 16, 64, 777, 10_000, 99_999, 1_000_000])
def test_the_straight_line_is_at_the_plan_times_bit_for_bit(nodes):
    """Its fractions of the way are those of the plan's t = np.linspace(0, t_f, N + 1)."""
    line = straight_line_guess(1.0, 960.0, 40.0, 0.0, 0.0, nodes)
    assert np.array_equal(line[0], np.linspace(0.0, 1.0, nodes + 1))


def test_a_read_only_plan_resamples_like_a_writable_one():
    u = np.random.default_rng(5).normal(size=(4, 101))
    rows = tuple(row.copy() for row in u)
    for row in rows:
        row.flags.writeable = False
    for points in (2, 4, 6):
        np.testing.assert_array_equal(resample(rows, 37, points), resample(u, 37, points))


@pytest.mark.parametrize('coarse, fine', [(1250, 10000), (7, 777), (100, 13), (3, 40), (1, 9)])
def test_linear_resampling_is_numpy_interp(coarse, fine):
    u = np.random.default_rng(coarse).normal(size=(4, coarse + 1))
    x, xs = np.linspace(0.0, 1.0, coarse + 1), np.linspace(0.0, 1.0, fine + 1)
    expected = np.array([np.interp(xs, x, row) for row in u])
    np.testing.assert_allclose(resample(u, fine), expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize('coarse, fine', [(1250, 10000), (8, 64), (16, 62), (100, 13), (3, 40)])
def test_cubic_resampling_is_exact_on_cubics(coarse, fine):
    x, xs = np.linspace(0.0, 1.0, coarse + 1), np.linspace(0.0, 1.0, fine + 1)

    def polynomials(t):
        return np.array([t ** 3 - 2.0 * t + 1.0, 3.0 * t ** 2, t, np.ones_like(t)])
    np.testing.assert_allclose(resample(polynomials(x), fine, 4), polynomials(xs),
                               rtol=0, atol=1e-12)


def test_cubic_resampling_is_fourth_order():
    """A smooth non-polynomial: halving the coarse step divides the error by ~16."""
    xs = np.linspace(0.0, 1.0, 1001)
    errors = [np.abs(resample(np.sin(3.0 * np.linspace(0.0, 1.0, m + 1))[None].repeat(4, 0),
                              1000, 4) - np.sin(3.0 * xs)).max() for m in (37, 74)]
    assert 12 < errors[0] / errors[1] < 20, errors


def test_read_only_rows_are_resampled_too():
    u = np.linspace(0.0, 1.0, 11)[None].repeat(4, 0)
    rows = [row.copy() for row in u]
    for row in rows:
        row.flags.writeable = False
    np.testing.assert_allclose(resample(rows, 20), resample(u, 20), rtol=0, atol=0)


@pytest.mark.parametrize('coarse, fine', [(1250, 156), (123, 15), (16, 62), (5, 40)])
def test_six_point_resampling_is_exact_on_quintics(coarse, fine):
    x, xs = np.linspace(0.0, 1.0, coarse + 1), np.linspace(0.0, 1.0, fine + 1)

    def polynomials(t):
        return np.array([t ** 5 - t ** 4, 2.0 * t ** 3 + t, t ** 2, np.ones_like(t)])
    np.testing.assert_allclose(resample(polynomials(x), fine, 6), polynomials(xs),
                               rtol=0, atol=1e-12)

"""The climb model against the paper's formulas and finite differences."""

import dataclasses

from climb_planner.numerics.model import AircraftParameters, PAPER_AIRCRAFT
from harness import evaluate
import numpy as np
import pytest
import references


def random_states(count, seed=0):
    rng = np.random.default_rng(seed)
    return np.array([rng.uniform(-2000.0, 60000.0, count),      # h [ft]
                     rng.uniform(-1.4, 1.4, count),             # gamma [rad]
                     rng.uniform(200.0, 1500.0, count),         # V [ft/s]
                     rng.uniform(-1e5, 1e5, count)])            # x [ft]


def test_coefficients_at_the_papers_angle_of_attack():
    assert PAPER_AIRCRAFT.lift_coefficient == pytest.approx(0.676482, rel=1e-13)
    assert PAPER_AIRCRAFT.drag_coefficient == pytest.approx(0.4869408, rel=1e-13)


def test_constants_are_the_papers():
    assert PAPER_AIRCRAFT.mass == 264000.0
    assert PAPER_AIRCRAFT.wing_area == pytest.approx(2662.4, rel=1e-15)
    assert (PAPER_AIRCRAFT.angle_of_attack, PAPER_AIRCRAFT.thrust_angle, PAPER_AIRCRAFT.gravity,
            PAPER_AIRCRAFT.sea_level_density, PAPER_AIRCRAFT.density_scale_height) == (
                12.0, 0.19, 32.0, 0.00239, 26600.0)


def test_rhs_matches_the_papers_formulas():
    u = random_states(500)
    f, _ = evaluate(u)
    expected = np.array(references.paper_rhs(u[0], u[1], u[2]))
    scale = np.max(np.abs(expected), axis=1, keepdims=True)
    np.testing.assert_allclose(f / scale, expected / scale, rtol=0, atol=1e-14)


def test_jacobian_matches_central_differences():
    u = random_states(200, seed=1)
    _, jac = evaluate(u)
    steps = np.array([1e-2, 1e-7, 1e-4, 1.0])        # per state, ~1e-7 of its size
    for j in range(4):
        du = np.zeros((4, 1))
        du[j] = steps[j]
        f_plus, _ = evaluate(u + du)
        f_minus, _ = evaluate(u - du)
        central = (f_plus - f_minus) / (2 * steps[j])
        np.testing.assert_allclose(jac[:, :, j], central.T, rtol=1e-6, atol=1e-9)


def test_jacobian_matches_complex_step_of_the_papers_formulas():
    u = random_states(200, seed=2)
    _, jac = evaluate(u)
    np.testing.assert_allclose(jac, references.paper_jacobian(u[0], u[1], u[2]),
                               rtol=1e-12, atol=1e-15)


def test_aircraft_parameters_change_the_model():
    u = random_states(10, seed=3)
    bigger_wing = dataclasses.replace(PAPER_AIRCRAFT, wing_area=2 * PAPER_AIRCRAFT.wing_area)
    f, _ = evaluate(u)
    f_big, _ = evaluate(u, bigger_wing)
    assert np.all(f_big[1] > f[1])                  # more lift: gamma' larger
    np.testing.assert_array_equal(f_big[0], f[0])   # h' = V sin(gamma) unchanged


@pytest.mark.parametrize('name, value, rule', [
    ('mass', 0.0, 'must be > 0'),
    ('wing_area', -1.0, 'must be > 0'),
    ('gravity', float('nan'), 'must be finite'),
    ('thrust_angle', '0.19', 'must be a real number'),
    ('lift_a0', True, 'must be a real number'),
])
def test_invalid_aircraft_parameters_are_refused(name, value, rule):
    with pytest.raises(ValueError, match=f'{name} {rule}'):
        AircraftParameters(**{name: value})


def test_evaluate_checks_the_shape():
    with pytest.raises(ValueError, match=r'shape \(4, n\)'):
        evaluate(np.zeros((3, 5)))

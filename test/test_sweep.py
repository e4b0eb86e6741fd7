"""The paper's sweep against a generic sparse direct solve of the same system."""

from climb_planner.numerics.guess import straight_line_guess
from climb_planner.numerics.model import PAPER_AIRCRAFT
from harness import evaluate, SingularStepError, sweep
import numpy as np
import pytest
import references


def relative_error(u, reference):
    return np.max(np.abs(u - reference)) / np.max(np.abs(reference))


def random_system(nodes, seed):
    """Well-conditioned A_n = I + 0.05 R_n with a12 bounded away from zero."""
    rng = np.random.default_rng(seed)
    a = np.eye(4) + 0.05 * rng.standard_normal((nodes, 4, 4))
    a[:, 0, 1] = rng.uniform(0.5, 1.0, nodes)
    a[:, 0, 0] = 1.0
    g = rng.standard_normal((nodes, 4))
    return a, g, rng.standard_normal(4)


@pytest.mark.parametrize('nodes, seed', [(1, 0), (2, 1), (7, 2), (100, 3), (5000, 4)])
def test_random_systems_match_sparse_solve(nodes, seed):
    a, g, bc = random_system(nodes, seed)
    u = sweep(a, g, *bc)
    reference = references.sparse_solve(a, g, *bc)
    assert relative_error(u, reference) <= 1e-9
    # The boundary values hold exactly.
    assert (u[0, 0], u[2, 0], u[3, 0], u[0, -1]) == tuple(bc)


@pytest.mark.parametrize('nodes', [10, 10000])
def test_climb_linearisation_matches_sparse_solve(nodes):
    """The system of the paper's first Newton step about the straight-line guess."""
    d = 40.0 / nodes
    guess = straight_line_guess(35000.0, 960.0, 40.0, 0.0, 0.0, nodes)
    f, jac = evaluate(guess[:, :-1], PAPER_AIRCRAFT)
    a = np.eye(4) + d * jac
    g = d * (f.T - np.einsum('nkj,jn->nk', jac, guess[:, :-1]))
    bc = (0.0, 960.0, 0.0, 35000.0)
    u = sweep(a, g, *bc)
    reference = references.sparse_solve(a, g, *bc)
    for k in range(4):
        assert relative_error(u[k], reference[k]) <= 1e-9


def test_zero_first_pivot_is_a_singular_step():
    a, g, bc = random_system(5, 0)
    a[0, 0, 1] = 0.0          # (a12)_0: u1(1) does not depend on u2(0)
    with pytest.raises(SingularStepError) as error:
        sweep(a, g, *bc)
    assert error.value.step == 0


def test_zero_bracket_is_a_singular_step():
    a, g, bc = random_system(6, 1)
    a[3, 0, :] = 0.0          # row 1 of A_3 is zero: the bracket at step 3 vanishes
    with pytest.raises(SingularStepError, match='step 3') as error:
        sweep(a, g, *bc)
    assert error.value.step == 3


def test_shapes_are_checked():
    with pytest.raises(ValueError, match='shape'):
        sweep(np.zeros((3, 4, 4)), np.zeros((2, 4)), 0.0, 1.0, 0.0, 1.0)

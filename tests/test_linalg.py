"""components/linalg.py: least squares in a fixed order, against exact answers and numpy."""

import random
from fractions import Fraction

import numpy as np
import pytest

from fwmav.components.linalg import lstsq, solve


def test_a_square_system_of_small_integers_is_solved_to_the_exact_answer():
    A = [[2.0, 1.0, 0.0, 0.0], [1.0, 3.0, 1.0, 0.0], [0.0, 1.0, 4.0, 1.0], [0.0, 0.0, 1.0, 5.0]]
    x = [1.0, -2.0, 0.5, 0.25]
    b = [sum(a * v for a, v in zip(row, x)) for row in A]  # exact: every product and sum is a short binary fraction
    assert solve(A, b) == pytest.approx(x, rel=1e-15, abs=1e-15)


def test_an_overdetermined_fit_meets_the_normal_equations_exactly_solved_in_rationals():
    rng = random.Random(7)
    A = [[rng.uniform(-1, 1) for _ in range(4)] for _ in range(36)]
    B = [[rng.uniform(-1, 1) for _ in range(3)] for _ in range(36)]
    X = lstsq(A, B)
    # the exact least-squares solution: (A^T A) X = A^T B in exact rational arithmetic
    a = [[Fraction(v) for v in row] for row in A]
    normal = [[sum(a[k][i] * a[k][j] for k in range(36)) for j in range(4)] for i in range(4)]
    for c in range(3):
        rhs = [sum(a[k][i] * Fraction(B[k][c]) for k in range(36)) for i in range(4)]
        M = [row[:] + [r] for row, r in zip(normal, rhs)]
        for j in range(4):  # Gauss-Jordan, exact
            p = next(r for r in range(j, 4) if M[r][j] != 0)
            M[j], M[p] = M[p], M[j]
            M[j] = [v / M[j][j] for v in M[j]]
            for r in range(4):
                if r != j:
                    M[r] = [v - M[r][j] * w for v, w in zip(M[r], M[j])]
        exact = [float(M[i][4]) for i in range(4)]
        assert [X[i][c] for i in range(4)] == pytest.approx(exact, rel=1e-13, abs=1e-15)


def test_it_agrees_with_numpy_on_a_badly_scaled_map_like_bee_plus():
    k, d = 1.9e-6, 3e-8  # EQ05's shape: one row of thrusts, three of torques 100 times smaller
    M = np.array([[k, k, k, k], [-d, -d, d, d], [d, -d, d, -d], [0.3 * d, -0.3 * d, -0.3 * d, 0.3 * d]])
    inverse = np.array(lstsq(M.tolist(), np.eye(4).tolist()))
    np.testing.assert_allclose(inverse, np.linalg.inv(M), rtol=1e-13, atol=1e-13 * np.abs(np.linalg.inv(M)).max())


def test_a_dependent_column_and_too_few_rows_are_refused():
    with pytest.raises(ValueError, match="column 2"):
        lstsq([[1.0, 0.0], [2.0, 0.0]], [[1.0], [1.0]])
    with pytest.raises(ValueError, match="fewer rows"):
        lstsq([[1.0, 2.0]], [[1.0]])

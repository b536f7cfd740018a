"""Generated straight-line code run on arrays (:mod:`analytic.held.rows`): the same values as the
compiled function state by state, and a refusal where the code is not straight-line."""
from __future__ import annotations

import math

import numpy as np
import pytest

from analytic.held.rows import function_rows, rhs_rows
from analytic.shell_pendulum.compiled import compiled_rhs, parameter_vector
from analytic.shell_pendulum.formulations import FORMULATIONS
from analytic.shell_pendulum.inertia import mass_matrices, mass_matrix
from analytic.shell_pendulum.numeric import numeric_model


@pytest.fixture(scope="module")
def params():
    from crossval.core.harness import load
    from crossval.systems import get_system
    return load(get_system("shell_pendulum"))[1]


@pytest.mark.parametrize("name", sorted(FORMULATIONS))
def test_rhs_rows_equal_the_compiled_rhs_at_every_row(name, params):
    rhs = compiled_rhs(name)
    p = parameter_vector(numeric_model(name, params, False))
    rng = np.random.default_rng(5)
    X = rng.uniform(-10, 10, (400, 4))
    U = rng.uniform(-5, 5, (400, 1))
    T = np.zeros(400)
    rows = rhs_rows(rhs)(T, X, U, p)
    one = np.empty_like(X)
    for k in range(len(X)):
        rhs(0.0, X[k].copy(), U[k].copy(), p, one[k])
    np.testing.assert_allclose(rows, one, rtol=1e-14, atol=1e-14 * np.abs(one).max())
    M = mass_matrices(name, X[:, 0], X[:, 1], params)
    assert np.array_equal(M[7], mass_matrix(name, X[7, 0], X[7, 1], params))


def _helper(a):
    return a


def _uses_helper(a, b):
    return (_helper(a) + math.cos(b),)


def _straight(a, b):
    return (a * math.cos(b), 2.0)


def test_code_that_calls_a_helper_is_refused():
    assert function_rows(_uses_helper) is None
    got = function_rows(_straight)(np.array([1.0, 2.0]), np.array([0.0, np.pi]))
    assert got.shape == (2, 2) and np.allclose(got, [[1.0, 2.0], [-2.0, 2.0]])

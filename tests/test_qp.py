"""The compiled interior-point QP solver against SciPy's on the same problems, and
its optimality conditions."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wmr_gym.core.qp import solve_qp, solve_qp_dense


def _problem(seed, n=10, m=30):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, n))
    hess = a @ a.T + 0.5 * np.eye(n)
    grad = rng.normal(size=n) * 5
    index = rng.integers(0, n, (m, 2))
    coef = rng.normal(size=(m, 2))
    coef[::3, 1] = 0.0  # rows with one non-zero
    bound = rng.uniform(0.05, 1.0, m)  # x = 0 is feasible
    dense = np.zeros((m, n))
    for r in range(m):
        dense[r, index[r, 0]] += coef[r, 0]
        dense[r, index[r, 1]] += coef[r, 1]
    return hess, grad, index, coef, bound, dense


def _objective(hess, grad, x):
    return 0.5 * x @ hess @ x + grad @ x


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31))
def test_the_compiled_solver_matches_the_plain_one(seed):
    hess, grad, index, coef, bound, dense = _problem(seed)
    x, iterations = solve_qp(hess, grad, index, coef, bound)
    assert iterations >= 0
    assert np.all(dense @ x <= bound + 1e-9)
    plain = solve_qp_dense(hess, grad, dense, bound)
    # the plain solver stops earlier (its tolerance is looser): ours is never worse
    assert _objective(hess, grad, x) <= _objective(hess, grad, plain) + 1e-8


def test_the_solution_satisfies_the_kkt_conditions():
    hess, grad, index, coef, bound, dense = _problem(3)
    x, _ = solve_qp(hess, grad, index, coef, bound)
    slack = bound - dense @ x
    active = slack < 1e-7
    assert active.any()
    # stationarity with non-negative multipliers on the active rows only
    mult, *_ = np.linalg.lstsq(dense[active].T, -(hess @ x + grad), rcond=None)
    np.testing.assert_allclose(dense[active].T @ mult, -(hess @ x + grad), atol=1e-7)
    assert np.all(mult >= -1e-7)


def test_an_unconstrained_minimum_is_exact_and_a_warm_start_is_taken():
    hess, grad, index, coef, _, _ = _problem(5)
    bound = np.full(len(index), 1e6)
    x, _ = solve_qp(hess, grad, index, coef, bound)
    np.testing.assert_allclose(x, np.linalg.solve(hess, -grad), rtol=1e-9, atol=1e-12)
    warm, iterations = solve_qp(hess, grad, index, coef, bound, start=x)
    np.testing.assert_allclose(warm, x, atol=1e-10)
    assert iterations >= 0


def test_an_infeasible_problem_is_reported():
    hess, grad = np.eye(2), np.zeros(2)
    index = np.array([[0, 0], [0, 0]])
    coef = np.array([[1.0, 0.0], [-1.0, 0.0]])
    _, iterations = solve_qp(hess, grad, index, coef, np.array([-1.0, -1.0]))  # x <= -1, x >= 1
    assert iterations == -1


@pytest.mark.parametrize("seed", [0, 1])
def test_solves_are_bit_for_bit_repeatable(seed):
    hess, grad, index, coef, bound, _ = _problem(seed)
    a, _ = solve_qp(hess, grad, index, coef, bound)
    b, _ = solve_qp(hess, grad, index, coef, bound)
    assert a.tobytes() == b.tobytes()

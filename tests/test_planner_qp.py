"""The SQP's minimum-norm step (planning/qp.py) on problems with many constraints (windows past dozens of near
obstacles), against a general QP solver and against the dual form it replaces there."""

import numpy as np
import pytest
from scipy.optimize import minimize

from cfpath.planning import qp


def _problem(rng, m: int, feasible: bool, nq: int = 6):
    G = rng.normal(size=(m, nq)) * rng.uniform(0.01, 1.0, size=(m, 1))
    if feasible:
        a0 = rng.uniform(-0.4, 0.4, size=nq)
        r = G @ a0 - rng.uniform(0.0, 0.05, size=m)  # a0 meets every constraint, inside the box
    else:
        r = rng.normal(scale=0.5, size=m)
    half = rng.uniform(0.5, 3.0, size=nq)
    return G, r, -half, half


def assert_slsqp_minimum_norm(a, G, r, lb, ub):
    """``a`` is feasible (``G a >= r``, inside the box) with the norm of SLSQP's minimum-norm optimum."""
    ref = minimize(lambda x: x @ x, np.zeros(len(lb)), jac=lambda x: 2 * x, method="SLSQP",
                   bounds=list(zip(lb, ub)),
                   constraints=[{"type": "ineq", "fun": lambda x: G @ x - r, "jac": lambda x: G}],
                   options={"ftol": 1e-14, "maxiter": 1000})
    assert ref.success and np.all(G @ ref.x >= r - 1e-7)
    assert np.all(G @ a >= r - 1e-9) and np.all(a >= lb - 1e-12) and np.all(a <= ub + 1e-12)
    np.testing.assert_allclose(a @ a, ref.x @ ref.x, rtol=1e-6, atol=1e-10)


@pytest.mark.parametrize("m", [70, 150, 400])
def test_many_constraints_give_the_minimum_norm_of_a_general_qp_solver(m):
    """Past DUAL_ROWS rows the step is Lawson & Hanson's LDP: feasible, and the same norm as SLSQP's optimum."""
    rng = np.random.default_rng(m)
    for _ in range(5):
        G, r, lb, ub = _problem(rng, m, feasible=True)
        assert m + 2 * len(lb) > qp.DUAL_ROWS
        a = qp.min_norm(G, r, lb, ub)
        assert_slsqp_minimum_norm(a, G, r, lb, ub)


@pytest.mark.parametrize("m", [70, 150, 400])
def test_infeasible_many_constraints_give_the_least_violation_of_the_dual(m):
    """Where the constraints cannot all hold, the step is the point the regularised dual gives (least squared
    violation, then least norm), and it is a stationary point of that function (checked on its own)."""
    rng = np.random.default_rng(100 + m)
    for _ in range(5):
        G, r, lb, ub = _problem(rng, m, feasible=False)
        a = qp.min_norm(G, r, lb, ub)
        A, c = qp._stacked(G, r, lb, ub)
        assert np.any(A @ a < c - 1e-6)  # infeasible indeed
        dual = qp._dual_min_norm(A, c)
        np.testing.assert_allclose(a, dual, rtol=0.0, atol=1e-4 * (1.0 + np.abs(dual).max()))  # (the dual's own rounding)
        eps = 1e-12 * float((A * A).sum())
        v = c - A @ a
        on = v > 0.0
        grad = eps * a - A[on].T @ v[on]  # ∇(ε/2 ‖a‖² + ½ ‖(c − A a)₊‖²)
        assert np.abs(grad).max() <= 1e-9 * (1.0 + np.abs(A[on].T @ v[on]).max())


def test_a_few_rows_keep_the_dual_form():
    """Up to DUAL_ROWS rows the step is the dual NNLS as before (bitwise: plans on ordinary scenes do not change)."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        G, r, lb, ub = _problem(rng, int(rng.integers(4, qp.DUAL_ROWS - 12)), feasible=bool(rng.integers(2)))
        A, c = qp._stacked(G, r, lb, ub)
        assert np.array_equal(qp.min_norm(G, r, lb, ub), qp._dual_min_norm(A, c))


@pytest.mark.parametrize("m", [1, 2, 3])
def test_a_few_constraints_give_the_minimum_norm_of_a_general_qp_solver(m):
    """Up to ACTIVE_SET_ENUMERATION rows the step enumerates active sets (scalar arithmetic on one Gram matrix):
    feasible and the same norm as SLSQP's optimum, also with the box binding and with nearly parallel rows."""
    assert m <= qp.ACTIVE_SET_ENUMERATION
    rng = np.random.default_rng(10 + m)
    for k in range(40):
        G, r, lb, ub = _problem(rng, m, feasible=True)
        if k % 4 == 1:  # a tight box: the bounds bind
            lb, ub = 0.3 * lb, 0.3 * ub
            a0 = np.clip(rng.uniform(-0.1, 0.1, size=len(lb)), lb, ub)
            r = G @ a0 - rng.uniform(0.0, 0.05, size=m)
        if k % 4 == 2 and m >= 2:  # nearly parallel rows
            G[1] = G[0] * (1.0 + 1e-9) + 1e-9 * rng.normal(size=G.shape[1])
        a = qp.min_norm(G, r, lb, ub)
        assert_slsqp_minimum_norm(a, G, r, lb, ub)

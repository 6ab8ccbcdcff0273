"""The convex step of the window solver: the minimum-norm amplitude meeting linear constraints and a box."""

from __future__ import annotations

import itertools

import numpy as np

# imported with the planning package, not on first use: a plan's time must not include scipy.optimize's import
# (~0.3-1 s here). proxsuite imports in ~30 ms but was not adopted: a first comparison on 400 random problems
# like the NNLS test's (eps_abs 1e-10, some infeasible) had not finished after 10 minutes (cause not found)
from scipy.optimize import nnls  # type: ignore[import-untyped]

from .window import ACTIVE_SET_ENUMERATION

__all__ = ["min_norm", "solve_gram"]


def solve_gram(H: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``H⁻¹ r`` for a Gram matrix ``H = G Gᵀ``; least squares (rank-revealing) if it is singular or ill-conditioned."""
    try:
        x = np.linalg.solve(H, r)
        if np.all(np.abs(H @ x - r) <= 1e-9 * (1.0 + np.abs(r))):
            return x
    except np.linalg.LinAlgError:
        pass
    return np.linalg.lstsq(H, r, rcond=1e-12)[0]

def min_norm(G: np.ndarray, r: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """argmin ‖a‖² subject to ``G a >= r`` and ``lb <= a <= ub``: by active sets for a few constraints, else
    through its dual (a non-negative least squares).

    With all constraints as ``A a >= c`` the solution is ``a = Aᵀλ`` with λ >= 0 minimising ``½ λᵀ A Aᵀ λ − cᵀλ``;
    writing ``A Aᵀ = L Lᵀ`` that is ``min ‖Lᵀλ − L⁻¹c‖`` over λ >= 0. An infeasible problem returns the dual's best
    effort; callers check feasibility.
    """
    # with a few constraints and the box inactive (the usual case), try the active sets in turn: the first whose
    # equality solution a = Gₛᵀ (Gₛ Gₛᵀ)⁻¹ rₛ meets the KKT conditions (λ >= 0, every constraint and bound met) is
    # the optimum of this strictly convex problem, found without the dual NNLS
    m = len(r)
    if m <= ACTIVE_SET_ENUMERATION:
        tol = 1e-12 * (1.0 + np.abs(r))
        for size in range(1, m + 1):
            for subset in itertools.combinations(range(m), size):
                Gs = G[list(subset)]
                try:
                    lam = np.linalg.solve(Gs @ Gs.T, r[list(subset)])
                except np.linalg.LinAlgError:
                    continue
                if np.any(lam < 0.0):
                    continue
                a = Gs.T @ lam
                if np.all(G @ a >= r - tol) and np.all(a >= lb) and np.all(a <= ub):
                    return a

    nq = G.shape[1]
    eye = np.eye(nq)
    finite_lb, finite_ub = np.isfinite(lb), np.isfinite(ub)
    A = np.vstack([G, eye[finite_lb], -eye[finite_ub]])
    c = np.concatenate([r, lb[finite_lb], -ub[finite_ub]])
    H = A @ A.T
    H += 1e-12 * max(np.trace(H), 1e-12) * np.eye(len(c))
    L = np.linalg.cholesky(H)
    lam, _ = nnls(L.T, np.linalg.solve(L, c), maxiter=50 * len(c))
    return A.T @ lam

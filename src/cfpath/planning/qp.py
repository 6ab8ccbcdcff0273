"""The convex step of the window solver: the minimum-norm amplitude meeting linear constraints and a box."""

from __future__ import annotations

import itertools
import math

import numpy as np

# imported with the planning package, not on first use: a plan's time must not include scipy.optimize's import
# (~0.3-1 s here). proxsuite imports in ~30 ms but was not adopted: a first comparison on 400 random problems
# like the NNLS test's (eps_abs 1e-10, some infeasible) had not finished after 10 minutes (cause not found); the
# problem has only nq variables, so its primal form (the LDP below) is small whatever the number of constraints
from scipy.optimize import nnls  # type: ignore[import-untyped]

from .window import ACTIVE_SET_ENUMERATION

__all__ = ["min_norm", "solve_gram"]

#: up to this many rows (constraints and finite bounds) the dual NNLS is the faster (measured: 0.2-0.4 ms at 20-50
#: rows against 0.5 ms; 35-220 ms at 100-400 rows against 1-4 ms)
DUAL_ROWS = 64
#: the LDP residual ‖ρ‖² below which a min-norm problem counts as infeasible (an amplitude beyond 1e5 rad)
LDP_INFEASIBLE = 1e-10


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
    through its dual (a non-negative least squares) for up to ``DUAL_ROWS`` rows, else as a least-distance program
    (Lawson & Hanson's LDP: one small non-negative least squares), or where that finds the constraints infeasible,
    the amplitude that violates them least (the point the dual gives then).

    With all constraints as ``A a >= c`` (m rows, n = nq columns), the LDP solves ``min ‖E u − f‖`` over u >= 0 with
    ``E = [Aᵀ; cᵀ]`` ``(n + 1, m)`` and ``f = (0, …, 0, 1)``; the residual ``ρ = E u − f`` gives
    ``a = −ρ[:n] / ρ[n]`` (Lawson & Hanson, *Solving Least Squares Problems*, ch. 23). Its cost grows with m n²,
    where the dual's Gram matrix ``A Aᵀ`` is m × m (a window with dozens of near obstacles has m in the thousands:
    ~60 ms per step in its Cholesky factor alone). Rows are scaled to unit norm first (the same constraints).
    An infeasible problem (``ρ = 0``) returns the least violation (:func:`_least_violation`); callers check
    feasibility.
    """
    # with a few constraints and the box inactive (the usual case), try the active sets in turn: the first whose
    # equality solution a = Gₛᵀ (Gₛ Gₛᵀ)⁻¹ rₛ meets the KKT conditions (λ >= 0, every constraint and bound met) is
    # the optimum of this strictly convex problem, found without the NNLS
    m = len(r)
    if m <= ACTIVE_SET_ENUMERATION:
        a = _enumerated(G, r, lb, ub)
        if a is not None:
            return a

    A0, c0 = _stacked(G, r, lb, ub)
    if len(c0) <= DUAL_ROWS:
        return _dual_min_norm(A0, c0)
    norms = np.sqrt((A0 * A0).sum(axis=1))
    keep = norms > 1e-300
    if np.any(c0[~keep] > 0.0):  # 0 >= c with c > 0: infeasible whatever a
        return _least_violation(A0, c0)
    A, c = A0[keep] / norms[keep, None], c0[keep] / norms[keep]
    n = A.shape[1]
    E = np.vstack([A.T, c[None, :]])
    f = np.zeros(n + 1)
    f[n] = 1.0
    u, _ = nnls(E, f, maxiter=50 * (n + 1 + len(c)))
    rho = E @ u - f
    # ρ[n] = −‖ρ‖² at the solution, and ‖a‖² = (1 − ‖ρ‖²)/‖ρ‖²: a residual this small means an amplitude beyond
    # 1e5 rad, i.e. no feasible one (Lawson & Hanson's test ‖ρ‖ = 0, with rounding)
    if -rho[n] <= LDP_INFEASIBLE:
        return _least_violation(A0, c0)
    return -rho[:n] / rho[n]


def _enumerated(G: np.ndarray, r: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray | None:
    """:func:`min_norm` by its active sets (a few rows): the first set S, by size, whose equality solution
    ``a = G_Sᵀ λ`` with ``(G_S G_Sᵀ) λ = r_S`` has ``λ >= 0`` and meets every constraint and bound (the KKT conditions
    of this strictly convex problem, so it is the optimum); None if none does (or a Gram block is singular).
    One Gram matrix ``H = G Gᵀ`` for all sets, and ``G a = H[:, S] λ``: scalar arithmetic for one or two rows,
    ``a`` formed only for a set that passes."""
    m = len(r)
    H = G @ G.T
    tol = (1e-12 * (1.0 + np.abs(r))).tolist()
    Hl, rl = H.tolist(), r.tolist()
    lb_l, ub_l = lb.tolist(), ub.tolist()

    def meets(subset: tuple[int, ...], lam: list[float]) -> np.ndarray | None:
        for i in range(m):  # G a >= r, from the Gram matrix
            if sum(Hl[i][k] * x for k, x in zip(subset, lam)) < rl[i] - tol[i]:
                return None
        a = G[list(subset)].T @ np.array(lam)
        for x, lo, hi in zip(a.tolist(), lb_l, ub_l):
            if x < lo or x > hi:
                return None
        return a

    for size in range(1, m + 1):
        for subset in itertools.combinations(range(m), size):
            if size == 1:
                (i,) = subset
                if Hl[i][i] <= 0.0:
                    continue
                lam = [rl[i] / Hl[i][i]]
            elif size == 2:
                i, j = subset
                det = Hl[i][i] * Hl[j][j] - Hl[i][j] * Hl[j][i]
                if not det > 1e-14 * Hl[i][i] * Hl[j][j]:  # (singular or nearly: the general solve below)
                    try:
                        lam = np.linalg.solve(H[np.ix_(subset, subset)], r[list(subset)]).tolist()
                    except np.linalg.LinAlgError:
                        continue
                else:
                    lam = [(Hl[j][j] * rl[i] - Hl[i][j] * rl[j]) / det, (Hl[i][i] * rl[j] - Hl[j][i] * rl[i]) / det]
            else:
                try:
                    lam = np.linalg.solve(H[np.ix_(subset, subset)], r[list(subset)]).tolist()
                except np.linalg.LinAlgError:
                    continue
            if min(lam) < 0.0:
                continue
            a = meets(subset, lam)
            if a is not None:
                return a
    return None


def _stacked(G: np.ndarray, r: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``G a >= r`` and the finite bounds of ``lb <= a <= ub`` as one system ``A a >= c``."""
    eye = np.eye(G.shape[1])
    finite_lb, finite_ub = np.isfinite(lb), np.isfinite(ub)
    return np.vstack([G, eye[finite_lb], -eye[finite_ub]]), np.concatenate([r, lb[finite_lb], -ub[finite_ub]])


def _dual_min_norm(A: np.ndarray, c: np.ndarray) -> np.ndarray:
    """argmin ‖a‖² subject to ``A a >= c`` through its dual (a non-negative least squares): the solution is
    ``a = Aᵀλ`` with λ >= 0 minimising ``½ λᵀ (A Aᵀ + ε I) λ − cᵀλ`` (ε: a tiny regularisation, so an infeasible
    problem gives the least violation); writing ``A Aᵀ + ε I = L Lᵀ`` that is ``min ‖Lᵀλ − L⁻¹c‖`` over λ >= 0."""
    H = A @ A.T
    H += 1e-12 * max(np.trace(H), 1e-12) * np.eye(len(c))
    L = np.linalg.cholesky(H)
    lam, _ = nnls(L.T, np.linalg.solve(L, c), maxiter=50 * len(c))
    return A.T @ lam


def _least_violation(A: np.ndarray, c: np.ndarray, max_steps: int = 100) -> np.ndarray:
    """The best effort of an infeasible ``A a >= c``: the minimiser of ``ψ(a) = ε/2 ‖a‖² + ½ ‖(c − A a)₊‖²`` with
    ``ε = 1e-12 ‖A‖²_F`` (least squared violation first, then least norm), by Newton steps on the active rows with an
    exact line search (ψ is strictly convex and piecewise quadratic: its slope along a step is piecewise linear and
    increasing; a full step whose active rows are those it was computed on is the minimum). The same point as the
    regularised dual NNLS of :func:`_dual_min_norm` (``max cᵀλ − ½ λᵀ (A Aᵀ + ε I) λ`` over λ >= 0, ``a = Aᵀλ``), in
    ``(n, n)`` systems instead of an ``(m, m)`` one."""
    n = A.shape[1]
    eps = 1e-12 * max(float((A * A).sum()), 1e-12)
    eye = eps * np.eye(n)
    a = np.zeros(n)
    v = c.copy()  # c − A a
    for _ in range(max_steps):
        active = v > 0.0
        As = A[active]
        grad = eps * a - As.T @ v[active]
        step = np.linalg.solve(eye + As.T @ As, -grad)
        w = A @ step  # along a + t·step the residuals are v − t w
        # ψ'(t) = ε (a·step + t step·step) − Σ_i w_i (v_i − t w_i)₊: the root in t > 0, between the breakpoints v_i/w_i
        base = eps * float(a @ step)
        curv = eps * float(step @ step)
        t = _exact_step(base, curv, v, w)
        a = a + t * step
        v = v - t * w
        if not np.isfinite(t) or t <= 0.0 or float(np.abs(t * step).max()) <= 1e-12 * (1.0 + float(np.abs(a).max())):
            break  # (no descent left, up to rounding)
        if abs(t - 1.0) <= 1e-9 and np.array_equal(v > 0.0, active):
            break
    return a


def _exact_step(base: float, curv: float, v: np.ndarray, w: np.ndarray) -> float:
    """The t >= 0 where the slope ``s(t) = base + curv t − Σ_i w_i (v_i − t w_i)₊`` (increasing in t) crosses zero:
    bisection over the breakpoints ``v_i / w_i``, then the root of the linear piece between two of them."""
    def slope(t: float) -> float:
        r = v - t * w
        on = r > 0.0
        return base + curv * t - float(w[on] @ r[on])

    if slope(0.0) >= 0.0:
        return 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        br = v / w
    br = np.sort(br[(w != 0.0) & (br > 0.0) & np.isfinite(br)])
    lo_i, hi_i = -1, len(br)  # slope < 0 at br[lo_i] (0 for -1), >= 0 at br[hi_i] (inf for len)
    while hi_i - lo_i > 1:
        mid = (lo_i + hi_i) // 2
        if slope(float(br[mid])) < 0.0:
            lo_i = mid
        else:
            hi_i = mid
    lo = 0.0 if lo_i < 0 else float(br[lo_i])
    hi = math.inf if hi_i == len(br) else float(br[hi_i])
    inside = lo + 1.0 if math.isinf(hi) else 0.5 * (lo + hi)  # the rows active on (lo, hi)
    on = (v - inside * w) > 0.0
    p = base - float(w[on] @ v[on])
    q = curv + float(w[on] @ w[on])
    root = -p / q if q > 0.0 else hi
    return min(max(root, lo), hi)

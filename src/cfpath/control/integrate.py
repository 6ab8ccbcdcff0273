"""The closed loop of :func:`cfpath.simulate`: fixed-step RK4 (Runge–Kutta–Nyström form) or semi-implicit Euler on
the plant's rigid-body dynamics (Pinocchio's ABA), under a control law with zero-order hold or continuous control.
See :mod:`cfpath.control.simulate` for the conventions (time grid, hold, saturation, noise)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import InvalidArgument, SimulationDiverged
from ..model import Robot
from .rollout import Integrator

__all__ = ["CHECK_EVERY", "integrate", "stage_matrices"]

#: The state is checked for finiteness every this many steps.
CHECK_EVERY = 256

def stage_matrices(h: float, integrator: Integrator) -> tuple[np.ndarray, ...]:
    """Matrices mapping the work array ``Y = [q; qd; 1; a1; a2; a3; a4]`` ``(7, nq)`` to stage and next states.

    Runge–Kutta–Nyström form of classical RK4 on ``(q, qd)``: stage 2 is ``(q + h/2 qd, qd + h/2 a1)``, stage 3
    ``(q + h/2 qd + h²/4 a1, qd + h/2 a2)``, stage 4 ``(q + h qd + h²/2 a2, qd + h a3)``, and the step
    ``q⁺ = q + h qd + h²/6 (a1 + a2 + a3)``, ``qd⁺ = qd + h/6 (a1 + 2a2 + 2a3 + a4)`` — algebraically identical to
    RK4 on the first-order system, with one small matrix product per stage.

    Row 2 of ``Y`` is all ones, so ``Y.reshape(-1)[: 2 nq + 1]`` is the homogeneous state ``[q; qd; 1]`` the control
    law takes. The stage matrices ``(3, 7)`` copy that row as their third output row (a stage state ``S`` ``(3, nq)``
    then flattens to a homogeneous ``[q_s; qd_s; 1; …]`` too); the step matrix ``(2, 7)`` writes ``q⁺, qd⁺`` only.
    """
    h2, hh = 0.5 * h, h * h
    ones = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]
    if integrator == "euler":  # semi-implicit: qd⁺ = qd + h a1, q⁺ = q + h qd⁺
        return (np.array([[1.0, h, 0, hh, 0, 0, 0], [0.0, 1.0, 0, h, 0, 0, 0]]),)
    m2 = np.array([[1.0, h2, 0, 0, 0, 0, 0], [0.0, 1.0, 0, h2, 0, 0, 0], ones])
    m3 = np.array([[1.0, h2, 0, hh / 4, 0, 0, 0], [0.0, 1.0, 0, 0, h2, 0, 0], ones])
    m4 = np.array([[1.0, h, 0, 0, hh / 2, 0, 0], [0.0, 1.0, 0, 0, 0, h, 0], ones])
    mf = np.array([[1.0, h, 0, hh / 6, hh / 6, hh / 6, 0], [0.0, 1.0, 0, h / 6, h / 3, h / 3, h / 6]])
    return m2, m3, m4, mf


def integrate(
    law,
    plant: Robot,
    q0: np.ndarray,
    qd0: np.ndarray,
    n_steps: int,
    dt: float,
    integrator: Integrator,
    continuous: bool,
    lower: np.ndarray | None,
    upper: np.ndarray | None,
    noise: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run the closed loop. Returns records ``(n+1, 4, nq)`` of (q, qd, 1, qdd), applied and commanded torques.

    The law gets the homogeneous measured state ``x = [q; qd; 1]`` (:data:`~cfpath.control.law.ControlLaw`), a view of
    the work array. ``noise`` ``(n+1, 2 nq + 1)`` is added to it (its last column is 0). With ``continuous`` the
    law's reference index is ``2k`` at ``t_k`` and ``2k + 1`` at ``t_k + dt/2``.
    """
    nq = plant.nq
    n1, n2 = 2 * nq + 1, 2 * nq
    model, data = plant.model, plant.model.createData()
    aba, minimum, maximum, isfinite = pin.aba, np.minimum, np.maximum, np.isfinite
    mats = stage_matrices(dt, integrator)
    rk4 = integrator == "rk4"
    if rk4:
        m2, m3, m4, mf = (m.dot for m in mats)
    else:
        (mf,) = (m.dot for m in mats)
    work = np.zeros((7, nq))  # rows: q, qd, 1, a1, a2, a3, a4
    work[0], work[1], work[2] = q0, qd0, 1.0
    x = work.reshape(-1)[:n1]  # persistent views of the live state: x = [q; qd; 1]
    q, qd = work[0], work[1]
    states = np.empty((n_steps + 1, 4, nq))  # rows of work[:4]: q, qd, 1, a1 = qdd
    tau_rec = np.empty((n_steps + 1, nq))
    cmd_rec = np.empty((n_steps + 1, nq))
    saturate = lower is not None and upper is not None
    if lower is None or upper is None:  # never read without saturation; arrays keep the loop's types simple
        lower = upper = np.zeros(nq)
    stride = 2 if continuous else 1

    def stage(j: int, s: np.ndarray, k: int) -> np.ndarray:
        """Acceleration at the stage state ``s`` ``(3, nq)`` (rows q, qd, 1) under the law at reference index ``j``."""
        qs, qds = s[0], s[1]
        xs = s.reshape(-1)[:n1]
        if noise is None:
            cmd = law(j, xs, qs, qds)
        else:
            xs = xs + noise[k]
            cmd = law(j, xs, xs[:nq], xs[nq:n2])
        return aba(model, data, qs, qds, minimum(maximum(cmd, lower), upper) if saturate else cmd)

    probe = np.asarray(law(0, x, q, qd))
    if probe.shape != (nq,):
        raise InvalidArgument(f"the controller's law returned shape {probe.shape}, expected ({nq},) torques [N·m]")

    def diverged(k: int) -> SimulationDiverged:
        rows = ~(isfinite(states[: k + 1]).all(axis=(1, 2)) & isfinite(tau_rec[: k + 1]).all(axis=1))
        when = float(np.flatnonzero(rows)[0] if rows.any() else k + 1) * dt
        return SimulationDiverged(
            f"the closed loop diverged: the state or torque is not finite at t = {when:.6g} s "
            f"(gains too high for dt = {dt:g} s, or an unstable controller)",
            time=when,
        )

    with np.errstate(all="ignore"):
        for k in range(n_steps + 1):
            if noise is None:
                cmd = law(stride * k, x, q, qd)
            else:
                xm = x + noise[k]
                cmd = law(stride * k, xm, xm[:nq], xm[nq:n2])
            tau = minimum(maximum(cmd, lower), upper) if saturate else cmd
            cmd_rec[k] = cmd
            tau_rec[k] = tau
            work[3] = aba(model, data, q, qd, tau)
            states[k] = work[:4]
            if k == n_steps:
                break
            if rk4:
                if continuous:
                    j = 2 * k + 1
                    work[4] = stage(j, m2(work), k)
                    work[5] = stage(j, m3(work), k)
                    work[6] = stage(j + 1, m4(work), k)
                else:
                    s = m2(work)
                    work[4] = aba(model, data, s[0], s[1], tau)
                    s = m3(work)
                    work[5] = aba(model, data, s[0], s[1], tau)
                    s = m4(work)
                    work[6] = aba(model, data, s[0], s[1], tau)
            work[:2] = mf(work)  # rows q, qd only: the ones row stays 1
            if not (k & (CHECK_EVERY - 1)) and not isfinite(x).all():
                raise diverged(k)
    if not (isfinite(states).all() and isfinite(tau_rec).all()):
        raise diverged(n_steps)
    return states, tau_rec, cmd_rec

"""The record of a closed-loop simulation (:class:`Rollout`) and what it achieved and cost (:class:`RolloutMetrics`).

Both are made by :func:`cfpath.simulate`; see :mod:`cfpath.control.simulate` for the conventions. Both have a short
``repr`` and a :meth:`~RolloutMetrics.summary` table for reading at a prompt.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from ..model import Robot
    from .law import Controller

__all__ = ["Hold", "Integrator", "Rollout", "RolloutMetrics"]

Hold = Literal["zoh", "continuous"]
Integrator = Literal["rk4", "euler"]


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class RolloutMetrics:
    """What a rollout achieved and cost. Vectors are per joint ``(nq,)``.

    Attributes:
        tracking_error_rms: RMS over the samples of the joint-error norm ``‖θ_d − θ‖`` [rad].
        tracking_error_max: Largest ``|θ_d,j − θ_j|`` over samples and joints [rad].
        joint_error_rms: RMS of ``θ_d,j − θ_j`` per joint [rad].
        joint_error_max: Largest ``|θ_d,j − θ_j|`` per joint [rad].
        final_error: Largest ``|θ_d,j − θ_j|`` at the last sample [rad].
        tool_error_max: Largest tool position error ``‖p(θ) − p(θ_d)‖`` [m].
        peak_torque: Largest applied ``|τ_j|`` [N·m].
        peak_torque_command: Largest commanded (pre-saturation) ``|τ_j|`` [N·m].
        torque_ratio: ``peak_torque / effort_limit`` of the plant (1 where it saturated).
        saturated: Whether any torque was clamped.
        saturation_steps: Number of samples at which joint j was clamped.
        saturation_time: First time a torque was clamped [s], or ``None``.
        peak_power: Largest ``|P_j| = |τ_j θ̇_j|`` [W].
        peak_total_power: Largest ``Σ_j |P_j|`` over time [W].
        energy: ``∫ Σ_j |τ_j θ̇_j| dt`` [J].
        energy_per_joint: ``∫ |τ_j θ̇_j| dt`` [J].
        base_force_peak: Largest ``‖F‖`` of the base reaction [N].
        base_moment_peak: Largest ``‖N‖`` of the base reaction, about the base origin [N·m].
        base_force_dynamic_peak: Largest ``‖F‖`` of the base reaction minus the static weight [N].
        base_moment_dynamic_peak: Largest ``‖N‖`` of the base reaction minus the static weight's moment [N·m].
        peak_velocity_ratio: Largest ``|θ̇_j|`` over the plant's velocity limit.
        position_limit_violation: Largest excursion beyond the plant's joint limits [rad] (0 if none; the plant has
            no hard stops).
        min_clearance: Smallest executed robot–obstacle distance [m]; ``inf`` for an empty scene, ``None`` without
            a scene.
        min_clearance_time: When it occurs [s], or ``None``.
        min_clearance_obstacle: Which obstacle, or ``None``.
    """

    tracking_error_rms: float
    tracking_error_max: float
    joint_error_rms: np.ndarray
    joint_error_max: np.ndarray
    final_error: float
    tool_error_max: float
    peak_torque: np.ndarray
    peak_torque_command: np.ndarray
    torque_ratio: np.ndarray
    saturated: bool
    saturation_steps: np.ndarray
    saturation_time: float | None
    peak_power: np.ndarray
    peak_total_power: float
    energy: float
    energy_per_joint: np.ndarray
    base_force_peak: float
    base_moment_peak: float
    base_force_dynamic_peak: float
    base_moment_dynamic_peak: float
    peak_velocity_ratio: np.ndarray
    position_limit_violation: float
    min_clearance: float | None
    min_clearance_time: float | None
    min_clearance_obstacle: str | None

    def __repr__(self) -> str:
        clearance = "" if self.min_clearance is None else f", min clearance {self.min_clearance:.4g} m"
        return (
            f"RolloutMetrics(energy {self.energy:.4g} J, peak |tau| {float(np.max(self.peak_torque)):.4g} N·m, "
            f"rms error {self.tracking_error_rms:.3g} rad, final error {self.final_error:.3g} rad{clearance}, "
            f"saturated={self.saturated})"
        )

    def summary(self, joint_names: tuple[str, ...] | list[str] | None = None) -> str:
        """A readable table: the overall numbers with their units, then one row per joint.

        Args:
            joint_names: Names of the joint rows (default ``joint 1`` … ``joint n``).
        """
        n = len(self.peak_torque)
        names = list(joint_names) if joint_names is not None else [f"joint {j + 1}" for j in range(n)]
        j_tau = int(np.argmax(self.peak_torque))
        clearance = "n/a (no scene)" if self.min_clearance is None else (
            f"{self.min_clearance:.4g} m at t = {self.min_clearance_time:.3f} s ({self.min_clearance_obstacle})"
            if self.min_clearance_obstacle is not None else f"{self.min_clearance:.4g} m (no obstacle)")
        saturated = f"yes, from t = {self.saturation_time:.3f} s" if self.saturated else "no"
        overall = [
            ("energy", f"{self.energy:.4g} J"),
            ("peak |tau|", (f"{self.peak_torque[j_tau]:.4g} N·m ({names[j_tau]}, "
                           f"{self.torque_ratio[j_tau]:.0%} of its limit)")),
            ("peak total power", f"{self.peak_total_power:.4g} W"),
            ("tracking error", (f"rms {self.tracking_error_rms:.3g} rad, max {self.tracking_error_max:.3g} rad, "
                               f"final {self.final_error:.3g} rad")),
            ("tool error max", f"{self.tool_error_max:.3g} m"),
            ("executed clearance", clearance),
            ("saturated", saturated),
            ("joint limits left by", f"{self.position_limit_violation:.3g} rad"),
            ("base force peak", (f"{self.base_force_peak:.4g} N ({self.base_force_dynamic_peak:.4g} N without the "
                                "weight)")),
            ("base moment peak", (f"{self.base_moment_peak:.4g} N·m ({self.base_moment_dynamic_peak:.4g} N·m "
                                 "without the weight)")),
        ]
        width = max(len(k) for k, _ in overall)
        lines = [f"{k:<{width}}  {v}" for k, v in overall]
        heads = ("joint", "rms err [rad]", "max err [rad]", "peak |tau| [N·m]", "tau/limit", "energy [J]",
                 "peak |v|/limit")
        rows = [(names[j], f"{self.joint_error_rms[j]:.3g}", f"{self.joint_error_max[j]:.3g}",
                 f"{self.peak_torque[j]:.4g}", f"{self.torque_ratio[j]:.3f}", f"{self.energy_per_joint[j]:.4g}",
                 f"{self.peak_velocity_ratio[j]:.3f}") for j in range(n)]
        widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(heads)]
        lines.append("")
        lines.append("  ".join(h.ljust(w) for h, w in zip(heads, widths)).rstrip())
        lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
        return "\n".join(lines)


@dataclass(frozen=True, eq=False)
class Rollout:
    """A simulated closed-loop execution. Time runs along axis 0 of every array; arrays are read-only.

    Attributes:
        t: Sample times ``(n,)`` [s].
        q: Plant joint positions θ ``(n, nq)`` [rad].
        qd: Plant joint velocities θ̇ ``(n, nq)`` [rad/s].
        qdd: Plant joint accelerations θ̈ ``(n, nq)`` [rad/s²] under the applied torque at ``t``.
        tau: Applied (saturated) torques ``(n, nq)`` [N·m], held over each step with ``hold="zoh"``.
        tau_command: Torques the controller asked for ``(n, nq)`` [N·m].
        q_des: Desired positions θ_d ``(n, nq)`` [rad].
        qd_des: Desired velocities ``(n, nq)`` [rad/s].
        qdd_des: Desired accelerations ``(n, nq)`` [rad/s²].
        tool_position: Plant tool position ``(n, 3)`` [m], base frame.
        tool_position_des: Tool position of the desired configuration ``(n, 3)`` [m].
        base_wrench: Wrench of the arm on its base ``(n, 6)``: force [N] then moment about the base origin [N·m].
        base_wrench_dynamic: ``base_wrench`` minus the static weight wrench at the same configuration ``(n, 6)``.
        clearance_t: Times of the clearance samples ``(m,)`` [s].
        clearance: Signed distance to each obstacle at those times ``(m, n_obstacles)`` [m] (``(0, 0)`` without
            a scene).
        obstacle_names: Names of the clearance columns.
        metrics: The summary numbers.
        controller: The controller (its robot is the model).
        plant: The simulated robot.
        dt: Control and integration step [s].
        integrator: ``"rk4"`` or ``"euler"``.
        hold: ``"zoh"`` or ``"continuous"``.
        replan: The :class:`cfpath.replan.ReplanReport` when the rollout replanned (``simulate(..., replan=)``), else None.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    tau_command: np.ndarray
    q_des: np.ndarray
    qd_des: np.ndarray
    qdd_des: np.ndarray
    tool_position: np.ndarray
    tool_position_des: np.ndarray
    base_wrench: np.ndarray
    base_wrench_dynamic: np.ndarray
    clearance_t: np.ndarray
    clearance: np.ndarray
    obstacle_names: tuple[str, ...]
    metrics: RolloutMetrics
    controller: Controller
    plant: Robot
    dt: float
    integrator: Integrator
    hold: Hold
    replan: object | None = None

    @property
    def nq(self) -> int:
        """Number of joints."""
        return self.q.shape[1]

    @property
    def duration(self) -> float:
        """Simulated time [s]."""
        return float(self.t[-1])

    @property
    def tracking_error(self) -> np.ndarray:
        """``θ_d − θ`` ``(n, nq)`` [rad]."""
        return self.q_des - self.q

    @property
    def power(self) -> np.ndarray:
        """Mechanical power per joint ``P = τ ⊙ θ̇`` ``(n, nq)`` [W] (positive when the drive does work)."""
        return self.tau * self.qd

    @property
    def saturation(self) -> np.ndarray:
        """Where the torque was clamped ``(n, nq)`` (bool)."""
        return self.tau_command != self.tau

    def __repr__(self) -> str:
        m = self.metrics
        return (
            f"Rollout({self.controller.name} on {self.plant.name!r}, {self.duration:g} s at dt={self.dt:g} s, "
            f"rms error {m.tracking_error_rms:.3g} rad, energy {m.energy:.4g} J, saturated={m.saturated})"
        )

    def summary(self) -> str:
        """A readable table: what was simulated, then :meth:`RolloutMetrics.summary` with the joint names."""
        head = (f"{self.controller.name} tracking on {self.plant.name!r} (model {self.controller.robot.name!r}): "
                f"{self.duration:g} s at dt = {self.dt:g} s, {self.integrator}, hold {self.hold}")
        return head + "\n" + self.metrics.summary(self.plant.joint_names)

"""What :func:`cfpath.simulate` measures on a finished rollout: the base wrench, the executed clearance (against the
obstacles at the rollout's times) and the :class:`~cfpath.control.rollout.RolloutMetrics`. See
:mod:`cfpath.control.simulate` for the definitions."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..geometry.scene import Scene
from ..model import Robot
from .rollout import RolloutMetrics, _frozen

__all__ = ["base_wrenches", "clearances", "metrics"]

def base_wrenches(robot: Robot, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wrench of the arm on its base ``(n, 6)`` [N, N·m] and the arm's centre of mass ``(n, 3)`` [m]."""
    model, data = robot.model, robot.model.createData()
    roots = [i for i in range(1, model.njoints) if model.parents[i] == 0]
    rnea, com = pin.rnea, pin.centerOfMass
    # RNEA updates data.liMi but not data.oMi (Pinocchio 4.1); for a joint on the base, oMi = liMi.
    placement, forces = data.liMi, data.f
    n = q.shape[0]
    wrench = np.empty((n, 6))
    centre = np.empty((n, 3))
    single = roots[0] if len(roots) == 1 else None
    for i in range(n):
        rnea(model, data, q[i], qd[i], qdd[i])
        if single is not None:
            wrench[i] = placement[single].act(forces[single]).vector
        else:
            wrench[i] = sum(placement[r].act(forces[r]).vector for r in roots)
        centre[i] = com(model, data, q[i], False)
    return -wrench, centre


def clearances(scene: Scene, plant: Robot, q: np.ndarray, t: np.ndarray, stride: int) -> tuple[np.ndarray, np.ndarray]:
    idx = np.arange(0, q.shape[0], stride)
    if idx[-1] != q.shape[0] - 1:
        idx = np.append(idx, q.shape[0] - 1)
    if len(scene) == 0:
        return t[idx], np.zeros((len(idx), 0))
    checker = scene.distance_model(plant)
    checker.reset()  # no warm start from earlier queries: the same rollout gives the same clearances, bitwise
    return t[idx], np.array([checker.distances(q[i], t[i]) for i in idx])  # moving obstacles at the times


def metrics(
    *,
    t: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
    cmd: np.ndarray,
    q_des: np.ndarray,
    tool: np.ndarray,
    tool_des: np.ndarray,
    wrench: np.ndarray,
    wrench_dyn: np.ndarray,
    clearance_t: np.ndarray,
    clearance: np.ndarray,
    names: Sequence[str],
    has_scene: bool,
    plant: Robot,
    continuous: bool,
) -> RolloutMetrics:
    err = q_des - q
    abs_err = np.abs(err)
    held = 0.5 * (tau[:-1] + tau[1:]) if continuous else tau[:-1]
    work = np.abs(held * np.diff(q, axis=0))
    power = np.abs(tau * qd)
    peak_torque = np.abs(tau).max(axis=0)
    clamped = cmd != tau
    steps = clamped.sum(axis=0)
    first = np.flatnonzero(clamped.any(axis=1))
    beyond = np.maximum(np.maximum(q - plant.upper, plant.lower - q), 0.0)
    min_clearance = min_time = min_name = None
    if has_scene:
        if clearance.size:
            i, o = np.unravel_index(int(np.argmin(clearance)), clearance.shape)
            min_clearance, min_time, min_name = float(clearance[i, o]), float(clearance_t[i]), names[int(o)]
        else:
            min_clearance = math.inf
    return RolloutMetrics(
        tracking_error_rms=float(np.sqrt(np.mean(np.sum(err**2, axis=1)))),
        tracking_error_max=float(abs_err.max()),
        joint_error_rms=_frozen(np.sqrt(np.mean(err**2, axis=0))),
        joint_error_max=_frozen(abs_err.max(axis=0)),
        final_error=float(abs_err[-1].max()),
        tool_error_max=float(np.linalg.norm(tool - tool_des, axis=1).max()),
        peak_torque=_frozen(peak_torque),
        peak_torque_command=_frozen(np.abs(cmd).max(axis=0)),
        torque_ratio=_frozen(peak_torque / plant.effort_limit),
        saturated=bool(first.size),
        saturation_steps=_frozen(steps),
        saturation_time=float(t[first[0]]) if first.size else None,
        peak_power=_frozen(power.max(axis=0)),
        peak_total_power=float(power.sum(axis=1).max()),
        energy=float(work.sum()),
        energy_per_joint=_frozen(work.sum(axis=0)),
        base_force_peak=float(np.linalg.norm(wrench[:, :3], axis=1).max()),
        base_moment_peak=float(np.linalg.norm(wrench[:, 3:], axis=1).max()),
        base_force_dynamic_peak=float(np.linalg.norm(wrench_dyn[:, :3], axis=1).max()),
        base_moment_dynamic_peak=float(np.linalg.norm(wrench_dyn[:, 3:], axis=1).max()),
        peak_velocity_ratio=_frozen(np.abs(qd).max(axis=0) / plant.velocity_limit),
        position_limit_violation=float(beyond.max()),
        min_clearance=min_clearance,
        min_clearance_time=min_time,
        min_clearance_obstacle=min_name,
    )

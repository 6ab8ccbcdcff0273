"""Plain-data reports of a plan and its rollout: JSON-ready dictionaries and CSV tables (no printing, no files
other than those asked for)."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..control.simulate import Rollout
from ..geometry.scene import Scene
from ..model import Robot
from ..planning import Plan

__all__ = [
    "geometry_columns", "moving_report", "plan_report", "rollout_report", "rollout_table", "trajectory_table", "write_csv", "write_json",
]


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    if isinstance(value, (np.floating, float)):
        x = float(value)
        return x if math.isfinite(x) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def moving_report(plan: Plan) -> dict[str, Any] | None:
    """For a scene where something moves, the closest approach along the plan measured with every obstacle where it
    is at each time (:func:`cfpath.planning.approach.closest_approach_along`) and whether it refutes the plan's
    certificate (a plan made against another prediction of the motion, such as the moving demo's static plan);
    None if nothing moves. The plan's own ``min_clearance_certified_m`` and ``min_clearance_time_s`` are against the
    obstacles it was planned for."""
    from ..planning.approach import closest_approach_along, contradicts, has_motion

    if len(plan.scene) == 0 or not has_motion(plan):
        return None
    approach = closest_approach_along(plan)
    assert approach is not None
    d = approach.distance
    return {
        "obstacles": [name for name, ob in zip(plan.scene.names, plan.scene.obstacles)
                      if getattr(ob, "motion", None) is not None],
        "closest_approach_m": d.distance,
        "closest_approach_time_s": approach.t,
        "closest_approach_link": d.link,
        "closest_approach_obstacle": d.obstacle,
        "certificate_refuted": contradicts(plan.min_clearance, d.distance),
    }


def plan_report(plan: Plan) -> dict[str, Any]:
    """The plan's numbers: mode, duration, clearance, certificate, windows, acceleration jumps [SI units]; with
    moving obstacles also ``along_motion`` (:func:`moving_report`)."""
    cert = plan.certificate
    return _jsonable(
        {
            "robot": plan.robot.name,
            "joint_names": list(plan.robot.joint_names),
            "mode": plan.mode,
            "route": plan.route,
            "route_waypoints_rad": plan.route_waypoints,
            "duration_s": plan.duration,
            "clearance_m": plan.clearance,
            "start_rad": plan.start,
            "goal_rad": plan.goal,
            "planning_time_s": plan.planning_time,
            "min_clearance_certified_m": plan.min_clearance,
            "min_clearance_time_s": plan.min_clearance_time,
            # per obstacle: the certified lower bound and the smallest sampled distance (the true minimum lies between)
            "obstacle_min_certified_m": plan.obstacle_lower_bound,
            "obstacle_min_sampled_m": plan.obstacle_clearance,
            "certificate_samples": None if cert is None else cert.samples,
            # what set the duration (duration = "min-time"/"min-energy"): {"limit", "joint"}; None for a given one
            "duration_set_by": None if plan.limiting is None else {"limit": plan.limiting[0],
                                                                   "joint": plan.limiting[1]},
            "reference_duration_s": plan.reference_duration,
            "energy_curve": None if plan.energy_curve is None else {
                "duration_s": plan.energy_curve.durations, "energy_J": plan.energy_curve.energy,
                "peak_power_W": plan.energy_curve.peak_power, "peak_torque_Nm": plan.energy_curve.peak_torque},
            "obstacles": list(plan.scene.names),
            "windows": [
                {
                    "obstacles": list(w.obstacles),
                    "t_start_s": w.t_start,
                    "period_s": w.period,
                    "amplitude_rad": w.amplitude,
                    "bump": w.bump,
                    "acceleration_jump_rad_s2": w.acceleration_jump,
                }
                for w in plan.windows
            ],
            "along_motion": moving_report(plan),
            # peak acceleration/jerk per joint against the limits, and whether they are enforced (limit_check)
            "motion_limits": plan.limit_check.as_dict(plan.robot.joint_names),
        }
    )


def rollout_report(rollout: Rollout) -> dict[str, Any]:
    """Every rollout metric (see :class:`cfpath.RolloutMetrics` for units) plus controller and plant names."""
    metrics = {f.name: getattr(rollout.metrics, f.name) for f in dataclasses.fields(rollout.metrics)}
    return _jsonable(
        {
            "controller": rollout.controller.name,
            "kp": getattr(rollout.controller, "kp", None),
            "kv": getattr(rollout.controller, "kv", None),
            "model": rollout.controller.robot.name,
            "plant": rollout.plant.name,
            "dt_s": rollout.dt,
            "integrator": rollout.integrator,
            "hold": rollout.hold,
            "metrics": metrics,
        }
    )


def geometry_columns(robot: Robot, scene: Scene | None, q: np.ndarray, t: np.ndarray) -> tuple[list[str], np.ndarray]:
    """Header ``tool_x, tool_y, tool_z, d_<obstacle>…`` and the tool position [m] and exact distance to each obstacle
    [m] at each configuration of ``q`` ``(n, nq)`` (times ``t`` ``(n,)`` [s]: where the moving obstacles are)."""
    header = ["tool_x", "tool_y", "tool_z"]
    columns = [robot.tool_positions(q)]
    if scene is not None and len(scene):
        header += [f"d_{name}" for name in scene.names]
        columns.append(scene.distances_along(robot, q, t))  # exact, independent of earlier queries
    return header, np.column_stack(columns)


def trajectory_table(plan: Plan, dt: float) -> tuple[list[str], np.ndarray]:
    """Header ``t, q_<joint>…, qd_<joint>…, qdd_<joint>…, tool_x, tool_y, tool_z, d_<obstacle>…`` and one row per
    sample ``(n, 1 + 3 nq + 3 + n_obstacles)``: the planned motion, the tool position [m] and the exact distance to
    each obstacle [m]."""
    t, q, qd, qdd = plan.trajectory.sample(dt)
    names = plan.robot.joint_names
    geometry_header, geometry = geometry_columns(plan.robot, plan.scene, q, t)
    header = ["t"] + [f"{p}_{n}" for p in ("q", "qd", "qdd") for n in names] + geometry_header
    return header, np.column_stack([t, q, qd, qdd, geometry])


def rollout_table(rollout: Rollout) -> tuple[list[str], np.ndarray]:
    """Header and rows of the simulated rollout: t, θ, θ̇, θ̈, τ, θ_d, θ̇_d, power per joint."""
    names = rollout.plant.joint_names
    columns = {"q": rollout.q, "qd": rollout.qd, "qdd": rollout.qdd, "tau": rollout.tau, "q_des": rollout.q_des,
               "qd_des": rollout.qd_des, "power": rollout.power}
    header = ["t"] + [f"{p}_{n}" for p in columns for n in names]
    return header, np.column_stack([rollout.t, *columns.values()])


def write_csv(path: Path, header: list[str], rows: np.ndarray) -> Path:
    """Write a CSV with a header line; numbers with 12 significant digits."""
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        for row in rows:
            writer.writerow([f"{x:.12g}" for x in row])
    return path


def write_json(path: Path, payload: dict[str, Any]) -> Path:
    """Write JSON (non-finite numbers become null)."""
    path.write_text(json.dumps(_jsonable(payload), indent=2) + "\n")
    return path

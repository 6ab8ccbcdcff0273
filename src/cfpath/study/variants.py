"""The variants of a study and one variant's run: its parameters, its scenario, its row of results.

A variant is the base scenario plus drawn and grid parameters; :func:`run_variant` plans and simulates it and returns
one row (a flat dictionary). A :class:`~cfpath.PlanningError` (no admissible plan), a
:class:`~cfpath.SimulationDiverged` (the closed loop blew up) and a :class:`~cfpath.ScenarioError` (e.g. a start
offset beyond a joint limit) are results — ``status`` says which, with the failed constraint and the message; any
other exception propagates (the scheduler retries the task).
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from ..control.simulate import simulate
from ..errors import PlanningError, ScenarioError, SimulationDiverged
from ..io.pipeline import build_controller
from ..io.scenario import Scenario
from ..planning import plan
from .spec import Perturbation, Study, check_value

__all__ = ["RESULT_COLUMNS", "STATUSES", "TIMING_COLUMNS", "run_variant", "variant_parameters", "variant_scenario"]

#: ``status`` values: ``ok`` (planned and simulated), ``planning_failed``, ``diverged``, ``invalid`` (the variant's
#: scenario is inadmissible for the robot), ``error`` (the task raised after its retries; only from the sweep).
STATUSES = ("ok", "planning_failed", "diverged", "invalid", "error")

#: Result columns and their value when a variant has none (NaN / None); units in the names.
RESULT_COLUMNS: dict[str, Any] = {
    "d0_m": math.nan,  # the variant's requested clearance
    "status": "",
    "success": False,  # ok and executed clearance >= d0
    "failed_constraint": None,
    "failed_obstacle": None,
    "failed_amount": math.nan,
    "message": "",
    "planning_time_s": math.nan,
    "certified_clearance_m": math.nan,
    "executed_clearance_m": math.nan,
    "executed_clearance_time_s": math.nan,
    "executed_clearance_obstacle": None,
    "energy_j": math.nan,
    "peak_torque_nm": math.nan,
    "torque_ratio_max": math.nan,
    "peak_power_w": math.nan,
    "tracking_error_rms_rad": math.nan,
    "tracking_error_max_rad": math.nan,
    "tool_error_max_m": math.nan,
    "saturated": None,
    "saturation_time_s": math.nan,
    "position_limit_violation_rad": math.nan,
    "peak_velocity_ratio": math.nan,
    "wall_time_s": math.nan,  # time taken by this variant, in its process
    "cpu_time_s": math.nan,  # CPU time of its process meanwhile (its cost regardless of the host's load)
}

#: Columns that measure time taken, not results: they differ between runs of the same variant.
TIMING_COLUMNS = ("planning_time_s", "wall_time_s", "cpu_time_s")

_NOISE_STREAM = 1  # the sensor-noise seed of draw k comes from SeedSequence([seed, k, 1])


def _draw(study: Study, k: int) -> dict[str, Any]:
    """Parameters of draw ``k``: the drawn scalars, offsets per component and their norms, the noise seed."""
    out: dict[str, Any] = {}
    if study.seed is None:
        return out
    rng = np.random.default_rng([study.seed, k])
    for name, law in study.vary.items():
        value = law.draw(rng)
        try:
            check_value(name, value, f"vary.{name}", study.scenario)
        except ScenarioError as exc:
            raise ScenarioError(exc.field, f"draw {k} gave {str(exc)[len(exc.field) + 2:]}; "
                                           "narrow the law or add clip = [low, high]") from None
        out[name] = value
    for key in ("start", "goal"):
        moved: Perturbation | None = getattr(study, key)
        if moved is not None:
            offset = moved.draw(rng)
            out.update({f"{key}_d_{j}": float(v) for j, v in zip(study.joint_names, offset)})
            out[f"{key}_offset_rad"] = float(np.linalg.norm(offset))
    for name, shift in zip(study.obstacle_names, study.obstacles):
        if shift is not None:
            offset = shift.draw(rng)
            out.update({f"obstacle_{name}_d{axis}": float(v) for axis, v in zip(("x", "y", "z"), offset)})
            out[f"obstacle_{name}_offset_m"] = float(np.linalg.norm(offset))
    if {"q_noise", "qd_noise"} & (set(study.vary) | set(study.grid)):
        out["noise_seed"] = int(np.random.SeedSequence([study.seed, k, _NOISE_STREAM]).generate_state(1, np.uint64)[0])
    return out


def variant_parameters(study: Study) -> list[dict[str, Any]]:
    """Every variant's parameters, in index order: ``index``, ``grid_point``, ``draw``, then the parameters.

    Variant ``index = grid_point * count + draw``; draw ``k`` is the same at every grid point.

    Raises:
        ScenarioError: A normal draw outside its parameter's range (naming the draw and the value).
    """
    try:
        draws = [_draw(study, k) for k in range(study.count)]
    except ScenarioError as exc:
        if study.source is None:
            raise
        raise ScenarioError(f"{study.source}: {exc.field}", str(exc)[len(exc.field) + 2:]) from None
    variants = []
    for g, point in enumerate(study.grid_points):
        for k, drawn in enumerate(draws):
            variants.append({"index": g * study.count + k, "grid_point": g, "draw": k, **point, **drawn})
    return variants


def variant_scenario(study: Study, params: dict[str, Any]) -> Scenario:
    """The base scenario with the variant's parameters applied (plant, plan fields, controller, offsets)."""
    base = study.scenario
    changes: dict[str, Any] = {}
    plant = dict(base.plant)
    for key in ("payload", "mass_scale"):
        if key in params:
            plant[key] = params[key]
    changes["plant"] = plant
    for key in ("clearance", "duration"):
        if key in params:
            changes[key] = params[key]
    if "omega" in params:
        changes["controller"] = {**base.controller, "omega": params["omega"]}
    for key in ("start", "goal"):
        if f"{key}_offset_rad" in params:
            offset = np.array([params[f"{key}_d_{j}"] for j in study.joint_names])
            changes[key] = getattr(base, key) + offset
    if any(f"obstacle_{n}_offset_m" in params for n in study.obstacle_names):
        moved = []
        for name, ob in zip(study.obstacle_names, base.obstacles):
            if f"obstacle_{name}_offset_m" in params:
                offset = np.array([params[f"obstacle_{name}_d{axis}"] for axis in "xyz"])
                ob = ob.moved(offset)
            moved.append(ob)
        changes["obstacles"] = tuple(moved)
    return dataclasses.replace(base, **changes)


def _elapsed(t0: float, c0: float) -> dict[str, float]:
    return {"wall_time_s": time.perf_counter() - t0, "cpu_time_s": time.process_time() - c0}


def run_variant(study: Study, params: dict[str, Any]) -> dict[str, Any]:
    """Plan and simulate one variant; its parameters and results as one flat row (see :data:`RESULT_COLUMNS`).

    Raises:
        Exception: Anything but a planning failure, a divergence or an inadmissible scenario (those are rows).
    """
    t0, c0 = time.perf_counter(), time.process_time()
    row = {**params, **RESULT_COLUMNS}
    try:
        scenario = variant_scenario(study, params)
        row["d0_m"] = scenario.clearance
        robot = scenario.load_robot()
    except (ScenarioError, ValueError) as exc:
        row.update(status="invalid", message=str(exc), **_elapsed(t0, c0))
        return row
    try:
        result = plan(robot, scenario.scene(), **scenario.plan_arguments(robot))
    except PlanningError as exc:
        row.update(status="planning_failed", failed_constraint=exc.constraint, failed_obstacle=exc.obstacle,
                   failed_amount=math.nan if exc.amount is None else float(exc.amount), message=str(exc),
                   **_elapsed(t0, c0))
        return row
    row.update(planning_time_s=result.planning_time, certified_clearance_m=result.min_clearance)
    noise = {k: params.get(k, 0.0) for k in ("q_noise", "qd_noise")}
    seed = params.get("noise_seed") if any(noise.values()) else None
    try:
        rollout = simulate(result, build_controller(robot, scenario.controller), plant=scenario.plant_robot(robot),
                           dt=scenario.dt, seed=seed, **noise)
    except SimulationDiverged as exc:
        row.update(status="diverged", message=str(exc), **_elapsed(t0, c0))
        return row
    m = rollout.metrics
    executed = math.nan if m.min_clearance is None else float(m.min_clearance)
    row.update(
        status="ok",
        success=bool(executed >= scenario.clearance) if m.min_clearance is not None else True,
        executed_clearance_m=executed,
        executed_clearance_time_s=math.nan if m.min_clearance_time is None else m.min_clearance_time,
        executed_clearance_obstacle=m.min_clearance_obstacle,
        energy_j=m.energy,
        peak_torque_nm=float(np.max(m.peak_torque)),
        torque_ratio_max=float(np.max(m.torque_ratio)),
        peak_power_w=m.peak_total_power,
        tracking_error_rms_rad=m.tracking_error_rms,
        tracking_error_max_rad=m.tracking_error_max,
        tool_error_max_m=m.tool_error_max,
        saturated=bool(m.saturated),
        saturation_time_s=math.nan if m.saturation_time is None else m.saturation_time,
        position_limit_violation_rad=m.position_limit_violation,
        peak_velocity_ratio=float(np.max(m.peak_velocity_ratio)),
        **_elapsed(t0, c0),
    )
    return row

"""Joint-space figures: displacement, velocity, acceleration (Fig. 3–5, 9), torques (Fig. 7–8), tracking error."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..trajectory.limit_check import enforced
from .common import (
    _QUANTITY_TITLE,
    LIMIT_STYLE,
    NOMINAL_STYLE,
    PLANNED_STYLE,
    ROLLOUT_STYLE,
    ROUTE_LABEL,
    ROUTE_STYLE,
    TORQUE_LIMIT_ZOOM_OUT,
    Quantity,
    RolloutLike,
    _check_rollout,
    _inverse_dynamics,
    _is_prismatic,
    _joint_axes,
    _joint_label,
    _mode_label,
    _new_figure,
    _shade_windows,
    _time_grid,
    _units,
    _window_handles,
    limits_text,
    route_times,
    route_waypoints,
    scale_axis,
    scale_floor,
)

if TYPE_CHECKING:
    from ..planning import Plan

__all__ = ["joint_figure", "torque_figure", "tracking_figure"]


def joint_figure(plan: Plan, quantity: Quantity = "position", rollout: RolloutLike | None = None) -> Figure:
    """Joint displacement, velocity or acceleration over time, nominal vs collision-free (Fig. 3–5, 9).

    One subplot per joint: the nominal quintic (grey dashed, the paper's "desired"), the collision-free trajectory
    (blue) and, if given, the rollout's simulated joints (orange); avoidance windows shaded, the time of the closest
    approach dotted. The joint limits (positions: ``robot.lower``/``upper``; velocities: ``±robot.velocity_limit``;
    accelerations: ``±robot.acceleration_limit`` where enforced, see ``cfpath.trajectory.limit_check.enforced``) are in
    each subplot's title, and red dashed lines where they are within reach of the curves. Each axis spans at least
    1/1000 of the largest joint's span (and 1e-4), so that round-off of a joint that does not move is drawn flat. For a
    plan on the global route (``plan.route == "global"``) the position figure marks the route's waypoints
    (``plan.route_waypoints``) at the times the trajectory passes them.

    Args:
        plan: The plan.
        quantity: ``"position"`` [rad], ``"velocity"`` [rad/s] or ``"acceleration"`` [rad/s²].
        rollout: Optional simulated rollout to overlay (its ``q``, ``qd`` or ``qdd``).

    Returns:
        The figure.
    """
    index = {"position": 0, "velocity": 1, "acceleration": 2}
    if quantity not in index:
        raise ValueError(f"quantity must be 'position', 'velocity' or 'acceleration', got {quantity!r}")
    nq = plan.robot.nq
    if rollout is not None:
        rollout = _check_rollout(rollout, nq)
    t = _time_grid(plan, rollout)
    nominal = plan.nominal(t)[index[quantity]]
    planned = plan.trajectory(t)[index[quantity]]
    simulated = None
    if rollout is not None:
        simulated = np.asarray((rollout.q, rollout.qd, rollout.qdd)[index[quantity]])
    lower, upper = _joint_limits(plan, quantity)
    columns = [nominal, planned] + ([simulated] if simulated is not None else [])
    floor = scale_floor([c[:, j] for c in columns for j in range(nq)])
    fig, axes = _joint_axes(nq)
    names = plan.robot.joint_names
    units = _units(plan, quantity)
    drawn = False
    route_t = route_times(plan) if quantity == "position" else None
    route_q = route_waypoints(plan)
    for j, ax in enumerate(axes):
        _shade_windows(ax, plan)
        ax.plot(t, nominal[:, j], **NOMINAL_STYLE)
        ax.plot(t, planned[:, j], **PLANNED_STYLE)
        if simulated is not None:
            ax.plot(rollout.t, simulated[:, j], **ROLLOUT_STYLE)  # type: ignore[union-attr]
        if route_t is not None and route_q is not None:
            ax.plot(route_t, route_q[:, j], label=ROUTE_LABEL, zorder=5, **ROUTE_STYLE)
        drawn |= bool(scale_axis(ax, [c[:, j] for c in columns], floor, lower[j], upper[j]))
        limits = limits_text(lower[j], upper[j], units[j])
        ax.set_title(f"{names[j]} ({limits})" if limits else names[j], fontsize=10)
        ax.set_ylabel(_joint_label(plan, j, quantity))
    handles = [
        Line2D([], [], label="nominal (no avoidance)", **NOMINAL_STYLE),
        Line2D([], [], label="collision-free (planned)", **PLANNED_STYLE),
    ]
    if simulated is not None:
        handles.append(Line2D([], [], label="simulated (CTC)", **ROLLOUT_STYLE))
    if route_t is not None:
        handles.append(Line2D([], [], label=ROUTE_LABEL, **ROUTE_STYLE))
    if drawn:
        handles.append(Line2D([], [], label={"position": "joint limit", "velocity": "velocity limit"}.get(
            quantity, "acceleration limit"), **LIMIT_STYLE))
    handles += _window_handles(plan)
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), frameon=False)
    note = ("\n(the generic default acceleration limits: give the arm's own with robot.with_limits)"
            if quantity == "acceleration" and not plan.robot.motion_limits_given[0] else "")
    fig.suptitle(f"{_QUANTITY_TITLE[quantity]} during obstacle avoidance — {_mode_label(plan)}{note}")
    return fig


def _joint_limits(plan: Plan, quantity: str) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper limits per joint of a quantity (``-inf``/``inf`` where there is none) [rad, rad/s]."""
    robot = plan.robot
    if quantity == "position":
        return np.asarray(robot.lower, dtype=float), np.asarray(robot.upper, dtype=float)
    if quantity == "velocity":
        v = np.asarray(robot.velocity_limit, dtype=float)
        v = np.where(np.isfinite(v) & (v > 0.0), v, np.inf)
        return -v, v
    if enforced(robot)[0]:  # enforced acceleration limits are kept by every plan: draw them
        a = np.asarray(robot.acceleration_limit, dtype=float)
        return -a, a
    return np.full(robot.nq, -np.inf), np.full(robot.nq, np.inf)  # defaults reported only: not a plan's limit


def _percent(ratio: float) -> str:
    """``0.1934 -> "19 %"``, ``0.0039 -> "0.39 %"``."""
    value = 100.0 * ratio
    return f"{value:.0f} %" if value >= 10.0 else f"{value:.2g} %"


def _torques(plan: Plan, rollout: RolloutLike | None) -> tuple[np.ndarray, np.ndarray, str]:
    """Times, torques and a label: the rollout's, or the inverse dynamics along the planned trajectory."""
    if rollout is not None:
        return np.asarray(rollout.t), np.asarray(rollout.tau), "simulated (CTC)"
    t = _time_grid(plan, None)
    return t, _inverse_dynamics(plan, *plan.trajectory(t)), "collision-free (inverse dynamics)"


def torque_figure(plan: Plan, rollout: RolloutLike | None = None) -> Figure:
    """Joint torques over time with the effort limits as dashed lines (Fig. 7–8).

    One subplot per joint: the rollout's applied torques (or, without a rollout, the inverse dynamics of the planned
    trajectory) and, grey dashed, the inverse dynamics of the nominal trajectory (what the motion would cost without
    avoidance); ± effort limit in red dashed where within reach of the curves (always stated in the title).

    Args:
        plan: The plan.
        rollout: Optional simulated rollout (its ``tau`` [N·m]).

    Returns:
        The figure.
    """
    nq = plan.robot.nq
    if rollout is not None:
        rollout = _check_rollout(rollout, nq)
    t, tau, label = _torques(plan, rollout)
    t_nom = _time_grid(plan, rollout)
    tau_nom = _inverse_dynamics(plan, *plan.nominal(t_nom))
    limits = plan.robot.effort_limit
    style = ROLLOUT_STYLE if rollout is not None else PLANNED_STYLE
    floor = scale_floor([c[:, j] for c in (tau, tau_nom) for j in range(nq)])
    fig, axes = _joint_axes(nq)
    names = plan.robot.joint_names
    units = _units(plan, "torque")
    drawn = False
    for j, ax in enumerate(axes):
        _shade_windows(ax, plan)
        ax.plot(t_nom, tau_nom[:, j], **NOMINAL_STYLE)
        ax.plot(t, tau[:, j], **style)
        limit = limits[j] if math.isfinite(limits[j]) and limits[j] > 0.0 else math.inf
        drawn |= bool(scale_axis(ax, [tau[:, j], tau_nom[:, j]], floor, -limit, limit, TORQUE_LIMIT_ZOOM_OUT))
        peak = float(np.max(np.abs(tau[:, j])))
        share = f" (peak {_percent(peak / limit)} of ±{limit:.3g} {units[j]})" if math.isfinite(limit) else ""
        ax.set_title(f"{names[j]}{share}", fontsize=10)
        ax.set_ylabel(_joint_label(plan, j, "torque"))
    handles = [
        Line2D([], [], label="nominal (inverse dynamics)", **NOMINAL_STYLE),
        Line2D([], [], label=label, **style),
        *([Line2D([], [], label="± effort limit", **LIMIT_STYLE)] if drawn else []),
        *_window_handles(plan),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), frameon=False)
    fig.suptitle(f"Joint torques — {_mode_label(plan)}")
    return fig


def tracking_figure(plan: Plan, rollout: RolloutLike) -> Figure:
    """Tracking error ``q − q_des`` of a rollout, all joints on one axis, and its velocity counterpart.

    Args:
        plan: The plan the rollout tracked.
        rollout: The simulated rollout.

    Returns:
        The figure.
    """
    rollout = _check_rollout(rollout, plan.robot.nq)
    t = np.asarray(rollout.t)
    e = np.asarray(rollout.q) - np.asarray(rollout.q_des)
    ed = np.asarray(rollout.qd) - np.asarray(rollout.qd_des)
    fig = _new_figure(9.0, 6.0)
    ax_e, ax_ed = fig.subplots(2, 1, sharex=True)
    unit = "m" if all(_is_prismatic(plan)) else "rad"
    for j, name in enumerate(plan.robot.joint_names):
        ax_e.plot(t, e[:, j], linewidth=1.2, label=name)
        ax_ed.plot(t, ed[:, j], linewidth=1.2, label=name)
    for ax in (ax_e, ax_ed):
        _shade_windows(ax, plan, closest_time=False)
        ax.grid(True, alpha=0.3)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
    ax_e.set_ylabel(f"position error $q - q_\\mathrm{{des}}$ [{unit}]")
    ax_ed.set_ylabel(f"velocity error $\\dot q - \\dot q_\\mathrm{{des}}$ [{unit}/s]")
    ax_ed.set_xlabel("time [s]")
    ax_e.legend(ncols=min(plan.robot.nq, 4), fontsize=8, loc="upper right")
    worst = float(np.max(np.abs(e)))
    ax_e.set_title(f"max |error| = {worst:.3g} {unit}", fontsize=10)
    fig.suptitle(f"Tracking error — {_mode_label(plan)}")
    return fig



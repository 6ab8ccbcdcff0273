"""Joint-space figures: displacement, velocity, acceleration (Fig. 3–5, 9), torques (Fig. 7–8), tracking error."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .common import (
    _QUANTITY_TITLE,
    LIMIT_STYLE,
    NOMINAL_STYLE,
    PLANNED_STYLE,
    ROLLOUT_STYLE,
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
    _window_handles,
)

if TYPE_CHECKING:
    from ..planner import Plan

__all__ = ["joint_figure", "torque_figure", "tracking_figure"]


def joint_figure(plan: Plan, quantity: Quantity = "position", rollout: RolloutLike | None = None) -> Figure:
    """Joint displacement, velocity or acceleration over time, nominal vs collision-free (Fig. 3–5, 9).

    One subplot per joint: the nominal quintic (grey dashed, the paper's "desired"), the collision-free trajectory
    (blue) and, if given, the rollout's simulated joints (orange); avoidance windows shaded, the time of the closest
    approach dotted.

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
    fig, axes = _joint_axes(nq)
    names = plan.robot.joint_names
    for j, ax in enumerate(axes):
        _shade_windows(ax, plan)
        ax.plot(t, nominal[:, j], **NOMINAL_STYLE)
        ax.plot(t, planned[:, j], **PLANNED_STYLE)
        if simulated is not None:
            ax.plot(rollout.t, simulated[:, j], **ROLLOUT_STYLE)  # type: ignore[union-attr]
        ax.set_title(names[j], fontsize=10)
        ax.set_ylabel(_joint_label(plan, j, quantity))
    handles = [
        Line2D([], [], label="nominal (no avoidance)", **NOMINAL_STYLE),
        Line2D([], [], label="collision-free (planned)", **PLANNED_STYLE),
    ]
    if simulated is not None:
        handles.append(Line2D([], [], label="simulated (CTC)", **ROLLOUT_STYLE))
    handles += _window_handles(plan)
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), frameon=False)
    fig.suptitle(f"{_QUANTITY_TITLE[quantity]} during obstacle avoidance — {_mode_label(plan)}")
    return fig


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
    avoidance); ± effort limit in red dashed.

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
    fig, axes = _joint_axes(nq)
    names = plan.robot.joint_names
    for j, ax in enumerate(axes):
        _shade_windows(ax, plan)
        ax.plot(t_nom, tau_nom[:, j], **NOMINAL_STYLE)
        ax.plot(t, tau[:, j], **style)
        if math.isfinite(limits[j]) and limits[j] > 0.0:
            ax.axhline(limits[j], **LIMIT_STYLE)
            ax.axhline(-limits[j], **LIMIT_STYLE)
        peak = float(np.max(np.abs(tau[:, j])))
        share = f", peak {100.0 * peak / limits[j]:.0f} % of limit" if limits[j] > 0.0 else ""
        ax.set_title(f"{names[j]}{share}", fontsize=10)
        ax.set_ylabel(_joint_label(plan, j, "torque"))
    handles = [
        Line2D([], [], label="nominal (inverse dynamics)", **NOMINAL_STYLE),
        Line2D([], [], label=label, **style),
        Line2D([], [], label="± effort limit", **LIMIT_STYLE),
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



"""The paper's figures (Seddaoui & Saaj, Fig. 2–12) for any plan and rollout, as matplotlib Figures saved to PNG.

* :func:`path_figure` — 3-D Cartesian tool path with the obstacles, the nominal path and the closest approach
  (Fig. 2, 6, 12).
* :func:`joint_figure` — joint displacement, velocity or acceleration, nominal vs collision-free, one subplot per
  joint, avoidance windows shaded (Fig. 3–5, 9).
* :func:`torque_figure` — joint torques with the effort limits dashed (Fig. 7–8).
* :func:`power_figure` — power per joint and cumulative energy (Fig. 10–11).
* :func:`tracking_figure` — tracking error of a rollout.
* :func:`compare_figure` — several runs side by side (e.g. fixed vs optimised) for any of the above quantities.
* :func:`save_figures` / :func:`save_comparison` — write the standard sets as PNG files.

A *rollout* is any object with the attributes ``t (n,)`` [s] and ``q, qd, qdd, tau, q_des, qd_des (n, nq)``
[rad, rad/s, rad/s², N·m, rad, rad/s] (e.g. a ``cfpath.simulate.Rollout``); this module only reads them. Where a
figure takes an optional rollout and none is given, torques and power are those of the ideal controller, i.e. the
inverse dynamics τ = D(q) q̈ + C(q, q̇) q̇ + G(q) along the planned trajectory.

Power of joint j is ``P_j = τ_j q̇_j`` [W]. The energy *consumed* is ``∫ |P_j| dt`` [J] (actuators that cannot
regenerate: braking costs energy too); pass ``regenerative=True`` for the net mechanical work ``∫ P_j dt``.

Figures are built on the Agg canvas directly (no pyplot): nothing opens a window, nothing is printed, and figures are
freed when no longer referenced. Units are SI throughout.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np
import pinocchio as pin
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from .scene import Box, Capsule, Cylinder, Obstacle, ObstacleDistance, Sphere

if TYPE_CHECKING:
    from mpl_toolkits.mplot3d import Axes3D

    from .planner import Plan

__all__ = [
    "CompareKind",
    "Quantity",
    "RolloutLike",
    "compare_figure",
    "joint_figure",
    "path_figure",
    "power_figure",
    "save_comparison",
    "save_figures",
    "torque_figure",
    "tracking_figure",
]

Quantity = Literal["position", "velocity", "acceleration"]
CompareKind = Literal["path", "position", "velocity", "acceleration", "torque", "power", "energy"]

NOMINAL_STYLE: dict[str, Any] = {"color": "#7f7f7f", "linestyle": "--", "linewidth": 1.3}
PLANNED_STYLE: dict[str, Any] = {"color": "#1f77b4", "linestyle": "-", "linewidth": 1.8}
ROLLOUT_STYLE: dict[str, Any] = {"color": "#ff7f0e", "linestyle": "-", "linewidth": 1.1}
LIMIT_STYLE: dict[str, Any] = {"color": "#d62728", "linestyle": "--", "linewidth": 1.0}
CLOSEST_STYLE: dict[str, Any] = {"color": "#2ca02c", "linestyle": ":", "linewidth": 1.2}
WINDOW_COLOR = "#ffbf00"
OBSTACLE_COLOR = "#d62728"
_SAMPLES = 600


class RolloutLike(Protocol):
    """What the figures read from a rollout (all arrays; ``t`` is ``(n,)``, the others ``(n, nq)``)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    q_des: np.ndarray
    qd_des: np.ndarray


# -- small helpers ---------------------------------------------------------------------------------------------------


def _new_figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _check_rollout(rollout: Any, nq: int) -> RolloutLike:
    missing = [name for name in ("t", "q", "qd", "qdd", "tau", "q_des", "qd_des") if not hasattr(rollout, name)]
    if missing:
        raise TypeError(f"rollout lacks the attributes {', '.join(missing)} (need t, q, qd, qdd, tau, q_des, qd_des)")
    n = np.shape(rollout.t)
    if len(n) != 1 or n[0] < 2:
        raise ValueError(f"rollout.t must be a 1-D array of >= 2 times [s], got shape {n}")
    for name in ("q", "qd", "qdd", "tau", "q_des", "qd_des"):
        shape = np.shape(getattr(rollout, name))
        if shape != (n[0], nq):
            raise ValueError(f"rollout.{name} must have shape ({n[0]}, {nq}), got {shape}")
    return rollout


def _is_prismatic(plan: Plan) -> list[bool]:
    model = plan.robot.model
    return [model.joints[j].shortname().startswith("JointModelP") for j in range(1, model.njoints)]


def _units(plan: Plan, quantity: str) -> list[str]:
    table = {
        "position": ("rad", "m"),
        "velocity": ("rad/s", "m/s"),
        "acceleration": ("rad/s²", "m/s²"),
        "torque": ("N·m", "N"),
        "error": ("rad", "m"),
    }
    revolute, prismatic = table[quantity]
    return [prismatic if p else revolute for p in _is_prismatic(plan)]


_SYMBOL = {
    "position": r"$q_{{{j}}}$",
    "velocity": r"$\dot q_{{{j}}}$",
    "acceleration": r"$\ddot q_{{{j}}}$",
    "torque": r"$\tau_{{{j}}}$",
    "error": r"$q_{{{j}}} - q_{{{j},\mathrm{{des}}}}$",
}
_QUANTITY_TITLE = {
    "position": "Joint displacement",
    "velocity": "Joint velocity",
    "acceleration": "Joint acceleration",
    "torque": "Joint torques",
}


def _mode_label(plan: Plan) -> str:
    mode = "optimised amplitude" if plan.mode == "optimised" else "fixed amplitude"
    return f"{plan.robot.name}, {mode}, d₀ = {1e3 * plan.clearance:.0f} mm"


def _time_grid(plan: Plan, rollout: RolloutLike | None) -> np.ndarray:
    end = plan.duration
    if rollout is not None:
        end = max(end, float(np.asarray(rollout.t)[-1]))
    return np.linspace(0.0, end, _SAMPLES)


def _inverse_dynamics(plan: Plan, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    robot = plan.robot
    return np.array([robot.inverse_dynamics(q[k], qd[k], qdd[k]) for k in range(len(q))])


def _closest_approach(plan: Plan) -> tuple[ObstacleDistance, np.ndarray] | None:
    """The witness points at ``plan.min_clearance_time`` and the configuration there, or None without obstacles."""
    if len(plan.scene) == 0 or not math.isfinite(plan.min_clearance_time):
        return None
    t = min(max(plan.min_clearance_time, 0.0), plan.duration)
    q = plan.trajectory(t)[0]
    per_obstacle = plan.scene.closest(plan.robot, q, gradient=False)
    if not per_obstacle:
        return None
    return min(per_obstacle, key=lambda c: c.distance), q


def _shade_windows(ax: Any, plan: Plan, closest_time: bool = True) -> None:
    for w in plan.windows:
        ax.axvspan(w.t_start, w.t_end, color=WINDOW_COLOR, alpha=0.15, linewidth=0)
    if closest_time and len(plan.scene) and math.isfinite(plan.min_clearance_time):
        ax.axvline(plan.min_clearance_time, **CLOSEST_STYLE)


def _window_handles(plan: Plan) -> list[Any]:
    handles: list[Any] = []
    if plan.windows:
        handles.append(Patch(color=WINDOW_COLOR, alpha=0.3, label="avoidance window"))
    if len(plan.scene) and math.isfinite(plan.min_clearance_time):
        handles.append(Line2D([], [], label="closest approach", **CLOSEST_STYLE))
    return handles


def _grid_shape(nq: int) -> tuple[int, int]:
    ncols = nq if nq <= 3 else (3 if nq <= 6 or nq == 9 else 4)
    return math.ceil(nq / ncols), ncols


def _joint_axes(nq: int) -> tuple[Figure, list[Any]]:
    """A new figure with one subplot per joint, sized for the grid."""
    nrows, ncols = _grid_shape(nq)
    fig = _new_figure(4.0 * ncols, 2.6 * nrows + 0.9)
    axes = fig.subplots(nrows, ncols, sharex=True, squeeze=False).ravel()
    for ax in axes[nq:]:
        ax.set_visible(False)
    for k, ax in enumerate(axes[:nq]):
        ax.grid(True, alpha=0.3)
        if k >= nq - ncols:
            ax.set_xlabel("time [s]")
            ax.tick_params(labelbottom=True)
    return fig, list(axes[:nq])


def _joint_label(plan: Plan, j: int, quantity: str) -> str:
    return f"{_SYMBOL[quantity].format(j=j + 1)} [{_units(plan, quantity)[j]}]"


# -- joint-space figures (Fig. 3–5, 7–9) ----------------------------------------------------------------------------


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


# -- power and energy (Fig. 10–11) -----------------------------------------------------------------------------------


def _cumulative(t: np.ndarray, power: np.ndarray, regenerative: bool) -> np.ndarray:
    """Cumulative trapezoidal integral of power over time, per column [J]."""
    p = power if regenerative else np.abs(power)
    steps = 0.5 * (p[1:] + p[:-1]) * np.diff(t)[:, None]
    return np.vstack([np.zeros((1, p.shape[1])), np.cumsum(steps, axis=0)])


def _power(plan: Plan, rollout: RolloutLike | None) -> tuple[np.ndarray, np.ndarray, str]:
    """Times, per-joint power [W] and a source label (rollout, or inverse dynamics along the plan)."""
    if rollout is not None:
        return np.asarray(rollout.t), np.asarray(rollout.tau) * np.asarray(rollout.qd), "simulated"
    t = _time_grid(plan, None)
    q, qd, qdd = plan.trajectory(t)
    return t, _inverse_dynamics(plan, q, qd, qdd) * qd, "inverse dynamics"


def _nominal_energy(plan: Plan, t_end: float, regenerative: bool) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, t_end, _SAMPLES)
    q, qd, qdd = plan.nominal(t)
    return t, _cumulative(t, _inverse_dynamics(plan, q, qd, qdd) * qd, regenerative).sum(axis=1)


def power_figure(plan: Plan, rollout: RolloutLike | None = None, *, regenerative: bool = False) -> Figure:
    """Power per joint and cumulative energy (Fig. 10–11).

    Top: ``P_j = τ_j q̇_j`` [W] of every joint and the total ``Σ_j |P_j|`` (``Σ_j P_j`` if regenerative). Bottom:
    cumulative energy per joint and in total [J], with the total the nominal trajectory would need (grey dashed).

    Args:
        plan: The plan.
        rollout: Optional simulated rollout (``tau`` and ``qd``); without one, the inverse dynamics of the plan.
        regenerative: Integrate signed power (net work) instead of ``|P|`` (energy consumed).

    Returns:
        The figure.
    """
    if rollout is not None:
        rollout = _check_rollout(rollout, plan.robot.nq)
    t, power, source = _power(plan, rollout)
    energy = _cumulative(t, power, regenerative)
    fig = _new_figure(9.0, 7.0)
    ax_p, ax_e = fig.subplots(2, 1, sharex=True)
    names = plan.robot.joint_names
    for j in range(plan.robot.nq):
        ax_p.plot(t, power[:, j], linewidth=1.2, label=names[j])
        ax_e.plot(t, energy[:, j], linewidth=1.2, label=f"{names[j]} ({energy[-1, j]:.3g} J)")
    if regenerative:
        ax_p.plot(t, power.sum(axis=1), color="black", linewidth=1.6, label=r"total $\sum_j P_j$")
    else:  # the rate of the energy consumed below
        ax_p.plot(t, np.abs(power).sum(axis=1), color="black", linewidth=1.6, label=r"total $\sum_j |P_j|$")
    ax_e.plot(t, energy.sum(axis=1), color="black", linewidth=2.0, label=f"total ({energy[-1].sum():.3g} J)")
    t_nom, e_nom = _nominal_energy(plan, float(t[-1]), regenerative)
    ax_e.plot(t_nom, e_nom, label=f"nominal total ({e_nom[-1]:.3g} J)", **NOMINAL_STYLE)
    for ax in (ax_p, ax_e):
        _shade_windows(ax, plan)
        ax.grid(True, alpha=0.3)
    ax_p.set_ylabel(r"power $P_j = \tau_j \dot q_j$ [W]")
    kind = r"net work $\int P_j\,dt$" if regenerative else r"energy consumed $\int |P_j|\,dt$"
    ax_e.set_ylabel(f"{kind} [J]")
    ax_e.set_xlabel("time [s]")
    ax_p.legend(ncols=min(plan.robot.nq + 1, 4), fontsize=8, loc="upper right")
    ax_e.legend(ncols=2, fontsize=8, loc="upper left")
    ax_p.set_title(f"power per joint ({source})", fontsize=10)
    fig.suptitle(f"Power consumed during obstacle avoidance — {_mode_label(plan)}")
    return fig


# -- Cartesian path (Fig. 2, 6, 12) ----------------------------------------------------------------------------------


def _revolved(radius: np.ndarray, z: np.ndarray, pose: pin.SE3, sides: int = 28) -> tuple[np.ndarray, ...]:
    """Grids X, Y, Z of the surface swept by the profile (radius, z) about the local z axis, placed by ``pose``."""
    theta = np.linspace(0.0, 2.0 * math.pi, sides)
    local = np.stack(
        [np.outer(radius, np.cos(theta)), np.outer(radius, np.sin(theta)), np.outer(z, np.ones_like(theta))], axis=-1
    )
    world = local @ pose.rotation.T + pose.translation
    return world[..., 0], world[..., 1], world[..., 2]


def _obstacle_profile(obstacle: Obstacle) -> tuple[np.ndarray, np.ndarray] | None:
    if isinstance(obstacle, Sphere):
        phi = np.linspace(-math.pi / 2.0, math.pi / 2.0, 16)
        return obstacle.radius * np.cos(phi), obstacle.radius * np.sin(phi)
    if isinstance(obstacle, Cylinder):
        r, h = obstacle.radius, obstacle.length / 2.0
        return np.array([0.0, r, r, 0.0]), np.array([-h, -h, h, h])
    if isinstance(obstacle, Capsule):
        phi = np.linspace(-math.pi / 2.0, 0.0, 8)
        r = np.concatenate([obstacle.radius * np.cos(phi), obstacle.radius * np.cos(phi[::-1])])
        h = obstacle.length / 2.0
        z = np.concatenate([-h + obstacle.radius * np.sin(phi), h - obstacle.radius * np.sin(phi[::-1])])
        return r, z
    return None


def _obstacle_polygons(obstacle: Obstacle) -> np.ndarray:
    """Faces ``(k, m, 3)`` of a box or of a mesh's convex hull, base frame [m]."""
    pose = obstacle.placement()
    if isinstance(obstacle, Box):
        hx, hy, hz = 0.5 * np.asarray(obstacle.size)
        corners = np.array([[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        faces = np.array([[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]])
        local = corners[faces]
    else:
        hull = obstacle.shape()
        points = np.array(hull.points(), dtype=float)
        triangles = np.array([[hull.polygons(k)[i] for i in range(3)] for k in range(hull.num_polygons)])
        local = points[triangles]
    return local @ pose.rotation.T + pose.translation


def _draw_obstacles(ax: Axes3D, plan: Plan) -> list[np.ndarray]:
    """Draw every obstacle; return point sets that bound them (for the axis limits)."""
    bounds = []
    for name, obstacle in zip(plan.scene.names, plan.scene.obstacles):
        profile = _obstacle_profile(obstacle)
        if profile is not None:
            X, Y, Z = _revolved(*profile, obstacle.placement())
            ax.plot_surface(X, Y, Z, color=OBSTACLE_COLOR, alpha=0.35, linewidth=0, shade=True)
            bounds.append(np.column_stack([X.ravel(), Y.ravel(), Z.ravel()]))
        else:
            polygons = _obstacle_polygons(obstacle)
            ax.add_collection3d(
                Poly3DCollection(
                    list(polygons), facecolor=OBSTACLE_COLOR, alpha=0.3, edgecolor="#8c1c1c", linewidth=0.3
                )
            )
            bounds.append(polygons.reshape(-1, 3))
        top = bounds[-1][np.argmax(bounds[-1][:, 2])]
        ax.text(*top, f" {name}", color="#8c1c1c", fontsize=8)
    return bounds


def _tool_path(plan: Plan, q: np.ndarray) -> np.ndarray:
    return np.array([plan.robot.tool_position(qk) for qk in q])


def _skeleton(plan: Plan, q: np.ndarray) -> np.ndarray:
    """Joint origins then the tool position at ``q``, base frame ``(njoints + 1, 3)`` [m]."""
    model = plan.robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    joints = [data.oMi[j].translation.copy() for j in range(1, model.njoints)]
    return np.array([np.zeros(3), *joints, plan.robot.tool_position(q)])


def _draw_path(ax: Axes3D, plan: Plan, rollout: RolloutLike | None) -> None:
    t = np.linspace(0.0, plan.duration, _SAMPLES // 2)
    nominal = _tool_path(plan, plan.nominal(t)[0])
    planned = _tool_path(plan, plan.trajectory(t)[0])
    clouds = [nominal, planned, np.zeros((1, 3))]
    clouds += _draw_obstacles(ax, plan)
    ax.plot(*nominal.T, label="nominal (no avoidance)", **NOMINAL_STYLE)
    ax.plot(*planned.T, label="collision-free (planned)", **PLANNED_STYLE)
    if rollout is not None:
        executed = _tool_path(plan, np.asarray(rollout.q)[:: max(1, len(rollout.q) // 400)])
        ax.plot(*executed.T, label="simulated (CTC)", **ROLLOUT_STYLE)
        clouds.append(executed)
    for w in plan.windows:  # the stretch of the planned path inside each avoidance window
        inside = (t >= w.t_start) & (t <= w.t_end)
        if inside.any():
            ax.plot(*planned[inside].T, color=WINDOW_COLOR, linewidth=4.0, alpha=0.45, zorder=1)
    ax.scatter(*planned[0], color="#2ca02c", s=30, marker="o", label="start", depthshade=False)
    ax.scatter(*planned[-1], color="black", s=40, marker="X", label="goal", depthshade=False)
    closest = _closest_approach(plan)
    if closest is not None:
        approach, q_star = closest
        arm = _skeleton(plan, q_star)
        ax.plot(*arm.T, color="#555555", linewidth=2.2, marker="o", markersize=3, alpha=0.7,
                label=f"arm at t = {plan.min_clearance_time:.2f} s")
        segment = np.array([approach.robot_point, approach.obstacle_point])
        ax.plot(*segment.T, color=CLOSEST_STYLE["color"], linewidth=2.0, marker="o", markersize=4,
                label=f"closest approach {1e3 * approach.distance:.1f} mm")
        clouds += [arm, segment]
    if plan.windows:
        ax.plot([], [], color=WINDOW_COLOR, linewidth=4.0, alpha=0.45, label="avoidance window")
    if len(plan.scene):
        ax.plot([], [], color=OBSTACLE_COLOR, linewidth=6.0, alpha=0.35, label="obstacles")

    points = np.concatenate(clouds, axis=0)
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = np.maximum(hi - lo, 0.05 * max(float(np.max(hi - lo)), 0.1))
    lo, hi = lo - 0.05 * span, hi + 0.05 * span
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))  # same scale on every axis
    center = 0.5 * (lo + hi)
    azimuth = math.degrees(math.atan2(center[1], center[0])) - 60.0 if np.linalg.norm(center[:2]) > 1e-3 else -60.0
    ax.view_init(elev=25.0, azim=azimuth)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(nbins=5))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")


def path_figure(plan: Plan, rollout: RolloutLike | None = None) -> Figure:
    """The Cartesian tool path in 3-D with the obstacles (Fig. 2, 6, 12).

    Shows the nominal (grey dashed) and collision-free (blue) tool paths, the simulated one if a rollout is given
    (orange), the stretches inside avoidance windows, start and goal, the obstacles (spheres, boxes, cylinders and
    capsules as surfaces, meshes as their convex hull), the arm's joint origins at the closest approach and the
    witness segment of that closest approach. Axes share one scale [m].

    Args:
        plan: The plan.
        rollout: Optional simulated rollout (its ``q``).

    Returns:
        The figure.
    """
    if rollout is not None:
        rollout = _check_rollout(rollout, plan.robot.nq)
    fig = _new_figure(10.0, 7.0)
    ax = fig.add_subplot(projection="3d")
    _draw_path(ax, plan, rollout)
    fig.legend(*ax.get_legend_handles_labels(), loc="outside right center", fontsize=9, frameon=False)
    fig.suptitle(f"Cartesian tool path — {_mode_label(plan)}")
    return fig


# -- comparisons -----------------------------------------------------------------------------------------------------


def _joint_series(plan: Plan, rollout: RolloutLike | None, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """(t, values (n, nq)) of one run: the rollout's signal, or the plan's (inverse dynamics for torques)."""
    if kind == "torque":
        t, tau, _ = _torques(plan, rollout)
        return t, tau
    index = ("position", "velocity", "acceleration").index(kind)
    if rollout is not None:
        return np.asarray(rollout.t), np.asarray((rollout.q, rollout.qd, rollout.qdd)[index])
    t = _time_grid(plan, None)
    return t, plan.trajectory(t)[index]


_COMPARE_TITLE = {
    "path": "Cartesian tool paths",
    "position": "Joint displacement",
    "velocity": "Joint velocity",
    "acceleration": "Joint acceleration",
    "torque": "Joint torques",
    "power": "Power per joint",
    "energy": "Cumulative energy consumed",
}


def _compare_paths(items: list[tuple[str, Plan, RolloutLike | None]]) -> Figure:
    n = len(items)
    fig = _new_figure(6.0 * n, 6.8)
    labels: dict[str, Any] = {}
    for k, (label, plan, rollout) in enumerate(items):
        ax = fig.add_subplot(1, n, k + 1, projection="3d")
        _draw_path(ax, plan, rollout)
        ax.set_title(f"{label}\n{_mode_label(plan)}", fontsize=10)
        for handle, text in zip(*ax.get_legend_handles_labels()):
            key = "closest approach" if text.startswith("closest approach") else text
            key = "arm at closest approach" if key.startswith("arm at t") else key
            labels.setdefault(key, handle)
    fig.legend(list(labels.values()), list(labels), loc="outside lower center", ncols=min(len(labels), 5),
               fontsize=9, frameon=False)
    return fig


def _compare_joints(items: list[tuple[str, Plan, RolloutLike | None]], kind: str) -> Figure:
    """One row per joint, one column per run; rows share their y scale."""
    n = len(items)
    nq = max(plan.robot.nq for _, plan, _ in items)
    fig = _new_figure(4.6 * n + 0.6, 1.9 * nq + 1.2)
    axes = fig.subplots(nq, n, sharex=True, sharey="row", squeeze=False)
    series = [_joint_series(plan, rollout, kind) for _, plan, rollout in items]
    row_values = [[v for (_, v), (_, plan, _) in zip(series, items) if j < plan.robot.nq] for j in range(nq)]
    limits_drawn = False
    for c, (label, plan, rollout) in enumerate(items):
        t, values = series[c]
        if kind == "torque":
            t_ref = _time_grid(plan, rollout)
            reference = _inverse_dynamics(plan, *plan.nominal(t_ref))
        else:
            t_ref = _time_grid(plan, rollout)
            reference = plan.nominal(t_ref)[("position", "velocity", "acceleration").index(kind)]
        style = ROLLOUT_STYLE if rollout is not None else PLANNED_STYLE
        for j in range(nq):
            ax = axes[j, c]
            if j >= plan.robot.nq:
                ax.set_visible(False)
                continue
            _shade_windows(ax, plan)
            ax.plot(t_ref, reference[:, j], **NOMINAL_STYLE)
            ax.plot(t, values[:, j], **style)
            if kind == "torque":  # limits drawn where they are within reach, noted otherwise (readable curves)
                limit = plan.robot.effort_limit[j]
                row_peak = max(float(np.max(np.abs(v[:, j]))) for v in row_values[j]) if row_values[j] else 0.0
                if math.isfinite(limit) and 0.0 < limit <= 2.0 * max(row_peak, 1e-12):
                    limits_drawn = True
                    ax.axhline(limit, **LIMIT_STYLE)
                    ax.axhline(-limit, **LIMIT_STYLE)
                elif math.isfinite(limit) and limit > 0.0:
                    ax.text(0.01, 0.96, f"limit ±{limit:.3g} N·m off scale", transform=ax.transAxes,
                            fontsize=7, color=LIMIT_STYLE["color"], va="top")
            ax.grid(True, alpha=0.3)
            if c == 0:
                ax.set_ylabel(_joint_label(plan, j, kind), fontsize=9)
            if j == 0:
                peak = float(np.max(np.abs(values)))
                unit = {"position": "rad", "velocity": "rad/s", "acceleration": "rad/s²", "torque": "N·m"}[kind]
                ax.set_title(f"{label} — peak {peak:.3g} {unit}\n{_mode_label(plan)}", fontsize=10)
        axes[nq - 1, c].set_xlabel("time [s]")
    first_plan = items[0][1]
    measured = any(rollout is not None for _, _, rollout in items)
    handles = [
        Line2D([], [], label="nominal (inverse dynamics)" if kind == "torque" else "nominal (no avoidance)",
               **NOMINAL_STYLE),
        Line2D([], [], label="simulated (CTC)" if measured else "collision-free (planned)",
               **(ROLLOUT_STYLE if measured else PLANNED_STYLE)),
    ]
    if limits_drawn:
        handles.append(Line2D([], [], label="± effort limit", **LIMIT_STYLE))
    handles += _window_handles(first_plan)
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 1 + n), frameon=False)
    return fig


def _compare_power(items: list[tuple[str, Plan, RolloutLike | None]], kind: str) -> Figure:
    """One axis per run with every joint's power (or cumulative energy) and the total, shared y scale."""
    n = len(items)
    fig = _new_figure(5.5 * n, 4.8)
    axes = fig.subplots(1, n, sharey=True, squeeze=False)[0]
    for c, (ax, (label, plan, rollout)) in enumerate(zip(axes, items)):
        t, power, _ = _power(plan, rollout)
        values = power if kind == "power" else _cumulative(t, power, False)
        _shade_windows(ax, plan)
        for j, name in enumerate(plan.robot.joint_names):
            ax.plot(t, values[:, j], linewidth=1.3, label=name)
        total = np.abs(values).sum(axis=1) if kind == "power" else values.sum(axis=1)
        label = r"total $\sum_j |P_j|$" if kind == "power" else "total"
        ax.plot(t, total, color="black", linewidth=1.8 if kind == "power" else 2.2, label=label)
        if kind == "energy":
            t_nom, e_nom = _nominal_energy(plan, float(t[-1]), False)
            ax.plot(t_nom, e_nom, label="nominal total", **NOMINAL_STYLE)
            summary = f"total {total[-1]:.3g} J (nominal {e_nom[-1]:.3g} J)"
        else:
            summary = f"peak |P| {float(np.max(np.abs(values))):.3g} W"
        ax.set_title(f"{label} — {summary}\n{_mode_label(plan)}", fontsize=10)
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
        if c == 0:
            ax.set_ylabel(r"power $P_j = \tau_j \dot q_j$ [W]" if kind == "power"
                          else r"energy consumed $\int |P_j|\,dt$ [J]")
            handles, _ = ax.get_legend_handles_labels()
            ax.legend(handles=handles + _window_handles(plan), fontsize=8, loc="upper left", ncols=2)
    return fig


def compare_figure(runs: Mapping[str, tuple[Plan, RolloutLike | None]], kind: CompareKind = "torque") -> Figure:
    """Several runs side by side, one column each, on shared scales (e.g. fixed vs optimised amplitude).

    * ``"path"``: the 3-D tool paths next to each other.
    * ``"position"``, ``"velocity"``, ``"acceleration"``, ``"torque"``: one row per joint (rows share their y
      scale), each run against the nominal trajectory (grey dashed); torques with the effort limits.
    * ``"power"``, ``"energy"``: one axis per run with every joint and the total (energy: also the nominal total).

    Args:
        runs: Label → (plan, rollout or None), in display order. Runs without a rollout use their planned trajectory
            and its inverse dynamics.
        kind: ``"path"``, ``"position"``, ``"velocity"``, ``"acceleration"``, ``"torque"``, ``"power"`` or
            ``"energy"``.

    Returns:
        The figure.
    """
    if kind not in _COMPARE_TITLE:
        raise ValueError(f"kind must be one of {', '.join(_COMPARE_TITLE)}, got {kind!r}")
    if not runs:
        raise ValueError("runs must contain at least one label → (plan, rollout) entry")
    items = [
        (label, plan, None if rollout is None else _check_rollout(rollout, plan.robot.nq))
        for label, (plan, rollout) in runs.items()
    ]
    if kind == "path":
        fig = _compare_paths(items)
    elif kind in ("power", "energy"):
        fig = _compare_power(items, kind)
    else:
        fig = _compare_joints(items, kind)
    fig.suptitle(_COMPARE_TITLE[kind])
    return fig


# -- saving ----------------------------------------------------------------------------------------------------------


def _save(fig: Figure, path: Path, dpi: int) -> Path:
    fig.savefig(path, dpi=dpi)
    fig.clear()
    return path


def save_figures(
    plan: Plan,
    rollout: RolloutLike | None,
    out_dir: str | os.PathLike[str],
    *,
    dpi: int = 130,
    prefix: str = "",
) -> dict[str, Path]:
    """Write the standard figure set as PNG files.

    Files (in ``out_dir``, created if needed): ``path.png`` (Fig. 2/6/12), ``position.png``, ``velocity.png``,
    ``acceleration.png`` (Fig. 3–5/9), ``torque.png`` (Fig. 7–8), ``power.png`` (Fig. 10–11) and, with a rollout,
    ``tracking.png``; each name preceded by ``prefix``.

    Args:
        plan: The plan.
        rollout: The simulated rollout, or None (torques and power then come from the inverse dynamics of the plan).
        out_dir: Output folder.
        dpi: Resolution [dots per inch].
        prefix: Prefix of every file name (e.g. ``"optimised_"``).

    Returns:
        Figure name → path written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    makers: dict[str, Any] = {
        "path": lambda: path_figure(plan, rollout),
        "position": lambda: joint_figure(plan, "position", rollout),
        "velocity": lambda: joint_figure(plan, "velocity", rollout),
        "acceleration": lambda: joint_figure(plan, "acceleration", rollout),
        "torque": lambda: torque_figure(plan, rollout),
        "power": lambda: power_figure(plan, rollout),
    }
    if rollout is not None:
        makers["tracking"] = lambda: tracking_figure(plan, rollout)
    return {name: _save(make(), out / f"{prefix}{name}.png", dpi) for name, make in makers.items()}


def save_comparison(
    runs: Mapping[str, tuple[Plan, RolloutLike | None]],
    out_dir: str | os.PathLike[str],
    *,
    kinds: Sequence[CompareKind] = ("path", "position", "torque", "power", "energy"),
    dpi: int = 130,
    prefix: str = "compare_",
) -> dict[str, Path]:
    """Write :func:`compare_figure` for each kind as ``<prefix><kind>.png``.

    Args:
        runs: Label → (plan, rollout or None).
        out_dir: Output folder (created if needed).
        kinds: Which comparisons to draw.
        dpi: Resolution [dots per inch].
        prefix: Prefix of every file name.

    Returns:
        Kind → path written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return {kind: _save(compare_figure(runs, kind), out / f"{prefix}{kind}.png", dpi) for kind in kinds}

"""What every figure shares: styles, the rollout protocol, time grids, labels, window shading, joint grids."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from ..scene import ObstacleDistance

if TYPE_CHECKING:
    from ..planner import Plan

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



"""Clearance over time: the distance from the robot to each obstacle, with d0 and the certified bound."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..planning.approach import contradicts, has_motion, plan_distances
from .common import (
    _SAMPLES,
    NOMINAL_STYLE,
    PLANNED_STYLE,
    ROLLOUT_STYLE,
    RolloutLike,
    _check_rollout,
    _mode_label,
    _new_figure,
    _shade_windows,
    _window_handles,
)
from .workspace import split_obstacles, workspace

if TYPE_CHECKING:
    from ..planning import Plan

__all__ = ["MAX_OBSTACLE_PANELS", "clearance_figure", "executed_clearance", "planned_clearance"]

#: At most this many obstacles get a panel (the nearest ones); the others are listed under the figure.
MAX_OBSTACLE_PANELS = 6
CLEARANCE_STYLE: dict[str, Any] = {"color": "#d62728", "linestyle": "-", "linewidth": 3.0, "alpha": 0.35}
BOUND_STYLE: dict[str, Any] = {"color": "#2ca02c", "linestyle": "-.", "linewidth": 1.3}
CONTACT_STYLE: dict[str, Any] = {"color": "black", "linestyle": "-", "linewidth": 0.8}


def planned_clearance(plan: Plan, t: np.ndarray, nominal: bool = False) -> np.ndarray:
    """Signed distance from the robot to each obstacle along the plan (or its nominal) at the plan times ``t``
    ``(n,)`` [s], every moving obstacle at its pose at each time → ``(len(t), n_obstacles)`` [m]."""
    return plan_distances(plan, t, nominal)


def executed_clearance(plan: Plan, rollout: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """The rollout's own clearance samples ``(t (m,), d (m, n_obstacles))`` in the plan's obstacle order, or None.

    Read from ``rollout.clearance_t``, ``rollout.clearance`` and ``rollout.obstacle_names`` (a
    :class:`cfpath.Rollout` has them); None if the rollout lacks them or names other obstacles.
    """
    t = getattr(rollout, "clearance_t", None)
    d = getattr(rollout, "clearance", None)
    names = getattr(rollout, "obstacle_names", None)
    if t is None or d is None or names is None:
        return None
    t, d = np.asarray(t, dtype=float), np.asarray(d, dtype=float)
    if t.ndim != 1 or len(t) < 2 or d.shape != (len(t), len(names)) or set(names) != set(plan.scene.names):
        return None
    order = [list(names).index(name) for name in plan.scene.names]
    return t, d[:, order]


def _far_list(far: list[tuple[str, float]]) -> str:
    listed = ", ".join(f"{name} ≥ {distance:.3g} m away" for name, distance in far[:4])
    return listed + (f" and {len(far) - 4} more" if len(far) > 4 else "")


def _bounds(plan: Plan) -> np.ndarray:
    """The certified lower bound per obstacle [m]: the certificate's, else the plan's overall bound for all."""
    n = len(plan.scene)
    certificate = plan.certificate
    if certificate is not None and np.shape(certificate.obstacle_lower_bound) == (n,):
        return np.asarray(certificate.obstacle_lower_bound, dtype=float)
    return np.full(n, plan.min_clearance)


def _y_range(curves: list[np.ndarray], levels: list[float], clearance: float) -> tuple[float, float]:
    """A y range that shows contact, d0, the bounds and the closest part of the curves, not the far excursions."""
    low = min([0.0, *levels] + [float(np.min(c)) for c in curves if c.size])
    closest = max(float(np.min(c)) for c in curves if c.size)
    high = max([*levels, 5.0 * clearance, 2.5 * closest])
    high = min(high, max(float(np.max(c)) for c in curves if c.size))
    high = max(high, *levels, 1.2 * clearance)
    pad = 0.06 * (high - low)
    return low - pad, high + pad


def clearance_figure(plan: Plan, rollout: RolloutLike | None = None) -> Figure:
    """The distance from the robot to each obstacle over time, with d0 and the certified bound.

    One panel per obstacle in the robot's workspace (the :data:`MAX_OBSTACLE_PANELS` nearest; the others are listed
    in the title, as are obstacles outside the workspace, see :mod:`.workspace`): the signed distance of the collision-free
    trajectory (blue), of the nominal trajectory without avoidance (grey dashed; below zero it collides), of the
    executed rollout if given and it carries clearance samples (orange), the clearance d0 (red dashed), the
    certified lower bound of the distance to that obstacle over the continuous trajectory (green dash-dot,
    ``plan.certificate.obstacle_lower_bound``; the plan's overall ``min_clearance`` without a certificate) and
    contact (black). Avoidance windows shaded. The y axis shows the range near the obstacle, where d0 matters.

    A moving obstacle is measured where it is at each time (:mod:`cfpath.planning.approach`); a certified bound that a
    measured distance falls below (a plan made against another prediction of the motion) is said not to hold.

    Args:
        plan: The plan.
        rollout: Optional simulated rollout (its ``clearance_t``, ``clearance``, ``obstacle_names``).

    Returns:
        The figure.
    """
    if rollout is not None:
        rollout = _check_rollout(rollout, plan.robot.nq)
    n_obstacles = len(plan.scene)
    if n_obstacles == 0:
        fig = _new_figure(9.0, 3.0)
        ax = fig.add_subplot()
        ax.text(0.5, 0.5, "no obstacles: nothing to clear", ha="center", va="center", transform=ax.transAxes)
        ax.set_axis_off()
        fig.suptitle(f"Clearance — {_mode_label(plan)}")
        return fig
    t = np.linspace(0.0, plan.duration, _SAMPLES)
    planned = planned_clearance(plan, t)
    nominal = planned_clearance(plan, t, nominal=True)
    executed = executed_clearance(plan, rollout) if rollout is not None else None
    bounds = _bounds(plan)
    near, far = split_obstacles(plan, workspace(plan.robot))
    near_names = {name for name, _ in near}
    inside = [o for o in np.argsort(planned.min(axis=0), kind="stable").tolist() if plan.scene.names[o] in near_names]
    shown = sorted(inside[:MAX_OBSTACLE_PANELS])
    if not shown:
        fig = _new_figure(9.0, 3.0)
        ax = fig.add_subplot()
        ax.text(0.5, 0.5, f"no obstacle within the robot's workspace ({_far_list(far)})", ha="center", va="center",
                transform=ax.transAxes, wrap=True)
        ax.set_axis_off()
        fig.suptitle(f"Clearance — {_mode_label(plan)}")
        return fig
    moving = {name for name, ob in zip(plan.scene.names, plan.scene.obstacles) if getattr(ob, "motion", None)}
    refuted = False
    ncols = 1 if len(shown) <= 3 else 2
    nrows = math.ceil(len(shown) / ncols)
    fig = _new_figure(9.5 if ncols == 1 else 13.0, 2.4 * nrows + 1.4)
    axes = fig.subplots(nrows, ncols, sharex=True, squeeze=False).ravel()
    for ax in axes[len(shown):]:
        ax.set_visible(False)
    for k, (ax, o) in enumerate(zip(axes, shown)):
        name = plan.scene.names[o]
        _shade_windows(ax, plan)
        curves = [planned[:, o], nominal[:, o]]
        ax.axhline(0.0, **CONTACT_STYLE)
        ax.axhline(plan.clearance, **CLEARANCE_STYLE)
        ax.axhline(bounds[o], **BOUND_STYLE)
        ax.plot(t, nominal[:, o], **NOMINAL_STYLE)
        ax.plot(t, planned[:, o], **PLANNED_STYLE)
        if executed is not None:
            ax.plot(executed[0], executed[1][:, o], **ROLLOUT_STYLE)
            curves.append(executed[1][:, o])
        ax.set_ylim(*_y_range(curves, [plan.clearance, float(bounds[o])], plan.clearance))
        ax.grid(True, alpha=0.3)
        ax.set_ylabel("distance [m]")
        j = int(np.argmin(planned[:, o]))
        certified = f"certified ≥ {bounds[o]:.4g} m"
        if contradicts(float(bounds[o]), float(planned[j, o])):
            certified = "certificate does not hold for this motion"
            refuted = True
        kind = " (moving)" if name in moving else ""
        title = f"{name}{kind}: planned min {planned[j, o]:.4g} m at {t[j]:.2f} s, {certified}"
        if executed is not None:
            title += f", executed min {float(np.min(executed[1][:, o])):.4g} m"
        ax.set_title(title, fontsize=9)
        if k >= len(shown) - ncols:
            ax.set_xlabel("time [s]")
            ax.tick_params(labelbottom=True)
    handles = [
        Line2D([], [], label="collision-free (planned)", **PLANNED_STYLE),
        Line2D([], [], label="nominal (no avoidance)", **NOMINAL_STYLE),
    ]
    if executed is not None:
        handles.append(Line2D([], [], label="simulated (CTC)", **ROLLOUT_STYLE))
    handles += [
        Line2D([], [], label=f"d₀ = {plan.clearance:.4g} m", **CLEARANCE_STYLE),
        Line2D([], [], label="certified lower bound" + (" (not for this motion)" if refuted else ""),
               **BOUND_STYLE),
        Line2D([], [], label="contact (d = 0)", **CONTACT_STYLE),
        *_window_handles(plan),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 4), fontsize=9, frameon=False)
    hidden = [plan.scene.names[o] for o in inside[MAX_OBSTACLE_PANELS:]]
    note = f"\nnot shown (farther): {', '.join(hidden[:6])}{' …' if len(hidden) > 6 else ''}" if hidden else ""
    if far:
        note += f"\noutside the robot's workspace: {_far_list(far)}"
    if has_motion(plan):
        note += "\nmoving obstacles: every distance is to the obstacle where it is at that time"
    fig.suptitle(f"Clearance to each obstacle — {_mode_label(plan)}{note}")
    return fig

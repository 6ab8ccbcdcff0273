"""Several runs side by side on shared scales (e.g. fixed vs optimised amplitude)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .common import (
    LIMIT_STYLE,
    LIMIT_ZOOM_OUT,
    NOMINAL_STYLE,
    PLANNED_STYLE,
    ROLLOUT_STYLE,
    TORQUE_LIMIT_ZOOM_OUT,
    CompareKind,
    RolloutLike,
    _check_rollout,
    _inverse_dynamics,
    _joint_label,
    _mode_label,
    _new_figure,
    _shade_windows,
    _time_grid,
    _units,
    _window_handles,
    limits_text,
    scale_axis,
    scale_floor,
)
from .joints import _joint_limits, _torques
from .path import draw_path_row
from .power import _cumulative, _nominal_energy, _power

if TYPE_CHECKING:
    from ..planning import Plan

__all__ = ["compare_figure"]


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
    """One row per run: the perspective view and the three orthographic views of :func:`path_figure`."""
    n = len(items)
    fig = _new_figure(15.0, 4.0 * n + 0.9)
    grid = fig.add_gridspec(n, 4, width_ratios=(1.2, 1.0, 1.0, 1.0))
    labels: dict[str, Any] = {}
    for row, (label, plan, rollout) in enumerate(items):
        for handle in draw_path_row(fig, grid, row, plan, rollout, label):
            labels.setdefault(handle.get_label(), handle)
    fig.legend(list(labels.values()), list(labels), loc="outside lower center", ncols=min(len(labels), 5),
               fontsize=9, frameon=False)
    return fig


def _compare_joints(items: list[tuple[str, Plan, RolloutLike | None]], kind: str) -> Figure:
    """One row per joint, one column per run; rows share their y scale, limits drawn where within reach."""
    n = len(items)
    nq = max(plan.robot.nq for _, plan, _ in items)
    fig = _new_figure(4.6 * n + 0.6, 1.9 * nq + 1.2)
    axes = fig.subplots(nq, n, sharex=True, sharey="row", squeeze=False)
    series = [_joint_series(plan, rollout, kind) for _, plan, rollout in items]
    references = []
    for _, plan, rollout in items:
        t_ref = _time_grid(plan, rollout)
        if kind == "torque":
            references.append((t_ref, _inverse_dynamics(plan, *plan.nominal(t_ref))))
        else:
            references.append((t_ref, plan.nominal(t_ref)[("position", "velocity", "acceleration").index(kind)]))
    columns = [v for (_, v) in series] + [r for (_, r) in references]
    floor = scale_floor([c[:, j] for c in columns for j in range(c.shape[1])])
    zoom = TORQUE_LIMIT_ZOOM_OUT if kind == "torque" else LIMIT_ZOOM_OUT
    unit = {"position": "rad", "velocity": "rad/s", "acceleration": "rad/s²", "torque": "N·m"}[kind]
    limits_drawn = False
    for c, (label, plan, rollout) in enumerate(items):
        t, values = series[c]
        t_ref, reference = references[c]
        lower, upper = _limits(plan, kind)
        style = ROLLOUT_STYLE if rollout is not None else PLANNED_STYLE
        for j in range(nq):
            ax = axes[j, c]
            if j >= plan.robot.nq:
                ax.set_visible(False)
                continue
            _shade_windows(ax, plan)
            ax.plot(t_ref, reference[:, j], **NOMINAL_STYLE)
            ax.plot(t, values[:, j], **style)
            row = [col[:, j] for col in columns if j < col.shape[1]]
            limits_drawn |= bool(scale_axis(ax, row, floor, lower[j], upper[j], zoom))
            ax.grid(True, alpha=0.3)
            if c == 0:
                ax.set_ylabel(_joint_label(plan, j, kind), fontsize=9)
                text = limits_text(lower[j], upper[j], _units(plan, kind)[j])
                ax.text(0.01, 0.96, f"{plan.robot.joint_names[j]}" + (f" ({text})" if text else ""),
                        transform=ax.transAxes, fontsize=7, va="top", color="#333333",
                        bbox={"facecolor": "white", "alpha": 0.7, "edgecolor": "none", "pad": 1.0})
            if j == 0:
                if kind == "position":
                    deviation = float(np.max(np.abs(plan.trajectory(t_ref)[0] - reference)))
                    summary = f"max |q − q_nominal| {deviation:.3g} {unit}"
                else:
                    summary = f"peak {float(np.max(np.abs(values))):.3g} {unit}"
                ax.set_title(f"{label} — {summary}\n{_mode_label(plan)}", fontsize=10)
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
        handles.append(Line2D([], [], label={"torque": "± effort limit", "velocity": "± velocity limit"}.get(
            kind, "joint limit"), **LIMIT_STYLE))
    handles += _window_handles(first_plan)
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 1 + n), frameon=False)
    return fig


def _limits(plan: Plan, kind: str) -> tuple[np.ndarray, np.ndarray]:
    if kind == "torque":
        e = np.asarray(plan.robot.effort_limit, dtype=float)
        e = np.where(np.isfinite(e) & (e > 0.0), e, np.inf)
        return -e, e
    return _joint_limits(plan, kind)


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
        total_label = r"total $\sum_j |P_j|$" if kind == "power" else "total"
        ax.plot(t, total, color="black", linewidth=1.8 if kind == "power" else 2.2, label=total_label)
        if kind == "energy":
            t_nom, e_nom = _nominal_energy(plan, float(t[-1]), False)
            ax.plot(t_nom, e_nom, label="nominal total", **NOMINAL_STYLE)
            summary = f"total {total[-1]:#.3g} J (nominal {e_nom[-1]:#.3g} J)"
        else:
            summary = f"peak total {float(np.max(total)):.3g} W"
        ax.set_title(f"{label} — {summary}\n{_mode_label(plan)}", fontsize=10)
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
        if c == 0:
            ax.set_ylabel(r"power $P_j = \tau_j \dot q_j$ [W]" if kind == "power"
                          else r"energy consumed $\int |P_j|\,dt$ [J]")
            handles, _ = ax.get_legend_handles_labels()
            handles += _window_handles(plan)
            fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 5), fontsize=8,
                       frameon=False)  # under the axes, not over the curves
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



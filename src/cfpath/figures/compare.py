"""Several runs side by side on shared scales (e.g. fixed vs optimised amplitude)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .common import (
    LIMIT_STYLE,
    NOMINAL_STYLE,
    PLANNED_STYLE,
    ROLLOUT_STYLE,
    CompareKind,
    RolloutLike,
    _check_rollout,
    _inverse_dynamics,
    _joint_label,
    _mode_label,
    _new_figure,
    _shade_windows,
    _time_grid,
    _window_handles,
)
from .joints import _torques
from .path import draw_path_row
from .power import _cumulative, _nominal_energy, _power

if TYPE_CHECKING:
    from ..planner import Plan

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



"""Distance over time of several rollouts around moving obstacles (e.g. a static plan vs a replanned rollout).

Each curve is a rollout's *executed* clearance: the minimum over the obstacles of the signed distance from the
simulated arm to each obstacle where it truly is at that time (``rollout.clearance_t``, ``rollout.clearance``, as
:func:`cfpath.simulate` measures it), with d0 dashed and contact (0 m) drawn; below contact the arm is inside the
obstacle. This module only reads the rollouts.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .common import LIMIT_STYLE, _new_figure

__all__ = ["RUN_COLORS", "distance_over_time_figure", "save_distance_over_time"]

#: Colours of the runs, in order (static first, then replanned, ...).
RUN_COLORS = ("#ff7f0e", "#1f77b4", "#2ca02c", "#9467bd", "#8c564b")
CONTACT_STYLE: dict[str, Any] = {"color": "black", "linestyle": "-", "linewidth": 0.8}


def _executed(rollout: Any, label: str) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(getattr(rollout, "clearance_t", np.zeros(0)), dtype=float)
    d = np.asarray(getattr(rollout, "clearance", np.zeros((0, 0))), dtype=float)
    if t.ndim != 1 or len(t) < 2 or d.ndim != 2 or d.shape[0] != len(t) or d.shape[1] == 0:
        raise ValueError(f"run {label!r}: the rollout has no executed clearance (simulate it with obstacles)")
    return t, d.min(axis=1)


def distance_over_time_figure(runs: Mapping[str, Any], clearance: float, *, title: str | None = None) -> Figure:
    """The executed minimum distance over time of each run, with d0 and contact.

    Args:
        runs: Label → rollout (a :class:`cfpath.Rollout` measured against the obstacles: ``clearance_t (m,)`` [s],
            ``clearance (m, n_obstacles)`` [m]).
        clearance: d0 [m], drawn dashed.
        title: The figure's title.

    Raises:
        ValueError: No run, or a run without executed clearance.
    """
    if not runs:
        raise ValueError("distance_over_time_figure needs at least one run")
    fig = _new_figure(8.0, 4.2)
    ax = fig.add_subplot(1, 1, 1)
    lowest = clearance
    for k, (label, rollout) in enumerate(runs.items()):
        t, d = _executed(rollout, label)
        i = int(np.argmin(d))
        color = RUN_COLORS[k % len(RUN_COLORS)]
        ax.plot(t, d, color=color, linewidth=1.6, label=f"{label}: min {1e3 * d[i]:.1f} mm at {t[i]:.2f} s")
        ax.plot([t[i]], [d[i]], "o", color=color, markersize=4)
        lowest = min(lowest, float(d[i]))
    ax.axhline(clearance, label=f"d0 = {1e3 * clearance:.0f} mm", **LIMIT_STYLE)
    ax.axhline(0.0, label="contact", **CONTACT_STYLE)
    if lowest < 0.0:
        ax.axhspan(min(ax.get_ylim()[0], 1.1 * lowest), 0.0, color="#d62728", alpha=0.08, linewidth=0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("minimum distance to the obstacles [m]")
    ax.set_title(title or "executed distance to the moving obstacles")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return fig


def save_distance_over_time(runs: Mapping[str, Any], clearance: float, path: str | os.PathLike[str], *,
                            title: str | None = None, dpi: int = 130) -> Path:
    """Write :func:`distance_over_time_figure` as a PNG file (parent folders created) and return its path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig = distance_over_time_figure(runs, clearance, title=title)
    fig.savefig(out, dpi=dpi)
    fig.clear()
    return out

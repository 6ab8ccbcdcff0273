"""Writing the standard figure sets as PNG files."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from matplotlib.figure import Figure

from .clearance import clearance_figure
from .common import CompareKind, RolloutLike
from .compare import compare_figure
from .joints import joint_figure, torque_figure, tracking_figure
from .path import path_figure
from .power import power_figure

if TYPE_CHECKING:
    from ..planning import Plan

__all__ = ["save_comparison", "save_figures"]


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
    ``acceleration.png`` (Fig. 3–5/9), ``torque.png`` (Fig. 7–8), ``power.png`` (Fig. 10–11), with obstacles
    ``clearance.png`` (distance to each obstacle over time, d0, certified bound) and, with a rollout,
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
    if len(plan.scene):
        makers["clearance"] = lambda: clearance_figure(plan, rollout)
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

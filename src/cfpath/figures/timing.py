"""Energy, peak power and peak torque of a plan's path against its duration (``duration="min-energy"``, issue 16).

The paper compares energy and peak power between trajectories (Fig. 10–11); with a uniform time scaling the same
certified path can be run in any duration, and :class:`cfpath.planning.duration.EnergyCurve` holds those measures of
its computed-torque reference on a grid of durations. :func:`energy_figure` draws them, with the chosen duration.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..planning.duration import EnergyCurve

__all__ = ["energy_figure", "save_energy_figure"]


def energy_figure(curve: EnergyCurve) -> Figure:
    """Three panels against the duration T [s]: energy [J], peak total power [W], peak |τ| [N·m]; a dashed line
    marks ``curve.chosen``."""
    fig = Figure(figsize=(6.0, 6.5), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 1, sharex=True)
    for ax, values, label in zip(axes, (curve.energy, curve.peak_power, curve.peak_torque),
                                 ("energy [J]", "peak power [W]", "peak |τ| [N·m]")):
        ax.plot(curve.durations, values, color="C0")
        ax.axvline(curve.chosen, color="C3", linestyle="--", linewidth=1.0)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].set_title(f"the same path at other durations (chosen T = {curve.chosen:.3g} s)")
    axes[-1].set_xlabel("duration T [s]")
    return fig


def save_energy_figure(curve: EnergyCurve, path: str | Path, dpi: int = 120) -> Path:
    """:func:`energy_figure` saved as a PNG at ``path``; returns the path."""
    path = Path(path)
    fig = energy_figure(curve)
    fig.savefig(path, dpi=dpi)
    fig.clear()
    return path

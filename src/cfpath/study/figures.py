"""Summary figures of a sweep, on the Agg canvas (no pyplot, no window): distributions of the executed clearance and
energy, and the success rate against each varied parameter."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .spec import PARAMETERS

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd  # type: ignore[import-untyped]

__all__ = ["clearance_figure", "energy_figure", "save_sweep_figures", "success_figure"]

_HELD, _BELOW = "tab:green", "tab:red"


def _figure(height: float = 3.6) -> Figure:
    fig = Figure(figsize=(6.4, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _d0_lines(ax, frame: pd.DataFrame, vertical: bool) -> None:
    for k, d0 in enumerate(sorted(frame["d0_m"].dropna().unique())):
        line = ax.axvline if vertical else ax.axhline
        line(d0, color="k", ls="--", lw=1, label="requested d0" if k == 0 else None)


def _split(frame: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    ok = frame[frame["status"] == "ok"]
    held = ok["success"].fillna(False).astype(bool)
    return ok[held], ok[~held]


def clearance_figure(frame: pd.DataFrame, summary: dict[str, Any]) -> Figure:
    """Histogram of the executed clearance [m] of the simulated variants, d0 marked."""
    fig = _figure()
    ax = fig.add_subplot()
    held, below = _split(frame)
    values = [held["executed_clearance_m"].to_numpy(float), below["executed_clearance_m"].to_numpy(float)]
    finite = np.concatenate(values)
    finite = finite[np.isfinite(finite)]
    if finite.size:
        bins = np.histogram_bin_edges(finite, bins=min(40, max(5, finite.size // 5))).tolist()
        ax.hist([v[np.isfinite(v)] for v in values], bins=bins, stacked=True, color=[_HELD, _BELOW],
                label=["held >= d0", "below d0"])
    _d0_lines(ax, frame, vertical=True)
    rate = summary["success"]
    lo, hi = rate["wilson95"]
    ax.set_title(f"executed clearance: {rate['successes']}/{rate['n']} variants succeed "
                 f"({100 * rate['rate']:.1f} %, 95 % CI {100 * lo:.1f}–{100 * hi:.1f} %)" if rate["n"] else
                 "executed clearance", fontsize=9)
    ax.set_xlabel("executed minimum clearance [m]")
    ax.set_ylabel("variants")
    ax.legend(fontsize=8)
    return fig


def energy_figure(frame: pd.DataFrame) -> Figure:
    """Histogram of the energy [J] of the simulated variants, split by whether the clearance held."""
    fig = _figure()
    ax = fig.add_subplot()
    held, below = _split(frame)
    values = [held["energy_j"].to_numpy(float), below["energy_j"].to_numpy(float)]
    both = np.concatenate(values)
    if both.size:
        bins = np.histogram_bin_edges(both, bins=min(40, max(5, both.size // 5))).tolist()
        ax.hist(values, bins=bins, stacked=True, color=[_HELD, _BELOW], label=["clearance held", "below d0"])
        ax.axvline(float(np.median(both)), color="k", lw=1, label=f"median {np.median(both):.4g} J")
    ax.set_title("energy  ∫ Σ|τ θ̇| dt  of the simulated variants", fontsize=9)
    ax.set_xlabel("energy [J]")
    ax.set_ylabel("variants")
    ax.legend(fontsize=8)
    return fig


def success_figure(frame: pd.DataFrame, parameter: str, groups: list[dict[str, Any]]) -> Figure:
    """Success rate (with Wilson 95 % intervals) per group of ``parameter`` above; executed clearance below."""
    fig = _figure(5.2)
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=[1, 1.3])
    centres = [g["value"] if "value" in g else 0.5 * (g["low"] + g["high"]) for g in groups]
    rates = np.array([g["rate"] for g in groups], dtype=float)
    lo = np.array([g["wilson95"][0] for g in groups], dtype=float)
    hi = np.array([g["wilson95"][1] for g in groups], dtype=float)
    top.errorbar(centres, 100 * rates, yerr=100 * np.vstack([rates - lo, hi - rates]), fmt="o-", capsize=3)
    for g in groups:
        if "low" in g:
            top.plot([g["low"], g["high"]], [100 * g["rate"]] * 2, color="tab:blue", lw=4, alpha=0.25)
    top.set_ylim(-5, 105)
    top.set_ylabel("success [%]")
    top.set_title(f"success rate against {parameter} (bars: 95 % Wilson interval)", fontsize=9)
    held, below = _split(frame)
    relative = frame["d0_m"].nunique() > 1  # several d0: plot the margin over each variant's own d0
    for part, color, label in ((held, _HELD, "held >= d0"), (below, _BELOW, "below d0")):
        y = part["executed_clearance_m"] - (part["d0_m"] if relative else 0.0)
        bottom.scatter(part[parameter], y, s=6, color=color, label=label, alpha=0.7)
    if relative:
        bottom.axhline(0.0, color="k", ls="--", lw=1, label="requested d0")
    else:
        _d0_lines(bottom, frame, vertical=False)
    unit = PARAMETERS.get(parameter, ("",))[0]
    bottom.set_xlabel(f"{parameter} [{unit}]" if unit else parameter)
    bottom.set_ylabel("executed clearance − d0 [m]" if relative else "executed clearance [m]")
    bottom.legend(fontsize=8)
    return fig


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def save_sweep_figures(frame: pd.DataFrame, summary: dict[str, Any], folder: Path, dpi: int = 120) -> list[Path]:
    """Write ``sweep_clearance.png``, ``sweep_energy.png`` and ``sweep_success_<parameter>.png``; return the paths."""
    folder = Path(folder)
    figures = {"sweep_clearance.png": clearance_figure(frame, summary), "sweep_energy.png": energy_figure(frame)}
    for parameter, groups in summary["by_parameter"].items():
        if groups and not all(math.isnan(g["rate"]) for g in groups):
            figures[f"sweep_success_{_slug(parameter)}.png"] = success_figure(frame, parameter, groups)
    paths = []
    for name, fig in figures.items():
        fig.savefig(folder / name, dpi=dpi)
        paths.append(folder / name)
    return paths

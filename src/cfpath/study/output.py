"""A sweep's outputs: the table (Parquet and CSV), ``summary.json`` and the summary figures.

:func:`summarize` condenses the table: counts per status, the success rate (``status == "ok"`` and executed
clearance >= d0) with its Wilson 95 % interval, distributions of the executed clearance, energy, peak torque and
power, and the success rate against each varied parameter (per grid value, or in equal-count bins of a drawn one).
:func:`write_sweep` writes everything into an existing folder; the CLI wraps it in a temporary folder renamed into
place, so that an interrupted sweep leaves no partial output.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .spec import Study

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd  # type: ignore[import-untyped]

__all__ = ["SUCCESS_DEFINITION", "parameter_groups", "summarize", "wilson_interval", "write_sweep"]

SUCCESS_DEFINITION = "planned and simulated (status ok) and the executed clearance stayed >= the requested d0"
_BINS = 10
_QUANTILES = {"min": 0.0, "p01": 0.01, "p05": 0.05, "p25": 0.25, "median": 0.5, "p75": 0.75, "p95": 0.95, "max": 1.0}


def _jsonable(value: Any) -> Any:
    """Plain JSON types; non-finite numbers become ``None``."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default); ``(nan, nan)`` for ``n = 0``."""
    if n == 0:
        return math.nan, math.nan
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def _rate(success: pd.Series) -> dict[str, Any]:
    n = int(success.size)
    k = int(success.fillna(False).astype(bool).sum())
    return {"n": n, "successes": k, "rate": k / n if n else math.nan, "wilson95": list(wilson_interval(k, n))}


def _distribution(values: pd.Series) -> dict[str, Any]:
    x = values.dropna().to_numpy(dtype=float)
    if x.size == 0:
        return {"n": 0}
    out: dict[str, Any] = {"n": int(x.size), "mean": float(np.mean(x)), "std": float(np.std(x))}
    out.update({k: float(np.quantile(x, q)) for k, q in _QUANTILES.items()})
    return out


def parameter_groups(frame: pd.DataFrame, parameter: str, grid: bool) -> list[dict[str, Any]]:
    """Success rate per value of a grid parameter, or per equal-count bin (at most 10) of a drawn one.

    Each group: ``value`` (grid) or ``low``/``high`` (bin edges, in the parameter's unit), ``n``, ``successes``,
    ``rate``, ``wilson95``, and the median executed clearance [m] and mean energy [J] of its ``ok`` variants.
    """
    import pandas as pd

    if grid:
        keys = frame[parameter]
    else:
        bins = min(_BINS, max(1, frame[parameter].nunique()))
        keys = pd.qcut(frame[parameter], bins, duplicates="drop") if bins > 1 else frame[parameter]
    groups = []
    for key, part in frame.groupby(keys, observed=True, sort=True):
        group: dict[str, Any] = {"value": float(key)} if grid or not isinstance(key, pd.Interval) else {
            "low": float(part[parameter].min()), "high": float(part[parameter].max())}
        group.update(_rate(part["success"]))
        ok = part[part["status"] == "ok"]
        group["executed_clearance_median_m"] = float(ok["executed_clearance_m"].median()) if len(ok) else math.nan
        group["energy_mean_j"] = float(ok["energy_j"].mean()) if len(ok) else math.nan
        groups.append(group)
    return groups


def summarize(frame: pd.DataFrame, study: Study) -> dict[str, Any]:
    """The JSON-ready summary of a sweep's table (see the module docstring)."""
    ok = frame[frame["status"] == "ok"]
    failed = frame[frame["status"] == "planning_failed"]
    summary: dict[str, Any] = {
        "study": study.describe(),
        "variants": len(frame),
        "status": {k: int(v) for k, v in frame["status"].value_counts().sort_index().items()},
        "success_definition": SUCCESS_DEFINITION,
        "success": _rate(frame["success"]),
        "clearance_held_when_simulated": _rate(ok["success"]),
        "failed_constraints": {str(k): int(v) for k, v in failed["failed_constraint"].value_counts().items()},
        "certified_clearance_m": _distribution(frame["certified_clearance_m"]),
        "executed_clearance_m": _distribution(ok["executed_clearance_m"]),
        "executed_minus_d0_m": _distribution(ok["executed_clearance_m"] - ok["d0_m"]),
        "energy_j": _distribution(ok["energy_j"]),
        "peak_torque_nm": _distribution(ok["peak_torque_nm"]),
        "peak_power_w": _distribution(ok["peak_power_w"]),
        "tracking_error_max_rad": _distribution(ok["tracking_error_max_rad"]),
        "saturated": int(ok["saturated"].fillna(False).astype(bool).sum()),
        "by_parameter": {p: parameter_groups(frame, p, p in study.grid) for p in study.parameters},
    }
    if len(study.grid) > 1:
        summary["by_grid_point"] = [{**point, **_rate(frame.loc[frame["grid_point"] == g, "success"])}
                                    for g, point in enumerate(study.grid_points)]
    return summary


def write_sweep(frame: pd.DataFrame, study: Study, folder: Path, *, run: dict[str, Any] | None = None) -> list[Path]:
    """Write ``variants.parquet``, ``variants.csv``, ``summary.json`` and ``sweep_*.png`` into ``folder``.

    Args:
        frame: The sweep's table.
        study: Its study.
        folder: An existing folder.
        run: Extra facts for ``summary.json`` under ``"run"`` (workers, wall time, throughput).

    Returns:
        The paths written.
    """
    from . import figures

    folder = Path(folder)
    table = frame.copy()
    table.attrs = {}
    paths = [folder / "variants.parquet", folder / "variants.csv", folder / "summary.json"]
    table.to_parquet(paths[0], engine="pyarrow", index=False)
    table.to_csv(paths[1], index=False)
    summary = summarize(frame, study)
    if run is not None:
        summary["run"] = run
    paths[2].write_text(json.dumps(_jsonable(summary), indent=2, allow_nan=False) + "\n")
    paths += figures.save_sweep_figures(frame, summary, folder)
    return paths

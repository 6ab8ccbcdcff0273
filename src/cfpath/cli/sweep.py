"""``cfpath sweep STUDY.toml``: every variant of a study planned and simulated on Dask; table, summary and figures.

Exit codes: 0 every variant has a result row (planning failures and divergences are results), 1 some tasks still
raised after their retries (their rows have ``status = "error"``; the output is written all the same), 2 invalid
input, 130 interrupted (nothing written). Nothing in the library imports this module.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path
from typing import Any

from ..errors import CfpathError

__all__ = ["add_parser", "run"]

_FAILED = ("planning_failed", "diverged", "invalid")


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register the ``sweep`` subcommand on the ``cfpath`` parser's subparsers."""
    p = subparsers.add_parser(
        "sweep", help="Monte-Carlo draws and parameter grids over a scenario, on Dask: table, summary.json, figures",
        description="Plan and simulate every variant of a study file on a local Dask cluster (default) or an "
                    "existing one; write variants.parquet, variants.csv, summary.json and sweep_*.png.")
    p.add_argument("study", help="study file (TOML): base scenario, [vary.*] draws, [grid]")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="worker processes of the local cluster (default: the CPU count)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--out", help="output folder (default: ./<study>-out)")
    p.add_argument("--retries", type=int, default=2, help="runs again a task that raised or lost its worker (default 2)")
    p.set_defaults(func=run)
    return p


def _dashboard(client: Any, local: bool) -> str | None:
    """The dashboard's address; a local cluster serves it only with bokeh installed."""
    if local and importlib.util.find_spec("bokeh") is None:
        return None
    return client.dashboard_link if "dashboard" in client.scheduler_info().get("services", {}) else None


class _Progress:
    """A tqdm bar on stderr: variants done, failures (no plan, diverged, invalid), task errors, ETA."""

    def __init__(self, total: int) -> None:
        from tqdm import tqdm  # type: ignore[import-untyped]

        self.counts = {"held": 0, "failed": 0, "errors": 0}
        self.bar = tqdm(total=total, unit="variant", file=sys.stderr, dynamic_ncols=True, mininterval=0.5,
                        desc="cfpath sweep")

    def __call__(self, row: dict[str, Any]) -> None:
        self.counts["held"] += bool(row["success"])
        self.counts["failed"] += row["status"] in _FAILED
        self.counts["errors"] += row["status"] == "error"
        self.bar.set_postfix(self.counts, refresh=False)
        self.bar.update(1)

    def close(self) -> None:
        self.bar.close()


def _report(summary: dict[str, Any]) -> list[str]:
    rate = summary["success"]
    lines = [f"success (executed clearance >= d0): {rate['successes']}/{rate['n']} = {100 * rate['rate']:.1f} % "
             f"(95 % CI {100 * rate['wilson95'][0]:.1f}–{100 * rate['wilson95'][1]:.1f} %)" if rate["n"] else
             "no variants"]
    lines.append("status: " + ", ".join(f"{k} {v}" for k, v in summary["status"].items()))
    for key, label, unit in (("executed_clearance_m", "executed clearance", "m"), ("energy_j", "energy", "J"),
                             ("peak_torque_nm", "peak torque", "N·m"), ("peak_power_w", "peak power", "W")):
        d = summary[key]
        if d["n"]:
            lines.append(f"{label} [{unit}]: min {d['min']:.4g}, p05 {d['p05']:.4g}, median {d['median']:.4g}, "
                         f"p95 {d['p95']:.4g}, max {d['max']:.4g}, mean {d['mean']:.4g} ± {d['std']:.3g}")
    return lines


def run(args: argparse.Namespace) -> int:
    """Run ``cfpath sweep``; see the module docstring for the exit codes."""
    from ..io._output import OutputFolder
    from ..study import execute, load_study, summarize, variant_parameters, write_sweep
    from .commands import _progress

    if args.retries is not None and args.retries < 0:
        raise CfpathError(f"--retries {args.retries}: must be >= 0")
    study = load_study(args.study)
    n = len(variant_parameters(study))  # draws are checked before any worker starts
    grid = " × ".join(str(len(v)) for v in study.grid.values())
    _progress(f"{args.study}: {n} variants ({grid + ' grid points × ' if grid else ''}{study.count} draws) of "
              f"{study.scenario_source}")
    out = Path(args.out) if args.out else Path(Path(args.study).stem + "-out")
    protect = [Path(args.study)] + ([study.scenario_source] if study.scenario_source is not None else [])
    with OutputFolder(out, protect=protect) as tmp:  # crash-safe, like cfpath plan
        cluster = execute.connect(args.scheduler) if args.scheduler else execute.local_cluster(args.workers)
        t_start = time.perf_counter()
        with cluster as client:
            workers = len(client.scheduler_info().get("workers", {}))
            link = _dashboard(client, local=not args.scheduler)
            where = f"Dask scheduler {client.scheduler.address}" if args.scheduler else "local Dask cluster"
            _progress(f"{where}: {workers} workers; dashboard: "
                      f"{link or 'not served (install bokeh>=3.1 for it)'}")
            t0 = time.perf_counter()
            progress = _Progress(n)
            try:
                frame = execute.sweep(study, client, retries=args.retries, on_result=progress)
            finally:
                progress.close()
            wall = time.perf_counter() - t0
        info = {"workers": workers, "scheduler": args.scheduler, "wall_time_s": wall,
                "startup_time_s": t0 - t_start, "variants_per_s": n / wall if wall > 0 else None,
                "retries": args.retries}
        _progress(f"{n} variants in {wall:.1f} s ({n / wall:.2f} variants/s on {workers} workers); writing the table, "
                  "summary.json and figures")
        write_sweep(frame, study, tmp, run=info)
        summary = summarize(frame, study)
    print("\n".join(_report(summary)))
    print(f"wrote {out.resolve()}: variants.parquet, variants.csv, summary.json, sweep_*.png")
    errors = summary["status"].get("error", 0)
    if errors:
        first = frame.loc[frame["status"] == "error", "message"].iloc[0]
        _progress(f"error: {errors} variants still failed after {args.retries} retries (status error); first: {first}")
        return 1
    return 0

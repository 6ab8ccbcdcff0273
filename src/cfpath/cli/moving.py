"""``cfpath demo --moving``: a sphere crossing the arm's path at 0.2 m/s, the static plan vs the replanned rollout.

Writes into ``--out`` (default ``./cfpath-demo-moving``), through the same crash-safe output folder as every command
(:mod:`cfpath.io._output`): ``static/`` and ``replanned/`` (each ``trajectory.csv``, ``rollout.csv``, ``report.json``,
figures and ``scene.html``, whose replay animates the sphere), ``distance.png`` (executed distance over time, both runs,
d0), ``report.json`` (the table, the replanner's counts and times, the scenario) and ``summary.txt``. In
``replanned/``, ``trajectory.csv`` is the initial (static) plan; the reference the arm tracked, spliced from every
replan, is the rollout's ``q_des``/``qd_des`` columns. Nothing in the library imports this module.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, cast

from ..io._output import OutputFolder

if TYPE_CHECKING:
    from ..replan import ReplanReport

__all__ = ["DEFAULT_OUT", "moving_rows", "run"]

DEFAULT_OUT = "cfpath-demo-moving"


def moving_rows(demo) -> list[dict]:
    """The table of :func:`cfpath.cli.demo.moving_demo`'s two runs: executed minimum distance, clear or not, replans
    and periods held without one (None for the static run)."""
    d0 = demo.static.clearance
    rows = []
    for label, rollout in (("static", demo.static_rollout), ("replanned", demo.replanned_rollout)):
        m, report = rollout.metrics, rollout.replan
        rows.append({
            "run": label,
            "executed min [m]": m.min_clearance,
            "at t [s]": m.min_clearance_time,
            "d0 [m]": d0,
            "result": "clear" if m.min_clearance >= d0 else ("collides" if m.min_clearance < 0.0 else "below d0"),
            "replans": report.replans if report is not None else None,
            "held": report.held if report is not None else None,
            "failures": report.failures if report is not None else None,
            "stops": report.stops if report is not None else None,
            # every period's time (a held one is a cheap check), and the slowest period that ran a plan
            "period p50 [ms]": 1e3 * report.replan_time(50) if report is not None else None,
            "period p99 [ms]": 1e3 * report.replan_time(99) if report is not None else None,
            "plan max [ms]": 1e3 * report.replan_time(100, planned=True) if report is not None else None,
            "energy [J]": m.energy,
            "max error [rad]": m.tracking_error_max,
        })
    return rows


def run(args: argparse.Namespace) -> int:
    """The ``demo --moving`` command (called by :func:`cfpath.cli.commands._demo`)."""
    from ..figures.moving import save_distance_over_time
    from ..io.report import write_json
    from ..io.scenario import parse_scenario
    from .commands import _check_csv_rate, _format_rows, _load_planner_dependencies, _progress, _save, _written
    from .demo import MOVING_SCENARIO, moving_demo

    _load_planner_dependencies()
    scenario = parse_scenario(MOVING_SCENARIO)
    _check_csv_rate(args, scenario.dt)
    out = Path(args.out if args.out is not None else DEFAULT_OUT)
    with OutputFolder(out) as tmp:
        _progress(f"moving: planning against the sphere frozen at t = 0, then simulating it as it is and replanned "
                  f"({scenario.duration} s at dt = {scenario.dt:g} s)")
        demo = moving_demo(scenario)
        rows = moving_rows(demo)
        table = _format_rows([{k: "-" if v is None else v for k, v in row.items()} for row in rows])
        print(table)
        ratio = demo.replanned_rollout.metrics.energy / demo.static_rollout.metrics.energy
        line = f"replanned / static: energy {ratio:.3f}"
        print(line, flush=True)
        for label, rollout in (("static", demo.static_rollout), ("replanned", demo.replanned_rollout)):
            _progress(f"{label}: writing {_written(args)}")
            _save(_Run(demo.static, rollout), tmp / label, args, f"cfpath demo --moving — {label}")
        if not args.no_figures:
            _progress("writing distance.png (executed distance over time, static vs replanned)")
            save_distance_over_time({"static": demo.static_rollout, "replanned": demo.replanned_rollout},
                                    demo.static.clearance, tmp / "distance.png",
                                    title="a sphere crossing at 0.2 m/s: static plan vs replanned every "
                                          f"{1e3 * demo.replanner.period:.0f} ms")
        report = cast("ReplanReport", demo.replanned_rollout.replan)
        events = [{"t": e.t, "outcome": e.outcome, "wall_time": e.wall_time, "detail": e.detail}
                  for e in report.events]
        write_json(tmp / "report.json", {"runs": rows, "replanned_over_static": {"energy": ratio},
                                         "replan_events": events, "scenario": MOVING_SCENARIO})
        (tmp / "summary.txt").write_text(table + "\n" + line + "\n")
    extra = "; distance.png" if not args.no_figures else ""
    _progress(f"wrote {out.resolve()}: static/ and replanned/ ({_written(args)}){extra}; report.json, summary.txt")
    return 0


class _Run:
    """What :func:`cfpath.cli.commands._save` reads from a run: its plan and rollout."""

    def __init__(self, plan, rollout) -> None:
        self.plan, self.rollout = plan, rollout

"""The ``cfpath`` command line: demo, plan, view, info. Nothing in the library imports this module.

Exit codes: 0 success, 2 invalid input or no admissible plan (one line on stderr: which field or constraint, what
value, why), 130 interrupted.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from .errors import CfpathError, ScenarioError


def _progress(message: str) -> None:
    print(f"cfpath: {message}", file=sys.stderr, flush=True)


_MARKER = ".cfpath-output"


def _check_replaceable(out: Path, protect: list[Path]) -> None:
    """Refuse to replace a folder cfpath did not write, the working folder, or a folder holding an input."""
    cwd = Path.cwd().resolve()
    if out == cwd or out in cwd.parents:
        raise CfpathError(f"--out {out}: refusing to replace the current folder or one of its parents")
    for path in protect:
        if out == path or out in path.parents:
            raise CfpathError(f"--out {out}: refusing to replace a folder that holds the input {path}")
    if out.exists():
        if not out.is_dir():
            raise CfpathError(f"--out {out}: exists and is not a folder")
        if any(out.iterdir()) and not (out / _MARKER).exists():
            raise CfpathError(
                f"--out {out}: exists, is not empty and was not written by cfpath (no {_MARKER} in it); "
                "choose another folder or remove it"
            )


@contextlib.contextmanager
def _atomic_output(out: Path, protect: list[Path] | None = None) -> Iterator[Path]:
    """A temporary folder next to ``out``, moved into place only if the block succeeds (else removed).

    An existing ``out`` is replaced only if it is empty or an earlier cfpath output (it has the marker file).
    """
    out = out.expanduser().resolve()
    _check_replaceable(out, [p.expanduser().resolve() for p in (protect or [])])
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o777 & ~umask)  # mkdtemp makes it private; the result is an ordinary folder
    try:
        yield tmp
        (tmp / _MARKER).write_text("written by cfpath; the next run with this --out may replace this folder\n")
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    if out.exists():
        old = out.with_name(f".{out.name}.old-{os.getpid()}")
        out.rename(old)
    tmp.rename(out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _warn_about(label: str, run) -> None:
    """What a user must not miss: saturation, limits left, executed clearance below the requested one."""
    m = run.rollout.metrics
    if m.saturated:
        joints = [run.plant.joint_names[j] for j in np.flatnonzero(m.saturation_steps)]
        _progress(f"warning: {label}: torque saturated at the effort limits from t = {m.saturation_time:.3f} s "
                  f"({', '.join(joints)}); tracking error up to {m.tracking_error_max:.3g} rad")
    if m.position_limit_violation > 0.0:
        _progress(f"warning: {label}: the simulated arm left its joint limits by up to {m.position_limit_violation:.3g} rad")
    if m.min_clearance is not None and m.min_clearance < run.plan.clearance:
        _progress(f"warning: {label}: executed clearance {m.min_clearance:.4g} m at t = {m.min_clearance_time:.3f} s "
                  f"({m.min_clearance_obstacle}) is below the planned clearance {run.plan.clearance:.4g} m")


def _load(path: str):
    from .scenario import load_scenario

    try:
        scenario = load_scenario(path)
        robot = scenario.load_robot()
    except ScenarioError as exc:
        if exc.field == str(path):
            raise
        raise ScenarioError(f"{path}: {exc.field}", str(exc).split(": ", 1)[1]) from exc
    return scenario, robot


def _write_run(run, out: Path, title: str) -> None:
    """trajectory.csv, rollout.csv, report.json, the figures and scene.html of one run."""
    from . import figures, viz
    from .report import plan_report, rollout_report, rollout_table, trajectory_table, write_csv, write_json

    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "trajectory.csv", *trajectory_table(run.plan, run.scenario.dt))
    write_csv(out / "rollout.csv", *rollout_table(run.rollout))
    write_json(out / "report.json", {"plan": plan_report(run.plan), "rollout": rollout_report(run.rollout)})
    figures.save_figures(run.plan, run.rollout, out)
    viz.write_scene_html(run.plan, out / "scene.html", q_path=run.rollout.q, times=run.rollout.t, title=title)


def _summary_rows(runs: dict) -> list[dict]:
    rows = []
    for label, run in runs.items():
        m = run.rollout.metrics
        rows.append(
            {
                "run": label,
                "mode": run.plan.mode,
                "plan [ms]": 1e3 * run.plan.planning_time,
                "certified >= [m]": run.plan.min_clearance,
                "sampled [m]": min(run.plan.obstacle_clearance.values(), default=float("inf")),
                "executed [m]": m.min_clearance if m.min_clearance is not None else float("nan"),
                "energy [J]": m.energy,
                "peak |tau| [N·m]": float(np.max(m.peak_torque)),
                "peak power [W]": m.peak_total_power,
                "max error [rad]": m.tracking_error_max,
                "saturated": "yes" if m.saturated else "no",
            }
        )
    return rows


def _format_rows(rows: list[dict]) -> str:
    keys = list(rows[0])
    cells = [[f"{r[k]:.4g}" if isinstance(r[k], float) else str(r[k]) for k in keys] for r in rows]
    widths = [max(len(k), *(len(c[i]) for c in cells)) for i, k in enumerate(keys)]
    lines = ["  ".join(k.ljust(w) for k, w in zip(keys, widths))]
    lines += ["  ".join(c.ljust(w) for c, w in zip(row, widths)) for row in cells]
    return "\n".join(lines)


def _load_planner_dependencies() -> None:
    """Import what the planner loads on first use (scipy.optimize, ~0.3 s), so that the planning times the
    commands print are planning, not a one-off import."""
    importlib.import_module("scipy.optimize")


def _demo(args: argparse.Namespace) -> int:
    from . import figures
    from .demo import DEMO_SCENARIOS, demo_scenarios
    from .pipeline import run
    from .report import write_json

    _load_planner_dependencies()

    scenarios = demo_scenarios()
    out = Path(args.out)
    runs = {}
    with _atomic_output(out) as tmp:
        for label, scenario in scenarios.items():
            _progress(f"{label}: planning and simulating ({scenario.duration:g} s at dt = {scenario.dt:g} s)")
            runs[label] = run(scenario)
            _warn_about(label, runs[label])
        for label, r in runs.items():
            _progress(f"{label}: writing CSV, report, figures and scene.html")
            _write_run(r, tmp / label, f"cfpath demo — {label}")
        _progress("writing the fixed vs optimised comparison figures")
        pair = {k: (runs[k].plan, runs[k].rollout) for k in ("paper_fixed", "paper_optimised")}
        figures.save_comparison(pair, tmp)
        rows = _summary_rows(runs)
        fixed, optimised = runs["paper_fixed"].rollout.metrics, runs["paper_optimised"].rollout.metrics
        ratios = {
            "energy": optimised.energy / fixed.energy,
            "peak_torque": float(np.max(optimised.peak_torque) / np.max(fixed.peak_torque)),
            "peak_power": optimised.peak_total_power / fixed.peak_total_power,
        }
        write_json(tmp / "report.json", {"runs": rows, "optimised_over_fixed": ratios, "scenarios": DEMO_SCENARIOS})
        table = _format_rows(rows)
        (tmp / "summary.txt").write_text(table + "\n")
    print(table)
    print(
        f"optimised / fixed: energy {ratios['energy']:.3f}, peak torque {ratios['peak_torque']:.3f}, "
        f"peak power {ratios['peak_power']:.3f}"
    )
    print(f"wrote {out.resolve()}: per run trajectory.csv, rollout.csv, report.json, figures, scene.html; "
          "compare_*.png, report.json, summary.txt")
    return 0


def _plan(args: argparse.Namespace) -> int:
    from .pipeline import run

    _load_planner_dependencies()

    scenario, robot = _load(args.scenario)
    out = Path(args.out) if args.out else Path(Path(args.scenario).stem + "-out")
    _progress(f"planning and simulating {args.scenario}")
    with _atomic_output(out, protect=[Path(args.scenario)]) as tmp:
        result = run(scenario, robot)
        _warn_about(Path(args.scenario).stem, result)
        _progress("writing CSV, report, figures and scene.html")
        _write_run(result, tmp, f"cfpath — {Path(args.scenario).stem}")
    print(_format_rows(_summary_rows({Path(args.scenario).stem: result})))
    print(f"wrote {out.resolve()}: trajectory.csv, rollout.csv, report.json, *.png, scene.html")
    return 0


def _view(args: argparse.Namespace) -> int:
    from . import viz
    from .planner import plan

    scenario, robot = _load(args.scenario)
    _progress(f"planning {args.scenario}")
    result = plan(robot, scenario.scene(), **scenario.plan_arguments(robot))
    with viz.live_view(result, play=True) as view:
        print(f"MeshCat viewer: {view.url}  (Ctrl-C to stop)", flush=True)
        deadline = None if args.seconds is None else time.monotonic() + args.seconds
        while not view.closed and (deadline is None or time.monotonic() < deadline):
            time.sleep(0.2)
    return 0


def _info(args: argparse.Namespace) -> int:
    from .robot import load_robot

    robot = load_robot(args.robot)
    pose = robot.tool_pose(robot.home)
    print(f"robot {robot.name}: {robot.nq} joints, tool frame {robot.tool_frame!r}, URDF {robot.urdf_path}")
    print(f"{'joint':<22}{'lower[rad]':>11}{'upper[rad]':>11}{'vel[rad/s]':>11}{'effort[Nm]':>11}{'mass[kg]':>10}{'home[rad]':>10}")
    for j, name in enumerate(robot.joint_names):
        print(
            f"{name:<22}{robot.lower[j]:>11.4f}{robot.upper[j]:>11.4f}{robot.velocity_limit[j]:>11.3f}"
            f"{robot.effort_limit[j]:>11.2f}{robot.link_masses[j]:>10.3f}{robot.home[j]:>10.4f}"
        )
    print(f"total moving mass {robot.total_mass:.3f} kg")
    with np.printoptions(precision=4, suppress=True):
        print(f"tool pose at home (base frame, m):\n{pose}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``cfpath`` command."""
    parser = argparse.ArgumentParser(
        prog="cfpath", description="Certified collision-free trajectories, computed-torque tracking, energy reports."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("demo", help="the paper's study on arm6: fixed vs optimised, and three obstacles")
    p.add_argument("--out", default="cfpath-demo", help="output folder (default: ./cfpath-demo)")
    p.set_defaults(func=_demo)
    p = sub.add_parser("plan", help="plan and simulate a scenario file, write CSV, report, figures, scene.html")
    p.add_argument("scenario", help="scenario file (TOML)")
    p.add_argument("--out", help="output folder (default: ./<scenario>-out)")
    p.set_defaults(func=_plan)
    p = sub.add_parser("view", help="live MeshCat viewer on 127.0.0.1 replaying a scenario's trajectory")
    p.add_argument("scenario", help="scenario file (TOML)")
    p.add_argument("--seconds", type=float, help="stop after this many seconds (default: until Ctrl-C)")
    p.set_defaults(func=_view)
    p = sub.add_parser("info", help="joints, limits, masses and tool pose of a robot")
    p.add_argument("robot", nargs="?", default="arm6", help="arm6, ur5, panda, ... or a URDF path")
    p.set_defaults(func=_info)
    from . import cli_sweep  # cfpath sweep: Monte-Carlo draws and grids on Dask (its own module)

    cli_sweep.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``cfpath`` console script."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (CfpathError, ValueError, OSError) as exc:
        # bad input of any kind: one line, no traceback (ValueError covers numpy/Pinocchio argument errors)
        print(f"cfpath: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("cfpath: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""The ``cfpath`` command line: demo, plan, view, info (``sweep``: :mod:`cfpath.cli.sweep`). Nothing in the library
imports this package.

Exit codes: 0 success; 2 invalid input, no admissible plan, or an output folder that must not or cannot be written
(one line on stderr: which file and field or constraint, what value, why); 1 an internal error, i.e. a bug in cfpath
(the traceback, and a line asking to report it); 128 + the signal number when interrupted (130 Ctrl-C, 143 SIGTERM,
129 SIGHUP), after removing the unfinished output.

Output folders are crash-safe (see :mod:`cfpath.io._output`): a run writes into one temporary folder that becomes
``--out`` only on success, and is removed on error, Ctrl-C, SIGTERM and SIGHUP (and by the next run after SIGKILL).
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
import traceback
import warnings
from pathlib import Path

import numpy as np

from .._stderr import captured_stderr
from ..errors import CfpathError, ScenarioError
from ..io._output import Interrupted, OutputFolder, handle_signals

_QUIET = False


def _progress(message: str) -> None:
    if not _QUIET:
        print(f"cfpath: {message}", file=sys.stderr, flush=True)


def _warn(message: str) -> None:
    print(f"cfpath: warning: {message}", file=sys.stderr, flush=True)


def _warn_about(label: str, run) -> None:
    """What a user must not miss: saturation, limits left, executed clearance below the requested one."""
    m = run.rollout.metrics
    if m.saturated:
        joints = [run.plant.joint_names[j] for j in np.flatnonzero(m.saturation_steps)]
        _warn(f"{label}: torque saturated at the effort limits from t = {m.saturation_time:.3f} s "
                  f"({', '.join(joints)}); tracking error up to {m.tracking_error_max:.3g} rad")
    if m.position_limit_violation > 0.0:
        _warn(f"{label}: the simulated arm left its joint limits by up to {m.position_limit_violation:.3g} rad")
    if m.min_clearance is not None and m.min_clearance < run.plan.clearance:
        _warn(f"{label}: executed clearance {m.min_clearance:.4g} m at t = {m.min_clearance_time:.3f} s "
                  f"({m.min_clearance_obstacle}) is below the planned clearance {run.plan.clearance:.4g} m")


def _load(path: str):
    """The scenario and its robot; every ScenarioError names the file first."""
    from ..io.scenario import load_scenario

    try:
        scenario = load_scenario(path)
        robot = scenario.load_robot()
    except ScenarioError as exc:
        if exc.field == str(path):
            raise
        raise ScenarioError(f"{path}: {exc.field}", str(exc).split(": ", 1)[1]) from exc
    return scenario, robot


def _inputs(scenario) -> list[Path]:
    """The files a scenario reads (it, its URDF, its meshes): an output folder must not hold them."""
    paths = [Path(scenario.source)] if scenario.source is not None else []
    if scenario.robot.lower().endswith(".urdf"):
        paths.append(Path(scenario.robot))
    paths += [Path(ob.path) for ob in scenario.obstacles if hasattr(ob, "path")]
    return paths


def _summary_rows(runs: dict) -> list[dict]:
    rows = []
    for label, run in runs.items():
        m = run.rollout.metrics
        rows.append(
            {
                "run": label,
                "mode": run.plan.mode,
                "route": run.plan.route,
                "T [s]": run.plan.duration,
                "T set by": _set_by(run.plan),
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


def _set_by(plan) -> str:
    """What set the duration: "given", or the limit and joint of duration = "min-time"/"min-energy"; a cosine
    window's acceleration jumps count against the acceleration limit (its jerk is unbounded: no jerk limit)."""
    if plan.limiting is None:
        return "given"
    limit, joint = plan.limiting
    jumps = "+jumps" if limit == "acceleration" and any(w.bump == "cosine" for w in plan.windows) else ""
    return f"{limit}{jumps} {joint}" if joint else limit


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


def _written(args: argparse.Namespace) -> str:
    parts = ["trajectory.csv", "rollout.csv", "report.json"]
    parts += [] if args.no_figures else ["*.png"]
    parts += [] if args.no_html else ["scene.html"]
    return ", ".join(parts)


def _save(run, out: Path, args: argparse.Namespace, title: str) -> None:
    from ..io.save import save

    save(run.plan, run.rollout, out, figures=not args.no_figures, html=not args.no_html,
         csv_rate=None if args.csv_rate == 0 else args.csv_rate, title=title)


class _InputError(CfpathError):
    """A library error re-raised with the scenario file's name in front."""


def _check_csv_rate(args: argparse.Namespace, dt: float) -> None:
    """Refuse a CSV rate above the control rate before any planning (save() would refuse it after)."""
    if args.csv_rate > 1.0 / dt * (1.0 + 1e-9):
        raise _InputError(f"--csv-rate {args.csv_rate:g} Hz is above the control rate {1.0 / dt:g} Hz (dt = {dt:g} s); "
                          "use 0 for every control step")


def _demo(args: argparse.Namespace) -> int:
    if args.moving:  # a sphere crossing at 0.2 m/s: static plan vs replanned (its own module)
        from . import moving as cli_moving

        return cli_moving.run(args)
    from ..io.pipeline import run
    from ..io.report import write_json
    from .demo import DEMO_SCENARIOS, demo_scenarios

    _load_planner_dependencies()
    scenarios = demo_scenarios()
    for scenario in scenarios.values():
        _check_csv_rate(args, scenario.dt)
    out = Path(args.out if args.out is not None else "cfpath-demo")
    runs = {}
    with OutputFolder(out) as tmp:
        for label, scenario in scenarios.items():
            _progress(f"{label}: planning and simulating ({scenario.duration} s at dt = {scenario.dt:g} s)")
            runs[label] = run(scenario)
            _warn_about(label, runs[label])
        rows = _summary_rows(runs)
        fixed, optimised = runs["paper_fixed"].rollout.metrics, runs["paper_optimised"].rollout.metrics
        ratios = {
            "energy": optimised.energy / fixed.energy,
            "peak_torque": float(np.max(optimised.peak_torque) / np.max(fixed.peak_torque)),
            "peak_power": optimised.peak_total_power / fixed.peak_total_power,
        }
        table = _format_rows(rows)
        print(table)
        print(f"optimised / fixed: energy {ratios['energy']:.3f}, peak torque {ratios['peak_torque']:.3f}, "
              f"peak power {ratios['peak_power']:.3f}", flush=True)
        for label, r in runs.items():
            _progress(f"{label}: writing {_written(args)}")
            _save(r, tmp / label, args, f"cfpath demo — {label}")
        if not args.no_figures:
            from .. import figures

            _progress("writing the fixed vs optimised comparison figures")
            pair = {k: (runs[k].plan, runs[k].rollout) for k in ("paper_fixed", "paper_optimised")}
            figures.save_comparison(pair, tmp)
        write_json(tmp / "report.json", {"runs": rows, "optimised_over_fixed": ratios, "scenarios": DEMO_SCENARIOS})
        (tmp / "summary.txt").write_text(table + "\n")
    extra = "; compare_*.png" if not args.no_figures else ""
    _progress(f"wrote {out.resolve()}: per run {_written(args)}{extra}; report.json, summary.txt")
    return 0


def _plan(args: argparse.Namespace) -> int:
    from ..io.pipeline import run

    _load_planner_dependencies()
    scenario, robot = _load(args.scenario)
    _check_csv_rate(args, scenario.dt)
    label = Path(args.scenario).stem
    out = Path(args.out) if args.out else Path(label + "-out")
    with OutputFolder(out, protect=_inputs(scenario)) as tmp:  # refuses a bad --out before planning
        _progress(f"planning and simulating {args.scenario}")
        try:
            result = run(scenario, robot)
        except CfpathError as exc:
            raise _prefixed(exc, args.scenario) from exc
        _warn_about(label, result)
        print(_format_rows(_summary_rows({label: result})), flush=True)
        if any(w.bump == "cosine" for w in result.plan.windows):
            print("cosine windows: their acceleration jumps are checked against the acceleration limit; "
                  "no jerk limit applies (unbounded jerk at the window edges)", flush=True)
        if result.plan.energy_curve is not None and not getattr(args, "no_figures", False):
            from ..figures.timing import save_energy_figure

            save_energy_figure(result.plan.energy_curve, tmp / "energy_vs_duration.png")
        _progress(f"writing {_written(args)}")
        _save(result, tmp, args, f"cfpath — {label}")
    _progress(f"wrote {out.resolve()}: {_written(args)}")
    return 0


def _prefixed(exc: CfpathError, path: str) -> CfpathError:
    return _InputError(f"{path}: {exc}")


def _view(args: argparse.Namespace) -> int:
    from .. import viz
    from ..planning import plan

    scenario, robot = _load(args.scenario)
    _progress(f"planning {args.scenario}")
    try:
        result = plan(robot, scenario.scene(), **scenario.plan_arguments(robot))
    except CfpathError as exc:
        raise _prefixed(exc, args.scenario) from exc
    if args.host not in ("127.0.0.1", "localhost", "::1"):
        _progress(f"warning: the viewer listens on {args.host}: anyone who can reach this machine can connect")
    # SIGTERM/SIGHUP also stop the server
    with handle_signals(), viz.live_view(result, play=True, host=args.host, port=args.port) as view:
        if args.seconds is None:
            print(f"MeshCat viewer: {view.url}  (Ctrl-C to stop)", flush=True)
        else:
            print(f"MeshCat viewer: {view.url}  (for {args.seconds:g} s)", flush=True)
        deadline = None if args.seconds is None else time.monotonic() + args.seconds
        while not view.closed and (deadline is None or time.monotonic() < deadline):
            time.sleep(0.2)
    return 0


def _info(args: argparse.Namespace) -> int:
    from ..model import load_robot
    from .info import robot_list, robot_text

    if args.list:
        print(robot_list())
        return 0
    with captured_stderr():  # urdfdom prints parse errors to fd 2; the RobotError says it in one line
        robot = load_robot(args.robot)
    print(robot_text(robot))
    return 0


def _version() -> str:
    from .. import __version__

    return f"cfpath {__version__}"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``cfpath`` command."""
    parser = argparse.ArgumentParser(
        prog="cfpath", description="Certified collision-free trajectories, computed-torque tracking, energy reports."
    )
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", required=True)

    def output_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("--no-figures", action="store_true", help="do not write the PNG figures")
        p.add_argument("--no-html", action="store_true", help="do not write scene.html")
        p.add_argument("--csv-rate", type=float, default=100.0, metavar="HZ",
                       help="rows per second in the CSV files (default 100; 0 for every control step, 1 kHz)")
        p.add_argument("--quiet", "-q", action="store_true", help="no progress messages (warnings and errors stay)")

    p = sub.add_parser("demo", help="the paper's study on arm6: fixed vs optimised, and three obstacles")
    p.add_argument("--out", help="output folder (default: ./cfpath-demo, with --moving ./cfpath-demo-moving)")
    p.add_argument("--moving", action="store_true",
                   help="instead: a sphere crossing the arm's path at 0.2 m/s, static plan vs replanned")
    output_options(p)
    p.set_defaults(func=_demo)
    p = sub.add_parser("plan", help="plan and simulate a scenario file, write CSV, report, figures, scene.html")
    p.add_argument("scenario", help="scenario file (TOML)")
    p.add_argument("--out", help="output folder (default: ./<scenario>-out)")
    output_options(p)
    p.set_defaults(func=_plan)
    p = sub.add_parser("view", help="live MeshCat viewer (127.0.0.1 by default) replaying a scenario's trajectory")
    p.add_argument("scenario", help="scenario file (TOML)")
    p.add_argument("--seconds", type=float, help="stop after this many seconds (default: until Ctrl-C)")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, help="port of the web page (default: the first free one from 7000)")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress messages")
    p.set_defaults(func=_view)
    p = sub.add_parser("info", help="a robot's joints (units, limits), self-collision pairs, reach and tool pose")
    p.add_argument("robot", nargs="?", default="arm6", help="arm6, ur5, panda, ... or a URDF path (default arm6)")
    p.add_argument("--list", action="store_true", help="list the robot names cfpath knows")
    p.set_defaults(func=_info, quiet=False)
    from . import sweep as cli_sweep  # cfpath sweep: Monte-Carlo draws and grids on Dask (its own module)

    cli_sweep.add_parser(sub)
    return parser


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``cfpath`` console script; returns the exit code (see the module docstring)."""
    global _QUIET
    args = build_parser().parse_args(argv)
    if getattr(args, "csv_rate", 1.0) < 0 or not np.isfinite(getattr(args, "csv_rate", 1.0)):
        print(f"cfpath: error: --csv-rate must be >= 0 Hz, got {args.csv_rate:g}", file=sys.stderr)
        return 2
    _QUIET = bool(getattr(args, "quiet", False))
    shown = warnings.showwarning
    warnings.showwarning = lambda message, *rest, **kw: _warn(_one_line(message))  # one line, no source line
    try:
        return int(args.func(args))
    except CfpathError as exc:  # every error cfpath raises on purpose (bad input, no plan, a refused --out)
        print(f"cfpath: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:  # the environment: a full disk, a permission, a port in use
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"cfpath: error: {where}{exc.strerror or _one_line(exc)}", file=sys.stderr)
        return 2
    except Interrupted as exc:
        removed = "; the unfinished output was removed" if args.command in ("plan", "demo") else ""
        print(f"cfpath: interrupted ({exc}){removed}", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print("cfpath: interrupted", file=sys.stderr)
        return 130
    except Exception:  # noqa: BLE001 - anything else is a bug of ours: show everything
        traceback.print_exc()
        print("cfpath: internal error: this is a bug in cfpath, not in your input; please report it with the "
              "command line, the scenario file and the traceback above", file=sys.stderr)
        return 1
    finally:
        _QUIET = False
        warnings.showwarning = shown


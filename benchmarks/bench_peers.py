"""cfpath vs OMPL and roboplan on the same tasks, in the same run, re-checked by one independent mesh checker (issue 6).

For every task (see ``_tasks.py``) and seed, the planners run back to back (so machine load hits them alike):

* ``cfpath`` — ``cfpath.plan(..., clearance=0.02)`` with the default cosine companion curve (paper Eq. 12), and
  ``cfpath smooth`` — the same with ``bump_kind="smooth"`` (C² windows). Deterministic: the seed changes nothing.
  Time includes the continuous-time certificate.
* ``OMPL`` — RRT-Connect + ``simplifySolution()`` + roboplan's TOPP-RA (see ``_peers.py``).
* ``roboplan`` — RRT-Connect + PathShortcutter + TOPP-RA.

Every output is then re-checked the same way: goal reached, joint limits, and the robot–obstacle distance on the
robot's *mesh* geometry on a grid of ≤ 1 ms and ≤ 0.5 mm of motion of any robot point (``_meshcheck.py``); its
kinematics are sampled every 1 ms; and it is tracked by cfpath's ComputedTorque (default gains) on the exact model at
1 kHz (``cfpath.simulate``) for energy and peak torque. The peers finish time-optimally (≈ 2 s) while cfpath takes
the duration it is given (5 s / 10 s), so energy and torque are also reported with each peer output uniformly
slowed down to cfpath's duration ("equal duration" table).

Run: ``python -m benchmarks peers [--runs N] [--tasks ur5-sphere arm6-paper ...]``.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import sys
import time
from collections.abc import Callable

import numpy as np

try:
    from . import _peers, _tasks
    from ._common import table, write_results
    from ._meshcheck import MeshChecker
except ImportError:  # run as a script
    import _peers  # type: ignore[no-redef]
    import _tasks  # type: ignore[no-redef]
    from _common import table, write_results  # type: ignore[no-redef]
    from _meshcheck import MeshChecker  # type: ignore[no-redef]

import cfpath

#: Time step of the kinematic metrics and of the tracking simulation [s].
SAMPLE_DT = 1e-3
#: Window of the finite difference that defines jerk [s] (the peers' native sample period, so that acceleration
#: jumps — TOPP-RA's bang-bang switches, the cosine window's edges — read alike).
JERK_WINDOW = 1e-2


def _try_simulation():
    """(ComputedTorque, simulate), or ``None`` with the reason if cfpath's control modules are not importable."""
    try:
        from cfpath.control import ComputedTorque
        from cfpath.control.simulate import simulate
    except Exception as exc:  # noqa: BLE001 - not finished yet
        return None, f"{type(exc).__name__}: {exc}"
    return (ComputedTorque, simulate), None


def kinematics(traj, robot: cfpath.Robot, goal: np.ndarray) -> dict:
    """Path length [rad], duration [s], peak |q̈| [rad/s²], peak jerk [rad/s³], limit use, goal error of ``traj``."""
    duration = float(traj.duration)
    n = int(np.ceil(duration / SAMPLE_DT)) + 1
    t = np.linspace(0.0, duration, n)
    q, qd, qdd = traj(t)
    lag = max(1, round(JERK_WINDOW / (t[1] - t[0])))
    jerk = (qdd[lag:] - qdd[:-lag]) / (t[lag] - t[0]) if n > lag else np.zeros((1, robot.nq))
    excess = np.maximum(q - robot.upper, robot.lower - q).max()
    return {
        "duration": duration,
        "path_length": float(np.linalg.norm(np.diff(q, axis=0), axis=1).sum()),
        "peak_acceleration": float(np.abs(qdd).max()),
        "peak_jerk": float(np.abs(jerk).max()),
        "peak_velocity_ratio": float((np.abs(qd) / robot.velocity_limit).max()),
        "joint_limit_excess": float(max(excess, 0.0)),
        "goal_error": float(np.abs(q[-1] - goal).max()),
    }


def tracking(traj, robot: cfpath.Robot, sim) -> dict:
    """Energy [J], peak |τ| [N·m] and more, tracking ``traj`` with ComputedTorque at 1 kHz on the exact model."""
    if sim is None:
        return {}
    ComputedTorque, simulate = sim
    m = simulate(traj, ComputedTorque(robot), dt=SAMPLE_DT).metrics
    return {
        "energy": float(m.energy),
        "peak_torque": float(np.max(m.peak_torque)),
        "peak_torque_ratio": float(np.max(m.torque_ratio)),
        "saturated": bool(m.saturated),
        "tracking_error_max": float(m.tracking_error_max),
    }


def evaluate(traj: cfpath.Trajectory, task: _tasks.Task, robot: cfpath.Robot, checker: MeshChecker, sim,
             stretch_to: float | None) -> dict:
    """Every re-checked metric of one timed output (and, if ``stretch_to``, of it slowed down to that duration)."""
    out = kinematics(traj, robot, task.goal)
    q0, _, _ = traj(np.array([0.0]))
    out["start_error"] = float(np.abs(q0[0] - task.start).max())
    check = checker.check(traj)
    out.update(min_clearance=check.min_distance, clearance_lower_bound=check.lower_bound, collision=check.collision,
               check_grid=check.grid_points, check_evaluated=check.evaluated)
    out["success"] = bool(not check.collision and out["goal_error"] < 1e-3 and out["start_error"] < 1e-3
                          and out["joint_limit_excess"] <= 1e-6)
    out["padding_held"] = bool(check.min_distance >= task.clearance - 1e-4)
    out.update(tracking(traj, robot, sim))
    if stretch_to is not None and stretch_to > traj.duration:
        slow = _slowed(traj, stretch_to / traj.duration)
        eq = kinematics(slow, robot, task.goal)
        eq.update(tracking(slow, robot, sim))
        out["equal_duration"] = {k: eq[k] for k in ("duration", "peak_acceleration", "peak_jerk", "energy",
                                                    "peak_torque", "saturated") if k in eq}
    return out


def _slowed(traj, factor: float):
    """``traj`` run ``factor`` times slower (same path)."""
    if isinstance(traj, _peers.SampledTrajectory):
        return traj.scaled(factor)
    return cfpath.Trajectory(traj.waypoints, traj.times * factor, tuple(
        w.__class__(w.t_start * factor, w.period * factor, w.amplitude, w.bump, w.obstacles) for w in traj.windows))


def _percentile(values: list[float], p: float) -> float:
    return float(np.percentile(values, p)) if values else float("nan")


def _median(rows: list[dict], key: str) -> float:
    vals = [r[key] for r in rows if r.get(key) is not None]
    return float(np.median(vals)) if vals else float("nan")


def run_task(task: _tasks.Task, runs: int, seed0: int, available: dict[str, str | None], sim) -> dict:
    """Plan ``task`` ``runs`` times with every available planner, interleaved, then re-check every output."""
    robot = cfpath.load_robot(task.robot)
    scene = task.scene()
    checker = MeshChecker(task.robot, scene)

    def cf(kind: str) -> Callable[[int], tuple]:
        def run(seed: int) -> tuple:
            t0 = time.perf_counter()
            try:
                plan = cfpath.plan(robot, scene, task.start, task.goal, task.duration, task.clearance, bump_kind=kind)
            except cfpath.PlanningError as exc:
                return None, time.perf_counter() - t0, {"error": str(exc)}
            return plan.trajectory, plan.planning_time, {"certified_min_clearance": plan.min_clearance}
        return run

    planners: dict[str, Callable[[int], tuple]] = {"cfpath": cf("cosine"), "cfpath smooth": cf("smooth")}
    extra: dict[str, dict] = {}
    timer = None
    if available.get("roboplan") is None:
        timer = _peers.ToppraTimer(_peers.roboplan_scene(robot, None, 0.0, task.acceleration))
    if available.get("ompl") is None:
        ompl = _peers.OmplPlanner(robot, scene, task.clearance, task.acceleration, timer)
        label = "OMPL" if timer is not None else "OMPL (quintics)"  # timed without roboplan: say so
        planners[label] = lambda seed, p=ompl: _unpack_peer(p.plan(task.start, task.goal, seed))
        extra[label] = {"timing": "roboplan TOPP-RA (Hermite)" if timer is not None else "rest-to-rest quintics"}
    if available.get("roboplan") is None:
        rscene = _peers.roboplan_scene(robot, scene, task.clearance, task.acceleration)
        rp = _peers.RoboplanPlanner(rscene, _peers.ToppraTimer(rscene))
        planners["roboplan"] = lambda seed, p=rp: _unpack_peer(p.plan(task.start, task.goal, seed))
        extra["roboplan"] = {"timing": "roboplan TOPP-RA (Hermite)"}

    for run in planners.values():  # warm-up, untimed
        run(999)
    records: dict[str, list[dict]] = {name: [] for name in planners}
    for k in range(runs):
        seed = seed0 + k
        for name, run in planners.items():
            traj, elapsed, info = run(seed)
            records[name].append({"seed": seed, "time": elapsed, "traj": traj, **info})

    cf_duration = task.duration
    results = {}
    for name, recs in records.items():
        deterministic = name.startswith("cfpath")
        evaluated: dict[int, dict] = {}
        first = None
        for i, rec in enumerate(recs):
            traj = rec.pop("traj")
            if traj is None:
                rec["success"] = False
                continue
            if deterministic and i > 0 and _same(traj, first):  # identical output: evaluate once
                rec.update(evaluated[0])
                continue
            if i == 0:
                first = traj
            evaluated[i] = evaluate(traj, task, robot, checker, sim, None if deterministic else cf_duration)
            rec.update(evaluated[i])
        results[name] = {"runs": recs, **extra.get(name, {})}
    return {"task": _task_info(task), "planners": results}


def _same(a: cfpath.Trajectory, b: cfpath.Trajectory) -> bool:
    """Whether two cfpath trajectories are identical (segments and windows)."""
    return (np.array_equal(a.waypoints, b.waypoints) and np.array_equal(a.times, b.times)
            and len(a.windows) == len(b.windows)
            and all(w.t_start == v.t_start and w.period == v.period and np.array_equal(w.amplitude, v.amplitude)
                    for w, v in zip(a.windows, b.windows)))


def _unpack_peer(res: _peers.PeerResult) -> tuple:
    """(trajectory to evaluate, timed wall time, info) of one peer query.

    The query is timed with TOPP-RA's default 10 ms output; the trajectory evaluated is the same timing law sampled
    at the 1 kHz of the metrics and the simulation (re-generated after the timing), so no interpolation between
    10 ms samples blurs the peers' accelerations.
    """
    info = {"phases": res.phases, "waypoints": None if res.waypoints is None else len(res.waypoints),
            "raw_waypoints": res.raw_waypoints, "error": res.error}
    traj = res.trajectory
    if traj is not None and res.resample is not None:
        fine = res.resample(SAMPLE_DT)
        info["resample_duration_change"] = abs(fine.duration - traj.duration)
        traj = fine
    return traj, res.time, info


def _task_info(task: _tasks.Task) -> dict:
    return {"name": task.name, "robot": task.robot, "start": task.start.tolist(), "goal": task.goal.tolist(),
            "obstacles": [repr(o) for o in task.obstacles], "cfpath_duration": task.duration,
            "clearance": task.clearance, "peer_acceleration_limit": task.acceleration,
            "description": task.description}


def summarise(result: dict) -> tuple[list[dict], list[dict]]:
    """Rows of the main and of the equal-duration table for one task."""
    rows, eq_rows = [], []
    base = None
    limit = result["task"]["peer_acceleration_limit"]
    for name, res in result["planners"].items():
        recs = res["runs"]
        times = [r["time"] for r in recs if "min_clearance" in r]  # queries that returned a trajectory
        ok = [r for r in recs if r.get("success")]
        t_med = float(np.median(times)) if times else float("nan")
        if name == "cfpath":
            base = t_med
        clearances = [r["min_clearance"] for r in recs if "min_clearance" in r]
        rows.append({
            "planner": name,
            "success": f"{len(ok)}/{len(recs)}",
            "held_d0": f"{sum(bool(r.get('padding_held')) for r in recs)}/{len(recs)}",
            "t_med_ms": 1e3 * t_med,
            "t_p90_ms": 1e3 * _percentile(times, 90),
            "x_cfpath": t_med / base if base and np.isfinite(base) else float("nan"),
            "length_rad": _median(ok, "path_length"),
            "T_s": _median(ok, "duration"),
            "acc_max": _median(ok, "peak_acceleration"),
            "acc_gt_lim": "-" if name.startswith("cfpath") else
            f"{sum(r['peak_acceleration'] > 1.01 * limit for r in ok)}/{len(ok)}",
            "jerk_max": _median(ok, "peak_jerk"),
            "clr_min_mm": 1e3 * min(clearances) if clearances else float("nan"),
            "clr_med_mm": 1e3 * float(np.median(clearances)) if clearances else float("nan"),
            "energy_J": _median(ok, "energy"),
            "tau_max_Nm": _median(ok, "peak_torque"),
            "saturated": f"{sum(bool(r.get('saturated')) for r in ok)}/{len(ok)}",
        })
        eq = [r["equal_duration"] for r in ok if "equal_duration" in r]
        src = eq if eq else (ok if name.startswith("cfpath") else [])
        if src:
            eq_rows.append({
                "planner": name,
                "T_s": _median(src, "duration"),
                "length_rad": _median(ok, "path_length"),
                "acc_max": _median(src, "peak_acceleration"),
                "jerk_max": _median(src, "peak_jerk"),
                "energy_J": _median(src, "energy"),
                "tau_max_Nm": _median(src, "peak_torque"),
            })
    return rows, eq_rows


MAIN_COLUMNS = [("planner", ""), ("success", ""), ("held_d0", ""), ("t_med_ms", ".2f"), ("t_p90_ms", ".2f"),
                ("x_cfpath", ".2f"), ("length_rad", ".2f"), ("T_s", ".2f"), ("acc_max", ".2f"), ("acc_gt_lim", ""),
                ("jerk_max", ".1f"), ("clr_min_mm", ".2f"), ("clr_med_mm", ".2f"), ("energy_J", ".2f"), ("tau_max_Nm", ".2f"),
                ("saturated", "")]
EQ_COLUMNS = [("planner", ""), ("T_s", ".2f"), ("length_rad", ".2f"), ("acc_max", ".3f"), ("jerk_max", ".2f"),
              ("energy_J", ".2f"), ("tau_max_Nm", ".2f")]

LEGEND = """\
success: re-checked (goal reached, joint limits, no contact on the mesh model); held_d0: mesh clearance >= d0 - 0.1 mm;
t_med/t_p90: wall time to a timed trajectory [ms] (runs that returned one); x_cfpath: t_med / cfpath's t_med (same run); medians over the
successful runs for length [rad, joint-space L2], T [s], acc_max [rad/s², any joint; acc_gt_lim: peer runs whose
peak exceeds their 5 rad/s² limit by > 1 %], jerk_max [rad/s³, 10 ms
differences], energy [J] and tau_max [N·m] (ComputedTorque, 1 kHz, exact model); clr_min/clr_med: worst and median
mesh clearance over the runs [mm]; saturated: runs whose torques hit the effort limits. Peers are timed by TOPP-RA
with the URDF velocity limits and 5 rad/s² on every joint; cfpath gets the task's duration and no acceleration limit."""


def _versions() -> dict[str, str | None]:
    out = {}
    for dist in ("cfpath", "ompl", "roboplan", "pin", "coal"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = None
    return out


def main(argv: list[str] | None = None) -> dict:
    """Run, print the tables, write ``results/bench_peers.json``; return the payload."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks peers", description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=30, help="seeded runs per planner and task (default 30)")
    parser.add_argument("--seed0", type=int, default=1, help="first seed (seeds seed0 .. seed0 + runs - 1)")
    parser.add_argument("--tasks", nargs="*", default=None, help="task names (default: all)")
    args = parser.parse_args(argv)

    available = _peers.availability()
    for peer, why in available.items():
        if why is not None:
            print(f"[peers] {peer} skipped: {why} (install the extra: pip install -e '.[bench]')")
    sim, why = _try_simulation()
    if sim is None:
        print(f"[peers] energy/torque columns skipped: cfpath.control / cfpath.simulate not importable ({why})")

    tasks = _tasks.peer_tasks()
    if args.tasks:
        tasks = [t for t in tasks if t.name in args.tasks]
    t_begin = time.perf_counter()
    payload: dict = {"runs": args.runs, "seeds": [args.seed0, args.seed0 + args.runs - 1], "versions": _versions(),
                     "peers_available": available, "sample_dt": SAMPLE_DT, "jerk_window": JERK_WINDOW,
                     "edge_step_rad": _peers.EDGE_STEP, "toppra_dt": _peers.TOPPRA_DT, "tasks": []}
    text_blocks = []
    for task in tasks:
        result = run_task(task, args.runs, args.seed0, available, sim)
        rows, eq_rows = summarise(result)
        result["summary"] = rows
        result["summary_equal_duration"] = eq_rows
        payload["tasks"].append(result)
        block = [f"## {task.name}: {task.description}; d0 = {task.clearance} m, {args.runs} runs",
                 table(rows, MAIN_COLUMNS)]
        if len(eq_rows) > 1:
            block += [f"equal duration (peer outputs slowed uniformly to cfpath's T = {task.duration:g} s):",
                      table(eq_rows, EQ_COLUMNS)]
        text = "\n".join(block)
        text_blocks.append(text)
        print(text + "\n", flush=True)
    print(LEGEND)
    payload["tables"] = text_blocks
    payload["legend"] = LEGEND
    payload["wall_time"] = time.perf_counter() - t_begin
    path = write_results("bench_peers", payload)
    print(f"total {payload['wall_time']:.0f} s; wrote {path}")
    return payload


if __name__ == "__main__":
    main(sys.argv[1:])

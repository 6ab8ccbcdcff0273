"""Timing a certified path (issue 16): the cost of ``duration="min-time"`` and ``"min-energy"`` against a plan of a
given duration of the same scene (targets ≤ 1.5× and ≤ 3×), and uniform scaling (min-time) against TOPP-RA retiming
(``plan.retimed()``) of the same path: duration, peak jerk, energy. In the same run, the cost of a fresh certificate
of the min-time trajectory (what min-time did before the reference plan's certificate carried over) and the bound it
proves against the carried one.

The three plans of a task are timed round-robin (``--rounds``, medians), after one untimed plan of each that builds
the scene's distance checker. Peak jerk and energy are measured independently of cfpath's bounds: central differences
of the accelerations with a 1 ms step on 20001 samples (TOPP-RA's acceleration is piecewise constant, so its jerk is
that of its steps at this resolution: the number shows the jumps, not a limit), and ``∫ Σ|τ q̇| dt`` with τ from
plain ``pin.rnea`` on 4001 samples.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import cfpath
from benchmarks import _tasks
from benchmarks._common import table, write_results

TASKS = {"arm6-paper": _tasks.arm6_paper_task, "arm6-three": _tasks.arm6_three_task, "ur5-sphere": _tasks.ur5_sphere_task}


def _peak_jerk(traj, step: float = 1e-3) -> float:
    t = np.linspace(step, traj.duration - step, 20001)
    return float(np.abs((traj(t + step)[2] - traj(t - step)[2]) / (2 * step)).max())


def _energy(robot: cfpath.Robot, traj) -> float:
    t = np.linspace(0.0, traj.duration, 4001)
    q, qd, qdd = traj(t)
    model, data = robot.model, robot.model.createData()
    tau = np.array([pin.rnea(model, data, a, b, c) for a, b, c in zip(q, qd, qdd)])
    return float(np.trapezoid(np.abs(tau * qd).sum(axis=1), t))


def measure(task: _tasks.Task, rounds: int) -> dict:
    robot = cfpath.load_robot(task.robot)
    scene = task.scene()
    calls = {
        "fixed": lambda: cfpath.plan(robot, scene, task.start, task.goal, task.duration, task.clearance),
        "min-time": lambda: cfpath.plan(robot, scene, task.start, task.goal, "min-time", task.clearance),
        "min-energy": lambda: cfpath.plan(robot, scene, task.start, task.goal, "min-energy", task.clearance,
                                          max_duration=task.duration),
    }
    plans = {k: f() for k, f in calls.items()}  # untimed: builds the distance checker
    times: dict[str, list[float]] = {k: [] for k in calls}
    for _ in range(rounds):
        for k, f in calls.items():
            t0 = time.perf_counter()
            f()
            times[k].append(time.perf_counter() - t0)
    # A/B in the same run: what a fresh certificate of the min-time trajectory costs (the re-certification that a
    # still scene no longer needs: the reference plan's certificate carries over), and what it proves
    fast = plans["min-time"]
    checker = scene.checker(robot)
    recert = []
    for _ in range(rounds):
        checker.reset()
        t0 = time.perf_counter()
        fresh = cfpath.certify(checker, fast.trajectory, tolerance=2.5e-4, sufficient=task.clearance, max_gap=1e-3)
        recert.append(time.perf_counter() - t0)
    med = {k: statistics.median(v) for k, v in times.items()}
    recert_s = statistics.median(recert)
    t0 = time.perf_counter()
    retimed = plans["fixed"].retimed()
    retime_s = time.perf_counter() - t0
    return {
        "task": task.name,
        "fixed_ms": 1e3 * med["fixed"],
        "min_time_ms": 1e3 * med["min-time"],
        "min_energy_ms": 1e3 * med["min-energy"],
        "min_time_ratio": med["min-time"] / med["fixed"],
        "min_energy_ratio": med["min-energy"] / med["fixed"],
        "recertify_ms": 1e3 * recert_s,
        "with_recertify_ratio": (med["min-time"] + recert_s) / med["fixed"],
        "carried_bound_m": fast.min_clearance,
        "fresh_bound_m": fresh.lower_bound,
        "limiting": f"{fast.limiting[0]} {fast.limiting[1]}" if fast.limiting else "",
        "uniform_T_s": fast.duration,
        "toppra_T_s": retimed.duration,
        "toppra_ms": 1e3 * retime_s,
        "uniform_jerk": _peak_jerk(fast.trajectory),
        "toppra_jerk": _peak_jerk(retimed.trajectory),
        "uniform_E_J": _energy(robot, fast.trajectory),
        "toppra_E_J": _energy(robot, retimed.trajectory),
        "min_energy_T_s": plans["min-energy"].duration,
        "min_energy_E_J": _energy(robot, plans["min-energy"].trajectory),
        "min_energy_set_by": plans["min-energy"].limiting[0] if plans["min-energy"].limiting else "",
    }


def main(argv: list[str] | None = None) -> dict:
    """Measure, print the tables, write ``results/bench_timing.json``; return the payload."""
    parser = argparse.ArgumentParser(prog="bench_timing", description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=15, help="timed rounds per task (medians)")
    parser.add_argument("--tasks", nargs="*", default=list(TASKS), choices=list(TASKS))
    args = parser.parse_args(argv)
    rows = [measure(TASKS[name](), args.rounds) for name in args.tasks]
    print("Planning cost (median ms; targets: min-time <= 1.5x fixed, min-energy <= 3x fixed)")
    print(table(rows, [("task", ""), ("fixed_ms", ".1f"), ("min_time_ms", ".1f"), ("min_time_ratio", ".2f"),
                       ("min_energy_ms", ".1f"), ("min_energy_ratio", ".2f")]))
    print("\nA/B: min-time keeps the reference plan's certificate (still obstacles); a fresh one would cost")
    print(table(rows, [("task", ""), ("min_time_ratio", ".2f"), ("recertify_ms", ".1f"), ("with_recertify_ratio", ".2f"),
                       ("carried_bound_m", ".5f"), ("fresh_bound_m", ".5f")]))
    print("\nUniform scaling (min-time) vs TOPP-RA retiming of the same path (jerk: finite differences, 1 ms)")
    print(table(rows, [("task", ""), ("limiting", ""), ("uniform_T_s", ".3f"), ("toppra_T_s", ".3f"),
                       ("uniform_jerk", ".3g"), ("toppra_jerk", ".3g"), ("uniform_E_J", ".3f"),
                       ("toppra_E_J", ".3f"), ("toppra_ms", ".0f")]))
    print("\nmin-energy within the task's duration")
    print(table(rows, [("task", ""), ("min_energy_T_s", ".3f"), ("min_energy_E_J", ".3f"), ("min_energy_set_by", "")]))
    payload = {"rows": rows, "rounds": args.rounds, "target_min_time_ratio": 1.5, "target_min_energy_ratio": 3.0,
               "worst_min_time_ratio": max(r["min_time_ratio"] for r in rows),
               "worst_min_energy_ratio": max(r["min_energy_ratio"] for r in rows)}
    path = write_results("bench_timing", payload)
    print(f"wrote {path}")
    return payload


if __name__ == "__main__":
    main(sys.argv[1:])

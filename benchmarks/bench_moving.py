"""Moving obstacles: a static plan vs closed-loop replanning on seeded crossing scenes (issue 17's benchmark).

Each scene: a robot (arm6 or UR5) moves from home to a seeded goal in 5 s; a sphere or a box crosses its nominal
tool path at a seeded time (30–70 % of the motion) at 0.05–0.3 m/s in a seeded direction (redrawn until it is at
least 3 d0 from the start at t = 0 and from the goal at the end, the goal at least 1 cm clear of self-collision).
The *static* plan is made against the obstacle frozen where it is at t = 0 (what a one-shot planner sees); the
*replanned* rollout runs
``cfpath.Replanner(period=0.05)`` (exact sensing) on it. Both are tracked by computed torque at 1 kHz and their
executed clearance is measured against the moving obstacle at the true times.

Reported: the fraction of scenes where the executed path comes closer than d0 (static, replanned), the executed
minimum clearance distribution, replan wall time p50/p99 over every period that was not idle (target p99 <= 10 ms;
a period whose running reference is still certified against the new prediction is "held" and costs only that
check) and the same for the CPU time (``time.process_time``: less sensitive to other processes on a shared
machine), the held periods, the periods that planned and their CPU time p50/max, failures and stops, and the
energy cost of replanning: the replanned rollout's energy over the static one's (p5/p50/p95, mean) and the extra
joules. Not in any period's time: the replanner's set-up before its first period (the distance models of the
robot among the obstacles, built once per run and re-posed onto every prediction: ``ReplanReport.setup_time``),
reported apart as "setup" (p50, max). Figures (``results/bench_moving_*.png``): the executed minimum distance over time of
the first scenes of each robot, static vs replanned, with d0 (``_distance.png``); the distribution of the
executed minimum clearance, static vs replanned (``_clearance.png``); the energy ratio per scene
(``_energy.png``).

Run: ``python -m benchmarks moving [--scenes N] [--curves K] [--first S] [--noise SIGMA]`` (N per robot, default
50, i.e. 100 scenes; K scenes per robot drawn over time, default 4; seeds from S, default 0; ``--noise``: observed
positions with Gaussian noise SIGMA [m] per axis and velocities with 5 SIGMA [m/s] per axis, seeded per scene,
instead of exact sensing; ``--margin M``: ``Replanner(margin=M)``, replans at d0 + M [m], held at d0).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

try:
    from ._common import RESULTS, table, write_results
except ImportError:  # run as a script
    from _common import RESULTS, table, write_results  # type: ignore[no-redef]

import cfpath

D0 = 0.05
DURATION = 5.0


def scene_for(robot: cfpath.Robot, seed: int):
    """A seeded crossing scene: (goal, true scene, frozen scene, speed)."""
    rng = np.random.default_rng(seed)
    lower, upper = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    home = robot.home
    for _ in range(50):  # redraw until the obstacle is clear of the start at t = 0 and of the goal at the end
        goal = np.clip(home + rng.uniform(-1.0, 1.0, robot.nq), lower, upper)
        try:  # and the goal clear of self-collision (twice the planner's default self clearance)
            robot.check_self_collision(goal, "goal", 0.01)
        except cfpath.PlanningError:
            continue
        nominal = cfpath.Trajectory.quintic(home, goal, DURATION)
        t_c = rng.uniform(0.3, 0.7) * DURATION
        p_c = robot.tool_position(nominal(t_c)[0])
        speed = rng.uniform(0.05, 0.3)
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        v = speed * direction
        c0 = p_c - v * t_c
        if rng.uniform() < 0.5:
            moving = cfpath.Sphere(c0, 0.05, name="ob", motion=cfpath.Linear(velocity=v))
            frozen = cfpath.Sphere(c0, 0.05, name="ob")
        else:
            moving = cfpath.Box(c0, [0.08, 0.08, 0.08], name="ob", motion=cfpath.Linear(velocity=v))
            frozen = cfpath.Box(c0, [0.08, 0.08, 0.08], name="ob")
        truth = cfpath.Scene([moving])
        checker = truth.checker(robot)
        if checker.distances(home, 0.0).min() >= 3 * D0 and checker.distances(goal, DURATION).min() >= 3 * D0 \
                and cfpath.Scene([frozen]).distances(robot, goal).min() >= 3 * D0:
            break
    return goal, truth, cfpath.Scene([frozen]), speed


def run_scene(robot: cfpath.Robot, seed: int, curves: bool = False, noise: float = 0.0, margin: float = 0.0) -> dict:
    goal, truth, frozen, speed = scene_for(robot, seed)
    row: dict = {"robot": robot.name, "seed": seed, "speed": speed}
    try:
        static = cfpath.plan(robot, frozen, robot.home, goal, DURATION, D0, bump_kind="smooth")
    except cfpath.PlanningError as exc:
        row["skipped"] = f"static plan: {exc}"
        return row
    start_clear = truth.distances(robot, robot.home).min()
    if start_clear < D0:
        row["skipped"] = "start within d0 of the moving obstacle"
        return row
    static = dataclasses.replace(static, scene=truth)
    controller = cfpath.ComputedTorque(robot)
    r_static = cfpath.simulate(static, controller)
    sensing = cfpath.Sensing(position_noise=noise, velocity_noise=5.0 * noise, seed=seed) if noise else cfpath.Sensing()
    r_replan = cfpath.simulate(static, controller, replan=cfpath.Replanner(period=0.05, sensing=sensing,
                                                                           margin=margin))
    report = r_replan.replan
    row.update(
        static_min=float(r_static.metrics.min_clearance), replan_min=float(r_replan.metrics.min_clearance),
        replans=report.replans, held=report.held, failures=report.failures, stops=report.stops,
        times=[e.wall_time for e in report.events if e.outcome != "idle"],
        cpu_times=[e.cpu_time for e in report.events if e.outcome != "idle"],
        # the periods that planned (replanned, or a failed replan), without the held ones' checks
        planned_cpu=[e.cpu_time for e in report.events if e.outcome not in ("idle", "held")],
        setup_ms=1e3 * report.setup_time,
        failure_reasons=sorted({e.detail.split(":")[0][:60] for e in report.events if e.detail}),
        energy_ratio=float(r_replan.metrics.energy / r_static.metrics.energy),
        energy_static=float(r_static.metrics.energy), energy_replan=float(r_replan.metrics.energy),
    )
    if curves:
        row["curves"] = {label: (r.clearance_t, r.clearance.min(axis=1))
                         for label, r in (("static", r_static), ("replanned", r_replan))}
    return row


def plot(rows: list[dict], path_prefix) -> list:
    """The three figures (see the module docstring); returns the paths written."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    done = [r for r in rows if "skipped" not in r]
    written = []
    shown = [r for r in done if "curves" in r]
    if shown:
        fig = Figure(figsize=(11, 2.6 * math.ceil(len(shown) / 2)), layout="constrained")
        FigureCanvasAgg(fig)
        for k, r in enumerate(shown):
            ax = fig.add_subplot(math.ceil(len(shown) / 2), 2, k + 1)
            for label, color in (("static", "#ff7f0e"), ("replanned", "#1f77b4")):
                t, d = r["curves"][label]
                ax.plot(t, d, color=color, linewidth=1.3, label=f"{label} (min {1e3 * d.min():.0f} mm)")
            ax.axhline(D0, color="#d62728", linestyle="--", linewidth=1.0, label="d0")
            ax.axhline(0.0, color="black", linewidth=0.7)
            ax.set_title(f"{r['robot']} seed {r['seed']}: {r['speed']:.2f} m/s", fontsize=9)
            ax.set_ylim(min(-0.05, ax.get_ylim()[0]), 0.4)
            ax.set_xlabel("time [s]", fontsize=8)
            ax.set_ylabel("distance [m]", fontsize=8)
            ax.legend(fontsize=7, loc="upper right")
        path = Path(f"{path_prefix}_distance.png")
        fig.savefig(path, dpi=110)
        written.append(path)
    fig = Figure(figsize=(7, 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for key, label, color in (("static_min", "static plan", "#ff7f0e"), ("replan_min", "replanned", "#1f77b4")):
        values = np.sort([r[key] for r in done])
        ax.step(values, np.arange(1, len(values) + 1) / len(values), where="post", color=color, label=label)
    ax.axvline(D0, color="#d62728", linestyle="--", label="d0")
    ax.set_xlabel("executed minimum clearance [m]")
    ax.set_ylabel("fraction of scenes")
    ax.set_title(f"{len(done)} crossing scenes (arm6, UR5)")
    ax.legend()
    path = Path(f"{path_prefix}_clearance.png")
    fig.savefig(path, dpi=110)
    written.append(path)
    fig = Figure(figsize=(7, 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for name, color in (("arm6", "#2ca02c"), ("ur5", "#9467bd")):
        ratios = [r["energy_ratio"] for r in done if r["robot"] == name]
        if ratios:
            ax.hist(ratios, bins=20, alpha=0.6, color=color, label=f"{name} (median {np.median(ratios):.2f})")
    ax.axvline(1.0, color="black", linewidth=0.8)
    ax.set_xlabel("energy of the replanned rollout / the static plan's")
    ax.set_ylabel("scenes")
    ax.legend()
    path = Path(f"{path_prefix}_energy.png")
    fig.savefig(path, dpi=110)
    written.append(path)
    return written


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=50, help="scenes per robot")
    parser.add_argument("--curves", type=int, default=4, help="scenes per robot drawn over time")
    parser.add_argument("--first", type=int, default=0, help="first seed")
    parser.add_argument("--noise", type=float, default=0.0, help="observed position noise [m] (velocity: 5x per s)")
    parser.add_argument("--margin", type=float, default=0.0, help="Replanner(margin=...) [m]")
    args = parser.parse_args(argv)
    rows = []
    for name in ("arm6", "ur5"):
        robot = cfpath.load_robot(name)
        for seed in range(args.first, args.first + args.scenes):
            rows.append(run_scene(robot, seed, curves=seed < args.first + args.curves, noise=args.noise,
                                  margin=args.margin))
            print(f"{name} {seed}: {rows[-1].get('skipped') or {k: rows[-1][k] for k in ('static_min', 'replan_min')}}",
                  file=sys.stderr)
    summary = []
    for name in ("arm6", "ur5", "all"):
        done = [r for r in rows if "skipped" not in r and (name == "all" or r["robot"] == name)]
        if not done:
            continue
        times = np.concatenate([r["times"] for r in done]) * 1e3
        cpu = np.concatenate([r["cpu_times"] for r in done]) * 1e3
        planned = np.concatenate([r["planned_cpu"] for r in done]) * 1e3
        ratios = np.array([r["energy_ratio"] for r in done])
        extra = np.array([r["energy_replan"] - r["energy_static"] for r in done])
        static_min = np.array([r["static_min"] for r in done])
        replan_min = np.array([r["replan_min"] for r in done])
        summary.append({
            "robot": name, "scenes": len(done),
            "skipped": sum("skipped" in r for r in rows if name == "all" or r["robot"] == name),
            "static<d0": float(np.mean(static_min < D0)), "replan<d0": float(np.mean(replan_min < D0)),
            "replan<d0-1mm": float(np.mean(replan_min < D0 - 1e-3)),
            "replan min p5 [m]": float(np.percentile(replan_min, 5)),
            "replan min p50 [m]": float(np.percentile(replan_min, 50)),
            "static min p50 [m]": float(np.percentile(static_min, 50)),
            "p50 [ms]": float(np.percentile(times, 50)), "p99 [ms]": float(np.percentile(times, 99)),
            "failures": int(sum(r["failures"] for r in done)), "stops": int(sum(r["stops"] for r in done)),
            "cpu p50 [ms]": float(np.percentile(cpu, 50)), "cpu p99 [ms]": float(np.percentile(cpu, 99)),
            "held": int(sum(r["held"] for r in done)), "planned": len(planned),
            "planned cpu p50 [ms]": float(np.percentile(planned, 50)) if planned.size else math.nan,
            "planned cpu max [ms]": float(planned.max()) if planned.size else math.nan,
            "energy ratio p5": float(np.percentile(ratios, 5)), "energy ratio p50": float(np.median(ratios)),
            "energy ratio p95": float(np.percentile(ratios, 95)), "energy ratio mean": float(ratios.mean()),
            "extra energy p50 [J]": float(np.median(extra)),
            "setup p50 [ms]": float(np.median([r["setup_ms"] for r in done])),
            "setup max [ms]": float(max(r["setup_ms"] for r in done)),
        })
    columns = [("robot", "s"), ("scenes", "d"), ("skipped", "d"), ("static<d0", ".2f"), ("replan<d0", ".2f"),
               ("replan<d0-1mm", ".2f"), ("replan min p5 [m]", ".4f"), ("replan min p50 [m]", ".4f"),
               ("static min p50 [m]", ".4f"), ("p50 [ms]", ".1f"), ("p99 [ms]", ".1f"), ("failures", "d"),
               ("stops", "d"), ("cpu p50 [ms]", ".1f"), ("cpu p99 [ms]", ".1f"), ("held", "d"), ("planned", "d"),
               ("planned cpu p50 [ms]", ".1f"), ("planned cpu max [ms]", ".1f"), ("energy ratio p5", ".3f"),
               ("energy ratio p50", ".3f"), ("energy ratio p95", ".3f"), ("energy ratio mean", ".3f"),
               ("extra energy p50 [J]", ".3f"), ("setup p50 [ms]", ".1f"), ("setup max [ms]", ".1f")]
    print(table(summary, columns))
    print("p50/p99 [ms]: wall time of every period that was not idle (held ones: the hold check); not in them: the "
          "set-up before the first period (distance models built once per run; 'setup' columns)")
    figures = plot(rows, RESULTS / "bench_moving")
    payload = {"d0": D0, "duration": DURATION, "first_seed": args.first, "noise": args.noise, "margin": args.margin,
               "summary": summary,
               "figures": [p.name for p in figures],
               "scenes": [{k: v for k, v in r.items() if k not in ("times", "cpu_times", "planned_cpu", "curves")}
                          for r in rows]}
    path = write_results("bench_moving", payload)
    print(f"wrote {path} and {', '.join(str(p) for p in figures)}")
    return payload


if __name__ == "__main__":
    main()

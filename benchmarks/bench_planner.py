"""Planning time of ``cfpath.plan`` (certificate included) and how it grows (issue 6 / planner targets).

* Headline: median wall time of one ``cfpath.plan`` call on arm6 (the paper's query, 10 s) with 1, 3 and 10
  obstacles, and on UR5 and Panda past one sphere. Targets on this 2-core machine: one obstacle <= 2 ms, three <= 5 ms.
* Growth with the number of obstacles (1, 3, 10, 30; nested scenes: the paper's sphere, + box + cylinder, + seeded
  random spheres away from the start and goal), with the trajectory duration (one obstacle), and with the number of
  via segments (the arm shuttles between start and goal, so every segment crosses the sphere and gets a window).
* Robustness: cfpath deforms one nominal path locally, so it can fail where a sampling planner would not. Over 8
  random cluttered scenes (10 and 30 obstacles packed into the arm's swept volume) the success count is reported.

Timing: each configuration is planned once untimed (builds the scene's distance checker), then all configurations are
timed round-robin, ``--repeat`` rounds, so that the load of the shared machine hits them alike; the median and p90 of
``plan.planning_time`` (measured inside ``plan``) are reported. Plots go to ``results/bench_planner.png``.

Run: ``python -m benchmarks planner [--repeat N]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, field

import numpy as np

try:
    from . import _tasks
    from ._common import RESULTS, table, write_results
    from ._layers import QueryCounter, layer_recorder, layer_table
except ImportError:  # run as a script
    import _tasks  # type: ignore[no-redef]
    from _common import RESULTS, table, write_results  # type: ignore[no-redef]
    from _layers import QueryCounter, layer_recorder, layer_table  # type: ignore[no-redef]

import cfpath

TARGETS_MS = {1: 2.0, 3: 5.0}
OBSTACLE_COUNTS = (1, 3, 10, 30)
DURATIONS = (2.5, 5.0, 10.0, 20.0, 40.0)
SEGMENTS = (1, 2, 4, 8, 16)
SCALING_BOX = _tasks.SCALING_BOX
CLUTTER_BOX = _tasks.CLUTTER_BOX
CLUTTER_SEEDS = tuple(range(8))
random_obstacles = _tasks.random_obstacles


@dataclass
class Case:
    """One planning query to time."""

    robot: cfpath.Robot
    scene: cfpath.Scene
    start: np.ndarray
    goal: np.ndarray
    duration: float
    kwargs: dict = field(default_factory=dict)
    times: list[float] = field(default_factory=list)
    plan: cfpath.Plan | None = None
    error: str | None = None

    def run(self) -> None:
        """Plan once; record the time (or the failure)."""
        try:
            self.plan = cfpath.plan(self.robot, self.scene, self.start, self.goal, self.duration, _tasks.CLEARANCE,
                                    **self.kwargs)
        except cfpath.PlanningError as exc:
            self.error = str(exc)
            return
        self.times.append(self.plan.planning_time)

    def result(self) -> dict:
        """Median and p90 of ``plan.planning_time`` [ms] and what the plan looks like, or the failure."""
        if self.error is not None or self.plan is None:
            return {"ok": False, "error": self.error}
        return {
            "ok": True,
            "median_ms": 1e3 * float(np.median(self.times)),
            "p90_ms": 1e3 * float(np.percentile(self.times, 90)),
            "runs": len(self.times),
            "windows": len(self.plan.windows),
            "certificate_samples": self.plan.certificate.samples if self.plan.certificate is not None else 0,
            "min_clearance_mm": 1e3 * self.plan.min_clearance,
        }


def measure(cases: list[Case], repeat: int) -> None:
    """One untimed call per case (builds its scene's checker), then ``repeat`` rounds over all cases.

    Round-robin, so that the load of this shared machine at any moment hits every case alike and the ratios between
    cases (the growth curves) stay meaningful even when the absolute numbers drift.
    """
    for case in cases:
        case.run()
        case.times.clear()
    for _ in range(repeat):
        for case in cases:
            if case.error is None:
                case.run()


def _panda_query(robot: cfpath.Robot) -> tuple[np.ndarray, np.ndarray, cfpath.Scene]:
    """Panda: home → joints 1 and 4 turned by 1.2 and 0.5 rad, a 5 cm sphere on the tool's path at mid-time."""
    start = robot.home.copy()
    goal = start.copy()
    goal[0] += 1.2
    goal[3] += 0.5
    centre = robot.tool_position(0.5 * (start + goal))
    return start, goal, cfpath.Scene([cfpath.Sphere(centre, 0.05)])


def build_cases() -> tuple[dict[str, Case], dict[str, list[tuple[float, Case]]]]:
    """The headline cases (by label) and the growth curves (x value, case); shared cases are timed once."""
    arm6 = cfpath.load_robot("arm6")
    by_count = {n: Case(arm6, cfpath.Scene(random_obstacles(arm6, n, 0)), arm6.home, _tasks.ARM6_GOAL, 10.0)
                for n in OBSTACLE_COUNTS}
    ur5_task = _tasks.ur5_sphere_task()
    panda = cfpath.load_robot("panda")
    p_start, p_goal, p_scene = _panda_query(panda)
    headline = {
        "arm6, 1 obstacle": by_count[1],
        "arm6, 3 obstacles": by_count[3],
        "arm6, 10 obstacles": by_count[10],
        "ur5, 1 sphere": Case(cfpath.load_robot("ur5"), ur5_task.scene(), ur5_task.start, ur5_task.goal,
                              ur5_task.duration),
        "panda, 1 sphere": Case(panda, p_scene, p_start, p_goal, 5.0),
    }
    scene = by_count[1].scene
    durations = [(T, by_count[1] if T == 10.0 else Case(arm6, scene, arm6.home, _tasks.ARM6_GOAL, T))
                 for T in DURATIONS]
    segments = []
    for m in SEGMENTS:
        # start, goal, start, goal, ...: m segments of 10 s, each crossing the sphere
        points = [arm6.home if k % 2 == 0 else _tasks.ARM6_GOAL for k in range(m + 1)]
        if m == 1:
            segments.append((m, by_count[1]))
        else:
            segments.append((m, Case(arm6, scene, points[0], points[-1], 10.0 * m, {"via": np.array(points[1:-1])})))
    curves = {"obstacles": [(n, by_count[n]) for n in OBSTACLE_COUNTS], "duration": durations, "segments": segments}
    return headline, curves


def robustness() -> list[dict]:
    """Success of cfpath over random cluttered scenes (each planned once)."""
    arm6 = cfpath.load_robot("arm6")
    rows = []
    for n in (10, 30):
        ok, times, errors = 0, [], []
        for seed in CLUTTER_SEEDS:
            scene = cfpath.Scene(random_obstacles(arm6, n, seed, CLUTTER_BOX))
            try:
                cfpath.plan(arm6, scene, arm6.home, _tasks.ARM6_GOAL, 10.0, _tasks.CLEARANCE)
                plan = cfpath.plan(arm6, scene, arm6.home, _tasks.ARM6_GOAL, 10.0, _tasks.CLEARANCE)
                ok += 1
                times.append(plan.planning_time)
            except cfpath.PlanningError as exc:
                errors.append({"seed": seed, "error": str(exc)})
        rows.append({"obstacles": n, "scenes": len(CLUTTER_SEEDS), "solved": ok,
                     "median_ms": 1e3 * float(np.median(times)) if times else float("nan"), "failures": errors})
    return rows


# -- random scenes (the headline) ------------------------------------------------------------------------------


def _percentiles(ms: list[float]) -> dict:
    if not ms:
        return {k: float("nan") for k in ("median_ms", "p90_ms", "p99_ms", "worst_ms")}
    a = np.asarray(ms)
    return {"median_ms": float(np.median(a)), "p90_ms": float(np.percentile(a, 90)),
            "p99_ms": float(np.percentile(a, 99)), "worst_ms": float(a.max())}


def random_scenes(seeds, ompl: bool = True) -> dict:
    """cfpath (and OMPL RRT-Connect + simplify, interleaved scene by scene) on the random scenes of
    :func:`_tasks.random_scene`: per robot the solved count, time percentiles, queries per plan, the heuristic
    layers used and the cfpath/OMPL ratio; every scene's outcome (seed, time, queries, layers) in ``scenes``."""
    have_ompl = ompl and _peers_available()
    out: dict = {"seeds": [int(s) for s in seeds], "clearance": _tasks.RANDOM_CLEARANCE,
                 "duration": _tasks.RANDOM_DURATION, "robots": {}}
    for name in _tasks.RANDOM_ROBOTS:
        robot = cfpath.load_robot(name)
        tasks = [_tasks.random_scene(robot, int(s)) for s in seeds]
        scenes = [t.scene() for t in tasks]
        peers = []
        for task, scene in zip(tasks, scenes):
            # the per-scene distance models, built outside the timing (as OMPL's model is): the obstacles', and the
            # one with the robot's self-collision columns that plan() uses by default (~2-4 ms to build per scene)
            scene.checker(robot)
            scene.distance_model(robot, self_collision=True)
            if have_ompl:
                from ._peers import OmplPlanner

                peers.append(OmplPlanner(robot, scene, task.clearance, _tasks.PEER_ACCELERATION, None))
        warm = _tasks.random_scene(robot, 10**6)  # one warm-up plan per robot: imports and first-call costs
        try:
            cfpath.plan(robot, warm.scene(), warm.start, warm.goal, warm.duration, warm.clearance)
        except cfpath.PlanningError:
            pass
        rows = []
        for k, (task, scene) in enumerate(zip(tasks, scenes)):
            row: dict = {"seed": task.seed, "obstacles": [ob.kind for ob in task.obstacles]}
            try:
                p = cfpath.plan(robot, scene, task.start, task.goal, task.duration, task.clearance)
                row.update(ok=True, ms=1e3 * p.planning_time, min_clearance=p.min_clearance,
                           windows=len(p.windows))
            except cfpath.PlanningError as exc:
                row.update(ok=False, error=str(exc)[:200])
            if have_ompl:
                res = peers[k].plan(task.start, task.goal, seed=task.seed + 1)
                row["ompl_ok"] = res.error is None
                row["ompl_ms"] = 1e3 * (res.phases.get("plan", 0.0) + res.phases.get("simplify", 0.0))
            rows.append(row)
        # untimed second pass: queries per plan and the layers used (wrapping costs time, so not in the timed pass)
        counter = QueryCounter()
        recorder = layer_recorder(counter)
        for task, scene, row in zip(tasks, scenes, rows):
            kwargs = {} if recorder is None else {"strategy": recorder.strategy}
            if recorder is not None:
                recorder.clear()
            counter.count = 0
            with counter:
                try:
                    cfpath.plan(robot, scene, task.start, task.goal, task.duration, task.clearance, **kwargs)
                except cfpath.PlanningError:
                    pass
                t_end = time.perf_counter()
            row["queries"] = counter.count
            if recorder is not None:
                row["layers"] = recorder.summary()
                row["layer_costs"] = recorder.costs(t_end, counter.count)
        out["robots"][name] = {"summary": _summary(rows, have_ompl), "scenes": rows}
    return out


def _peers_available() -> bool:
    try:
        from ._peers import availability
    except ImportError:
        return False
    return availability().get("ompl") is None


def _summary(rows: list[dict], have_ompl: bool) -> dict:
    ok = [r for r in rows if r["ok"]]
    s = {"scenes": len(rows), "solved": len(ok), **_percentiles([r["ms"] for r in ok]),
         "queries_median": float(np.median([r["queries"] for r in rows])),
         "queries_p90": float(np.percentile([r["queries"] for r in rows], 90)),
         "queries_max": int(max(r["queries"] for r in rows))}
    if have_ompl:
        ompl_ok = [r for r in rows if r["ompl_ok"]]
        s["ompl_solved"] = len(ompl_ok)
        s["ompl_median_ms"] = float(np.median([r["ompl_ms"] for r in ompl_ok])) if ompl_ok else float("nan")
        s["ratio_of_medians"] = s["median_ms"] / s["ompl_median_ms"]
        both = [r["ms"] / r["ompl_ms"] for r in rows if r["ok"] and r["ompl_ok"]]
        s["median_ratio"] = float(np.median(both)) if both else float("nan")
        s["solved_of_ompl_solved"] = sum(1 for r in ompl_ok if r["ok"])
    layers: dict[str, int] = {}
    for r in rows:
        for layer in r.get("layers", ()):
            layers[layer] = layers.get(layer, 0) + 1
    s["layers"] = layers  # scenes whose plan ended in each layer (see layer_recorder)
    s["layer_table"] = layer_table(rows)
    return s


def plot(curves: dict[str, list[dict]], path) -> None:
    """Three panels: time vs obstacles, vs duration, vs via segments."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), constrained_layout=True)
    specs = [("obstacles", "obstacles", "number of obstacles"), ("duration", "duration_s", "trajectory duration [s]"),
             ("segments", "segments", "number of via segments")]
    for ax, (key, x_key, label) in zip(axes, specs):
        rows = [r for r in curves[key] if r["ok"]]
        x = [r[x_key] for r in rows]
        ax.plot(x, [r["median_ms"] for r in rows], "o-", label="median")
        ax.plot(x, [r["p90_ms"] for r in rows], "s--", alpha=0.6, label="p90")
        ax.set_xlabel(label)
        ax.set_ylabel("planning time [ms]")
        if key != "duration":
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xticks(x)
            ax.set_xticklabels([str(v) for v in x])
            ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            ax.yaxis.set_major_formatter(ScalarFormatter())
            ax.yaxis.set_minor_formatter(NullFormatter())
        else:
            ax.set_ylim(bottom=0.0)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    axes[0].set_title("arm6, nested scenes (paper's 3 + random spheres)")
    axes[1].set_title("arm6, one sphere")
    axes[2].set_title("arm6 shuttling past one sphere")
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict:
    """Measure, print the tables, plot, write ``results/bench_planner.json``; return the payload."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks planner", description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=30, help="timed calls per configuration (default 30)")
    parser.add_argument("--seeds", type=int, default=len(_tasks.RANDOM_SEEDS),
                        help="random scenes per robot: seeds 0..N-1 (default 200)")
    parser.add_argument("--first-seed", type=int, default=0, help="first random seed (default 0)")
    parser.add_argument("--random-only", action="store_true", help="only the random scenes (no JSON, no plot)")
    parser.add_argument("--no-ompl", action="store_true", help="random scenes without the OMPL comparison")
    args = parser.parse_args(argv)
    t_begin = time.perf_counter()

    seeds = range(args.first_seed, args.first_seed + args.seeds)
    random_result = random_scenes(seeds, ompl=not args.no_ompl)
    print(f"random scenes (issue 13 generator, seeds {seeds.start}-{seeds.stop - 1}, d0 = "
          f"{_tasks.RANDOM_CLEARANCE} m, T = {_tasks.RANDOM_DURATION} s): cfpath.plan wall time (ms)")
    random_rows = [{"robot": name, **r["summary"]} for name, r in random_result["robots"].items()]
    cols = [("robot", ""), ("scenes", "d"), ("solved", "d"), ("median_ms", ".2f"), ("p90_ms", ".2f"),
            ("p99_ms", ".1f"), ("worst_ms", ".1f"), ("queries_median", ".0f"), ("queries_p90", ".0f")]
    if not args.no_ompl and "ompl_median_ms" in random_rows[0]:
        cols += [("ompl_solved", "d"), ("ompl_median_ms", ".2f"), ("ratio_of_medians", ".2f"), ("median_ratio", ".2f")]
    print(table(random_rows, cols))
    for row in random_rows:
        if row["layer_table"]:
            print(f"\n{row['robot']}: what each heuristic layer buys (solved: scenes it solved that the earlier "
                  "layers did not; ms, queries: spent in it over all scenes, untimed counting pass)")
            print(table(row["layer_table"], [("layer", ""), ("solved", "d"), ("reached", "d"), ("ms", ".0f"),
                                             ("queries", "d")]))
    if args.random_only:
        return random_result

    headline_cases, curve_cases = build_cases()
    unique = list({id(c): c for c in [*headline_cases.values(), *(c for v in curve_cases.values() for _, c in v)]}.values())
    measure(unique, args.repeat)
    rows = []
    for label, case in headline_cases.items():
        n = 1 if "1 " in label else (3 if "3 " in label else None)
        r = {"case": label, **case.result(), "target_ms": TARGETS_MS.get(n) if n else None}
        r["meets_target"] = bool(r["median_ms"] <= r["target_ms"]) if r["ok"] and r["target_ms"] else None
        rows.append(r)
    print("cfpath.plan wall time, certificate included (ms; d0 = 0.02 m)")
    cols = [("case", ""), ("median_ms", ".2f"), ("p90_ms", ".2f"), ("target", ""), ("windows", "d"),
            ("certificate_samples", "d"), ("min_clearance_mm", ".2f")]
    print(table([{**r, "target": f"<= {r['target_ms']:g}" if r["target_ms"] else "-"} for r in rows if r["ok"]], cols))
    for r in rows:
        if not r["ok"]:
            print(f"{r['case']}: FAILED: {r['error']}")

    curves: dict[str, list[dict]] = {}
    for key, x_key in (("obstacles", "obstacles"), ("duration", "duration_s"), ("segments", "segments")):
        curves[key] = [{x_key: x, **case.result()} for x, case in curve_cases[key]]
        print(f"\ngrowth with {key}")
        ok = [r for r in curves[key] if r["ok"]]
        print(table(ok, [(x_key, "g"), ("median_ms", ".2f"), ("p90_ms", ".2f"), ("windows", "d"),
                         ("certificate_samples", "d")]))
        for r in curves[key]:
            if not r["ok"]:
                print(f"{x_key} = {r[x_key]}: FAILED: {r['error']}")

    robust = robustness()
    print("\nrobustness: cluttered random scenes (spheres packed into the arm's swept volume)")
    print(table(robust, [("obstacles", "d"), ("scenes", "d"), ("solved", "d"), ("median_ms", ".1f")]))

    png = RESULTS / "bench_planner.png"
    RESULTS.mkdir(parents=True, exist_ok=True)
    plot(curves, png)
    payload = {"random_scenes": random_result, "headline": rows, "growth": curves, "robustness": robust, "targets_ms": TARGETS_MS,
               "repeat": args.repeat, "plot": png.name, "wall_time": time.perf_counter() - t_begin}
    path = write_results("bench_planner", payload)
    print(f"\nplot {png}\nwrote {path}")
    return payload


if __name__ == "__main__":
    main(sys.argv[1:])

"""Cost of self-collision planning: cfpath.plan on the random scenes with ``self_clearance=None`` (A: obstacles only)
and the default 5 mm (B: one robot–robot column per self-collision link pair), interleaved scene by scene.

Per robot: scenes both solve, how many B refuses (start or goal in self-collision), how many give bitwise the same
windows (the plans whose self pairs stay far from contact), and the median and total wall time of each (median of
``--rounds`` calls per scene, A and B alternating first). Writes ``benchmarks/results/bench_self_collision.json``.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

try:
    from . import _tasks
    from ._common import table, write_results
except ImportError:  # run as a script
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from benchmarks import _tasks
    from benchmarks._common import table, write_results

import cfpath


def _same_windows(a: cfpath.Plan, b: cfpath.Plan) -> bool:
    return len(a.windows) == len(b.windows) and all(
        wa.t_start == wb.t_start and wa.period == wb.period and np.array_equal(wa.amplitude, wb.amplitude)
        for wa, wb in zip(a.windows, b.windows))


def run(seeds, rounds: int) -> dict:
    out: dict = {"seeds": [int(s) for s in seeds], "rounds": rounds, "robots": {}}
    for name in _tasks.RANDOM_ROBOTS:
        robot = cfpath.load_robot(name)
        _ = robot.self_collision_pairs  # computed once per robot, outside the timing
        tasks = [_tasks.random_scene(robot, int(s)) for s in seeds]
        scenes = [t.scene() for t in tasks]
        for scene in scenes:  # the distance models, built outside the timing
            scene.checker(robot)
            scene.distance_model(robot, self_collision=True)
        rows = []
        for task, scene in zip(tasks, scenes):
            res: dict = {}
            times: dict = {"A": [], "B": []}
            for r in range(rounds):
                order = (("A", None), ("B", 0.005)) if r % 2 == 0 else (("B", 0.005), ("A", None))
                for key, self_clearance in order:
                    t0 = time.perf_counter()
                    try:
                        res[key] = cfpath.plan(robot, scene, task.start, task.goal, task.duration, task.clearance,
                                               self_clearance=self_clearance)
                    except cfpath.PlanningError as exc:
                        res[key] = exc
                    times[key].append(time.perf_counter() - t0)
            a, b = res["A"], res["B"]
            row = {"seed": task.seed, "A_ms": 1e3 * float(np.median(times["A"])),
                   "B_ms": 1e3 * float(np.median(times["B"])),
                   "A_ok": isinstance(a, cfpath.Plan), "B_ok": isinstance(b, cfpath.Plan)}
            if row["A_ok"] and row["B_ok"]:
                row.update(same=_same_windows(a, b), min_self_clearance=b.min_self_clearance)
            elif not row["B_ok"]:
                row.update(B_error=str(b)[:200], B_constraint=b.constraint)
            rows.append(row)
        both = [r for r in rows if r["A_ok"] and r["B_ok"]]
        summary = {
            "robot": name, "scenes": len(rows), "both_solved": len(both),
            "B_refused_self": sum(1 for r in rows if r.get("B_constraint") == "self_collision"),
            "identical": sum(r["same"] for r in both),
            "A_median_ms": float(np.median([r["A_ms"] for r in both])) if both else float("nan"),
            "B_median_ms": float(np.median([r["B_ms"] for r in both])) if both else float("nan"),
            "A_total_ms": sum(r["A_ms"] for r in both), "B_total_ms": sum(r["B_ms"] for r in both),
        }
        summary["ratio_total"] = summary["B_total_ms"] / summary["A_total_ms"] if both else float("nan")
        out["robots"][name] = {"summary": summary, "scenes": rows}
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m benchmarks self_collision", description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=30, help="random scenes per robot: seeds 0..N-1 (default 30)")
    parser.add_argument("--rounds", type=int, default=3, help="timed calls per scene and variant (default 3)")
    args = parser.parse_args(argv)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = run(range(args.seeds), args.rounds)
    rows = [r["summary"] for r in result["robots"].values()]
    print(table(rows, [("robot", "s"), ("both_solved", "d"), ("B_refused_self", "d"), ("identical", "d"),
                       ("A_median_ms", ".2f"), ("B_median_ms", ".2f"), ("A_total_ms", ".0f"), ("B_total_ms", ".0f"),
                       ("ratio_total", ".2f")]))
    write_results("bench_self_collision", result)
    return result


if __name__ == "__main__":
    main()

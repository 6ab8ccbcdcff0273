"""Cost of computed-torque control and of closed-loop rollouts (issue 4).

* One ComputedTorque evaluation (the bound law the simulator calls, and the checked ``torque()``) next to a bare
  ``pin.rnea`` call on the same state — target ratio <= 1.5.
* Wall time of a 10 s rollout at 1 kHz with RK4 on arm6, everything included (reference sampling, loop, tool and
  base-reaction post-processing, executed clearance every 10 ms) — target <= 0.3 s, i.e. >= 30× real time — next to
  the floor of its Pinocchio calls alone (4 ABA + 1 RNEA per step in a bare Python loop).

Run: ``python -m benchmarks control`` (or ``python benchmarks/bench_control.py``).
"""

from __future__ import annotations

import sys
import time

import numpy as np
import pinocchio as pin

try:
    from ._common import median_time, table, write_results
except ImportError:  # run as a script
    from _common import median_time, table, write_results  # type: ignore[no-redef]

import cfpath
from cfpath.control import ComputedTorque
from cfpath.control.simulate import simulate

ROBOTS = ("arm6", "ur5", "panda")
TARGET_RATIO = 1.5
TARGET_ROLLOUT_S = 0.3
ROLLOUT_S = 10.0
DT = 1e-3


def evaluation_rows() -> list[dict]:
    rows = []
    for name in ROBOTS:
        robot = cfpath.load_robot(name)
        m, d = robot.model, robot.model.createData()
        rng = np.random.default_rng(0)
        n = robot.nq
        q = np.clip(robot.home + rng.normal(scale=0.1, size=n), robot.lower, robot.upper)
        v, a = rng.normal(size=(2, n))
        ref = rng.normal(scale=0.1, size=(3, 16, n)) + np.stack([q, v, a])[:, None, :]
        ctc = ComputedTorque(robot)
        law = ctc.bind(*ref)
        x = np.concatenate([q, v, [1.0]])  # the homogeneous measured state [q; qd; 1] the simulator passes
        xq, xv = x[:n], x[n : 2 * n]
        q_d, v_d, a_d = ref[:, 7]

        cases = {  # (default arguments bind this robot's values: the closures are timed within this iteration)
            "bound law": lambda law=law, x=x, xq=xq, xv=xv: law(7, x, xq, xv),
            "torque()": lambda ctc=ctc, q=q, v=v, q_d=q_d, v_d=v_d, a_d=a_d: ctc.torque(q, v, q_d, v_d, a_d),
        }
        bare = lambda m=m, d=d, q=q, v=v, a=a: pin.rnea(m, d, q, v, a)  # noqa: E731
        for case, fn in cases.items():
            w, b = [], []
            for _ in range(5):  # interleave so machine load affects both alike
                w.append(median_time(fn, repeat=400, number=20))
                b.append(median_time(bare, repeat=400, number=20))
            tw, tb = float(np.median(w)), float(np.median(b))
            rows.append({"robot": name, "call": case, "ctc_us": tw * 1e6, "rnea_us": tb * 1e6, "ratio": tw / tb})
    return rows


def _floor_loop(robot: cfpath.Robot, steps: int) -> None:
    """The Pinocchio calls of an RK4 + computed-torque rollout, nothing else: 1 RNEA + 4 ABA per step."""
    m, d, dp = robot.model, robot.model.createData(), robot.model.createData()
    q, v, a = robot.home.copy(), np.zeros(robot.nq), np.zeros(robot.nq)
    rnea, aba = pin.rnea, pin.aba
    for _ in range(steps):
        tau = rnea(m, d, q, v, a)
        aba(m, dp, q, v, tau)
        aba(m, dp, q, v, tau)
        aba(m, dp, q, v, tau)
        aba(m, dp, q, v, tau)


def rollout_rows(repeat: int = 7) -> list[dict]:
    robot = cfpath.load_robot("arm6")
    move = np.array([1.0, 0.5, -0.5, 1.0, 0.8, 1.0])
    trajectory = cfpath.Trajectory.quintic(robot.home, robot.home + move, ROLLOUT_S)
    scene = cfpath.Scene([cfpath.Sphere([0.25, 0.25, 0.45], 0.05), cfpath.Box([0.0, -0.4, 0.2], [0.1, 0.1, 0.1])])
    plan = cfpath.Plan(
        robot=robot, scene=scene, trajectory=trajectory, nominal=trajectory, clearance=0.05, mode="fixed",
        min_clearance=0.0, min_clearance_time=0.0,
    )
    ctc = ComputedTorque(robot)
    steps = round(ROLLOUT_S / DT)
    variants = {
        "rk4 zoh (plan + scene)": lambda: simulate(plan, ctc, dt=DT),
        "rk4 zoh (bare trajectory)": lambda: simulate(trajectory, ctc, dt=DT),
        "rk4 continuous hold": lambda: simulate(trajectory, ctc, dt=DT, hold="continuous"),
        "euler zoh": lambda: simulate(trajectory, ctc, dt=DT, integrator="euler"),
        "floor: 1 rnea + 4 aba per step": lambda: _floor_loop(robot, steps),
    }
    times: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(repeat):  # interleaved
        for name, fn in variants.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    floor = float(np.median(times["floor: 1 rnea + 4 aba per step"]))
    rows = []
    for name, samples in times.items():
        wall = float(np.median(samples))
        rows.append(
            {"rollout": name, "wall_s": wall, "x_real_time": ROLLOUT_S / wall, "vs_floor": wall / floor, "steps": steps}
        )
    return rows


def main(argv: list[str] | None = None) -> dict:
    """Measure, print the tables, write ``results/bench_control.json``; return the payload."""
    evals = evaluation_rows()
    rollouts = rollout_rows()
    print(f"ComputedTorque evaluation vs bare pin.rnea (median µs per call; target ratio <= {TARGET_RATIO})")
    print(table(evals, [("robot", ""), ("call", ""), ("ctc_us", ".2f"), ("rnea_us", ".2f"), ("ratio", ".2f")]))
    print()
    print(f"{ROLLOUT_S:g} s rollout at {1 / DT:g} Hz on arm6 (median wall time; target <= {TARGET_ROLLOUT_S} s)")
    print(table(rollouts, [("rollout", ""), ("wall_s", ".3f"), ("x_real_time", ".1f"), ("vs_floor", ".2f")]))
    law_arm6 = next(r for r in evals if r["robot"] == "arm6" and r["call"] == "bound law")
    main_rollout = rollouts[0]
    payload = {
        "evaluation": evals,
        "rollouts": rollouts,
        "target_ratio": TARGET_RATIO,
        "target_rollout_s": TARGET_ROLLOUT_S,
        "arm6_law_ratio": law_arm6["ratio"],
        "arm6_rollout_s": main_rollout["wall_s"],
    }
    path = write_results("bench_control", payload)
    print(f"arm6: bound law {law_arm6['ratio']:.2f}× rnea; 10 s rollout {main_rollout['wall_s']:.3f} s "
          f"({main_rollout['x_real_time']:.0f}× real time)")
    print(f"wrote {path}")
    return payload


if __name__ == "__main__":
    main(sys.argv[1:])

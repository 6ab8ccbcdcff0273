"""Per-call cost of each Robot method next to the bare Pinocchio call it wraps (issue: wrappers within 1.5×).

Run: ``python -m benchmarks dynamics`` (or ``python benchmarks/bench_dynamics.py``).
"""

from __future__ import annotations

import sys

import numpy as np
import pinocchio as pin

try:
    from ._common import median_time, table, write_results
except ImportError:  # run as a script
    from _common import median_time, table, write_results  # type: ignore[no-redef]

import cfpath

ROBOTS = ("arm6", "ur5", "panda")


def cases(robot: cfpath.Robot):
    """(method name, wrapper call, bare Pinocchio call) for every Robot method."""
    m, d = robot.model, robot.model.createData()
    rng = np.random.default_rng(0)
    q = np.clip(robot.home + rng.normal(scale=0.1, size=robot.nq), robot.lower, robot.upper)
    v, a = rng.normal(size=(2, robot.nq))
    tau = robot.inverse_dynamics(q, v, a)
    fid = m.getFrameId(robot.tool_frame)
    lwa = pin.LOCAL_WORLD_ALIGNED

    def bare_tool_pose():
        pin.framesForwardKinematics(m, d, q)
        return d.oMf[fid].homogeneous

    return [
        ("mass_matrix", lambda: robot.mass_matrix(q), lambda: pin.crba(m, d, q)),
        ("coriolis", lambda: robot.coriolis(q, v), lambda: pin.computeCoriolisMatrix(m, d, q, v)),
        ("gravity", lambda: robot.gravity(q), lambda: pin.computeGeneralizedGravity(m, d, q)),
        ("inverse_dynamics", lambda: robot.inverse_dynamics(q, v, a), lambda: pin.rnea(m, d, q, v, a)),
        ("forward_dynamics", lambda: robot.forward_dynamics(q, v, tau), lambda: pin.aba(m, d, q, v, tau)),
        ("nonlinear_effects", lambda: robot.nonlinear_effects(q, v), lambda: pin.nonLinearEffects(m, d, q, v)),
        ("tool_pose", lambda: robot.tool_pose(q), bare_tool_pose),
        ("jacobian", lambda: robot.jacobian(q), lambda: pin.computeFrameJacobian(m, d, q, fid, lwa)),
    ]


def main(argv: list[str] | None = None) -> dict:
    """Measure, print the table, write ``results/bench_dynamics.json``; return the payload."""
    rows = []
    for name in ROBOTS:
        robot = cfpath.load_robot(name)
        for method, wrapped, bare in cases(robot):
            # interleave the two measurements so that machine load affects both alike
            w, b = [], []
            for _ in range(5):
                w.append(median_time(wrapped, repeat=400, number=20))
                b.append(median_time(bare, repeat=400, number=20))
            tw, tb = float(np.median(w)), float(np.median(b))
            rows.append({"robot": name, "method": method, "wrapper_us": tw * 1e6, "bare_us": tb * 1e6, "ratio": tw / tb})
    text = table(rows, [("robot", ""), ("method", ""), ("wrapper_us", ".2f"), ("bare_us", ".2f"), ("ratio", ".2f")])
    worst = max(rows, key=lambda r: r["ratio"])
    print("Robot method vs bare Pinocchio call (median µs per call; target ratio <= 1.5)")
    print(text)
    print(f"worst ratio {worst['ratio']:.2f} ({worst['robot']}.{worst['method']})")
    payload = {"rows": rows, "target_ratio": 1.5, "worst_ratio": worst["ratio"]}
    path = write_results("bench_dynamics", payload)
    print(f"wrote {path}")
    return payload


if __name__ == "__main__":
    main(sys.argv[1:])

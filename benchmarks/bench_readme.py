"""The numbers the README's "Honest numbers" quotes, recomputed from the code as it is (`python -m benchmarks readme`).

Every claim of that section that is not a planner-speed benchmark (those come from `bench_planner`) is printed here
with the value measured now: the demo's fixed-vs-optimised energy and peak power, the executed clearance and the goal
miss with an unmodelled payload (and with the payload modelled, or stiffer gains), the tracking error of the
zero-order-hold and continuous computed-torque laws, and the cost of a 10 s rollout. The JSON keeps them with the
machine description; the README quotes this script's output.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import cfpath
from cfpath.cli.demo import demo_scenarios
from cfpath.io.pipeline import run

try:  # run as `python -m benchmarks readme` or as a script
    from ._common import write_results
except ImportError:  # pragma: no cover
    from _common import write_results  # type: ignore[no-redef]


def demo_rows() -> dict[str, dict[str, float]]:
    """The demo's three runs: energy, peak power, peak torque, executed clearance, tracking error."""
    out = {}
    for label, scenario in demo_scenarios().items():
        result = run(scenario)
        m = result.rollout.metrics
        out[label] = {
            "energy_j": m.energy,
            "peak_power_w": m.peak_total_power,
            "peak_torque_nm": float(np.max(m.peak_torque)),
            "executed_clearance_m": m.min_clearance,
            "tracking_error_max_rad": m.tracking_error_max,
            "windows": len(result.plan.windows),
        }
    return out


def payload_rows() -> dict[str, dict[str, float]]:
    """The README's Python example: the optimised demo plan tracked with an unmodelled 0.5 kg payload, then with the
    payload modelled, then with stiffer gains (ω_n = 40 rad/s)."""
    robot = cfpath.load_robot("arm6")
    scene = cfpath.Scene([cfpath.Sphere([0.35, 0.25, 0.40], 0.05, name="ball"),
                          cfpath.Box([0.20, 0.40, 0.66], [0.08, 0.08, 0.08], rpy=[0, 0, 0.4])])
    plan = cfpath.plan(robot, scene, robot.home, [1.2, 0.4, 1.9, 0, 0.5, 0], 10.0, 0.05)
    plant = robot.with_payload(0.5)
    cases = {
        "unmodelled payload": cfpath.ComputedTorque(robot),
        "payload modelled": cfpath.ComputedTorque(plant),
        "stiffer gains (omega 40)": cfpath.ComputedTorque.from_natural_frequency(robot, 40.0),
    }
    out = {}
    for label, controller in cases.items():
        rollout = cfpath.simulate(plan, controller, plant=plant)
        m = rollout.metrics
        out[label] = {"rms_error_rad": m.tracking_error_rms, "final_error_rad": m.final_error,
                      "executed_clearance_m": m.min_clearance, "saturated": bool(m.saturated)}
    return out


def tracking_rows() -> dict[str, float]:
    """Tracking of the exact model: zero-order hold vs the continuous law, and a 10 s rollout's wall time."""
    robot = cfpath.load_robot("arm6")
    plan = cfpath.plan(robot, cfpath.Scene([cfpath.Sphere([0.35, 0.25, 0.40], 0.05)]), robot.home,
                       [1.2, 0.4, 1.9, 0, 0.5, 0], 10.0, 0.05)
    ctc = cfpath.ComputedTorque(robot)
    out = {}
    for hold in ("zoh", "continuous"):
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            rollout = cfpath.simulate(plan, ctc, hold=hold)
            best = min(best, time.perf_counter() - t0)
        out[f"{hold}_tracking_error_max_rad"] = rollout.metrics.tracking_error_max
        out[f"{hold}_rollout_s"] = best
    return out


def main(argv: list[str] | None = None) -> int:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)
    demo = demo_rows()
    fixed, optimised = demo["paper_fixed"], demo["paper_optimised"]
    print("demo (cfpath demo): fixed vs optimised")
    for key in ("energy_j", "peak_power_w", "peak_torque_nm", "executed_clearance_m", "tracking_error_max_rad"):
        ratio = optimised[key] / fixed[key] if fixed[key] else float("nan")
        print(f"  {key:<24} fixed {fixed[key]:.4g}  optimised {optimised[key]:.4g}  ratio {ratio:.3g}")
    print(f"  three obstacles: {demo['three_obstacles']['windows']} window(s), "
          f"energy {demo['three_obstacles']['energy_j']:.4g} J")
    payload = payload_rows()
    print("README example: arm6, ball + box, 0.5 kg payload on the plant")
    for label, row in payload.items():
        print(f"  {label:<26} rms {row['rms_error_rad']:.3g} rad, final {row['final_error_rad']:.3g} rad, "
              f"executed clearance {row['executed_clearance_m']:.4g} m, saturated {row['saturated']}")
    tracking = tracking_rows()
    print("exact model, one sphere, 10 s at 1 kHz, RK4")
    for key, value in tracking.items():
        print(f"  {key:<36} {value:.3g}")
    write_results("bench_readme", {"demo": demo, "payload": payload, "tracking": tracking})
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

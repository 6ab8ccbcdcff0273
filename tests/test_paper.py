"""The paper's claim on its own scene: the optimised plan costs less energy and torque than the fixed one."""

from __future__ import annotations

from pathlib import Path

import cfpath
from cfpath.io.scenario import load_scenario

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def plan_example(name: str) -> cfpath.Plan:
    scenario = load_scenario(EXAMPLES / f"{name}.toml")
    robot = scenario.load_robot()
    return cfpath.plan(robot, scenario.scene(), **scenario.plan_arguments(robot))


def test_optimised_uses_less_energy_than_fixed_on_the_demo_scene():
    fixed, optimised = plan_example("paper_fixed"), plan_example("paper_optimised")
    assert fixed.mode == "fixed" and optimised.mode == "optimised"
    # both are safe; the optimised one keeps exactly d0, the fixed one deviates more than needed
    assert optimised.min_clearance >= 0.05 and fixed.min_clearance >= optimised.min_clearance
    comparison = cfpath.compare({"fixed": fixed, "optimised": optimised}, cfpath.ComputedTorque(fixed.robot))
    ratio = comparison.ratio("energy", "optimised", "fixed")
    # measured 0.67 (4.71 J vs 7.00 J): the smaller deviation needs less joint motion and torque
    assert ratio < 1.0, f"optimised/fixed energy ratio {ratio:.3f}\n{comparison.format(reference='fixed')}"
    for label in ("fixed", "optimised"):
        assert comparison.table[label]["tracking_error_rms"] < 1e-3
        assert comparison.table[label]["min_clearance"] >= 0.05 - 1e-3

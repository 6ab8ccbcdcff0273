"""One call from a scenario to a plan and its closed-loop rollout: robot → scene → plan → controller → rollout."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..control.law import ComputedTorque, Controller, PDGravity
from ..control.simulate import Rollout, simulate
from ..errors import InvalidArgument
from ..model import Robot
from ..planning import Plan, plan
from .scenario import Scenario

__all__ = ["Run", "build_controller", "run"]


@dataclass(frozen=True)
class Run:
    """Everything one scenario produced.

    Attributes:
        scenario: The scenario.
        plan: The certified plan (its ``robot`` is the controller's model).
        controller: The tracking controller.
        plant: The simulated robot (the model, or the model with payload / mass scale).
        rollout: The closed-loop simulation.
    """

    scenario: Scenario
    plan: Plan
    controller: Controller
    plant: Robot
    rollout: Rollout


def build_controller(robot: Robot, spec: dict[str, Any]) -> Controller:
    """The controller a scenario's ``[controller]`` table describes (see :mod:`cfpath.io.scenario`)."""
    kind = spec.get("type", "ctc")
    kp, kv, omega = spec.get("kp"), spec.get("kv"), spec.get("omega")
    if kind == "ctc":
        if kp is None and kv is None and omega is not None:
            return ComputedTorque.from_natural_frequency(robot, omega)
        return ComputedTorque(robot, kp, kv)
    if kind == "pd":
        if kp is None or kv is None:
            return PDGravity.from_natural_frequency(robot, 20.0 if omega is None else omega)
        return PDGravity(robot, kp, kv)
    raise InvalidArgument(f"controller type must be 'ctc' or 'pd', got {kind!r}")


def run(scenario: Scenario, robot: Robot | None = None) -> Run:
    """Plan the scenario, then track the plan on the (possibly mismatched) plant.

    Args:
        scenario: The scenario.
        robot: The already loaded robot of the scenario, to skip loading it again.

    Raises:
        ScenarioError: Invalid scenario fields (against the robot: joint counts, limits).
        PlanningError: No admissible trajectory (see :func:`cfpath.plan`).
    """
    robot = scenario.load_robot() if robot is None else robot
    result = plan(robot, scenario.scene(), **scenario.plan_arguments(robot))
    controller = build_controller(robot, scenario.controller)
    plant = scenario.plant_robot(robot)
    rollout = simulate(result, controller, plant=plant, dt=scenario.dt)
    return Run(scenario, result, controller, plant, rollout)

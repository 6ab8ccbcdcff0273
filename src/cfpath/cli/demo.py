"""The paper's study on the Table 1 arm, as scenarios: one sphere with a fixed amplitude and period (the paper's
first round, Fig. 2–5, 7, 10), the same sphere optimised (Fig. 6, 8, 9, 11), and three heterogeneous obstacles
(Fig. 12). ``examples/*.toml`` hold the same scenarios as files (a test keeps them equal).

``cfpath demo --moving`` runs :data:`MOVING_SCENARIO` instead (:func:`moving_demo`): a sphere crossing the arm's
nominal tool path at 0.2 m/s; the *static* plan, made against the sphere frozen where it is at t = 0 (what a one-shot
planner sees), collides with it; the *replanned* rollout (:class:`cfpath.Replanner`, every 50 ms from the desired state
against the observed sphere) clears it. Both are tracked on the same plant and measured against the moving sphere
at the true times."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..io.scenario import Scenario, parse_scenario

if TYPE_CHECKING:
    from ..control.law import Controller
    from ..control.simulate import Rollout
    from ..geometry.scene import Scene
    from ..model import Robot
    from ..planning import Plan
    from ..replan import Replanner

__all__ = ["DEMO_SCENARIOS", "MOVING_SCENARIO", "MovingDemo", "demo_scenarios", "frozen", "moving_demo"]

_COMMON: dict[str, Any] = {
    "robot": "arm6",
    "start": [0.0, 0.0, 1.5708, 0.0, 0.0, 0.0],
    "goal": [1.2, 0.4, 1.9, 0.0, 0.5, 0.0],
    "duration": 10.0,
    "clearance": 0.05,
    "controller": {"type": "ctc"},
}
_SPHERE = {"type": "sphere", "name": "sphere", "center": [0.35, 0.25, 0.40], "radius": 0.05}

#: Scenario tables of the demo, by label (the same content as ``examples/<label>.toml``).
DEMO_SCENARIOS: dict[str, dict[str, Any]] = {
    "paper_fixed": {
        **_COMMON,
        # the paper's literal a = A (θf − θi) with a per-joint A chosen by hand: raise shoulder and elbow
        "paper_A": [0.0, 0.4, 0.25, 0.0, 0.0, 0.0],
        "period": 6.0,
        "obstacles": [_SPHERE],
    },
    "paper_optimised": {**_COMMON, "obstacles": [_SPHERE]},
    "three_obstacles": {
        **_COMMON,
        "start": "home",
        "controller": {"type": "ctc", "omega": 20.0},
        "obstacles": [
            _SPHERE,
            {"type": "box", "name": "box", "center": [0.20, 0.40, 0.66], "size": [0.08, 0.08, 0.08], "rpy": [0.0, 0.0, 0.4]},
            {"type": "cylinder", "name": "cylinder", "center": [0.60, 0.12, 0.42], "radius": 0.03, "length": 0.12,
             "rpy": [math.pi / 2, 0.0, 0.0]},
        ],
    },
}


def demo_scenarios() -> dict[str, Scenario]:
    """The demo's scenarios, validated."""
    return {label: parse_scenario(table) for label, table in DEMO_SCENARIOS.items()}


#: The moving-obstacle demo (``cfpath demo --moving``; ``examples/moving_crossing.toml`` holds the same): arm6 from
#: home to the paper's goal in 5 s; the sphere's centre crosses the nominal tool path at t = 2.5 s moving at
#: 0.2 m/s along +y (its ``center`` is its position at t = 0, 0.5 m before the crossing).
MOVING_SCENARIO: dict[str, Any] = {
    "robot": "arm6",
    "start": "home",
    "goal": [1.2, 0.4, 1.9, 0.0, 0.5, 0.0],
    "duration": 5.0,
    "clearance": 0.05,
    "bump": "smooth",
    "controller": {"type": "ctc"},
    "obstacles": [{"type": "sphere", "name": "ball", "center": [0.3945, -0.2301, 0.5154], "radius": 0.05,
                   "motion": {"velocity": [0.0, 0.2, 0.0]}}],
}
#: How the demo replans: every 50 ms, exact sensing.
MOVING_PERIOD = 0.05


def frozen(scene: Scene, t: float = 0.0) -> Scene:
    """The scene with every moving obstacle frozen where it is at time ``t`` [s] (what a one-shot planner sees)."""
    from ..geometry.moving import shifted
    from ..geometry.scene import Scene

    return Scene([dataclasses.replace(shifted(ob, t), motion=None) if getattr(ob, "motion", None) is not None else ob
                  for ob in scene.obstacles], allowed=scene.allowed)


@dataclass(frozen=True)
class MovingDemo:
    """What :func:`moving_demo` produced.

    Attributes:
        scenario: The scenario (its scene holds the moving sphere).
        static: The static plan (made against the sphere frozen at t = 0), with ``scene`` the true moving scene so
            that its rollouts are measured against the moving sphere; its certificate is against the frozen one.
        controller: The tracking controller.
        static_rollout: The static plan tracked as it is.
        replanned_rollout: The rollout with replanning (``replanned_rollout.replan`` is its
            :class:`~cfpath.replan.ReplanReport`).
        replanner: The replanner used.
    """

    scenario: Scenario
    static: Plan
    controller: Controller
    static_rollout: Rollout
    replanned_rollout: Rollout
    replanner: Replanner


def moving_demo(scenario: Scenario | None = None, robot: Robot | None = None,
                replanner: Replanner | None = None) -> MovingDemo:
    """Plan ``scenario`` (default :data:`MOVING_SCENARIO`) against its obstacles frozen at t = 0, then track that
    plan twice on the scenario's plant: as it is, and replanned every period by ``replanner`` (default every
    :data:`MOVING_PERIOD` s, exact sensing) against the true moving obstacles.

    Raises:
        PlanningError: The static plan has no admissible trajectory.
    """
    from ..control.simulate import simulate
    from ..io.pipeline import build_controller
    from ..planning import plan
    from ..replan import Replanner

    scenario = parse_scenario(MOVING_SCENARIO) if scenario is None else scenario
    robot = scenario.load_robot() if robot is None else robot
    replanner = Replanner(period=MOVING_PERIOD) if replanner is None else replanner
    truth = scenario.scene()
    static = plan(robot, frozen(truth), **scenario.plan_arguments(robot))
    static = dataclasses.replace(static, scene=truth)
    controller = build_controller(robot, scenario.controller)
    plant = scenario.plant_robot(robot)
    kept = simulate(static, controller, plant=plant, dt=scenario.dt)
    replanned = simulate(static, controller, plant=plant, dt=scenario.dt, replan=replanner)
    return MovingDemo(scenario, static, controller, kept, replanned, replanner)

"""Scenario files: the examples load and plan; every invalid field gives a ScenarioError naming it."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import cfpath
from cfpath.io.scenario import load_scenario

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

BASE = """
robot = "arm6"
start = [0.0, 0.0, 1.5708, 0.0, 0.0, 0.0]
goal = [1.2, 0.4, 1.9, 0.0, 0.5, 0.0]
duration = 10.0
clearance = 0.05
[[obstacles]]
type = "sphere"
center = [0.35, 0.25, 0.40]
radius = 0.05
"""


def write(tmp_path, text: str) -> Path:
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("name", sorted(p.stem for p in EXAMPLES.glob("*.toml")))
def test_examples_load_and_plan(name):
    scenario = load_scenario(EXAMPLES / f"{name}.toml")
    robot = scenario.load_robot()
    plan = cfpath.plan(robot, scenario.scene(), **scenario.plan_arguments(robot))
    assert plan.min_clearance >= scenario.clearance


def test_fixed_example_uses_the_literal_form():
    scenario = load_scenario(EXAMPLES / "paper_fixed.toml")
    robot = scenario.load_robot()
    args = scenario.plan_arguments(robot)
    np.testing.assert_allclose(args["amplitude"], scenario.paper_A * (scenario.goal - args["start"]))


def test_goal_table_is_a_pose_and_paths_are_relative(tmp_path):
    text = BASE.replace('goal = [1.2, 0.4, 1.9, 0.0, 0.5, 0.0]', "").replace("clearance = 0.05", "clearance = 0.05\n[goal]\nposition = [0.3, 0.2, 0.5]\nrpy = [0.0, 1.57, 0.0]")
    scenario = load_scenario(write(tmp_path, text))
    assert scenario.goal.shape == (4, 4)
    np.testing.assert_allclose(scenario.goal[:3, 3], [0.3, 0.2, 0.5])
    (tmp_path / "arm.urdf").write_text(cfpath.model.dh.arm6_urdf_string())
    scenario = load_scenario(write(tmp_path, BASE.replace('robot = "arm6"', 'robot = "arm.urdf"')))
    assert Path(scenario.robot) == tmp_path / "arm.urdf"
    assert scenario.load_robot().nq == 6


@pytest.mark.parametrize(
    "old, new, field",
    [
        ('robot = "arm6"\n', "", "robot"),
        ("duration = 10.0", 'duration = "ten"', "duration"),
        ("radius = 0.05", "radius = -0.05", "obstacles[0].radius"),
        ("radius = 0.05", "radius = nan", "obstacles[0].radius"),
        ('robot = "arm6"', 'robot = "arm7"', "robot"),
        ("clearance = 0.05", "clearance = 0.05\ncleareance = 1", "cleareance"),
        ('type = "sphere"', 'type = "cone"', "obstacles[0].type"),
        ("center = [0.35, 0.25, 0.40]", "center = [0.35, 0.25]", "obstacles[0].center"),
        ("radius = 0.05", "", "obstacles[0].radius"),
        ("start = [0.0, 0.0, 1.5708, 0.0, 0.0, 0.0]", "start = [0.0, 0.0, 1.5708]", "start"),
        ("start = [0.0, 0.0, 1.5708, 0.0, 0.0, 0.0]", "start = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]", "start"),
        ("radius = 0.05", "radius = 0.05\n[controller]\ntype = \"lqr\"", "controller.type"),
        ("radius = 0.05", "radius = 0.05\n[plant]\nmass_scale = 0", "plant.mass_scale"),
        ("duration = 10.0", "duration = 10.0\namplitude = 0.1\npaper_A = 0.1", "paper_A"),
    ],
)
def test_bad_fields_name_the_field(tmp_path, old, new, field):
    assert old in BASE
    path = write(tmp_path, BASE.replace(old, new, 1))
    with pytest.raises(cfpath.ScenarioError) as err:
        scenario = load_scenario(path)
        scenario.load_robot()
    assert err.value.field == field, str(err.value)
    assert str(err.value).startswith(field)


def test_unreadable_and_malformed_files(tmp_path):
    with pytest.raises(cfpath.ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "missing.toml")
    with pytest.raises(cfpath.ScenarioError, match="not valid TOML"):
        load_scenario(write(tmp_path, "robot = [1,"))


@pytest.mark.parametrize("label", ["paper_fixed", "paper_optimised", "three_obstacles"])
def test_demo_scenarios_equal_the_example_files(label):
    from cfpath.cli.demo import demo_scenarios

    demo, example = demo_scenarios()[label], load_scenario(EXAMPLES / f"{label}.toml")
    robot = example.load_robot()
    a, b = demo.plan_arguments(robot), example.plan_arguments(robot)
    for key in a:
        if a[key] is None or isinstance(a[key], str):
            assert a[key] == b[key], key
        else:
            np.testing.assert_allclose(a[key], b[key], err_msg=key)
    assert demo.controller == example.controller and demo.dt == example.dt
    assert len(demo.obstacles) == len(example.obstacles)
    for x, y in zip(demo.obstacles, example.obstacles):
        assert type(x) is type(y) and x.name == y.name
        np.testing.assert_allclose(x.placement().homogeneous, y.placement().homogeneous, atol=1e-12)
        np.testing.assert_allclose(x.shape().computeVolume(), y.shape().computeVolume())


@pytest.mark.parametrize(
    "controller, field",
    [
        ('type = "pd"\nkp = 5.0', "controller.kv"),
        ('type = "ctc"\nomega = 10.0\nkp = 100.0', "controller.omega"),
    ],
)
def test_controller_fields_are_never_silently_dropped(tmp_path, controller, field):
    with pytest.raises(cfpath.ScenarioError) as err:
        load_scenario(write(tmp_path, BASE + f"\n[controller]\n{controller}\n"))
    assert err.value.field == field


def test_plant_payload_com_needs_a_payload_and_via_must_be_inside_the_limits(tmp_path):
    with pytest.raises(cfpath.ScenarioError) as err:
        load_scenario(write(tmp_path, BASE + "\n[plant]\npayload_com = [0.0, 0.0, 0.1]\n"))
    assert err.value.field == "plant.payload_com"
    text = BASE.replace("duration = 10.0", "via = [[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]\nduration = 10.0")
    with pytest.raises(cfpath.ScenarioError) as err:
        load_scenario(write(tmp_path, text)).load_robot()
    assert err.value.field == "via[0]" and "outside the joint limits" in str(err.value)


def test_fallback_and_seed_fields():
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    from cfpath.io.scenario import parse_scenario as parse_dict

    def parse_scenario(text):
        return parse_dict(tomllib.loads(text))

    base = 'robot = "arm6"\nstart = "home"\ngoal = [1.2, 0.4, 1.9, 0, 0.5, 0]\nduration = 10.0\nclearance = 0.05\n'
    scenario = parse_scenario(base + 'fallback = "ompl"\nseed = 7\n')
    robot = scenario.load_robot()
    arguments = scenario.plan_arguments(robot)
    assert arguments["fallback"] == "ompl" and arguments["seed"] == 7
    assert parse_scenario(base).plan_arguments(robot)["fallback"] is None
    with pytest.raises(cfpath.ScenarioError, match="fallback"):
        parse_scenario(base + 'fallback = "rrt"\n')
    with pytest.raises(cfpath.ScenarioError, match="seed"):
        parse_scenario(base + "seed = -1\n")

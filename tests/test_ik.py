"""Inverse kinematics: position-only goals, and unreachable goals reported against the arm's reach.

Reach and misses are checked against independent math: the analytic reach of a planar two-link arm, and dense random
sampling of the UR5's configurations (no configuration may get farther than the reported reach, nor closer to the
goal than the reported miss).
"""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
import pytest

import cfpath
from cfpath.io.pipeline import run
from cfpath.io.scenario import parse_scenario
from cfpath.model.ik import ToolGoal, goal_configuration, reach, solve_ik

FAR = np.array([2.0, 0.0, 0.5])  # beyond the UR5's reach


@pytest.fixture(scope="module")
def ur5():
    return cfpath.load_robot("ur5")


def _tool(robot, q) -> pin.SE3:
    """The tool pose at ``q`` from Pinocchio directly (a fresh workspace)."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, np.asarray(q, dtype=float))
    return data.oMf[robot.model.getFrameId(robot.tool_frame)]


def _sampled_positions(robot, n=20000) -> np.ndarray:
    """Tool positions at ``n`` uniform random configurations inside the limits [m]."""
    rng = np.random.default_rng(7)
    lower, upper = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId(robot.tool_frame)
    out = np.empty((n, 3))
    for k, q in enumerate(rng.uniform(lower, upper, size=(n, robot.nq))):
        pin.framesForwardKinematics(model, data, q)
        out[k] = data.oMf[fid].translation
    return out


def test_position_only_goal_keeps_the_tool_down_and_costs_less_than_rpy_zero(ur5):
    """The issue's case: a UR5 position goal with rpy = [0, 0, 0] flips the tool upward (≈ π rad of tool rotation)
    and costs far more energy; orientation = "free" reaches the position within 1e-4 m with little rotation."""
    target = _tool(ur5, [0.8, -1.4, 1.8, -1.97, -1.57, 0.0]).translation
    runs = {}
    for label, goal in (("free", {"position": target.tolist(), "orientation": "free"}),
                        ("rpy0", {"position": target.tolist(), "rpy": [0.0, 0.0, 0.0]})):
        scenario = parse_scenario({"robot": "ur5", "start": "home", "goal": goal, "duration": 4.0, "clearance": 0.02,
                                   "dt": 2e-3})
        runs[label] = run(scenario, ur5)
    start = _tool(ur5, ur5.home)
    free, rpy0 = (_tool(ur5, runs[k].plan.goal) for k in ("free", "rpy0"))
    assert np.linalg.norm(free.translation - target) < 1e-4
    assert np.linalg.norm(rpy0.translation - target) < 1e-4
    turned = {k: float(np.linalg.norm(pin.log3(start.rotation.T @ T.rotation))) for k, T in (("free", free),
                                                                                              ("rpy0", rpy0))}
    assert turned["rpy0"] > 3.0 and turned["free"] < 0.5 * np.pi  # rpy0 flips the tool; free does not
    assert (start.rotation[:, 2] @ [0, 0, 1]) < -0.99 and (free.rotation[:, 2] @ [0, 0, 1]) < -0.5  # still down
    motion = {k: float(np.abs(runs[k].plan.goal - ur5.home).sum()) for k in runs}
    energy = {k: runs[k].rollout.metrics.energy for k in runs}
    assert motion["free"] < 0.5 * motion["rpy0"]
    assert energy["free"] < 0.5 * energy["rpy0"]


def test_tool_goal_api_and_solve_ik_orientation_false(ur5):
    target = _tool(ur5, [0.3, -1.2, 1.5, -1.8, -1.57, 0.2])
    goal = ToolGoal(target.translation)
    assert goal.free_orientation and goal.pose is None and "orientation free" in repr(goal)
    q = goal_configuration(ur5, goal, ur5.home)
    assert np.linalg.norm(_tool(ur5, q).translation - target.translation) < 1e-4
    pose = ToolGoal.from_rpy(target.translation, pin.rpy.matrixToRpy(target.rotation))
    np.testing.assert_allclose(pose.pose, target.homogeneous, atol=1e-12)
    q_pose = goal_configuration(ur5, target.homogeneous, ur5.home)
    assert np.linalg.norm(pin.log6(target.actInv(_tool(ur5, q_pose))).vector) < 2e-4
    q_ignored = solve_ik(ur5, target.homogeneous, ur5.home, orientation=False)  # the pose's orientation ignored
    np.testing.assert_allclose(q_ignored, q, atol=1e-12)
    np.testing.assert_array_equal(goal_configuration(ur5, ur5.home, ur5.home), ur5.home)
    with pytest.raises(cfpath.InvalidArgument, match="orientation=True needs"):
        solve_ik(ur5, goal, ur5.home, orientation=True)
    with pytest.raises(cfpath.InvalidArgument, match="not a rotation matrix"):
        ToolGoal([0.3, 0.0, 0.3], 2 * np.eye(3))
    with pytest.raises(cfpath.InvalidArgument, match="goal position"):
        ToolGoal([0.3, np.nan, 0.3])


def test_reach_is_the_farthest_the_tool_gets(ur5):
    r = reach(ur5)
    np.testing.assert_allclose(r.center, ur5.model.jointPlacements[1].translation, atol=1e-12)
    assert r.joint == "shoulder_pan_joint"
    d = np.linalg.norm(_sampled_positions(ur5) - r.center, axis=1)
    assert d.max() <= r.radius + 1e-9  # nothing sampled gets farther
    assert d.max() > r.radius - 0.03  # and the reported reach is nearly attained by sampling
    assert r.radius <= r.chain_bound


def test_unreachable_goal_reports_the_reach_and_the_true_miss(ur5):
    """Was "best attempt misses it by 2.01 m" for a point 1.09 m beyond the reach."""
    with pytest.raises(cfpath.PlanningError) as err:
        solve_ik(ur5, ToolGoal.from_rpy(FAR, [0.0, 0.0, 0.0]), ur5.home, restarts=4)
    message = str(err.value)
    r = reach(ur5)
    distance = float(np.linalg.norm(FAR - r.center))
    assert err.value.constraint == "ik"
    assert f"out of reach by {distance - r.radius:#.3g} m" in message
    assert f"{distance:#.3g} m from the origin of the first joint 'shoulder_pan_joint'" in message
    assert f"gets at most {r.radius:#.3g} m from there" in message
    nearest = float(re.search(r"nearest tool position is ([0-9.]+) m", message).group(1))
    assert abs(nearest - err.value.amount) < 5e-3
    sampled = np.linalg.norm(_sampled_positions(ur5, 5000) - FAR, axis=1).min()
    assert distance - r.radius - 1e-9 <= err.value.amount <= sampled + 1e-9  # the true miss: no sample does better
    assert err.value.amount < distance - r.radius + 0.05


PLANAR = """<robot name="planar">
  <link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial><collision><origin xyz="0.5 0 0"/><geometry><box size="1 0.05 0.05"/></geometry></collision></link>
  <link name="l2"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial><collision><origin xyz="0.3 0 0"/><geometry><box size="0.6 0.05 0.05"/></geometry></collision></link>
  <link name="tip"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.2"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="2" effort="50"/></joint>
  <joint name="elbow" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="1 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" velocity="2" effort="50"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.6 0 0"/></joint>
</robot>"""


@pytest.fixture
def planar(tmp_path):
    path = tmp_path / "planar.urdf"
    path.write_text(PLANAR)
    return cfpath.load_robot(str(path), tool_frame="tip")


def test_planar_arm_reach_and_misses_are_analytic(planar):
    """Links of 1 m and 0.6 m in the plane z = 0.2 m: reach 1.6 m; a point at 2.5 m in the plane misses by 0.9 m,
    a point 0.3 m above a reachable one misses by 0.3 m."""
    r = reach(planar)
    assert r.radius == pytest.approx(1.6, abs=1e-6) and r.chain_bound == pytest.approx(1.6, abs=1e-12)
    with pytest.raises(cfpath.PlanningError, match=r"out of reach by 0\.900 m: it is 2\.50 m from the origin of the "
                                                   r"first joint 'shoulder'.*at most 1\.60 m.*nearest tool position is "
                                                   r"0\.900 m"):
        solve_ik(planar, ToolGoal([2.5, 0.0, 0.2]), [0.1, 0.1])
    with pytest.raises(cfpath.PlanningError, match="inside the reach sphere") as err:
        solve_ik(planar, ToolGoal([1.0, 0.5, 0.5]), [0.1, 0.1])
    assert err.value.amount == pytest.approx(0.3, abs=1e-6)


def test_a_reachable_position_with_an_unreachable_orientation_says_so(planar):
    q = solve_ik(planar, ToolGoal([1.0, 0.5, 0.2]), [0.1, 0.1])
    assert np.linalg.norm(_tool(planar, q).translation - [1.0, 0.5, 0.2]) < 1e-5
    tilted = ToolGoal.from_rpy([1.0, 0.5, 0.2], [0.5, 0.0, 0.0])  # a roll the planar arm cannot make
    with pytest.raises(cfpath.PlanningError, match=r'goal orientation unreachable.*position alone is reachable '
                                                   r'\(orientation = "free"') as err:
        solve_ik(planar, tilted, [0.1, 0.1])
    assert err.value.constraint == "ik" and err.value.amount > 0.4


def test_scenario_goal_orientation_field():
    base = {"robot": "ur5", "start": "home", "duration": 4.0, "clearance": 0.02}
    scenario = parse_scenario({**base, "goal": {"position": [0.3, 0.3, 0.3], "orientation": "free"}})
    assert isinstance(scenario.goal, ToolGoal) and scenario.goal.free_orientation
    for goal, field, what in (
        ({"position": [0.3, 0.3, 0.3]}, "goal.rpy", 'orientation = "free" for position-only IK'),
        ({"position": [0.3, 0.3, 0.3], "orientation": "fixed"}, "goal.orientation", 'must be "free"'),
        ({"position": [0.3, 0.3, 0.3], "orientation": "free", "rpy": [0, 0, 0]}, "goal.rpy", "one or the other"),
        ({"orientation": "free"}, "goal.position", "missing"),
    ):
        with pytest.raises(cfpath.ScenarioError, match=re.escape(what)) as err:
            parse_scenario({**base, "goal": goal})
        assert err.value.field == field


def test_scenario_with_an_unreachable_free_goal_is_one_cli_line(tmp_path, capsys):
    from cfpath import cli

    path = tmp_path / "far.toml"
    path.write_text('robot = "ur5"\nstart = "home"\nduration = 4.0\nclearance = 0.02\n'
                    '[goal]\nposition = [2.0, 0.0, 0.5]\norientation = "free"\n')
    assert cli.main(["plan", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"cfpath: error: {path}: goal position [2, 0, 0.5] m is out of reach by")
    assert not (tmp_path / "out").exists()


def test_plan_accepts_a_position_only_tool_goal(ur5):
    target = ur5.tool_position(np.array([0.8, -1.4, 1.8, -1.97, -1.57, 0.0]))
    plan = cfpath.plan(ur5, cfpath.Scene(), ur5.home, cfpath.ToolGoal(target), 4.0, 0.02)
    assert np.linalg.norm(ur5.tool_position(plan.goal) - target) < 1e-4

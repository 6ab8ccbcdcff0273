"""Every example-robot-data arm loads by name and plans; tool frames, locks, mimic and continuous joints."""

from __future__ import annotations

import shutil

import numpy as np
import pinocchio as pin
import pytest

import cfpath
from cfpath.errors import RobotError
from cfpath.model import example_robot_data_share, robot_names

ROBOTS = example_robot_data_share() / "example-robot-data" / "robots"
SENSOR_WORDS = ("imu", "sonar", "laser", "camera", "rgbd", "range", "accelerometer")


def toward_middle(robot: cfpath.Robot, step: float = 0.2) -> np.ndarray:
    """A goal ``step`` [rad or m, scaled to the range] from home toward the middle of each joint range."""
    lower, upper = robot.lower, robot.upper
    middle = 0.5 * (np.maximum(lower, -np.pi) + np.minimum(upper, np.pi))
    direction = np.where(middle >= robot.home, 1.0, -1.0)
    span = np.minimum(upper - lower, 2 * np.pi)
    return np.clip(robot.home + direction * np.minimum(step, 0.25 * span), lower, upper)


@pytest.mark.parametrize("name", [n for n in robot_names() if n != "arm6"])
def test_every_named_arm_loads_and_plans_one_obstacle(name):
    robot = cfpath.load_robot(name)
    assert robot.nq >= 2 and robot.model.nq == robot.model.nv
    assert not any(w in robot.tool_frame.lower() for w in SENSOR_WORDS)
    if name != "finger_edu":  # a finger is all it is
        assert not any(w in j for j in robot.joint_names for w in ("finger", "gripper", "hand_")), robot.joint_names
    assert np.all(robot.lower <= robot.home) and np.all(robot.home <= robot.upper)
    assert np.all(robot.velocity_limit > 0) and np.all(robot.effort_limit > 0)
    robot.check_self_collision(robot.home, "home")  # the documented home is not in self-collision
    goal = toward_middle(robot)
    for _ in range(6):  # a goal clear of self-contact (plan refuses one closer than its 5 mm self clearance)
        if robot.self_distances(goal).min(initial=np.inf) >= 0.01:
            break
        goal = 0.5 * (goal + robot.home)
    reach = float(np.linalg.norm(robot.tool_position(robot.home))) + 1.0
    sphere = cfpath.Sphere(robot.tool_position(robot.home) + [0.0, 0.0, reach], 0.05, name="far")
    plan = cfpath.plan(robot, cfpath.Scene([sphere]), robot.home, goal, duration=4.0, clearance=0.05)
    assert plan.min_clearance >= 0.05
    np.testing.assert_allclose(plan.trajectory.position(plan.duration), goal, atol=1e-9)


def test_names_are_listed_and_in_the_not_found_message():
    names = robot_names()
    assert names[0] == "arm6" and {"ur5", "panda", "z1", "kinova", "xarm7", "so100", "tiago"} <= set(names)
    assert cfpath.ROBOT_NAMES == names
    assert set(cfpath.model.robot_summaries()) == set(names)
    with pytest.raises(cfpath.RobotNotFound, match=r"'iiwa'.*z1, .*kinova|'iiwa'.*kinova.*z1"):
        cfpath.load_robot("iiwa")


def test_z1_gripper_is_locked_and_its_stator_frame_is_the_link(tmp_path):
    z1 = cfpath.load_robot("z1")
    assert z1.nq == 6 and "jointGripper" not in z1.joint_names
    # By path, a copy of the file is just a file (7 joints); lock its gripper at another value.
    copy = tmp_path / "z1.urdf"
    copy.write_text((ROBOTS / "z1_description/urdf/z1.urdf").read_text())
    stand_ins = ["link01", "link05"]
    locked = cfpath.load_robot(copy, lock={"jointGripper": -0.5}, tool_frame="gripperMover", visual_as_collision=stand_ins)
    q = z1.home
    # independent: plain Pinocchio, frames by (name, BODY)
    model = pin.buildModelFromUrdf(str(copy))
    data = model.createData()
    assert model.nq == 7
    pin.framesForwardKinematics(model, data, np.append(q, -0.5))
    stator = data.oMf[model.getFrameId("gripperStator", pin.FrameType.BODY)].homogeneous
    mover = data.oMf[model.getFrameId("gripperMover", pin.FrameType.BODY)].homogeneous
    np.testing.assert_allclose(z1.tool_pose(q), stator, atol=1e-12)
    np.testing.assert_allclose(locked.tool_pose(q), mover, atol=1e-12)
    # the preset's own file by path is the preset
    assert cfpath.load_robot(ROBOTS / "z1_description/urdf/z1.urdf").nq == 6


def test_so100_gripper_link_and_joint_share_a_name():
    so100 = cfpath.load_robot("so100", tool_frame="gripper")
    model = pin.buildModelFromUrdf(str(ROBOTS / "so_arm_description/urdf/so100.urdf"))
    data = model.createData()
    q = so100.home
    pin.framesForwardKinematics(model, data, np.append(q, 0.0))
    np.testing.assert_allclose(so100.tool_pose(q), data.oMf[model.getFrameId("gripper", pin.FrameType.BODY)].homogeneous,
                               atol=1e-12)


def test_default_tool_frame_is_the_end_of_the_longest_chain():
    from cfpath.model import default_tool_frame

    ur5 = pin.buildModelFromUrdf(str(ROBOTS / "ur_description/urdf/ur5_robot.urdf"))
    assert default_tool_frame(ur5) == "tool0"
    full = pin.buildModelFromUrdf(str(ROBOTS / "baxter_description/urdf/baxter.urdf"))
    assert full.frames[len(full.frames) - 1].name == "sonar_ring"  # what "the last frame" used to give
    tool = default_tool_frame(full)
    assert "gripper" in tool or "finger" in tool, tool


def test_mimic_grippers_by_path_are_refused_naming_the_joints(tmp_path):
    """Copies of the files (the files themselves load as their presets); meshes resolve through the share folder."""
    baxter, pro = tmp_path / "baxter.urdf", tmp_path / "tiago_pro.urdf"
    shutil.copy(ROBOTS / "baxter_description/urdf/baxter.urdf", baxter)
    shutil.copy(ROBOTS / "tiago_pro_description/robots/tiago_pro.urdf", pro)
    with pytest.raises(RobotError, match=r"'l_gripper_r_finger_joint' mimics joint 'l_gripper_l_finger_joint'"):
        cfpath.load_robot(baxter)
    with pytest.raises(RobotError, match=r"mimics joint 'gripper_left_finger_joint'"):
        cfpath.load_robot(pro)
    # the presets lock the masters; the mimic fingers follow, none is a free joint
    pro = cfpath.load_robot("tiago_pro")
    assert pro.joint_names == tuple(f"arm_left_{k}_joint" for k in range(1, 8))
    pro.check_self_collision(pro.home, "home", clearance=0.0)


def test_continuous_kinova_by_path_unbounded_bounded_or_locked(tmp_path):
    copy = tmp_path / "kinova.urdf"
    shutil.copy(ROBOTS / "kinova_description/robots/kinova.urdf", copy)
    by_path = cfpath.load_robot(copy, "j2s6s200_end_effector", srdf=ROBOTS / "kinova_description/srdf/kinova.srdf")
    assert by_path.continuous.tolist() == [True, False, False, True, False, True]
    bounded = cfpath.load_robot(copy, "j2s6s200_end_effector", continuous_range=(-2 * np.pi, 2 * np.pi))
    assert bounded.upper[0] == pytest.approx(2 * np.pi) and not bounded.continuous.any()
    kinova = cfpath.load_robot("kinova")
    assert kinova.nq == 6 and kinova.upper[0] == np.inf and kinova.continuous.sum() == 3
    continuous = {"j2s6s200_joint_1": 0.4, "j2s6s200_joint_4": -2.0, "j2s6s200_joint_6": 3.5}
    locked = cfpath.load_robot(copy, "j2s6s200_end_effector", lock=continuous)
    assert locked.joint_names == ("j2s6s200_joint_2", "j2s6s200_joint_3", "j2s6s200_joint_5")
    q3 = np.array([2.0, 1.5, 2.5])
    q6 = np.array([0.4, 2.0, 1.5, -2.0, 2.5, 3.5])
    np.testing.assert_allclose(locked.tool_pose(q3), kinova.tool_pose(q6), atol=1e-12)
    # independent: Pinocchio's own continuous joints (cos, sin)
    model = pin.buildModelFromUrdf(str(copy))
    data = model.createData()
    q = []
    for jm, value in zip(model.joints[1:], q6):
        q += [np.cos(value), np.sin(value)] if jm.nq == 2 else [value]
    pin.framesForwardKinematics(model, data, np.array(q))
    expected = data.oMf[model.getFrameId("j2s6s200_end_effector", pin.FrameType.BODY)].homogeneous
    np.testing.assert_allclose(kinova.tool_pose(q6), expected, atol=1e-12)


def test_tiago_arm_with_the_mobile_base_locked():
    tiago = cfpath.load_robot("tiago")
    assert tiago.joint_names == tuple(f"arm_{k}_joint" for k in range(1, 8))
    lifted = cfpath.load_robot("tiago", lock={"torso_lift_joint": 0.3})
    q = tiago.home
    # the torso is locked 0.15 m higher: every arm point moves up by exactly that
    np.testing.assert_allclose(lifted.tool_position(q) - tiago.tool_position(q), [0.0, 0.0, 0.15], atol=1e-12)


@pytest.mark.parametrize(("name", "srdf", "state"), [
    ("panda", "panda_description/srdf/panda.srdf", "default"),
    ("z1", "z1_description/srdf/z1.srdf", "home"),
    ("kinova", "kinova_description/srdf/kinova.srdf", "arm_up"),
])
def test_home_is_the_srdf_group_state(name, srdf, state):
    from lxml import etree

    root = etree.parse(str(ROBOTS / srdf)).getroot()
    group = next(g for g in root.iter("group_state") if g.get("name") == state)
    values = {j.get("name"): float(j.get("value")) for j in group.iter("joint")}
    robot = cfpath.load_robot(name)
    for j, joint in enumerate(robot.joint_names):  # the same angle, possibly one turn away (kinova's joint 3)
        assert np.angle(np.exp(1j * (robot.home[j] - values[joint]))) == pytest.approx(0.0, abs=1e-12), joint

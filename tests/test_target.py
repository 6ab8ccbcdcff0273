"""A moving target (issue 17, item 3): rendezvous error at arrival measured by finite differences of forward kinematics
(independent of the planner's numbers), the certificate of the reversed plan against dense Coal checks, pre-grasp
rest, and the refusals. Seeded (IK restarts seed 0, fixed scenes)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import cfpath
from cfpath.planning.target import Reversed, TargetMotion, rendezvous, reversed_scene

from .test_moving import dense_moving

T = 4.0
Q_MEET = np.array([1.0, 0.5, 1.7, 0.2, 0.6, 0.3])  # where arm6 meets the target (the target is built through it)
H = 1e-5


def tool_pose(robot, q) -> np.ndarray:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, np.asarray(q, dtype=float))
    return data.oMf[robot.tool_frame_id].homogeneous.copy()


@pytest.fixture(scope="module")
def target(arm6) -> TargetMotion:
    """A point on a body drifting at 3.6 cm/s and tumbling at 0.3 rad/s about a centre 8 cm from it."""
    pose = tool_pose(arm6, Q_MEET)
    return TargetMotion.through(pose, T, velocity=[0.03, 0.02, 0.0], angular_velocity=[0.0, 0.1, 0.3],
                                centre=pose[:3, 3] + [0.08, 0.0, 0.0])


def test_target_motion_is_a_rigid_body_motion(target):
    """Pose, twist and acceleration against finite differences of the pose and the rigid-body formulas."""
    t = 1.3
    P, before, after = target.pose_at(t), target.pose_at(t - H), target.pose_at(t + H)
    v = (after[:3, 3] - before[:3, 3]) / (2 * H)
    w = pin.log3(after[:3, :3] @ before[:3, :3].T) / (2 * H)
    np.testing.assert_allclose(target.twist_at(t), np.concatenate([v, w]), atol=1e-8)
    a = (after[:3, 3] - 2 * P[:3, 3] + before[:3, 3]) / H**2
    np.testing.assert_allclose(target.acceleration_at(t), a, atol=1e-4)
    # the distance to the body's centre is constant (a point on the body), the centre moves at v
    centre = np.asarray(target.centre) + np.asarray(target.velocity) * np.array([[0.0], [t]])
    assert abs(np.linalg.norm(target.pose_at(0.0)[:3, 3] - centre[0]) - np.linalg.norm(P[:3, 3] - centre[1])) < 1e-12
    np.testing.assert_allclose(np.linalg.det(P[:3, :3]), 1.0)


def _check_rendezvous(robot, result, target, orientation=True):
    """Tool vs target at arrival: position, orientation, velocity, angular velocity, acceleration, all by
    finite differences of forward kinematics along the planned trajectory."""
    traj = result.trajectory
    at, before, before2 = (tool_pose(robot, traj(T - k * H)[0]) for k in (0, 1, 2))
    goal = target.pose_at(T)
    assert np.linalg.norm(at[:3, 3] - goal[:3, 3]) < 2e-5  # IK tolerance 1e-5 m
    v_tool = (3 * at[:3, 3] - 4 * before[:3, 3] + before2[:3, 3]) / (2 * H)  # one-sided, second order
    v_target = (3 * goal[:3, 3] - 4 * target.pose_at(T - H)[:3, 3] + target.pose_at(T - 2 * H)[:3, 3]) / (2 * H)
    assert np.linalg.norm(v_tool - v_target) < 1e-5 * max(1.0, np.linalg.norm(v_target)) + 1e-6
    if orientation:
        assert np.abs(at[:3, :3] - goal[:3, :3]).max() < 2e-4
        w_tool = pin.log3(at[:3, :3] @ before[:3, :3].T) / H
        w_target = pin.log3(goal[:3, :3] @ target.pose_at(T - H)[:3, :3].T) / H
        np.testing.assert_allclose(w_tool, w_target, atol=1e-5)
    # the tool's acceleration matches the target's (3 points back, step 1e-3 s: FD of the planned positions)
    h = 1e-3
    p = [tool_pose(robot, traj(T - k * h)[0])[:3, 3] for k in range(4)]
    a_tool = (2 * p[0] - 5 * p[1] + 4 * p[2] - p[3]) / h**2
    np.testing.assert_allclose(a_tool, target.acceleration_at(T), atol=2e-3)
    return v_target


def test_rendezvous_meets_the_target_moving_with_it(arm6, target):
    result = rendezvous(arm6, cfpath.Scene([]), arm6.home, target, T, 0.05)
    v_target = _check_rendezvous(arm6, result, target)
    assert np.linalg.norm(v_target) > 0.03  # the target really moves at arrival
    q0, qd0, _ = result.trajectory(0.0)
    np.testing.assert_allclose(q0, arm6.home, atol=1e-12)
    np.testing.assert_allclose(qd0, 0.0, atol=1e-12)  # from rest
    assert np.linalg.norm(result.goal_velocity) > 0.01


def test_rendezvous_position_only_matches_the_linear_velocity(arm6, target):
    result = rendezvous(arm6, cfpath.Scene([]), arm6.home, target, T, 0.05, orientation=False)
    _check_rendezvous(arm6, result, target, orientation=False)


def test_rendezvous_around_obstacles_is_certified_forward(arm6, target):
    """A fixed sphere on the nominal tool path and a moving one: the reversed plan's windows and certificate hold
    for the forward trajectory against the forward scene (dense Coal at 2 ms)."""
    free = rendezvous(arm6, cfpath.Scene([]), arm6.home, target, T, 0.05)
    mid = arm6.tool_position(free.trajectory(0.5 * T)[0])
    early = arm6.tool_position(free.trajectory(0.3 * T)[0])
    v = np.array([0.0, -0.1, 0.0])  # crosses the tool path at 0.3 T
    scene = cfpath.Scene([cfpath.Sphere(mid, 0.04, name="fixed"),
                          cfpath.Sphere(early - v * 0.3 * T, 0.03, name="drift", motion=cfpath.Linear(velocity=v))])
    result = rendezvous(arm6, scene, arm6.home, target, T, 0.05)
    assert result.plan.windows  # it had to deviate
    assert result.min_clearance >= 0.05
    t = np.linspace(0.0, T, 2001)
    dense = dense_moving(arm6, scene, result.trajectory, t)
    assert dense.min() >= 0.05 - 1e-6
    assert dense_moving(arm6, scene, free.trajectory, t).min(axis=0).max() < 0.0  # the free path hits both
    _check_rendezvous(arm6, result, target)  # and still meets the target


def test_reversed_scene_and_trajectory_mirror_time(arm6):
    box = cfpath.Box([0.3, 0.1, 0.4], [0.1, 0.05, 0.05], rpy=[0.1, 0.2, 0.3], name="b",
                     motion=cfpath.Linear(velocity=[0.1, 0.0, 0.02], angular_velocity=[0.0, 0.0, 0.5]))
    way = cfpath.Sphere([0.0, 0.0, 0.0], 0.05, name="w",
                        motion=cfpath.Waypoints([0.0, 1.0, 3.0], [[0.1, 0.0, 0.5], [0.2, 0.1, 0.5], [0.2, 0.3, 0.4]]))
    scene = cfpath.Scene([box, way])
    back = reversed_scene(scene, T)
    from cfpath.geometry.moving import placement_at

    for s in (0.0, 0.7, 2.5, 4.0):
        for ob, rb in zip(scene.obstacles, back.obstacles):
            np.testing.assert_allclose(placement_at(rb, s).homogeneous, placement_at(ob, T - s).homogeneous,
                                       atol=1e-12)
    traj = cfpath.Trajectory.quintic(arm6.home, Q_MEET, T)
    rev = Reversed(traj)
    t = np.linspace(0.1, 3.9, 7)
    _, qd, qdd = rev(t)
    np.testing.assert_allclose(qd, (rev(t + H)[0] - rev(t - H)[0]) / (2 * H), atol=1e-7)
    np.testing.assert_allclose(qdd, (rev(t + H)[1] - rev(t - H)[1]) / (2 * H), atol=1e-5)
    np.testing.assert_allclose(rev.start, Q_MEET)
    np.testing.assert_allclose(rev.goal, arm6.home)


def test_pregrasp_rests_at_the_offset_pose(arm6, target):
    offset = np.eye(4)
    offset[2, 3] = -0.05  # 5 cm back along the target's z axis
    result = rendezvous(arm6, cfpath.Scene([]), arm6.home, target, T, 0.05, mode="pregrasp", offset=offset)
    q, qd, _ = result.trajectory(T)
    np.testing.assert_allclose(qd, 0.0, atol=1e-12)
    at, goal = tool_pose(arm6, q), target.pose_at(T)
    np.testing.assert_allclose(at[:3, 3], goal[:3, 3] + goal[:3, :3] @ [0.0, 0.0, -0.05], atol=2e-5)


def test_a_tracked_rendezvous_arrives_with_the_target(arm6, target):
    """Computed torque tracks the rendezvous trajectory: the simulated tool at T is on the target, moving with it."""
    result = rendezvous(arm6, cfpath.Scene([]), arm6.home, target, T, 0.05)
    rollout = cfpath.simulate(result.trajectory, cfpath.ComputedTorque(arm6))
    at = tool_pose(arm6, rollout.q[-1])
    assert np.linalg.norm(at[:3, 3] - target.pose_at(T)[:3, 3]) < 1e-4
    J = pin.computeFrameJacobian(arm6.model, arm6.model.createData(), rollout.q[-1], arm6.tool_frame_id,
                                 pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(J @ rollout.qd[-1], target.twist_at(T), atol=1e-3)


def test_refusals_name_the_problem(arm6, target):
    with pytest.raises(cfpath.InvalidArgument, match="mode"):
        rendezvous(arm6, cfpath.Scene([]), arm6.home, target, T, 0.05, mode="grab")
    with pytest.raises(cfpath.InvalidArgument, match="offset"):
        rendezvous(arm6, cfpath.Scene([]), arm6.home, target, T, 0.05, offset=np.eye(4))
    with pytest.raises(cfpath.InvalidArgument, match="rotation"):
        TargetMotion(np.diag([1.0, 1.0, -1.0, 1.0]))
    with pytest.raises(cfpath.InvalidArgument, match="velocity"):
        TargetMotion(np.eye(4), velocity=[0.0, np.nan, 0.0])
    far_pose = np.eye(4)
    far_pose[:3, 3] = [5.0, 0.0, 0.5]  # beyond arm6's reach
    far = TargetMotion.through(far_pose, T)
    with pytest.raises(cfpath.PlanningError) as info:
        rendezvous(arm6, cfpath.Scene([]), arm6.home, far, T, 0.05)
    assert info.value.constraint == "ik"

"""Continuous joints end to end: the angle chart against Pinocchio's own (cos, sin) joints, plans past ±π certified by an
independent Pinocchio + Coal re-check, computed-torque tracking, CSV columns, info output; the continuous double
pendulum and the kinova arm."""

from __future__ import annotations

import csv
import warnings

import coal
import numpy as np
import pinocchio as pin
import pytest

import cfpath
from cfpath import cli
from cfpath.geometry.motion import MotionBounds
from cfpath.model import example_robot_data_share
from cfpath.model.chart import chart_configuration, native_configuration

from .independent import obstacle_objects

SHARE = example_robot_data_share()
ROBOTS = SHARE / "example-robot-data" / "robots"
PENDULUM = ROBOTS / "double_pendulum_description/urdf/double_pendulum_continuous.urdf"
KINOVA = ROBOTS / "kinova_description/robots/kinova.urdf"


def pendulum(**kwargs) -> cfpath.Robot:
    with warnings.catch_warnings():  # the URDF gives velocity="0" effort="0": "not given" (warned) unless given here
        warnings.simplefilter("ignore")
        return cfpath.load_robot(PENDULUM, velocity_limit=10.0, effort_limit=5.0, **kwargs)


def native(urdf):
    """Pinocchio's own model of the file: continuous joints with nq = 2 (cos, sin); hulls built here by Coal."""
    model, gmodel, _ = pin.buildModelsFromUrdf(str(urdf), package_dirs=[str(SHARE)])
    for go in gmodel.geometryObjects:
        if isinstance(go.geometry, coal.BVHModelBase):
            go.geometry.buildConvexHull(True, "Qt")
            go.geometry = go.geometry.convex
    return model, gmodel


def by_hand(model: pin.Model, angles) -> np.ndarray:
    """The native configuration of one value per joint, written out: (cos θ, sin θ) for a continuous joint."""
    q = []
    for jm, value in zip(model.joints[1:], angles, strict=True):
        q += [np.cos(value), np.sin(value)] if jm.nq == 2 else [value]
    return np.array(q)


def dense_min_distance(model, gmodel, scene, q_chart: np.ndarray) -> float:
    """min over the samples and the moving geometries of the plain Coal distance to any obstacle [m]."""
    data, gdata = model.createData(), gmodel.createData()
    obstacles = obstacle_objects(scene)
    request = coal.DistanceRequest()
    moving = [g for g, go in enumerate(gmodel.geometryObjects) if go.parentJoint != 0]
    best = np.inf
    for q in q_chart:
        pin.updateGeometryPlacements(model, data, gmodel, gdata, by_hand(model, q))
        for g in moving:
            M = gdata.oMg[g]
            tf = coal.Transform3s(M.rotation, M.translation)
            for shape, otf in obstacles:
                best = min(best, coal.distance(gmodel.geometryObjects[g].geometry, tf, shape, otf, request,
                                               coal.DistanceResult()))
    return best


def test_pendulum_loads_as_two_unbounded_angles():
    robot = pendulum()
    assert robot.name == "double_pendulum_continuous"  # the preset of that file; loads by that name too
    assert robot.nq == robot.model.nv == 2 and robot.continuous.tolist() == [True, True]
    assert robot.joint_units == ("rad", "rad") and [robot.joint_type(j) for j in range(2)] == ["continuous"] * 2
    assert np.all(robot.lower == -np.inf) and np.all(robot.upper == np.inf)
    np.testing.assert_array_equal(robot.velocity_limit, [10.0, 10.0])
    robot.check_configuration([7.0, -12.5])  # every finite angle is inside the limits
    with pytest.raises(cfpath.InvalidArgument, match=r"joint 'joint2' \(2nd of 2\) is nan"):
        robot.check_configuration([0.0, np.nan])


def test_pendulum_kinematics_match_pinocchio_cos_sin():
    robot = pendulum()
    tools = {"link1": pendulum(tool_frame="link1"), "link2": robot}
    model, _ = native(PENDULUM)
    data = model.createData()
    rng = np.random.default_rng(3)
    for angles in [*rng.uniform(-9.0, 9.0, size=(6, 2)), np.array([np.pi, -np.pi]), np.array([4.0, 2 * np.pi + 0.3])]:
        q = by_hand(model, angles)
        pin.framesForwardKinematics(model, data, q)
        for frame, tool in tools.items():
            expected = data.oMf[model.getFrameId(frame, pin.FrameType.BODY)].homogeneous
            np.testing.assert_allclose(tool.tool_pose(angles), expected, atol=1e-12)
        J = pin.computeFrameJacobian(model, data, q, model.getFrameId("link2", pin.FrameType.BODY),
                                     pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(robot.jacobian(angles), J, atol=1e-12)
        # one more turn of either joint is the same pose, a different configuration
        np.testing.assert_allclose(robot.tool_pose(angles + [2 * np.pi, -2 * np.pi]), robot.tool_pose(angles),
                                   atol=1e-12)


def test_pendulum_dynamics_match_pinocchio_cos_sin():
    robot = pendulum()
    model, _ = native(PENDULUM)
    data = model.createData()
    rng = np.random.default_rng(5)
    for _ in range(5):
        angles, v, a = rng.uniform(-8.0, 8.0, 2), rng.normal(size=2), rng.normal(size=2)
        q = by_hand(model, angles)
        np.testing.assert_allclose(robot.inverse_dynamics(angles, v, a), pin.rnea(model, data, q, v, a), atol=1e-12)
        np.testing.assert_allclose(robot.mass_matrix(angles), pin.crba(model, data, q), atol=1e-12)
        np.testing.assert_allclose(robot.gravity(angles), pin.computeGeneralizedGravity(model, data, q), atol=1e-12)
        np.testing.assert_allclose(robot.coriolis(angles, v), pin.computeCoriolisMatrix(model, data, q, v), atol=1e-12)
        tau = rng.normal(size=2) * 0.1
        np.testing.assert_allclose(robot.forward_dynamics(angles, v, tau), pin.aba(model, data, q, v, tau), atol=1e-9)


def test_native_configuration_and_back():
    robot = pendulum()
    model, _ = native(PENDULUM)
    angles = np.array([4.0, -3.5])
    q = native_configuration(model, robot.joint_names, angles)
    np.testing.assert_allclose(q, [np.cos(4.0), np.sin(4.0), np.cos(-3.5), np.sin(-3.5)], atol=1e-15)
    back = chart_configuration(model, robot.joint_names, q)
    np.testing.assert_allclose(back, [4.0 - 2 * np.pi, -3.5 + 2 * np.pi], atol=1e-12)  # atan2: in (−π, π]
    np.testing.assert_allclose(robot.tool_pose(back), robot.tool_pose(angles), atol=1e-12)


def test_nearest_equivalent_is_pinocchio_difference():
    robot = pendulum()
    model, _ = native(PENDULUM)
    start = np.array([0.3, -7.0])
    for goal in (np.array([4.0, 0.0]), np.array([-10.0, 3.0]), np.array([0.2, -7.5])):
        near = robot.nearest_equivalent(goal, start)
        # the shortest way: Pinocchio's difference between the two poses, from the start's angle
        step = pin.difference(model, by_hand(model, start), by_hand(model, goal))
        np.testing.assert_allclose(near, start + step, atol=1e-12)
        assert np.all(np.abs(near - start) <= np.pi)
        np.testing.assert_allclose(robot.tool_pose(near), robot.tool_pose(goal), atol=1e-12)
    kinova = cfpath.load_robot("kinova")  # a bounded joint is never moved
    goal = kinova.home + [5.0, 0.1, 0.1, -4.0, 0.1, 7.0]
    near = kinova.nearest_equivalent(goal, kinova.home)
    np.testing.assert_array_equal(near[~kinova.continuous], goal[~kinova.continuous])
    np.testing.assert_allclose(near[kinova.continuous] - kinova.home[kinova.continuous],
                               [5.0 - 2 * np.pi, -4.0 + 2 * np.pi, 7.0 - 2 * np.pi], atol=1e-12)


def test_motion_bound_of_a_continuous_joint_is_the_revolute_one():
    robot, bounded = pendulum(), pendulum(continuous_range=(-10.0, 10.0))
    reach = MotionBounds(robot.model, robot.collision_model).reach
    np.testing.assert_allclose(reach, MotionBounds(bounded.model, bounded.collision_model).reach, rtol=0, atol=0)
    # independent: the speed of every hull vertex, from Pinocchio's own (cos, sin) model, is within Σ R_j |q̇_j|
    model, gmodel = native(PENDULUM)
    data = model.createData()
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(20):
        angles, v = rng.uniform(-8.0, 8.0, 2), rng.normal(size=2)
        q = by_hand(model, angles)
        pin.computeJointJacobians(model, data, q)
        bound = float(reach @ np.abs(v))
        for go in gmodel.geometryObjects:
            if go.parentJoint == 0:
                continue
            M = data.oMi[go.parentJoint] * go.placement
            local = np.asarray(go.geometry.points())  # the hull's vertices (n, 3), in the geometry's frame
            points = local @ M.rotation.T + M.translation
            J = pin.getJointJacobian(model, data, go.parentJoint, pin.LOCAL_WORLD_ALIGNED)
            r = points - data.oMi[go.parentJoint].translation
            speed = np.linalg.norm(J[:3] @ v - np.cross(r, J[3:] @ v), axis=1)  # ṗ = v_o + ω × r
            assert speed.max() <= bound + 1e-12
            worst = max(worst, speed.max() / bound)
    assert worst > 0.5  # and the bound is not vacuous


def pendulum_scene() -> cfpath.Scene:
    """A ball at 3.5 rad on the pendulum's circle (past π): the straight 0 → 4 rad swing would hit it."""
    angle, radius = 3.5, 0.26
    centre = np.array([0.02, 0.0, 0.035]) + radius * np.array([0.0, -np.sin(angle), np.cos(angle)])
    return cfpath.Scene([cfpath.Sphere(centre, 0.025, name="ball")])


@pytest.fixture(scope="module")
def swing():
    robot = pendulum()
    plan = cfpath.plan(robot, pendulum_scene(), [0.0, 0.0], [4.0, 0.0], duration=4.0, clearance=0.01)
    return robot, plan


def test_pendulum_plan_past_pi_is_certified_by_an_independent_check(swing):
    robot, plan = swing
    assert plan.windows and plan.min_clearance >= 0.01
    t = np.linspace(0.0, plan.duration, 2001)
    q = plan.trajectory(t)[0]
    assert q[:, 0].max() >= 4.0 - 1e-9 and np.any(np.abs(np.diff(np.sign(q[:, 0] - np.pi))) > 0)  # crosses π
    np.testing.assert_allclose(q[-1], [4.0, 0.0], atol=1e-12)  # the goal as given, not 4 − 2π
    model, gmodel = native(PENDULUM)
    true = dense_min_distance(model, gmodel, plan.scene, q)
    assert true >= plan.min_clearance - 1e-6
    # without the window the arm hits the ball: the check is not vacuous
    nominal = cfpath.plan(robot, cfpath.Scene([]), [0.0, 0.0], [4.0, 0.0], duration=4.0, clearance=0.01)
    assert dense_min_distance(model, gmodel, plan.scene, nominal.trajectory(t)[0]) < 0.01


def test_pendulum_ctc_tracks_the_swing_and_csv_columns_are_rad(swing, tmp_path):
    robot, plan = swing
    rollout = cfpath.simulate(plan, cfpath.ComputedTorque(robot), plant=robot, dt=1e-3)
    assert rollout.metrics.tracking_error_max < 1e-3
    np.testing.assert_allclose(rollout.q[-1], [4.0, 0.0], atol=1e-3)  # an unwrapped angle, tracked past π
    assert rollout.q[:, 0].max() > np.pi
    written = cfpath.save(plan, rollout, tmp_path / "run", figures=True, html=False)
    with open(written["trajectory.csv"]) as f:
        rows = list(csv.reader(f))
    header, values = rows[0], np.array(rows[1:], dtype=float)
    q_col = [header.index("q_joint1"), header.index("q_joint2")]
    np.testing.assert_allclose(values[:, q_col], plan.trajectory(values[:, 0])[0], atol=1e-9)
    assert values[-1, q_col[0]] == pytest.approx(4.0, abs=1e-9)  # rad, one column per joint, not cos/sin
    assert not any(h.startswith(("cos", "sin")) for h in header)
    with open(written["rollout.csv"]) as f:
        rollout_header = next(csv.reader(f))
    assert "q_joint1" in rollout_header and "tau_joint2" in rollout_header
    figures = [path for path in written.values() if str(path).endswith(".png")]
    assert figures and all(path.stat().st_size > 0 for path in figures)  # joint limits ±inf: drawn without a limit


def test_global_route_samples_a_finite_box_around_continuous_joints():
    from cfpath.planning.global_route import find_route

    robot = pendulum()
    lower, upper = robot.sampling_bounds([0.0, 0.0], [4.0, 0.0])
    np.testing.assert_allclose(lower, [-np.pi, -np.pi])
    np.testing.assert_allclose(upper, [4.0 + np.pi, np.pi])
    route = find_route(robot, pendulum_scene(), np.zeros(2), np.array([4.0, 0.0]), 0.01, seed=1)
    assert np.isfinite(route.raw_waypoints).all()
    assert np.all(route.raw_waypoints >= lower - 1e-12) and np.all(route.raw_waypoints <= upper + 1e-12)
    np.testing.assert_allclose(route.waypoints[-1], [4.0, 0.0])


def test_kinova_by_name_plans_past_two_pi_certified_by_an_independent_check():
    kinova = cfpath.load_robot("kinova")  # no continuous_range: joints 1, 4, 6 are unbounded angles
    assert kinova.continuous.tolist() == [True, False, False, True, False, True]
    start = kinova.home
    goal = start + np.array([5.0, 0.3, -0.3, 3.5, 0.2, -7.0])  # joint 1 to 6.57 rad, joint 6 to −7 rad: beyond ±2π
    nominal = cfpath.plan(kinova, cfpath.Scene([]), start, goal, duration=20.0, clearance=0.02)
    ball = cfpath.Sphere(kinova.tool_position(nominal.trajectory.position(10.0)) + [0.0, 0.0, 0.12], 0.06, name="ball")
    scene = cfpath.Scene([ball])
    plan = cfpath.plan(kinova, scene, start, goal, duration=20.0, clearance=0.02)
    assert plan.windows and plan.min_clearance >= 0.02
    t = np.linspace(0.0, plan.duration, 1501)
    q = plan.trajectory(t)[0]
    np.testing.assert_allclose(q[-1], goal, atol=1e-9)
    model, gmodel = native(KINOVA)
    assert model.nq == 9  # three (cos, sin) pairs
    assert dense_min_distance(model, gmodel, scene, q) >= plan.min_clearance - 1e-6
    assert dense_min_distance(model, gmodel, scene, nominal.trajectory(t)[0]) < 0.02  # the ball is in the way


def test_cli_info_says_continuous(capsys):
    assert cli.main(["info", "kinova"]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[1]: line.split() for line in out.splitlines() if line[:1].isdigit()}
    assert rows["j2s6s200_joint_1"][2:5] == ["continuous", "none", "none"]
    assert rows["j2s6s200_joint_2"][2] == "revolute"
    assert "nan" not in out.lower() and "inf" not in out.split("self-collision")[0].lower()


def test_cli_plans_a_kinova_scenario_past_two_pi(tmp_path, capsys):
    import json

    kinova = cfpath.load_robot("kinova")
    start = kinova.home
    goal = start + np.array([5.0, 0.3, -0.3, 3.5, 0.2, -7.0])
    centre = kinova.tool_position(0.5 * (start + goal)) + [0.0, 0.0, 0.12]
    path = tmp_path / "kinova.toml"
    path.write_text(f'robot = "kinova"\nstart = {start.tolist()}\ngoal = {goal.tolist()}\nduration = 20.0\n'
                    f'clearance = 0.02\n\n[[obstacles]]\ntype = "sphere"\ncenter = {centre.tolist()}\nradius = 0.06\n')
    code = cli.main(["plan", str(path), "--out", str(tmp_path / "out"), "--quiet", "--no-figures", "--no-html"])
    assert code == 0, capsys.readouterr().err
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    np.testing.assert_allclose(report["plan"]["goal_rad"], goal, atol=1e-12)  # as given, beyond ±2π
    with open(tmp_path / "out" / "trajectory.csv") as f:
        rows = list(csv.reader(f))
    column = rows[0].index("q_j2s6s200_joint_6")
    assert float(rows[-1][column]) == pytest.approx(-7.0, abs=1e-9)


def test_velocity_limit_of_a_continuous_joint_is_checked_as_a_revolute_one():
    robot = pendulum().with_limits(velocity=1.0)
    with pytest.raises(cfpath.PlanningError, match=r"velocity limit of joint 'joint1' \(1st of 2\) by up to 0.875 rad/s"):
        cfpath.plan(robot, cfpath.Scene([]), [0.0, 0.0], [4.0, 0.0], duration=4.0, clearance=0.01)  # 15/8 · 4/4 rad/s
    fastest = cfpath.plan(robot, cfpath.Scene([]), [0.0, 0.0], [4.0, 0.0], duration="min-time", clearance=0.01)
    assert fastest.limiting == ("velocity", "joint1")
    assert fastest.duration == pytest.approx(15 / 8 * 4.0 / 1.0, rel=0.01)  # the quintic's peak speed 15Δ/(8T)

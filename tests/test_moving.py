"""Moving obstacles (issue 17): the certificate and the plan against dense independent re-checks at the right times.

The obstacle's pose at each time is computed here (scipy's rotation vectors, numpy's interpolation), and the
distances by plain Coal queries (``tests/independent.py`` style), not by cfpath's distance model.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

import cfpath

GOAL = np.array([1.2, 0.4, 1.9, 0.0, 0.5, 0.0])
T = 5.0
D0 = 0.05


def pose_at(ob, t: float) -> coal.Transform3s:
    """The obstacle's pose at ``t``, computed independently of cfpath.geometry.moving."""
    rpy = ob.__dict__.get("rpy", np.zeros(3))
    R0 = Rotation.from_euler("xyz", rpy).as_matrix()  # roll, pitch, yaw about fixed x, y, z
    m = ob.motion
    if m is None:
        return coal.Transform3s(R0, np.array(ob.center))
    if isinstance(m, cfpath.Linear):
        R = Rotation.from_rotvec(np.array(m.angular_velocity) * t).as_matrix() @ R0
        return coal.Transform3s(R, np.array(ob.center) + np.array(m.velocity) * t)
    c = np.array([np.interp(t, m.times, np.array(m.positions)[:, i]) for i in range(3)])
    return coal.Transform3s(R0, c)


def dense_moving(robot, scene, traj, t: np.ndarray, t0: float = 0.0) -> np.ndarray:
    """Minimum distance per obstacle at each time ``(len(t), n_obstacles)``, obstacles at ``t0 + t``."""
    model, data = robot.model, robot.model.createData()
    gmodel = robot.collision_model
    gdata = gmodel.createData()
    shapes = [ob.shape() for ob in scene.obstacles]
    q = traj(t)[0]
    request = coal.DistanceRequest()
    out = np.full((len(t), len(shapes)), np.inf)
    for k in range(len(t)):
        pin.updateGeometryPlacements(model, data, gmodel, gdata, q[k])
        poses = [pose_at(ob, t0 + t[k]) for ob in scene.obstacles]
        for g, go in enumerate(gmodel.geometryObjects):
            M = gdata.oMg[g]
            tf = coal.Transform3s(M.rotation, M.translation)
            for o, shape in enumerate(shapes):
                out[k, o] = min(out[k, o], coal.distance(go.geometry, tf, shape, poses[o], request, coal.DistanceResult()))
    return out


def crossing_scene(robot, speed: float = 0.2):
    """A sphere crossing the tool's nominal path at mid-time, a rotating box and a waypoint capsule nearby."""
    nominal = cfpath.Trajectory.quintic(robot.home, GOAL, T)
    mid = robot.tool_position(nominal(0.5 * T)[0])
    late = robot.tool_position(nominal(0.8 * T)[0])
    v = np.array([0.0, speed, 0.0])
    return cfpath.Scene([
        cfpath.Sphere(mid - v * 0.5 * T, 0.05, name="ball", motion=cfpath.Linear(velocity=v)),
        cfpath.Box(late + [0.0, 0.0, 0.16], [0.2, 0.04, 0.04], name="bar",
                   motion=cfpath.Linear(velocity=[0.0, 0.0, 0.01], angular_velocity=[0.0, 0.0, 0.8])),
        cfpath.Capsule(late + [0.25, 0.0, 0.0], 0.03, 0.1, name="drift",
                       motion=cfpath.Waypoints([0.0, 2.0, 4.0], [late + [0.25, 0, 0], late + [0.1, 0, 0.05],
                                                                 late + [0.2, 0.1, 0.05]])),
    ])


def test_certificate_is_a_lower_bound_at_the_right_times(arm6):
    scene = crossing_scene(arm6)
    nominal = cfpath.Trajectory.quintic(arm6.home, GOAL, T)
    checker = scene.checker(arm6)
    assert checker.timed and checker.obstacle_speed >= 0.2
    checker.reset()
    cert = cfpath.certify(checker, nominal, tolerance=2e-4)
    t = np.linspace(0.0, T, 1501)
    dense = dense_moving(arm6, scene, nominal, t)
    per_obstacle = dense.min(axis=0)
    assert np.all(cert.obstacle_lower_bound <= per_obstacle + 1e-9)
    assert cert.lower_bound >= per_obstacle.min() - 2e-3  # tight, too
    for o, ob in enumerate(scene.obstacles):  # each alone: a tight bound of its own, still below the dense minimum
        alone = cfpath.Scene([ob]).checker(arm6)
        alone.reset()
        bound = cfpath.certify(alone, nominal, tolerance=2e-4).lower_bound
        assert per_obstacle[o] - 2e-3 <= bound <= per_obstacle[o] + 1e-9
    assert per_obstacle[0] < 0.0  # the ball crosses the nominal path (a certificate of the static pose would not)
    # the same samples with the obstacles frozen at t = 0 are far from it: the times matter
    frozen = dense_moving(arm6, cfpath.Scene([cfpath.Sphere(scene.obstacles[0].center, 0.05)]), nominal, t)
    assert frozen.min() > per_obstacle[0] + 0.05
    # the model's own distances agree with the independent ones at those times
    q = nominal(t[::50])[0]
    ours = np.empty((len(q), 3))
    checker.fill(q, ours, None, t[::50])
    np.testing.assert_allclose(ours, dense[::50], atol=2e-6)


def test_plan_clears_moving_obstacles_over_continuous_time(arm6):
    scene = crossing_scene(arm6)
    plan = cfpath.plan(arm6, scene, arm6.home, GOAL, T, D0)
    t = np.linspace(0.0, T, 2501)
    dense = dense_moving(arm6, scene, plan.trajectory, t).min(axis=0)
    assert dense.min() >= D0 - 1e-9
    assert D0 <= plan.min_clearance <= dense.min() + 1e-9
    assert "ball" in {n for w in plan.windows for n in w.obstacles}
    assert dense[0] <= D0 + 2e-3  # optimised: the ball is passed at about d0, not far away


def test_fill_needs_times_for_moving_columns(arm6):
    checker = crossing_scene(arm6).checker(arm6)
    with pytest.raises(ValueError, match="moving obstacle"):
        checker.fill(arm6.home[None, :], np.empty((1, 3)))


def test_a_still_motion_gives_the_static_plan_bitwise(arm6):
    """A Linear(0) obstacle takes the timed code path (a MovingColumn, times passed everywhere): same plan, bitwise."""
    nominal = cfpath.Trajectory.quintic(arm6.home, GOAL, T)
    centre = arm6.tool_position(nominal(0.5 * T)[0]) + [0.0, 0.02, 0.0]
    static = cfpath.plan(arm6, cfpath.Scene([cfpath.Sphere(centre, 0.05)]), arm6.home, GOAL, T, D0)
    still = cfpath.plan(arm6, cfpath.Scene([cfpath.Sphere(centre, 0.05, motion=cfpath.Linear())]), arm6.home, GOAL,
                        T, D0)
    assert still.scene.checker(arm6).timed
    assert static.windows and len(static.windows) == len(still.windows)
    for a, b in zip(static.windows, still.windows):
        assert a.t_start == b.t_start and a.period == b.period and np.array_equal(a.amplitude, b.amplitude)
    assert static.min_clearance == still.min_clearance


def test_motion_validation():
    with pytest.raises(ValueError, match="velocity"):
        cfpath.Linear(velocity=[1.0, 2.0])
    with pytest.raises(ValueError, match="increasing"):
        cfpath.Waypoints([0.0, 0.0], [[0, 0, 0], [1, 0, 0]])
    with pytest.raises(ValueError, match="shaped"):
        cfpath.Waypoints([0.0, 1.0], [[0, 0, 0]])
    with pytest.raises(ValueError, match="motion"):
        cfpath.Sphere([0, 0, 0], 0.1, motion=[0.1, 0, 0])
    assert cfpath.Waypoints([0.0, 2.0], [[0, 0, 0], [1, 0, 0]]).speed_bound(1.0) == 0.5
    assert cfpath.Linear([0.3, 0.4, 0.0], [0.0, 0.0, 2.0]).speed_bound(0.1) == pytest.approx(0.7)


def test_shifted_scene_is_the_scene_later(arm6):
    scene = crossing_scene(arm6)
    later = scene.shifted(1.3)
    q = cfpath.Trajectory.quintic(arm6.home, GOAL, T)(2.0)[0]
    a = scene.checker(arm6).distances(q, 3.3)
    b = later.checker(arm6).distances(q, 2.0)
    np.testing.assert_allclose(a, b, atol=1e-9)


# -- planning from a moving state, splicing (item 2) ------------------------------------------------------------


def test_plan_from_a_moving_state_splices_without_a_jump(arm6):
    scene = crossing_scene(arm6)
    old = cfpath.plan(arm6, scene, arm6.home, GOAL, T, D0, bump_kind="smooth")
    t_s = 1.7
    state = old.trajectory(t_s)
    assert np.abs(state[1]).max() > 0.1  # the arm is moving there
    goal = GOAL + np.array([0.1, -0.05, 0.0, 0.0, 0.0, 0.0])
    new = cfpath.plan(arm6, scene, None, goal, 3.0, D0, start_state=state, t0=t_s, bump_kind="smooth")
    # the nominal starts in the state and rests at the goal
    for a, b in zip(new.nominal(0.0), state):
        np.testing.assert_allclose(a, b, atol=1e-12)
    np.testing.assert_allclose(new.nominal(3.0)[0], goal, atol=1e-12)
    np.testing.assert_allclose(new.nominal(3.0)[1:], 0.0, atol=1e-12)
    spliced = cfpath.splice(old.trajectory, new.trajectory, t_s)
    for eps in (1e-5, 1e-6, 1e-7):  # one-sided limits converge to the same state (q, q̇, q̈)
        left, right = spliced(t_s - eps), spliced(t_s + eps)
        for k, (a, b) in enumerate(zip(left, right)):
            np.testing.assert_allclose(a, b, atol=[1e-9, 1e-6, 1e-3][k] + 50 * eps)
    np.testing.assert_allclose(spliced(t_s + 1.0)[0], new.trajectory(1.0)[0], atol=0)
    np.testing.assert_allclose(spliced(1.0)[0], old.trajectory(1.0)[0], atol=0)
    assert spliced.duration == pytest.approx(t_s + 3.0)
    # the new plan is certified against the obstacles at t0 + t
    t = np.linspace(0.0, 3.0, 1201)
    dense = dense_moving(arm6, scene, new.trajectory, t, t0=t_s).min()
    assert D0 <= new.min_clearance <= dense + 1e-9
    with pytest.raises(ValueError, match="start_state"):
        cfpath.splice(old.trajectory, new.trajectory, t_s + 0.1)


def test_a_moving_start_that_overshoots_a_joint_limit_is_refused(arm6):
    """Rest-to-rest quintics stay between their end points; one from a moving state need not (sampled check)."""
    q = arm6.home.copy()
    j = 2
    q[j] = arm6.lower[j] + 0.05
    qd = np.zeros(6)
    qd[j] = -1.0  # towards the lower limit: the quintic overshoots it before turning back
    goal = q.copy()
    goal[j] += 0.2
    with pytest.raises(cfpath.PlanningError, match="limits of joint 'joint_3' \\(3rd of 6\\)"):
        cfpath.plan(arm6, cfpath.Scene(), None, goal, 2.0, D0, start_state=(q, qd, np.zeros(6)))
    plan = cfpath.plan(arm6, cfpath.Scene(), None, goal, 2.0, D0, start_state=(q, 0.1 * qd, np.zeros(6)))
    assert plan.trajectory(np.linspace(0, 2, 2001))[0][:, j].min() >= arm6.lower[j]


def test_start_state_is_checked(arm6):
    with pytest.raises(ValueError, match=r"start_state\[1\]"):
        cfpath.plan(arm6, cfpath.Scene(), None, GOAL, 2.0, D0, start_state=(arm6.home, [0.0], np.zeros(6)))
    with pytest.raises(ValueError, match="start differs"):
        cfpath.plan(arm6, cfpath.Scene(), GOAL, GOAL, 2.0, D0, start_state=(arm6.home, np.zeros(6), np.zeros(6)))


def test_scenario_motion_tables(tmp_path):
    text = """robot = "arm6"
start = "home"
goal = [1.2, 0.4, 1.9, 0.0, 0.5, 0.0]
duration = 5.0
clearance = 0.05

[[obstacles]]
type = "sphere"
center = [0.3, -0.2, 0.5]
radius = 0.05
[obstacles.motion]
velocity = [0, 0.2, 0]
angular_velocity = [0, 0, 1]

[[obstacles]]
type = "box"
center = [0.3, 0.2, 0.9]
size = [0.05, 0.05, 0.05]
[obstacles.motion]
times = [0, 2]
positions = [[0.3, 0.2, 0.9], [0.3, 0.3, 0.9]]
"""
    path = tmp_path / "moving.toml"
    path.write_text(text)
    scenario = cfpath.load_scenario(path)
    ball, box = scenario.obstacles
    np.testing.assert_array_equal(ball.motion.velocity, [0, 0.2, 0])
    np.testing.assert_array_equal(ball.motion.angular_velocity, [0, 0, 1])
    np.testing.assert_array_equal(box.motion.positions, [[0.3, 0.2, 0.9], [0.3, 0.3, 0.9]])
    for bad, field in (("velocity = [0, 0.2]", "velocity"), ("speed = 1.0", "unknown keys speed"),
                       ("times = [0, 1]", "exactly the keys")):
        path.write_text(text.replace("velocity = [0, 0.2, 0]\nangular_velocity = [0, 0, 1]", bad))
        with pytest.raises(cfpath.ScenarioError, match=rf"obstacles\[0\]\.motion.*{field}"):
            cfpath.load_scenario(path)


def test_polynomial_limit_excess_is_exact(arm6):
    """The exact extrema of quintics with boundary states against dense samples."""
    from cfpath.planning.limits import polynomial_excess

    rng = np.random.default_rng(4)
    for _ in range(5):
        wp = rng.uniform(arm6.lower + 0.3, arm6.upper - 0.3, size=(3, 6))
        v = rng.uniform(-1.0, 1.0, size=(3, 6))
        a = rng.uniform(-3.0, 3.0, size=(3, 6))
        traj = cfpath.Trajectory(wp, np.array([0.0, 1.3, 2.1]), (), v, a)
        pos, vel = polynomial_excess(arm6, traj)
        q, qd, _ = traj(np.linspace(0.0, 2.1, 200001))
        dense_pos = np.maximum(q.max(axis=0) - arm6.upper, arm6.lower - q.min(axis=0))
        dense_vel = np.abs(qd).max(axis=0) - arm6.velocity_limit
        np.testing.assert_allclose(pos, dense_pos, atol=1e-9)
        np.testing.assert_allclose(vel, dense_vel, atol=1e-6)


def test_scene_distances_take_the_moving_obstacles_time():
    """Scene.distances/distance/closest with t=: the moving sphere where it is at t, the same numbers as a still
    sphere placed at c + v·t (and not those of its t = 0 pose)."""
    robot = cfpath.load_robot("arm6")
    q = robot.home
    c, v, t = np.array([0.3, 0.2, 0.5]), np.array([0.05, -0.02, 0.01]), 3.0
    moving = cfpath.Scene([cfpath.Sphere(c, 0.04, name="s", motion=cfpath.Linear(velocity=v))])
    still = cfpath.Scene([cfpath.Sphere(c + v * t, 0.04, name="s")])
    assert moving.distances(robot, q, t)[0] == pytest.approx(still.distances(robot, q)[0], abs=1e-9)
    assert moving.distance(robot, q, t=t) == pytest.approx(still.distance(robot, q), abs=1e-9)
    assert moving.closest(robot, q, t=t)[0].distance == pytest.approx(still.closest(robot, q)[0].distance, abs=1e-9)
    assert abs(moving.distances(robot, q)[0] - still.distances(robot, q)[0]) > 1e-3  # t = 0 is elsewhere
    with pytest.raises(cfpath.InvalidArgument, match="t must be a finite"):
        moving.distances(robot, q, float("nan"))


@pytest.mark.parametrize("t0", [float("nan"), float("inf"), "5", None])
def test_t0_must_be_a_finite_real_time(t0):
    """plan(t0=...) with a given duration or "min-time": a non-finite or non-number start time is refused naming t0."""
    robot = cfpath.load_robot("arm6")
    scene = cfpath.Scene([cfpath.Sphere([0.3, 0.2, 0.5], 0.04, motion=cfpath.Linear(velocity=[0.05, 0.0, 0.0]))])
    goal = [1.2, 0.4, 1.9, 0.0, 0.5, 0.0]
    for duration in (8.0, "min-time"):
        with pytest.raises(cfpath.InvalidArgument, match="t0 must be a finite time") as info:
            cfpath.plan(robot, scene, robot.home, goal, duration, 0.02, t0=t0)
        assert info.value.argument == "t0"

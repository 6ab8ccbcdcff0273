"""Robot API against independent math: the DH product, yourdfpy, dynamics identities, finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest

import cfpath
from cfpath.errors import InvalidArgument
from cfpath.model.dh import ARM6_URDF_PATH, arm6_urdf_string

from .conftest import random_configurations

# Table 1 of the paper, typed in again here (not imported), degrees and mm.
TABLE1 = [  # alpha [deg], a [mm], d [mm], range [deg]
    (90, 0, 160, (-150, 150)),
    (0, 250, 0, (-60, 60)),
    (90, 160, 0, (60, 155)),
    (-90, 0, 160, (-160, 160)),
    (90, 0, 0, (-90, 90)),
    (0, 0, 72 + 100, (-200, 200)),
]


def dh_matrix(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    rz = np.array([[math.cos(theta), -math.sin(theta), 0, 0], [math.sin(theta), math.cos(theta), 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    tz = np.eye(4)
    tz[2, 3] = d
    tx = np.eye(4)
    tx[0, 3] = a
    rx = np.array([[1, 0, 0, 0], [0, math.cos(alpha), -math.sin(alpha), 0], [0, math.sin(alpha), math.cos(alpha), 0], [0, 0, 0, 1]])
    return rz @ tz @ tx @ rx


def test_tool_pose_is_the_product_of_the_six_dh_matrices(arm6):
    for q in random_configurations(arm6, 200, seed=1):
        expected = np.eye(4)
        for theta, (alpha, a, d, _) in zip(q, TABLE1):
            expected = expected @ dh_matrix(theta, d / 1000, a / 1000, math.radians(alpha))
        np.testing.assert_allclose(arm6.tool_pose(q), expected, atol=1e-9)


def test_joint_limits_are_table1_and_home_is_inside(arm6):
    lower = [math.radians(r[0]) for *_, r in TABLE1]
    upper = [math.radians(r[1]) for *_, r in TABLE1]
    np.testing.assert_allclose(arm6.lower, lower, atol=1e-12)
    np.testing.assert_allclose(arm6.upper, upper, atol=1e-12)
    assert np.all(arm6.lower <= arm6.home) and np.all(arm6.home <= arm6.upper)
    assert not (arm6.lower[2] <= 0.0 <= arm6.upper[2]), "the all-zero configuration is outside joint 3's range"


def test_home_inside_limits_for_every_robot(any_robot):
    assert np.all(any_robot.lower <= any_robot.home) and np.all(any_robot.home <= any_robot.upper)
    assert np.all(any_robot.velocity_limit > 0) and np.all(any_robot.effort_limit > 0)


def test_committed_urdf_equals_regenerated():
    assert ARM6_URDF_PATH.read_text() == arm6_urdf_string()


def test_yourdfpy_forward_kinematics_agrees_with_pinocchio(arm6):
    import yourdfpy

    urdf = yourdfpy.URDF.load(str(ARM6_URDF_PATH), load_meshes=False)
    for q in random_configurations(arm6, 20, seed=2):
        urdf.update_cfg(dict(zip(arm6.joint_names, q)))
        np.testing.assert_allclose(urdf.get_transform("tool", "base_link"), arm6.tool_pose(q), atol=1e-9)


def test_inertias_are_physically_valid(any_robot):
    for j in range(1, any_robot.model.njoints):
        inertia = any_robot.model.inertias[j]
        eig = np.linalg.eigvalsh(inertia.inertia)
        assert inertia.mass > 0
        if any_robot.name == "arm6":
            assert eig.min() > 0
        a, b, c = eig
        assert a + b >= c - 1e-12, f"triangle inequality fails on body {j}: {eig}"


def test_mass_matrix_symmetric_positive_definite(any_robot):
    for q in random_configurations(any_robot, 20, seed=3):
        D = any_robot.mass_matrix(q)
        np.testing.assert_allclose(D, D.T, atol=1e-12)
        assert np.linalg.eigvalsh(D).min() > 0


def test_equation_1_equals_rnea_and_aba_inverts_it(any_robot):
    rng = np.random.default_rng(4)
    for q in random_configurations(any_robot, 20, seed=4):
        v, a = rng.normal(size=(2, any_robot.nq))
        tau = any_robot.mass_matrix(q) @ a + any_robot.coriolis(q, v) @ v + any_robot.gravity(q)
        np.testing.assert_allclose(tau, any_robot.inverse_dynamics(q, v, a), atol=1e-9)
        np.testing.assert_allclose(any_robot.forward_dynamics(q, v, tau), a, atol=1e-7)
        np.testing.assert_allclose(any_robot.nonlinear_effects(q, v), tau - any_robot.mass_matrix(q) @ a, atol=1e-9)


def test_ddot_minus_2c_is_skew_symmetric(any_robot):
    rng = np.random.default_rng(5)
    h = 1e-6
    for q in random_configurations(any_robot, 10, seed=5):
        v = rng.normal(size=any_robot.nq)
        d_dot = (any_robot.mass_matrix(q + h * v) - any_robot.mass_matrix(q - h * v)) / (2 * h)
        N = d_dot - 2 * any_robot.coriolis(q, v)
        np.testing.assert_allclose(N, -N.T, atol=1e-6)


def potential_energy(robot: cfpath.Robot, q: np.ndarray) -> float:
    """Σ m_i g h_i from the centres of mass, computed here from the model's link inertias and placements."""
    import pinocchio as pin

    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    g = robot.model.gravity.linear
    return -sum(
        robot.model.inertias[j].mass * float(g @ data.oMi[j].act(robot.model.inertias[j].lever)) for j in range(1, robot.model.njoints)
    )


def test_gravity_is_gradient_of_potential_energy(any_robot):
    h = 1e-6
    for q in random_configurations(any_robot, 10, seed=6):
        grad = np.array(
            [(potential_energy(any_robot, q + h * e) - potential_energy(any_robot, q - h * e)) / (2 * h) for e in np.eye(any_robot.nq)]
        )
        np.testing.assert_allclose(any_robot.gravity(q), grad, atol=1e-6)


def test_jacobian_matches_finite_differences_of_tool_pose(any_robot):
    h = 1e-6
    for q in random_configurations(any_robot, 5, seed=7):
        J = any_robot.jacobian(q)
        R = any_robot.tool_pose(q)[:3, :3]
        for k, e in enumerate(np.eye(any_robot.nq)):
            Tp, Tm = any_robot.tool_pose(q + h * e), any_robot.tool_pose(q - h * e)
            np.testing.assert_allclose(J[:3, k], (Tp[:3, 3] - Tm[:3, 3]) / (2 * h), atol=1e-6)
            dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h)
            w = dR @ R.T
            np.testing.assert_allclose(J[3:, k], [w[2, 1], w[0, 2], w[1, 0]], atol=1e-6)


def test_with_payload_adds_the_weight_at_the_tool_and_leaves_the_original(arm6):
    q = arm6.home
    g0 = arm6.gravity(q).copy()
    heavy = arm6.with_payload(1.0)
    assert heavy.total_mass == pytest.approx(arm6.total_mass + 1.0)
    np.testing.assert_allclose(arm6.gravity(q), g0)
    # Extra gravity torque of a point mass at the tool: J_linear^T * (m * -g).
    extra = arm6.jacobian(q)[:3].T @ (1.0 * np.array([0, 0, 9.81]))
    np.testing.assert_allclose(heavy.gravity(q) - g0, extra, atol=1e-3)


def test_with_mass_scale_scales_gravity(arm6):
    q = random_configurations(arm6, 1, seed=8)[0]
    np.testing.assert_allclose(arm6.with_mass_scale(1.2).gravity(q), 1.2 * arm6.gravity(q), atol=1e-9)
    with pytest.raises(ValueError, match="scale"):
        arm6.with_mass_scale(0)


def test_panda_plans_with_seven_joints(panda):
    assert panda.nq == 7 and all("finger" not in n for n in panda.joint_names)


def test_bad_specs_name_what_was_asked_and_what_exists(tmp_path):
    with pytest.raises(cfpath.RobotNotFound, match=r"'ur6'.*arm6, ur3, ur5"):
        cfpath.load_robot("ur6")
    with pytest.raises(cfpath.RobotNotFound, match="no such file"):
        cfpath.load_robot(tmp_path / "missing.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(cfpath.RobotNotFound, match="could not read"):
        cfpath.load_robot(bad)
    with pytest.raises(cfpath.FrameNotFound, match=r"'nope'.*tool"):
        cfpath.load_robot("arm6", tool_frame="nope")


def test_a_urdf_file_named_like_a_preset_is_just_a_file(tmp_path, arm6):
    for stem in ("panda", "ur_arm"):
        path = tmp_path / f"{stem}.urdf"
        path.write_text(ARM6_URDF_PATH.read_text())
        robot = cfpath.load_robot(path, tool_frame="tool")
        assert robot.nq == 6 and np.all(robot.lower <= robot.home) and np.all(robot.home <= robot.upper)


def test_load_by_urdf_path_and_bad_vectors(arm6):
    robot = cfpath.load_robot(ARM6_URDF_PATH, tool_frame="tool")
    q = arm6.home
    np.testing.assert_allclose(robot.tool_pose(q), arm6.tool_pose(q))
    with pytest.raises(ValueError, match=r"shape \(6,\)"):
        arm6.gravity(np.zeros(5))
    with pytest.raises(InvalidArgument, match=r"^q: joint 'joint_3' \(3rd of 6\) = 0 rad is outside the joint limits "
                                              r"\[1.0472, 2.70526\] rad$"):
        arm6.check_configuration(np.zeros(6))
    with pytest.raises(InvalidArgument, match=r"^goal: joint 'joint_3' \(3rd of 6\) is nan, not a finite number \[rad\]$"):
        arm6.check_configuration([0, 0, np.nan, 0, 0, 0], "goal")


def test_joint_labels_use_names_and_1_based_ordinals():
    from cfpath.model.limits import ordinal

    assert [ordinal(n) for n in (1, 2, 3, 4, 11, 12, 13, 21, 22, 101, 111)] == [
        "1st", "2nd", "3rd", "4th", "11th", "12th", "13th", "21st", "22nd", "101st", "111th"]


def test_arm6_collision_shapes_enclose_its_tubes(arm6):
    """Every point of the DH skeleton (computed here) lies inside the collision geometry, a tube radius deep."""
    from cfpath.model.dh import ARM6_DH

    probe = 1e-3
    for q in random_configurations(arm6, 4, seed=13):
        points, depths = [], []
        T = np.eye(4)
        for theta, (alpha, a, d, _), row in zip(q, TABLE1, ARM6_DH):
            p0 = T[:3, 3]
            mid = T @ dh_matrix(theta, d / 1000, 0.0, 0.0)
            T = T @ dh_matrix(theta, d / 1000, a / 1000, math.radians(alpha))
            for start, end in ((p0, mid[:3, 3]), (mid[:3, 3], T[:3, 3])):
                if np.linalg.norm(end - start) < 1e-9:
                    continue
                for s in np.linspace(0.1, 0.9, 9):
                    points.append(start + s * (end - start))
                    depths.append(row.tube_radius)
        scene = cfpath.Scene([cfpath.Sphere(p, probe) for p in points])
        d = scene.distances(arm6, q)
        # a probe sphere at depth h inside a convex shape reports about −(h + probe)
        assert np.all(d <= -(np.array(depths) + probe) + 1e-6), d.max()


def test_with_gravity_removes_or_changes_the_gravity_load(arm6):
    q = random_configurations(arm6, 1, seed=14)[0]
    np.testing.assert_allclose(arm6.with_gravity().gravity(q), 0.0, atol=1e-12)
    lunar = arm6.with_gravity((0.0, 0.0, -1.62))
    np.testing.assert_allclose(lunar.gravity(q), arm6.gravity(q) * 1.62 / 9.81, atol=1e-9)
    with pytest.raises(ValueError, match="gravity"):
        arm6.with_gravity((0.0, 0.0))


def test_a_robot_that_cannot_be_kept_clear_is_refused_when_built(tmp_path):
    """No collision geometry, or none on a moving link: a RobotError when the Robot is built, never an IndexError in
    the planner; no moving joint at all (everything locked): a one-line InvalidArgument from plan()."""
    import pinocchio as pin

    from cfpath.errors import RobotError

    from .test_urdf_validation import urdf

    path = urdf(tmp_path)
    robot = cfpath.load_robot(path)
    with pytest.raises(RobotError, match="robot 'x' has no collision geometry:"):
        cfpath.Robot(robot.model, pin.GeometryModel(), pin.GeometryModel(), name="x", tool_frame="l2",
                     home=robot.home, urdf_path=None)
    base_only = robot.collision_model.copy()
    for go in list(base_only.geometryObjects):
        if go.parentJoint != 0:
            base_only.removeGeometryObject(go.name)
    assert base_only.ngeoms >= 1
    with pytest.raises(RobotError, match="robot 'x' has no collision geometry on a moving link"):
        cfpath.Robot(robot.model, base_only, pin.GeometryModel(), name="x", tool_frame="l2", home=robot.home,
                     urdf_path=None)
    locked = cfpath.load_robot(path, joints=[])  # a kinematic object still (tool_pose), but nothing to plan
    assert locked.nq == 0
    with pytest.raises(cfpath.InvalidArgument, match="start: robot 'arm' has no moving joint"):
        cfpath.plan(locked, cfpath.Scene([cfpath.Sphere([1.0, 1.0, 1.0], 0.1)]), locked.home, locked.home, 1.0, 0.01)

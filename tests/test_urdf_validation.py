"""URDF defects are RobotErrors naming the link and what is wrong; urdfdom's stderr never reaches the user."""

from __future__ import annotations

import struct
import warnings
from pathlib import Path

import numpy as np
import pytest

import cfpath
from cfpath.errors import RobotError

BASE = '<link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>'
INERTIAL = ('<inertial><mass value="{mass}"/><inertia ixx="{ixx}" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>'
            '</inertial>')
ARM = """<robot name="two">
  {base}
  <link name="l1">{inertial}
    <collision><origin xyz="{xyz}"/><geometry>{shape}</geometry></collision>{visual}</link>
  <link name="l2">{inertial2}{l2}</link>
  <joint name="j1" type="{kind}"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="{lower}" upper="1" velocity="{velocity}" {effort}/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.4"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" velocity="2" effort="5"/>{mimic}</joint>
</robot>"""
L2_COLLISION = '<collision><origin xyz="0 0 0.1"/><geometry><sphere radius="0.04"/></geometry></collision>'


def urdf(tmp_path, name="arm.urdf", **changes) -> str:
    fields = {'base': BASE, 'inertial': INERTIAL.format(mass=1, ixx=0.01), 'inertial2': INERTIAL.format(mass=0.5, ixx=0.01),
                  'xyz': "0 0 0.2", 'shape': '<cylinder radius="0.03" length="0.4"/>', 'visual': "", 'l2': L2_COLLISION,
                  'kind': "revolute", 'lower': "-1", 'velocity': "1", 'effort': 'effort="10"', 'mimic': ""}
    fields.update(changes)
    path = tmp_path / name
    path.write_text(ARM.format(**fields))
    return str(path)


def test_the_template_loads(tmp_path):
    robot = cfpath.load_robot(urdf(tmp_path))
    assert robot.nq == 2 and robot.tool_frame == "l2"


@pytest.mark.parametrize(
    ("changes", "link", "what"),
    [
        ({'shape': '<cylinder radius="0.03"/>'}, "l1", "'length'"),
        ({'shape': '<box/>'}, "l1", "'size'"),
        ({'xyz': "nan 0 0.2"}, "l1", "origin"),
        ({'xyz': "0 0"}, "l1", "origin"),
        ({'inertial': INERTIAL.format(mass=1, ixx="inf")}, "l1", "ixx"),
        ({'inertial': INERTIAL.format(mass="nan", ixx=0.01)}, "l1", "mass"),
        ({'lower': "nan"}, "j1", "lower"),
        ({'shape': '<sphere radius="-inf"/>'}, "l1", "radius"),
        ({"shape": '<capsule radius="0.03" length="0.4"/>'}, "l1", "holds <capsule>"),
        ({"visual": '<visual><geometry><cone radius="0.1"/></geometry></visual>'}, "l1", r"1st <visual> \(line 4\).*<cone>"),
        ({"visual": "<visual><geometry></geometry></visual>"}, "l1", "holds nothing"),
    ],
)
def test_malformed_numbers_and_geometry_name_the_link(tmp_path, capfd, changes, link, what):
    with pytest.raises(RobotError, match=rf"{link}'.*{what}") as info:
        cfpath.load_robot(urdf(tmp_path, **changes))
    assert info.value.link == link
    assert capfd.readouterr().err == ""


def test_a_collision_element_urdfdom_drops_is_an_error_with_what_it_said(tmp_path, capfd):
    """urdfdom drops a <collision> it cannot parse and prints "Error:". The lxml checks refuse the known cases first;
    the catch-all behind them compares the file's <collision> elements with the geometry model: exercised here on a
    file description that skipped those checks."""
    from cfpath.model import urdf as module

    text = Path(urdf(tmp_path, shape='<cone radius="0.1" length="0.2"/>')).read_text()
    description = module.UrdfDescription(tmp_path / "arm.urdf", text, {}, ("base", "l1", "l2"),
                                         {"base": 1, "l1": 1, "l2": 1}, {})
    with pytest.raises(RobotError, match=r"link 'l1'.*could not be parsed.*Unknown geometry type 'cone'"):
        module.build_models(description, [], "arm", ())
    assert capfd.readouterr().err == "", "urdfdom's own lines must not reach the user"


def test_a_moving_link_without_collision_geometry(tmp_path):
    visual = '<visual><geometry><sphere radius="0.04"/></geometry></visual>'
    with pytest.raises(RobotError, match=r"link 'l2' moves.*no <collision>") as info:
        cfpath.load_robot(urdf(tmp_path, l2=visual))
    assert info.value.link == "l2"
    robot = cfpath.load_robot(urdf(tmp_path, l2=visual), visual_as_collision=["l2"])
    assert "l2" in {robot.model.frames[g.parentFrame].name for g in robot.collision_model.geometryObjects}
    # a massless frame link without any geometry is fine (a tool frame)
    assert cfpath.load_robot(urdf(tmp_path, l2="", inertial2="")).nq == 2


def test_no_moving_collision_geometry_at_all(tmp_path):
    with pytest.raises(RobotError, match="no moving link has collision geometry"):
        cfpath.load_robot(_no_geometry(tmp_path))


def _no_geometry(tmp_path) -> str:
    text = Path(urdf(tmp_path, l2="")).read_text()
    text = text.replace('<collision><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.03" length="0.4"/></geometry>'
                        "</collision>", "")
    path = tmp_path / "bare.urdf"
    path.write_text(text)
    return str(path)


def _stl(path, vertices) -> None:
    """A binary STL of triangles (v0, v1, v2), (v0, v2, v3), ... over ``vertices``."""
    triangles = [(vertices[0], vertices[k], vertices[k + 1]) for k in range(1, len(vertices) - 1)]
    with open(path, "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(triangles)))
        f.writelines(struct.pack("<12fH", 0, 0, 1, *np.ravel(tri), 0) for tri in triangles)


def test_a_flat_collision_mesh_names_link_and_file_and_does_not_crash(tmp_path):
    _stl(tmp_path / "flat.stl", [(0, 0, 0), (0.1, 0, 0), (0.1, 0.1, 0), (0, 0.1, 0), (0.05, 0.05, 0)])
    with pytest.raises(RobotError, match=r"link 'l1' collision mesh 'flat.stl'.*coplanar") as info:
        cfpath.load_robot(urdf(tmp_path, shape='<mesh filename="flat.stl"/>'))
    assert info.value.link == "l1"


def test_package_dirs_and_a_missing_visual_mesh(tmp_path):
    pkg = tmp_path / "pkgs" / "mine" / "meshes"
    pkg.mkdir(parents=True)
    _stl(pkg / "tet.stl", [(0, 0, 0), (0.1, 0, 0), (0, 0.1, 0), (0, 0, 0.1), (0.1, 0, 0)])
    shape = '<mesh filename="package://mine/meshes/tet.stl"/>'
    visual = '<visual><geometry><mesh filename="package://mine/meshes/missing.dae"/></geometry></visual>'
    path = urdf(tmp_path, shape=shape, visual=visual)
    with pytest.raises(RobotError, match="tet.stl"):
        cfpath.load_robot(path)  # the package folder is unknown
    robot = cfpath.load_robot(path, package_dirs=[tmp_path / "pkgs"])
    assert robot.collision_model.ngeoms == 3
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert robot.visual_model.ngeoms == 0
    assert any("no visual geometry" in str(w.message) for w in caught)


def test_zero_or_missing_limits_are_not_given_not_zero(tmp_path):
    path = urdf(tmp_path, velocity="0", effort="")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = cfpath.load_robot(path)
    said = [str(w.message) for w in caught]
    assert any("no velocity limit (missing or 0) for j1;" in m for m in said)
    assert any("no effort limit (missing or 0) for j1;" in m for m in said)
    assert robot.velocity_limit[0] == np.inf and robot.effort_limit[0] == np.inf
    assert robot.velocity_limit[1] == 2.0 and robot.effort_limit[1] == 5.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        given = cfpath.load_robot(path, velocity_limit=1.5, effort_limit={"j1": 7.0})
    np.testing.assert_array_equal(given.velocity_limit, [1.5, 2.0])  # a number fills only the missing ones
    np.testing.assert_array_equal(given.effort_limit, [7.0, 5.0])
    changed = given.with_limits(velocity={"j2": 0.5}, effort=3.0)
    np.testing.assert_array_equal(changed.velocity_limit, [1.5, 0.5])
    np.testing.assert_array_equal(changed.effort_limit, [3.0, 3.0])
    np.testing.assert_array_equal(given.velocity_limit, [1.5, 2.0])
    with pytest.raises(ValueError, match=r"velocity limit of joint 'j1' must be > 0 rad/s"):
        given.with_limits(velocity=0.0)
    with pytest.raises(ValueError, match="no such joint"):
        given.with_limits(effort={"j9": 1.0})


def test_prismatic_joints_speak_metres(tmp_path):
    robot = cfpath.load_robot(urdf(tmp_path, kind="prismatic", lower="-0.2"))
    assert robot.joint_units == ("m", "rad")
    assert robot.unit(0, 1) == "m/s" and robot.unit(0, -1) == "N" and robot.unit(1, -1) == "N·m"
    with pytest.raises(ValueError, match=r"q: joint 'j1' \(1st of 2\) = 2 m is outside the joint limits \[-0.2, 1\] m"):
        robot.check_configuration([2.0, 0.0])
    with pytest.raises(ValueError, match=r"velocity limit of joint 'j1' must be > 0 m/s"):
        robot.with_limits(velocity=-1.0)


def test_mimic_joints_are_refused_unless_the_master_is_locked(tmp_path):
    path = urdf(tmp_path, mimic='<mimic joint="j1" multiplier="-2" offset="0.1"/>')
    with pytest.raises(RobotError, match=r"joint 'j2' mimics joint 'j1'.*lock") as info:
        cfpath.load_robot(path)
    assert info.value.link == "j2"
    with pytest.raises(RobotError, match="mimics 'j1', which is free"):
        cfpath.load_robot(path, lock={"j2": 0.0})
    with pytest.raises(RobotError, match=r"'j2' = 0.2 rad, but it mimics 'j1' and must be -0.5 rad"):
        cfpath.load_robot(path, lock={"j1": 0.3, "j2": 0.2})
    import pinocchio as pin

    free = pin.buildModelFromUrdf(path)  # mimic ignored: two independent joints
    # j1 locked at 0.3: j2 follows at -2 * 0.3 + 0.1 = -0.5 (inside its limits)
    robot = cfpath.load_robot(path, lock={"j1": 0.3}, tool_frame="l2", velocity_limit=1.0)
    assert robot.nq == 0
    data = free.createData()
    pin.framesForwardKinematics(free, data, np.array([0.3, -0.5]))
    np.testing.assert_allclose(robot.tool_pose(np.zeros(0)), data.oMf[free.getFrameId("l2", pin.FrameType.BODY)].homogeneous,
                               atol=1e-12)


def test_lock_errors_name_the_joint(tmp_path):
    path = urdf(tmp_path)
    with pytest.raises(RobotError, match=r"lock: 'jx' is not a moving joint.*j1, j2"):
        cfpath.load_robot(path, lock={"jx": 0.0})
    with pytest.raises(RobotError, match=r"lock: joint 'j1' = 2 rad is outside its limits \[-1, 1\] rad"):
        cfpath.load_robot(path, lock={"j1": 2.0})
    with pytest.raises(RobotError, match=r"joints: 'jx' not moving joints"):
        cfpath.load_robot(path, joints=["jx"])
    robot = cfpath.load_robot(path, joints=["j2"], lock={"j1": 0.5})
    assert robot.joint_names == ("j2",)


def test_continuous_joints_load_unbounded_bounded_or_locked(tmp_path):
    path = urdf(tmp_path, kind="continuous")
    free = cfpath.load_robot(path)  # the angle chart: one unbounded coordinate [rad]
    assert free.nq == free.model.nv == 2 and free.continuous.tolist() == [True, False]
    assert free.lower[0] == -np.inf and free.upper[0] == np.inf and free.joint_type(0) == "continuous"
    assert free.velocity_limit[0] == 1.0 and free.effort_limit[0] == 10.0  # the URDF's, as for a revolute joint
    free.check_configuration([40.0, 0.5])  # any finite angle is inside the limits
    with pytest.raises(cfpath.InvalidArgument, match=r"joint 'j1' \(1st of 2\) is inf"):
        free.check_configuration([np.inf, 0.5])
    bounded = cfpath.load_robot(path, continuous_range=(-6.5, 6.5))  # back compatibility: a bounded revolute joint
    assert bounded.nq == 2 and bounded.lower[0] == -6.5 and bounded.upper[0] == 6.5 and not bounded.continuous.any()
    np.testing.assert_allclose(free.tool_pose([2.5, 0.3]), bounded.tool_pose([2.5, 0.3]), atol=1e-12)
    np.testing.assert_allclose(free.tool_pose([2.5 + 2 * np.pi, 0.3]), bounded.tool_pose([2.5, 0.3]), atol=1e-12)
    locked = cfpath.load_robot(path, lock={"j1": 2.5})
    assert locked.joint_names == ("j2",)
    np.testing.assert_allclose(locked.tool_pose([0.3]), bounded.tool_pose([2.5, 0.3]), atol=1e-12)

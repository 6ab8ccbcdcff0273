"""Robots by name: the bundled arm6 and the fixed-base arms of example-robot-data.

Each preset names the URDF and SRDF inside example-robot-data's ``robots/`` folder, the tool frame, the joints that
are locked (grippers, and everything but the arm on a mobile base), and where its home configuration comes from.
example-robot-data has no iiwa, sawyer or gen3.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import RobotNotFound

__all__ = ["PRESETS", "UR_HOME", "Preset", "example_robot_data_share", "robot_names"]

UR_HOME = (0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0)


@dataclass(frozen=True)
class Preset:
    """How to load one example-robot-data robot by name.

    Attributes:
        urdf: URDF path relative to example-robot-data's ``robots/`` folder.
        srdf: SRDF path (collision pairs, home state), or ``None``.
        tool_frame: Default tool frame, or ``None`` for the end of the longest kinematic chain.
        lock: Joints locked by default: name -> value [rad or m], ``None`` for the reference configuration's value.
        joints: If given, the only joints left free (every other moving joint is locked at its reference value).
        home_state: SRDF group state used as reference and home.
        home: Home configuration of the free joints, overriding the reference.
        continuous_range: Range [rad] given to continuous joints, loaded as bounded revolute joints (``None``: they
            stay continuous, unbounded angles).
        visual_as_collision: Links without collision geometry whose visual geometry stands in for it.
        summary: One line for ``cfpath info --list``.
    """

    urdf: str
    srdf: str | None = None
    tool_frame: str | None = None
    lock: tuple[tuple[str, float | None], ...] = ()
    joints: tuple[str, ...] | None = None
    home_state: str | None = None
    home: tuple[float, ...] | None = None
    continuous_range: tuple[float, float] | None = None
    visual_as_collision: tuple[str, ...] = ()
    summary: str = field(default="", compare=False)


def _ur(kind: str, limited: bool = False, gripper: bool = False) -> Preset:
    stem = f"{kind}_gripper" if gripper else f"{kind}_joint_limited_robot" if limited else f"{kind}_robot"
    srdf = {"ur5_robot": "ur5.srdf", "ur5_joint_limited_robot": "ur5_joint_limited_robot.srdf",
            "ur5_gripper": "ur5_gripper.srdf", "ur3_gripper": "ur3_gripper.srdf"}.get(stem)
    what = "(with a gripper)" if gripper else "(limited to ±π)" if limited else ""
    return Preset(f"ur_description/urdf/{stem}.urdf", None if srdf is None else f"ur_description/srdf/{srdf}", "tool0",
                  home=UR_HOME, summary=f"Universal Robots {kind.upper()}, 6 joints {what}".strip())


_TIAGO_ARM = tuple(f"arm_{k}_joint" for k in range(1, 8))
_TIAGO_PRO_ARM = tuple(f"arm_left_{k}_joint" for k in range(1, 8))

PRESETS: dict[str, Preset] = {
    "ur3": _ur("ur3"),
    "ur5": _ur("ur5"),
    "ur10": _ur("ur10"),
    "ur3_limited": _ur("ur3", limited=True),
    "ur5_limited": _ur("ur5", limited=True),
    "ur10_limited": _ur("ur10", limited=True),
    "ur3_gripper": _ur("ur3", gripper=True),
    "ur5_gripper": _ur("ur5", gripper=True),
    "panda": Preset("panda_description/urdf/panda.urdf", "panda_description/srdf/panda.srdf", "panda_hand_tcp",
                    (("panda_finger_joint1", 0.0),), home_state="default",
                    summary="Franka Emika Panda, 7 joints (fingers locked)"),
    "kinova": Preset("kinova_description/robots/kinova.urdf", "kinova_description/srdf/kinova.srdf",
                     "j2s6s200_end_effector", home_state="arm_up",
                     summary="Kinova Jaco2 j2s6s200, 6 joints (3 of them continuous)"),
    "xarm7": Preset("xarm_description/urdf/xarm7.urdf", "xarm_description/srdf/xarm7.srdf", "link_eef",
                    summary="UFactory xArm7, 7 joints"),
    "z1": Preset("z1_description/urdf/z1.urdf", "z1_description/srdf/z1.srdf", "gripperStator",
                 (("jointGripper", 0.0),), home_state="home", visual_as_collision=("link01", "link05"), summary="Unitree Z1, 6 joints (gripper locked)"),
    "so100": Preset("so_arm_description/urdf/so100.urdf", None, "gripper", (("gripper", 0.0),),
                    visual_as_collision=("gripper", "jaw"), summary="SO-ARM100, 5 joints (jaw locked)"),
    "so101": Preset("so_arm_description/urdf/so101.urdf", None, "gripper_frame_link", (("gripper", 0.0),),
                    summary="SO-101, 5 joints (jaw locked)"),
    "finger_edu": Preset("finger_edu_description/robots/finger_edu.urdf", "finger_edu_description/srdf/finger_edu.srdf",
                         "finger_tip_link", home_state="hanging", summary="ODRI finger (edu), 3 joints"),
    "asr_twodof": Preset("asr_twodof_description/urdf/TwoDofs.urdf", None, "Tip", visual_as_collision=("Link1", "Link2"),
                         summary="ASR planar two-link arm, 2 joints"),
    "talos_arm": Preset("talos_data/robots/talos_left_arm.urdf", None, "gripper_left_base_link",
                        (("gripper_left_joint", 0.0),), summary="TALOS left arm, 6 joints (gripper locked)"),
    "baxter": Preset("baxter_description/urdf/baxter.urdf", "baxter_description/srdf/baxter_manipulation.srdf",
                     "left_gripper", joints=("left_s0", "left_s1", "left_e0", "left_e1", "left_w0", "left_w1", "left_w2"),
                     home_state="neutral",
                     visual_as_collision=("left_hand_camera_link", "left_hand_range_link", "left_hand_accelerometer_link"),
                     summary="Rethink Baxter left arm, 7 joints (head, right arm, grippers locked)"),
    "tiago": Preset("tiago_description/robots/tiago.urdf", None, "arm_tool_link", (("torso_lift_joint", 0.15),),
                    joints=_TIAGO_ARM, home=(0.2, -1.34, -0.2, 1.94, -1.57, 1.37, 0.0),
                    summary="PAL TIAGo arm, 7 joints (mobile base, torso at 0.15 m, head and hand locked)"),
    "tiago_pro": Preset("tiago_pro_description/robots/tiago_pro.urdf", None, "arm_left_tool_link",
                        (("torso_lift_joint", 0.15),), joints=_TIAGO_PRO_ARM,
                        summary="PAL TIAGo Pro left arm, 7 joints (base, torso, head, right arm, grippers locked)"),
    "anymal_kinova": Preset("anymal_b_simple_description/robots/anymal-kinova.urdf",
                            "anymal_b_simple_description/srdf/anymal-kinova.srdf", "j2s6s200_end_effector",
                            joints=tuple(f"j2s6s200_joint_{k}" for k in range(1, 7)), home_state="standing_with_arm_up",
                            summary="Kinova arm on a standing ANYmal B (trunk fixed, legs locked), 6 joints"),
    "pr2": Preset("pr2_description/urdf/pr2.urdf", "pr2_description/srdf/pr2.srdf", "r_gripper_tool_frame",
                  joints=("r_shoulder_pan_joint", "r_shoulder_lift_joint", "r_upper_arm_roll_joint", "r_elbow_flex_joint",
                          "r_forearm_roll_joint", "r_wrist_flex_joint", "r_wrist_roll_joint"),
                  visual_as_collision=("r_wrist_roll_link", "r_gripper_motor_accelerometer_link", "r_forearm_cam_frame"),
                  summary="PR2 right arm, 7 joints (base, torso, head, left arm, gripper locked; 2 of them continuous)"),
    "double_pendulum_continuous": Preset(
        "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
        summary="Double pendulum, 2 continuous joints (its URDF gives no velocity or effort limits: unlimited, warned)"),
    "b1_z1": Preset("b1_description/urdf/b1-z1.urdf", "b1_description/srdf/b1-z1.srdf", "gripperStator",
                    joints=tuple(f"joint{k}" for k in range(1, 7)), home_state="standing_with_arm_home",
                    visual_as_collision=("link01", "link05"),
                    summary="Unitree Z1 on a standing B1 quadruped (trunk fixed, legs and gripper locked), 6 joints"),
}


def robot_names() -> tuple[str, ...]:
    """Every name :func:`cfpath.load_robot` accepts (besides URDF paths), bundled ``arm6`` first."""
    return ("arm6", *PRESETS)


def robot_summaries() -> dict[str, str]:
    """``{name: one-line description}`` for ``cfpath info --list``."""
    return {"arm6": "Seddaoui & Saaj's Table 1 arm, 6 joints (bundled)", **{k: p.summary for k, p in PRESETS.items()}}


def example_robot_data_share() -> Path:
    """The ``share`` folder of the installed example-robot-data (``package://`` URIs resolve against it).

    Raises:
        RobotNotFound: If example-robot-data is not installed in this environment.
    """
    for entry in sys.path:
        candidate = Path(entry) / "cmeel.prefix" / "share"
        if (candidate / "example-robot-data" / "robots").is_dir():
            return candidate
    raise RobotNotFound("example-robot-data", robot_names(),
                        "example-robot-data is not installed (pip install example-robot-data)")


def preset_for_file(path: Path) -> str | None:
    """The preset whose URDF is this very file (so loading it by path behaves as by name), if any."""
    try:
        robots = example_robot_data_share() / "example-robot-data" / "robots"
        resolved = path.resolve()
    except (RobotNotFound, OSError):
        return None
    for name, preset in PRESETS.items():
        if (robots / preset.urdf).resolve() == resolved:
            return name
    return None


def as_array(values: tuple[float, ...] | None) -> np.ndarray | None:
    return None if values is None else np.array(values, dtype=float)

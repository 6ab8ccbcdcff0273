"""``load_robot``: a Robot from a name or a URDF path, validated, with joints locked and limits resolved."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import RobotError, RobotNotFound
from .collision import convexify
from .limits import LimitSpec, resolve_limit
from .lock import lock_joints, reference_configuration
from .presets import (
    PRESETS,
    Preset,
    example_robot_data_share,
    preset_for_file,
    robot_names,
)
from .robot import Robot, frame_id
from .urdf import UrdfDescription, build_models, parse_urdf

__all__ = ["default_tool_frame", "load_robot"]



def default_tool_frame(model: pin.Model) -> str:
    """The end of the longest kinematic chain: the link (or operational frame) with the most moving joints between
    it and the base, then the most frames; the last such frame in file order. Sensor frames are never chosen."""
    depth = [0] * model.njoints
    for j in range(1, model.njoints):
        depth[j] = depth[model.parents[j]] + 1
    frame_depth = [0] * len(model.frames)
    best, key = 0, (-1, -1, -1)
    for k, frame in enumerate(model.frames):
        if k:
            frame_depth[k] = frame_depth[frame.parentFrame] + 1 if frame.parentFrame < k else 0
        if frame.type not in (pin.FrameType.BODY, pin.FrameType.OP_FRAME):
            continue
        candidate = (depth[frame.parentJoint], frame_depth[k], k)
        if candidate > key:
            best, key = k, candidate
    return model.frames[best].name


def _joint_value(model: pin.Model, q: np.ndarray, name: str) -> float:
    jm = model.joints[model.getJointId(name)]
    if jm.nq == 2:  # continuous: (cos, sin)
        return math.atan2(q[jm.idx_q + 1], q[jm.idx_q])
    return float(q[jm.idx_q])


def _locks(model: pin.Model, description: UrdfDescription, q_ref: np.ndarray, preset: Preset | None,
           lock: Mapping[str, float] | None, joints: Sequence[str] | None) -> dict[str, float]:
    out: dict[str, float] = {}
    for name, value in (preset.lock if preset is not None else ()):
        out[name] = _joint_value(model, q_ref, name) if value is None else value
    free = joints if joints is not None else (preset.joints if preset is not None else None)
    if free is not None:
        moving = list(model.names[1:])
        unknown = [n for n in free if n not in moving]
        if unknown:
            raise RobotError(f"joints: {', '.join(map(repr, unknown))} not moving joints of {description.path.name}; "
                             f"joints: {', '.join(moving)}", link=unknown[0])
        for name in moving:
            mimic = description.joints[name].mimic if name in description.joints else None
            if name not in free and mimic is None:
                out.setdefault(name, _joint_value(model, q_ref, name))
    for name, value in (lock or {}).items():
        out[name] = value
    if joints is not None:
        for name in joints:
            out.pop(name, None)
    return out


def _check_collision_geometry(model: pin.Model, gmodel: pin.GeometryModel, description: UrdfDescription) -> None:
    with_geometry = {model.frames[go.parentFrame].name for go in gmodel.geometryObjects}
    moving, moving_links = False, []
    for link in description.links:
        if not model.existFrame(link):
            continue
        joint = model.frames[frame_id(model, link)].parentJoint
        if joint == 0:
            continue
        moving_links.append(link)
        if link in with_geometry:
            moving = True
        elif description.visuals.get(link, 0):
            raise RobotError(
                f"{description.path.name}: link {link!r} moves (joint {model.names[joint]!r}) and has a <visual> but no "
                "<collision> geometry: the planner would pass through it; add a <collision> element or load with "
                f"visual_as_collision=[{link!r}]", link=link
            )
    if model.nq and not moving:
        where = "no link" if not with_geometry else "no moving link"
        raise RobotError(f"{description.path.name}: {where} has collision geometry (moving links: "
                         f"{', '.join(moving_links)}); the planner needs some: add <collision> elements, or load with "
                         "visual_as_collision=[...] to use the visual geometry", link=moving_links[0] if moving_links else None)


def _zero_range(model: pin.Model, description: UrdfDescription) -> None:
    for j in range(1, model.njoints):
        idx = model.joints[j].idx_q
        lo, hi = model.lowerPositionLimit[idx], model.upperPositionLimit[idx]
        if not lo < hi:
            name = model.names[j]
            unit = description.joints[name].unit if name in description.joints else "rad"
            raise RobotError(f"joint {name!r}: position limits [{lo:g}, {hi:g}] {unit} leave no motion (missing lower/"
                             f"upper in the URDF?); lock it (lock={{{name!r}: value}}) or fix its <limit>", link=name)


def load_robot(
    spec: str | Path,
    tool_frame: str | None = None,
    *,
    srdf: str | Path | None = None,
    lock: Mapping[str, float] | None = None,
    joints: Sequence[str] | None = None,
    package_dirs: Sequence[str | Path] = (),
    velocity_limit: LimitSpec | None = None,
    effort_limit: LimitSpec | None = None,
    continuous_range: tuple[float, float] | None = None,
    visual_as_collision: Sequence[str] = (),
    convex_hulls: bool = True,
) -> Robot:
    """Load a robot by name or URDF path.

    Args:
        spec: ``"arm6"`` (the bundled Table 1 arm), an example-robot-data name (see :func:`robot_names`: ``"ur5"``,
            ``"panda"``, ``"z1"``, ``"kinova"``, ``"xarm7"``, ``"tiago"``...; grippers locked), or a path to a URDF file.
            A path to the very file of a preset loads as that preset.
        tool_frame: Frame used as the tool, by name; when a link and a joint share the name, the link's frame. Default:
            the preset's, else the end of the longest kinematic chain (:func:`default_tool_frame`).
        srdf: SRDF file whose ``disable_collisions`` select the self-collision pairs (default: the preset's; a URDF
            path without one gets sampled pairs, see :attr:`Robot.self_collision_pairs`).
        lock: Joints to lock: ``{name: position}`` [rad or m; a continuous joint's angle]; they leave the
            configuration vector. A mimic joint follows its locked master.
        joints: The joints to keep free; every other moving joint is locked at the reference (SRDF home) value or
            its value in ``lock``. E.g. the arm of a mobile robot.
        package_dirs: Extra folders where ``package://`` and relative mesh paths are searched (before the URDF's own
            folder and example-robot-data's share folder).
        velocity_limit: Velocity limit [rad/s or m/s] for joints whose URDF gives none or 0 (one number), or
            ``{joint: value}`` for any joint. Without it such a joint is unlimited (``inf``) with a warning.
        effort_limit: Same for effort limits [N·m or N].
        continuous_range: Load continuous joints as bounded revolute joints with this range [rad] (e.g.
            ``(-2π, 2π)``; kept for back compatibility). By default a continuous joint is an unbounded angle [rad]
            (position limits ``±inf``, :attr:`Robot.continuous`; see :mod:`cfpath.model.chart`).
        visual_as_collision: Links without ``<collision>`` elements whose visual geometry is used for collision
            instead (a moving link with a visual but no collision geometry is otherwise refused).
        convex_hulls: Replace collision meshes by their convex hulls (exact signed distances, and fast).

    Returns:
        The Robot.

    Raises:
        RobotNotFound: Unknown name or unreadable URDF (the message lists the names that exist).
        RobotError: A URDF defect (non-finite number, dropped geometry, moving link without collision geometry,
            degenerate mesh), a free mimic joint, a bad ``lock``.
        FrameNotFound: Unknown tool frame (the message lists the model's frames).
    """
    from .dh import ARM6_ACCELERATION, ARM6_HOME, ARM6_JERK, ARM6_URDF_PATH

    name, preset, names = str(spec), None, robot_names()
    dirs = [str(d) for d in package_dirs]
    try:
        share: Path | None = example_robot_data_share()
    except RobotNotFound:
        share = None
    if name == "arm6":
        urdf = ARM6_URDF_PATH
    elif name in PRESETS:
        if share is None:
            example_robot_data_share()  # raises with the install hint
        preset = PRESETS[name]
        urdf = share / "example-robot-data" / "robots" / preset.urdf  # type: ignore[operator]
    else:
        urdf = Path(name).expanduser()
        if urdf.suffix.lower() != ".urdf" or not urdf.is_file():
            reason = "no such file" if urdf.suffix.lower() == ".urdf" else "not a known name nor a .urdf path"
            raise RobotNotFound(name, names, reason)
        name = urdf.stem
        known = preset_for_file(urdf)
        if known is not None:
            name, preset = known, PRESETS[known]
    robots = None if share is None else share / "example-robot-data" / "robots"
    srdf_path = Path(srdf) if srdf is not None else (robots / preset.srdf if preset and preset.srdf and robots else None)
    if srdf_path is not None and not srdf_path.is_file():
        raise RobotError(f"SRDF {srdf_path}: no such file")
    stand_ins = tuple(visual_as_collision) + (preset.visual_as_collision if preset is not None else ())
    description = parse_urdf(urdf, str(spec), names, continuous_range or (preset.continuous_range if preset else None),
                             stand_ins)
    dirs += [str(urdf.parent)] + ([str(share)] if share is not None else [])
    model, collision, load_visual = build_models(description, dirs, str(spec), names)

    q_ref = reference_configuration(model, srdf_path, preset.home_state if preset else None)
    locks = _locks(model, description, q_ref, preset, lock, joints)
    model_full = model
    model, (collision,) = lock_joints(model, [collision], description, locks)

    def visual() -> pin.GeometryModel:  # loaded on first use (the viewer), reduced like the collision model
        return lock_joints(model_full, [load_visual()], description, locks)[1][0]

    _zero_range(model, description)
    _check_collision_geometry(model, collision, description)

    units = ["m" if j.shortname().startswith("JointModelP") else "rad" for j in model.joints[1:]]
    joint_names = list(model.names[1:])
    given = [description.joints[n] for n in joint_names]
    model.velocityLimit = resolve_limit("velocity", joint_names, units, [j.velocity for j in given], velocity_limit,
                                        only_missing=True, robot=name)
    model.effortLimit = resolve_limit("effort", joint_names, units, [j.effort for j in given], effort_limit,
                                      only_missing=True, robot=name)

    motion: dict = {}
    if name == "arm6" and preset is None and str(spec) == "arm6":
        home = np.asarray(ARM6_HOME, dtype=float)
        if model.nq == len(ARM6_ACCELERATION):  # documented limits of the bundled arm (not after locking joints)
            motion = {"acceleration": ARM6_ACCELERATION, "jerk": ARM6_JERK}
        default_tool: str | None = "tool"
    else:
        home = np.array([_joint_value(model_full, q_ref, n) for n in joint_names])
        if preset is not None and preset.home is not None and len(preset.home) == model.nq:
            home = np.array(preset.home, dtype=float)
        lower, upper = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
        for j, unit in enumerate(units):  # a revolute angle outside the range may be inside it one turn away
            for turn in (2 * math.pi, -2 * math.pi):
                if unit == "rad" and not lower[j] <= home[j] <= upper[j] and lower[j] <= home[j] + turn <= upper[j]:
                    home[j] += turn
        home = np.clip(home, lower, upper)
        default_tool = preset.tool_frame if preset is not None else None
    tool = tool_frame if tool_frame is not None else default_tool
    if tool is None:
        tool = default_tool_frame(model)
    frame_id(model, tool)  # FrameNotFound before the hulls are built
    if convex_hulls:
        collision = convexify(model, collision)
    return Robot(model, collision, visual, name=name, tool_frame=tool, home=home, urdf_path=Path(urdf),
                 srdf_path=srdf_path, **motion)

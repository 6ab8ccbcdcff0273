"""Locking joints out of a model; mimic and continuous joints.

Mimic joints are refused unless their master is locked, in which case they follow it (Pinocchio 4.1 can build mimic
joints, ``buildModelFromUrdf(..., mimic=True)``, but its forward dynamics, ABA, does not support them: "This algorithm
does not support Joint Mimic type"). Continuous joints arrive here already in the angle chart (revolute joints with
infinite limits, :mod:`cfpath.model.chart`): locked at an angle [rad], or free.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import RobotError
from .urdf import UrdfDescription, captured_stderr

__all__ = ["lock_joints", "reference_configuration"]

_MOVING = ("revolute", "continuous", "prismatic")


def lock_joints(
    model: pin.Model,
    geometry: Sequence[pin.GeometryModel],
    description: UrdfDescription,
    lock: Mapping[str, float],
) -> tuple[pin.Model, list[pin.GeometryModel]]:
    """Remove the locked joints from the model, fixing each at its value (mimic joints follow a locked master).

    Args:
        model: The full model.
        geometry: Geometry models to reduce with it.
        description: The parsed file (mimic and continuous information).
        lock: Joint name -> position [rad or m]; a continuous joint's angle [rad].

    Raises:
        RobotError: An unknown joint name, a value outside the joint's limits, or a free mimic joint.
    """
    lock = dict(lock)
    for name, value in list(lock.items()):
        joint = description.joints.get(name)
        if joint is None or joint.type not in _MOVING or not model.existJointName(name):
            moving = [j.name for j in description.joints.values() if j.type in _MOVING]
            raise RobotError(f"lock: {name!r} is not a moving joint of {description.path.name}; joints: {', '.join(moving)}",
                             link=name)
        value = float(value)
        if not math.isfinite(value):
            raise RobotError(f"lock: joint {name!r} = {value} {joint.unit} is not a finite number", link=name)
        lock[name] = value
    for joint in description.joints.values():  # a mimic joint follows its locked master
        if joint.mimic is None or joint.type not in _MOVING:
            continue
        master, multiplier, offset = joint.mimic
        if master in lock:
            follow = multiplier * lock[master] + offset
            if joint.name in lock and abs(lock[joint.name] - follow) > 1e-9:
                raise RobotError(
                    f"lock: joint {joint.name!r} = {lock[joint.name]:.6g} {joint.unit}, but it mimics {master!r} and "
                    f"must be {follow:.6g} {joint.unit} (× {multiplier:g} + {offset:g}); lock only the master", link=joint.name
                )
            lock[joint.name] = follow
        elif joint.name in lock:
            raise RobotError(f"joint {joint.name!r} mimics {master!r}, which is free: lock both (lock={{{master!r}: value}})",
                             link=joint.name)
        else:
            raise RobotError(
                f"joint {joint.name!r} mimics joint {master!r} (× {multiplier:g} + {offset:g}); cfpath does not plan "
                f"mimic joints (Pinocchio's forward dynamics does not support them): lock the master, e.g. "
                f"lock={{{master!r}: {0.0 if joint.lower is None else max(0.0, joint.lower):g}}}, and the mimic joint "
                "follows it", link=joint.name
            )
    q_ref = pin.neutral(model)
    ids = []
    for name, value in lock.items():
        joint_id = model.getJointId(name)
        jm = model.joints[joint_id]
        if jm.nq == 1:  # revolute, prismatic, or continuous in the angle chart (infinite limits)
            lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
            if not lo - 1e-9 <= value <= hi + 1e-9:
                unit = description.joints[name].unit
                raise RobotError(f"lock: joint {name!r} = {value:.6g} {unit} is outside its limits [{lo:.6g}, {hi:.6g}] {unit}",
                                 link=name)
            q_ref[jm.idx_q] = value
        else:
            q_ref[jm.idx_q:jm.idx_q + 2] = (math.cos(value), math.sin(value))
        ids.append(joint_id)
    if not ids:
        return model, list(geometry)
    # Pinocchio's buildReducedModel looks a locked joint's frame up by name alone and fails when a link has the same
    # name (so100 "gripper"): rename such frames while reducing, then restore their names.
    tag = "\x00cfpath-link"
    renamed = [f for f in model.frames if f.name in lock and f.type != pin.FrameType.JOINT]
    for frame in renamed:
        frame.name += tag
    try:
        reduced, geoms = pin.buildReducedModel(model, list(geometry), sorted(ids), q_ref)
    finally:
        for frame in renamed:
            frame.name = frame.name[: -len(tag)]
    for frame in reduced.frames:
        frame.name = frame.name.removesuffix(tag)
    return reduced, list(geoms)


def reference_configuration(model: pin.Model, srdf: Path | None, state: str | None) -> np.ndarray:
    """A configuration of the full model: the SRDF group state if there is one, else zero clipped to the limits."""
    lower, upper = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
    q = pin.neutral(model)
    finite = np.isfinite(lower) & np.isfinite(upper) & (lower <= upper)
    q[finite] = np.clip(q[finite], lower[finite], upper[finite])
    if srdf is not None and state is not None:
        with captured_stderr():
            try:
                pin.loadReferenceConfigurations(model, str(srdf), False)
            except Exception:  # noqa: BLE001  # pragma: no cover - malformed SRDF in a third-party package
                return q
        if state in model.referenceConfigurations:
            q = np.array(model.referenceConfigurations[state], dtype=float)
    return q

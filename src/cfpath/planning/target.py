"""A moving target: a tool pose on a body that moves, met at a given arrival time (rendezvous) or approached to rest.

:class:`TargetMotion` is a pose fixed on a rigid body whose centre moves at constant linear velocity and that turns at
constant angular velocity about that centre (a point on a tumbling satellite, a part on a conveyor). Everything is
in the robot's base frame: metres, radians, seconds from the plan's start.

:func:`rendezvous` plans from rest at ``start`` to the target as it is at the arrival time ``T``:

* ``mode="rendezvous"`` (default): the goal configuration is the inverse kinematics of the target's pose at ``T``
  (:func:`cfpath.model.ik.solve_ik`, from ``start``), and the tool arrives *moving with the target*: final joint
  velocity ``q̇_T = J⁺ V`` (``J`` the tool frame's 6×nq Jacobian in base-frame axes at ``q_T``, ``V = [v_p; ω]`` the
  target's twist: the velocity of its origin and its angular velocity) and final joint acceleration
  ``q̈_T = J⁺ (A − J̇ q̇_T)`` (``A`` the classical acceleration of the target's origin and 0 angular acceleration), so
  that just after ``T`` the tool can keep following it. With ``orientation=False`` only the position and the linear
  velocity and acceleration are matched (3 rows). The nominal is the quintic with those boundary states
  (:class:`cfpath.Trajectory`'s Hermite form); windows and certificate as :func:`cfpath.plan`'s, obtained by planning
  the time-reversed problem (from the moving state at ``T`` back to rest at ``start``, ``start_state``, with every
  obstacle's motion reversed) and reversing the result, so the certificate holds over ``[0, T]`` unchanged (the same
  configurations at mirrored times against the same obstacle poses).
* ``mode="pregrasp"``: rest at the pre-grasp pose ``target.pose_at(T) @ offset`` (e.g. a stand-off along the
  target's z axis), a plain :func:`cfpath.plan`.

The result's :attr:`Rendezvous.trajectory` is callable like a :class:`cfpath.Trajectory` (``t -> (q, qd, qdd)``,
``duration``, ``nq``), so :func:`cfpath.simulate` tracks it; outside ``[0, T]`` it holds the end configurations
(a rendezvous trajectory ends moving at ``T``: what follows is the capture controller's business).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pinocchio as pin

from .._validate import positive
from ..errors import InvalidArgument, PlanningError
from ..geometry.moving import Linear, Waypoints
from ..geometry.scene import Scene
from ..model import Robot
from ..model.ik import solve_ik

__all__ = ["Rendezvous", "Reversed", "TargetMotion", "rendezvous", "reversed_scene"]

#: Largest accepted residual of the velocity match ``‖J q̇_T − V‖`` [m/s and rad/s] (a singular or underactuated
#: arm cannot follow the target: refused, not approximated silently).
VELOCITY_TOLERANCE = 1e-6


def _vector(value, what: str) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise InvalidArgument(f"TargetMotion.{what} must be 3 finite numbers, got {value!r}", argument=what)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class TargetMotion:
    """A pose on a rigid body moving at constant linear and angular velocity (base frame).

    At time t [s]: the body's centre is ``c(t) = c₀ + v t``, its rotation ``R(t) = exp([ω]ₓ t)``, and the target's
    pose is ``(R(t) R₀, c(t) + R(t) (p₀ − c₀))``.

    Attributes:
        pose: The target's pose at t = 0, 4×4 homogeneous (base frame, m); the tool frame is to meet it.
        velocity: The body centre's velocity ``v`` ``(3,)`` [m/s].
        angular_velocity: The body's angular velocity ``ω`` ``(3,)`` [rad/s].
        centre: The body's centre at t = 0 ``c₀`` ``(3,)`` [m], the point ``ω`` turns about; default the target's
            own position (it then only turns about itself).
    """

    pose: np.ndarray
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    centre: np.ndarray | None = None

    def __post_init__(self) -> None:
        pose = np.array(self.pose, dtype=float)
        if pose.shape != (4, 4) or not np.isfinite(pose).all():
            raise InvalidArgument(f"TargetMotion.pose must be a finite 4×4 homogeneous matrix, got shape {pose.shape}",
                                  argument="pose")
        rot = pose[:3, :3]
        if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) or np.linalg.det(rot) < 0:
            raise InvalidArgument("TargetMotion.pose: its 3×3 block is not a rotation (R Rᵀ ≠ I or det R < 0)",
                                  argument="pose")
        pose.setflags(write=False)
        object.__setattr__(self, "pose", pose)
        object.__setattr__(self, "velocity", _vector(self.velocity, "velocity"))
        object.__setattr__(self, "angular_velocity", _vector(self.angular_velocity, "angular_velocity"))
        object.__setattr__(self, "centre", _vector(pose[:3, 3] if self.centre is None else self.centre, "centre"))

    @classmethod
    def through(cls, pose, t: float, velocity=(0.0, 0.0, 0.0), angular_velocity=(0.0, 0.0, 0.0),
                centre=None) -> TargetMotion:
        """The target whose pose at time ``t`` [s] is ``pose`` (4×4, base frame, m), the body's centre then at
        ``centre`` ``(3,)`` [m] (default the pose's position), moving at ``velocity`` [m/s] and turning at
        ``angular_velocity`` [rad/s]."""
        pose_t = np.array(pose, dtype=float)
        motion = cls(pose_t, velocity, angular_velocity, centre)  # validates; its pose at 0 is pose_t
        back = motion._rotation(-float(t))
        c_t = np.asarray(motion.centre)
        c0 = c_t - motion.velocity * float(t)
        pose0 = np.eye(4)
        pose0[:3, :3] = back @ pose_t[:3, :3]
        pose0[:3, 3] = c0 + back @ (pose_t[:3, 3] - c_t)
        return cls(pose0, motion.velocity, motion.angular_velocity, c0)

    def _rotation(self, t: float) -> np.ndarray:
        return pin.exp3(self.angular_velocity * float(t))

    def pose_at(self, t: float) -> np.ndarray:
        """The target's pose at time ``t`` [s], 4×4 (base frame, m)."""
        rot = self._rotation(t)
        c0 = np.asarray(self.centre)
        out = np.eye(4)
        out[:3, :3] = rot @ self.pose[:3, :3]
        out[:3, 3] = c0 + self.velocity * float(t) + rot @ (self.pose[:3, 3] - c0)
        return out

    def twist_at(self, t: float) -> np.ndarray:
        """``[v_p; ω]`` ``(6,)`` at time ``t``: the velocity of the target's origin [m/s] and the angular velocity
        [rad/s], base-frame axes."""
        lever = self.pose_at(t)[:3, 3] - (np.asarray(self.centre) + self.velocity * float(t))
        return np.concatenate([self.velocity + np.cross(self.angular_velocity, lever), self.angular_velocity])

    def acceleration_at(self, t: float) -> np.ndarray:
        """The classical acceleration of the target's origin ``ω × (ω × r)`` ``(3,)`` [m/s²] (``r`` from the centre)
        at time ``t``; the angular acceleration is 0."""
        lever = self.pose_at(t)[:3, 3] - (np.asarray(self.centre) + self.velocity * float(t))
        w = self.angular_velocity
        return np.cross(w, np.cross(w, lever))


@dataclass(frozen=True)
class Reversed:
    """``q(t) = r(T − t)`` for a trajectory ``r`` of duration T: the time-reversed motion (``q̇ = −ṙ``, ``q̈ = r̈``).

    Attributes:
        inner: The trajectory run backwards (callable ``t -> (q, qd, qdd)`` with ``duration`` and ``nq``).
    """

    inner: object

    @property
    def duration(self) -> float:
        """T [s]."""
        return float(self.inner.duration)  # type: ignore[attr-defined]

    @property
    def nq(self) -> int:
        """Number of joints."""
        return int(self.inner.nq)  # type: ignore[attr-defined]

    @property
    def start(self) -> np.ndarray:
        """Initial configuration [rad]."""
        return self(0.0)[0]

    @property
    def goal(self) -> np.ndarray:
        """Final configuration [rad] (reached at T, possibly moving)."""
        return self(self.duration)[0]

    def __call__(self, t):
        """Positions, velocities and accelerations at times ``t`` [s] (clipped to ``[0, T]``)."""
        t_arr = np.asarray(t, dtype=float)
        scalar = t_arr.ndim == 0
        s = self.duration - np.clip(t_arr.reshape(-1), 0.0, self.duration)
        q, qd, qdd = self.inner(s)  # type: ignore[operator]
        if scalar:
            return q[0], -qd[0], qdd[0]
        return q, -qd, qdd

    def positions_velocities(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``self(t)[:2]``."""
        q, qd, _ = self(t)
        return q, qd

    def position(self, t: float) -> np.ndarray:
        """Joint positions at one time ``t`` [s] → ``(nq,)`` [rad]."""
        return self(float(t))[0]


def _reversed_obstacle(obstacle, T: float):
    motion = getattr(obstacle, "motion", None)
    if motion is None:
        return obstacle
    if isinstance(motion, Linear):  # pose at T − s: (c + v T) − v s, exp(−ω s) exp(ω T) R
        pose = motion.placement(obstacle.placement(), T)
        changes: dict = {"center": np.array(pose.translation), "motion": Linear(-motion.velocity,
                                                                                -motion.angular_velocity)}
        if "rpy" in obstacle.__dict__:
            changes["rpy"] = np.array(pin.rpy.matrixToRpy(pose.rotation))
        return dataclasses.replace(obstacle, **changes)
    if isinstance(motion, Waypoints):
        return dataclasses.replace(obstacle, motion=Waypoints(T - motion.times[::-1], motion.positions[::-1]))
    raise InvalidArgument(f"obstacle {getattr(obstacle, 'name', '?')!r}: cannot reverse a motion of type "
                          f"{type(motion).__name__} (Linear and Waypoints only)", argument="scene")


def reversed_scene(scene: Scene, T: float) -> Scene:
    """The scene on the reversed clock ``s = T − t``: every moving obstacle's pose at s is its pose at ``T − s``."""
    return Scene([_reversed_obstacle(ob, float(T)) for ob in scene.obstacles], allowed=scene.allowed)


@dataclass(frozen=True)
class Rendezvous:
    """A plan that meets a :class:`TargetMotion` at the arrival time.

    Attributes:
        target: The target.
        arrival: The arrival time T [s].
        mode: ``"rendezvous"`` or ``"pregrasp"``.
        goal: The configuration at T ``(nq,)`` [rad].
        goal_velocity: The joint velocity at T ``(nq,)`` [rad/s] (0 for a pre-grasp rest).
        goal_acceleration: The joint acceleration at T ``(nq,)`` [rad/s²].
        goal_pose: The tool pose aimed at, at T (the target's, or the pre-grasp pose), 4×4 [m].
        plan: The certified plan: for ``"rendezvous"`` that of the *time-reversed* problem (its trajectory runs from
            T back to 0, its scene is on the reversed clock); its ``min_clearance`` is the forward trajectory's.
        trajectory: The forward trajectory, 0 → T (what :func:`cfpath.simulate` tracks).
    """

    target: TargetMotion
    arrival: float
    mode: str
    goal: np.ndarray
    goal_velocity: np.ndarray
    goal_acceleration: np.ndarray
    goal_pose: np.ndarray
    plan: object = field(repr=False)
    trajectory: object = field(repr=False)

    @property
    def min_clearance(self) -> float:
        """Certified lower bound of the distance to the obstacles over ``[0, T]`` [m]."""
        return float(self.plan.min_clearance)  # type: ignore[attr-defined]


def _end_state(robot: Robot, q: np.ndarray, twist: np.ndarray, accel: np.ndarray,
               orientation: bool) -> tuple[np.ndarray, np.ndarray]:
    """``q̇ = J⁺ V`` and ``q̈ = J⁺ (A − J̇ q̇)`` at ``q`` for the tool frame (rows 0–2 only without orientation)."""
    model, data, fid = robot.model, robot.model.createData(), robot.tool_frame_id
    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    J = pin.computeFrameJacobian(model, data, q, fid, frame)
    rows = slice(0, 6 if orientation else 3)
    J = J[rows]
    V = twist[rows]
    qd = np.linalg.pinv(J) @ V
    residual = float(np.linalg.norm(J @ qd - V))
    if residual > VELOCITY_TOLERANCE * max(1.0, float(np.linalg.norm(V))):
        raise PlanningError(f"the arm cannot match the target's {'twist' if orientation else 'velocity'} at the "
                            f"arrival configuration (residual {residual:.3g} of |V| = {np.linalg.norm(V):.3g}: "
                            "a singular configuration, or too few joints); use mode='pregrasp'",
                            constraint="rendezvous", amount=residual)
    pin.forwardKinematics(model, data, q, qd, np.zeros(robot.nq))
    drift = pin.getFrameClassicalAcceleration(model, data, fid, frame)  # J̇ q̇ (classical, q̈ = 0)
    A = np.concatenate([accel, np.zeros(3)])[rows]
    qdd = np.linalg.pinv(J) @ (A - drift.vector[rows])
    return qd, qdd


def rendezvous(
    robot: Robot,
    scene: Scene,
    start,
    target: TargetMotion,
    arrival: float,
    clearance: float,
    *,
    mode: Literal["rendezvous", "pregrasp"] = "rendezvous",
    orientation: bool = True,
    offset=None,
    ik_seed: int = 0,
    **plan_options,
) -> Rendezvous:
    """Plan from rest at ``start`` to the moving target at the arrival time (see the module docstring).

    Args:
        robot: The robot.
        scene: The obstacles (moving ones on the plan's clock).
        start: Start configuration ``(nq,)`` [rad], at rest.
        target: The target's motion.
        arrival: The arrival time T [s] (the plan's duration).
        clearance: d0 [m].
        mode: ``"rendezvous"``: arrive moving with the target; ``"pregrasp"``: rest at ``pose_at(T) @ offset``.
        orientation: Match the target's orientation and angular velocity too (default), or only its position and
            linear velocity (``False``).
        offset: Pre-grasp offset in the target's frame, 4×4 [m] (``"pregrasp"`` only; default the identity).
        ik_seed: Seed of the IK restarts.
        **plan_options: Passed to :func:`cfpath.plan` (e.g. ``bump_kind``, ``self_clearance``, ``strategy``);
            ``bump_kind`` defaults to ``"smooth"`` for a rendezvous (the reversed plan starts moving).

    Raises:
        PlanningError: The goal is out of reach (``constraint="ik"``), the arm cannot match the target's velocity
            there (``"rendezvous"``), or no admissible trajectory (see :func:`cfpath.plan`).
        InvalidArgument: A bad mode, offset or arrival time.
    """
    from .plan import plan

    arrival = positive(arrival, "arrival", "s")
    if not isinstance(target, TargetMotion):
        raise InvalidArgument(f"target must be a cfpath.TargetMotion, got {type(target).__name__}", argument="target")
    q_start = robot.check_configuration(start, "start")
    pose = target.pose_at(arrival)
    if mode == "pregrasp":
        offset_m = np.eye(4) if offset is None else np.array(offset, dtype=float)
        if offset_m.shape != (4, 4) or not np.isfinite(offset_m).all():
            raise InvalidArgument(f"offset must be a finite 4×4 homogeneous matrix [m], got {offset!r}",
                                  argument="offset")
        pose = pose @ offset_m
    elif mode != "rendezvous":
        raise InvalidArgument(f"mode must be 'rendezvous' or 'pregrasp', got {mode!r}", argument="mode")
    elif offset is not None:
        raise InvalidArgument("offset applies to mode='pregrasp' only (a rendezvous meets the target itself)",
                              argument="offset")
    goal_target = pose if orientation else pose[:3, 3]
    q_goal = solve_ik(robot, goal_target, q_start, seed=ik_seed)
    rest = np.zeros(robot.nq)
    if mode == "pregrasp":
        result = plan(robot, scene, q_start, q_goal, arrival, clearance, **plan_options)
        return Rendezvous(target, arrival, mode, q_goal, rest, rest, pose, result, result.trajectory)
    qd_goal, qdd_goal = _end_state(robot, q_goal, target.twist_at(arrival), target.acceleration_at(arrival),
                                   orientation)
    plan_options.setdefault("bump_kind", "smooth")
    if plan_options.get("t0", 0.0) != 0.0:
        raise InvalidArgument("t0 is not supported by rendezvous (give the scene on the plan's clock)", argument="t0")
    backwards = plan(robot, reversed_scene(scene, arrival), None, q_start, arrival, clearance,
                     start_state=(q_goal, -qd_goal, qdd_goal), **plan_options)
    return Rendezvous(target, arrival, mode, q_goal, qd_goal, qdd_goal, pose, backwards,
                      Reversed(backwards.trajectory))

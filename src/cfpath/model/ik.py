"""Inverse kinematics of the tool frame: damped least squares within joint limits, full pose or position only.

A Cartesian goal is a :class:`ToolGoal`: a position [m] and an orientation (a rotation matrix), or no orientation
(``orientation=None``: position-only IK, the tool keeps the orientation the least joint motion from the initial
guess gives it). :func:`goal_configuration` turns any goal that :func:`cfpath.plan` accepts (a configuration, a 4×4
pose, a :class:`ToolGoal`) into a configuration. When IK fails, the error says whether the position is out of the
arm's reach (:func:`reach`: the farthest the tool gets from the first joint's origin, from the kinematic chain), how
close the tool really gets to it, and whether only the orientation is out of reach.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .._validate import point, real_array
from ..errors import InvalidArgument, PlanningError
from .robot import Robot

__all__ = ["Reach", "ToolGoal", "goal_configuration", "reach", "solve_ik"]


@dataclass(frozen=True, eq=False)
class ToolGoal:
    """A goal for the tool frame, in the robot's base frame.

    Attributes:
        position: Tool position ``(3,)`` [m].
        orientation: Tool orientation as a 3×3 rotation matrix, or ``None`` for a position-only goal (the
            orientation is free: IK moves the joints as little as it can from the initial guess).
    """

    position: np.ndarray
    orientation: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", point(self.position, "goal position"))
        if self.orientation is not None:
            rot = real_array(self.orientation, "goal orientation")
            if rot.shape != (3, 3) or not np.isfinite(rot).all():
                raise InvalidArgument(f"goal orientation must be a finite 3×3 rotation matrix (or None for a free "
                                      f"orientation), got shape {rot.shape}", argument="orientation")
            if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) or np.linalg.det(rot) < 0:
                raise InvalidArgument("goal orientation is not a rotation matrix (R Rᵀ ≠ I or det R < 0)",
                                      argument="orientation")
            rot.setflags(write=False)
            object.__setattr__(self, "orientation", rot)

    @classmethod
    def from_pose(cls, pose) -> ToolGoal:
        """The goal of a 4×4 homogeneous tool pose [m]."""
        arr = real_array(pose, "goal pose")
        if arr.shape != (4, 4) or not np.isfinite(arr).all():
            raise InvalidArgument(f"goal pose must be a finite 4×4 homogeneous matrix, got shape {arr.shape}",
                                  argument="goal")
        return cls(arr[:3, 3], arr[:3, :3])

    @classmethod
    def from_rpy(cls, position, rpy) -> ToolGoal:
        """The goal of a position [m] and roll, pitch, yaw [rad] (Pinocchio's ``rpyToMatrix``: R = Rz(y) Ry(p) Rx(r))."""
        angles = real_array(rpy, "goal rpy", "rad")
        if angles.shape != (3,) or not np.isfinite(angles).all():
            raise InvalidArgument(f"goal rpy must be 3 finite numbers [rad], got {rpy!r}", argument="rpy")
        return cls(position, pin.rpy.rpyToMatrix(*angles))

    @property
    def free_orientation(self) -> bool:
        """True for a position-only goal."""
        return self.orientation is None

    @property
    def pose(self) -> np.ndarray | None:
        """The 4×4 pose [m], or ``None`` when the orientation is free."""
        if self.orientation is None:
            return None
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.orientation, self.position
        return T

    def __repr__(self) -> str:
        p = ", ".join(f"{x + 0.0:.4g}" for x in self.position)
        if self.orientation is None:
            return f"ToolGoal(position=[{p}] m, orientation free)"
        rpy = ", ".join(f"{x + 0.0:.4g}" for x in pin.rpy.matrixToRpy(self.orientation))
        return f"ToolGoal(position=[{p}] m, rpy=[{rpy}] rad)"


def _as_goal(target, orientation: bool | None) -> ToolGoal:
    if isinstance(target, ToolGoal):
        goal = target
    else:
        arr = real_array(target, "goal")
        if arr.shape == (4, 4):
            goal = ToolGoal.from_pose(arr)
        elif arr.shape == (3,):
            goal = ToolGoal(arr)
        else:
            raise InvalidArgument(f"IK target must be a ToolGoal, a 4×4 tool pose or a position (3,) [m], got shape "
                                  f"{arr.shape}", argument="goal")
    if orientation is False and goal.orientation is not None:
        return ToolGoal(goal.position)
    if orientation is True and goal.orientation is None:
        raise InvalidArgument("orientation=True needs a target with an orientation (a 4×4 pose or a ToolGoal with "
                              "orientation)", argument="orientation")
    return goal


@dataclass(frozen=True)
class Reach:
    """How far the tool frame gets from the arm's base.

    Attributes:
        joint: Name of the first moving joint of the tool's chain (its origin is the centre), or ``""`` if none.
        center: That joint's origin in the base frame ``(3,)`` [m] (it stays put when the joint is revolute).
        radius: The largest distance from ``center`` to the tool frame within the joint limits [m], found by
            maximising it from seeded starts (a lower bound of the true maximum, tight in practice).
        chain_bound: Sum of the chain's link lengths (joint-to-joint offsets, prismatic travel, tool offset) [m]:
            an upper bound of the reach that needs no search.
    """

    joint: str
    center: np.ndarray
    radius: float
    chain_bound: float


def _chain(model: pin.Model, fid: int) -> list[int]:
    chain, j = [], int(model.frames[fid].parentJoint)
    while j > 0:
        chain.append(j)
        j = int(model.parents[j])
    return chain[::-1]


def _bounds(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    lower = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    upper = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    return lower, upper


def _extremum(robot: Robot, fid: int, point_: np.ndarray, sign: float, seeds: list[np.ndarray]
              ) -> tuple[float, np.ndarray]:
    """min over q of ``sign · ‖p_tool(q) − point_‖²`` within the limits (L-BFGS-B from each seed): (distance, q)."""
    from scipy.optimize import minimize

    model, data = robot.model, robot.model.createData()
    lower, upper = _bounds(robot)

    def f(q: np.ndarray) -> tuple[float, np.ndarray]:
        pin.framesForwardKinematics(model, data, q)
        e = data.oMf[fid].translation - point_
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        return sign * float(e @ e), sign * 2.0 * (J.T @ e)

    best_value, best_q = np.inf, seeds[0]
    for q0 in seeds:
        res = minimize(f, np.clip(q0, lower, upper), jac=True, method="L-BFGS-B", bounds=list(zip(lower, upper)),
                       options={"maxiter": 200})
        if res.fun < best_value:
            best_value, best_q = float(res.fun), res.x
    return float(np.sqrt(max(sign * best_value, 0.0))), best_q


def reach(robot: Robot, *, seed: int = 0, starts: int = 3) -> Reach:
    """The reach of the robot's tool frame from the first joint of its chain (see :class:`Reach`).

    Args:
        robot: The robot.
        seed: Seed of the random starts (``numpy.random.default_rng(seed)``).
        starts: Random starts besides :attr:`Robot.home`.
    """
    model = robot.model
    fid = robot.tool_frame_id
    chain = _chain(model, fid)
    data = model.createData()
    pin.framesForwardKinematics(model, data, robot.home)
    if not chain:
        return Reach("", data.oMf[fid].translation.copy(), 0.0, 0.0)
    first = chain[0]
    center = (data.oMi[int(model.parents[first])] * model.jointPlacements[first]).translation.copy()
    bound = float(np.linalg.norm(model.frames[fid].placement.translation))
    for j in chain:
        if j != first:
            bound += float(np.linalg.norm(model.jointPlacements[j].translation))
        jm = model.joints[j]
        if jm.shortname().startswith("JointModelP"):
            lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
            bound += float(max(abs(lo), abs(hi)))
    rng = np.random.default_rng(seed)
    lower, upper = _bounds(robot)
    seeds = [np.array(robot.home)] + [rng.uniform(lower, upper) for _ in range(starts)]
    radius, _ = _extremum(robot, fid, center, -1.0, seeds)
    return Reach(str(model.names[first]), center, min(radius, bound), bound)


def _fmt(v: np.ndarray) -> str:
    return "[" + ", ".join(f"{x + 0.0:.4g}" for x in v) + "]"


def _failure(robot: Robot, goal: ToolGoal, fid: int, ends: list[np.ndarray], best_pos: float, best_rot: float,
             attempts: int) -> PlanningError:
    """The error of a failed IK: out of reach (with the reach and the true nearest miss), or orientation only."""
    r = reach(robot)
    distance = float(np.linalg.norm(goal.position - r.center))
    nearest, _ = _extremum(robot, fid, goal.position, 1.0, ends[:6])
    where = (f"{distance:#.3g} m from the origin of the first joint {r.joint!r} at {_fmt(r.center)} m"
             if r.joint else f"{distance:#.3g} m from the fixed tool frame")
    reach_text = (f"the tool frame {robot.tool_frame!r} gets at most {r.radius:#.3g} m from there within the joint "
                  f"limits (at most {r.chain_bound:#.3g} m by the sum of the link lengths)")
    if nearest > 1e-4:
        if distance > r.radius:
            head = f"goal position {_fmt(goal.position)} m is out of reach by {distance - r.radius:#.3g} m: it is {where}"
        else:
            head = (f"goal position {_fmt(goal.position)} m is not reachable within the joint limits although it is "
                    f"inside the reach sphere: it is {where}")
        return PlanningError(f"{head}; {reach_text}; the nearest tool position is {nearest:#.3g} m from the goal",
                             constraint="ik", amount=nearest)
    return PlanningError(
        f"goal orientation unreachable within the joint limits at position {_fmt(goal.position)} m: the position "
        f"alone is reachable (orientation = \"free\" in a scenario, ToolGoal(position) in Python), but the best of "
        f"{attempts} attempts with the orientation misses it by {best_pos:#.3g} m and {best_rot:#.3g} rad",
        constraint="ik", amount=best_rot,
    )


def solve_ik(
    robot: Robot,
    target,
    q_init,
    *,
    orientation: bool | None = None,
    position_tolerance: float = 1e-5,
    rotation_tolerance: float = 1e-4,
    damping: float = 1e-3,
    max_iterations: int = 300,
    restarts: int = 16,
    seed: int = 0,
) -> np.ndarray:
    """Joint configuration whose tool frame reaches ``target``, inside the joint limits.

    Damped least squares on the tool-frame error, each step clipped to the joint limits; first from ``q_init``, then
    from random restarts drawn with ``numpy.random.default_rng(seed)``. The solution closest to ``q_init`` among the
    converged ones is returned. With an orientation, the error is ``log6`` of ``T_target⁻¹ · T(q)``; without, the
    position error alone (minimum-norm steps from ``q_init``: the tool turns no more than reaching needs).

    Args:
        robot: The robot.
        target: A :class:`ToolGoal`, a 4×4 homogeneous tool pose, or a tool position ``(3,)`` [m] (base frame).
        q_init: Initial guess ``(nq,)`` [rad or m].
        orientation: ``False`` ignores the target's orientation (position-only IK); ``None`` (default) solves for
            the orientation when the target has one.
        position_tolerance: Accepted position error [m].
        rotation_tolerance: Accepted rotation error [rad].
        damping: Levenberg damping λ.
        max_iterations: Iterations per attempt.
        restarts: Random restarts after the first attempt.
        seed: Seed of the restart generator.

    Returns:
        The configuration ``(nq,)`` [rad or m].

    Raises:
        PlanningError: ``constraint="ik"`` when no attempt converges: the message gives the distance of the goal
            from the arm's base against the arm's reach (:func:`reach`), the nearest the tool gets to the goal
            position (``amount`` [m]), or, when the position is reachable, the orientation miss (``amount`` [rad]).
        InvalidArgument: A malformed target or initial guess.
    """
    goal = _as_goal(target, orientation)
    q_start = robot.check_configuration(q_init, "IK initial guess", within_limits=False)
    full = goal.orientation is not None
    goal_se3 = pin.SE3(goal.orientation if full else np.eye(3), goal.position)
    model, data = robot.model, robot.model.createData()
    fid = robot.tool_frame_id
    lower, upper = robot.lower, robot.upper
    finite_lower, finite_upper = _bounds(robot)
    rng = np.random.default_rng(seed)
    best_pos, best_rot = np.inf, np.inf
    solutions, ends = [], []
    guesses = [np.clip(q_start, lower, upper)]
    guesses += [rng.uniform(finite_lower, finite_upper) for _ in range(restarts)]
    rows = 6 if full else 3
    for attempt, q in enumerate(guesses):
        for _ in range(max_iterations):
            pin.framesForwardKinematics(model, data, q)
            if full:
                err_se3 = goal_se3.actInv(data.oMf[fid])
                err = pin.log6(err_se3).vector
                pos_err, rot_err = float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:]))
            else:
                err = data.oMf[fid].translation - goal.position
                pos_err, rot_err = float(np.linalg.norm(err)), 0.0
            if pos_err < position_tolerance and rot_err < rotation_tolerance:
                solutions.append(q.copy())
                break
            if full:
                J = pin.Jlog6(err_se3) @ pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)
            else:
                J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
            step = -J.T @ np.linalg.solve(J @ J.T + damping * np.eye(rows), err)
            q = np.clip(q + step, lower, upper)
        ends.append(q.copy())
        if pos_err + rot_err < best_pos + best_rot:
            best_pos, best_rot = pos_err, rot_err
        if solutions and attempt == 0:
            return solutions[0]
    if not solutions:
        order = np.argsort([float(np.linalg.norm(_tool_position(robot, fid, q) - goal.position)) for q in ends])
        raise _failure(robot, goal, fid, [ends[k] for k in order], best_pos, best_rot, len(guesses))
    return min(solutions, key=lambda s: float(np.linalg.norm(s - guesses[0])))


def _tool_position(robot: Robot, fid: int, q: np.ndarray) -> np.ndarray:
    """Tool position at ``q`` [m] (a fresh workspace)."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return data.oMf[fid].translation.copy()


def goal_configuration(robot: Robot, goal, q_start, *, seed: int = 0) -> np.ndarray:
    """The goal configuration of any goal :func:`cfpath.plan` accepts.

    Args:
        robot: The robot.
        goal: A configuration ``(nq,)`` [rad or m], a 4×4 tool pose, or a :class:`ToolGoal` (position-only when its
            orientation is ``None``).
        q_start: The start configuration, IK's initial guess ``(nq,)``.
        seed: Seed of the IK restarts.

    Raises:
        PlanningError: ``constraint="ik"``, see :func:`solve_ik`.
        InvalidArgument: A configuration outside the joint limits or malformed.
    """
    if isinstance(goal, ToolGoal):
        return solve_ik(robot, goal, q_start, seed=seed)
    arr = real_array(goal, "goal")
    if arr.shape == (4, 4):
        return solve_ik(robot, arr, q_start, seed=seed)
    return robot.check_configuration(arr, "goal")

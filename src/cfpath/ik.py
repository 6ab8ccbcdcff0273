"""Inverse kinematics of the tool frame: damped least squares within joint limits."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .errors import PlanningError
from .robot import Robot

__all__ = ["solve_ik"]


def solve_ik(
    robot: Robot,
    target: np.ndarray,
    q_init: np.ndarray,
    *,
    position_tolerance: float = 1e-5,
    rotation_tolerance: float = 1e-4,
    damping: float = 1e-3,
    max_iterations: int = 300,
    restarts: int = 16,
    seed: int = 0,
) -> np.ndarray:
    """Joint configuration whose tool pose is ``target``, inside the joint limits.

    Damped least squares on the tool-frame pose error (``log6`` of ``T_target⁻¹ · T(q)``), each step clipped to the
    joint limits; first from ``q_init``, then from random restarts drawn with ``numpy.random.default_rng(seed)``.
    The solution closest to ``q_init`` among the converged ones is returned.

    Args:
        robot: The robot.
        target: Desired tool pose, 4×4 homogeneous matrix in the base frame [m].
        q_init: Initial guess ``(nq,)`` [rad].
        position_tolerance: Accepted position error [m].
        rotation_tolerance: Accepted rotation error [rad].
        damping: Levenberg damping λ.
        max_iterations: Iterations per attempt.
        restarts: Random restarts after the first attempt.
        seed: Seed of the restart generator.

    Returns:
        The configuration ``(nq,)`` [rad].

    Raises:
        PlanningError: ``constraint="ik"`` with the smallest residual reached, when no attempt converges.
    """
    target = np.asarray(target, dtype=float)
    if target.shape != (4, 4) or not np.isfinite(target).all():
        raise ValueError(f"goal pose must be a finite 4×4 homogeneous matrix, got shape {target.shape}")
    rot = target[:3, :3]
    if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) or np.linalg.det(rot) < 0:
        raise ValueError("goal pose rotation block is not a rotation matrix")
    goal = pin.SE3(rot, target[:3, 3])
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId(robot.tool_frame)
    lower, upper = robot.lower, robot.upper
    finite_lower = np.where(np.isfinite(lower), lower, -np.pi)
    finite_upper = np.where(np.isfinite(upper), upper, np.pi)
    rng = np.random.default_rng(seed)
    best_err, best_rot = np.inf, np.inf
    solutions = []
    guesses = [np.clip(np.asarray(q_init, dtype=float), lower, upper)]
    guesses += [rng.uniform(finite_lower, finite_upper) for _ in range(restarts)]
    for attempt, q in enumerate(guesses):
        for _ in range(max_iterations):
            pin.framesForwardKinematics(model, data, q)
            err_se3 = goal.actInv(data.oMf[fid])
            err = pin.log6(err_se3).vector
            pos_err, rot_err = np.linalg.norm(err[:3]), np.linalg.norm(err[3:])
            if pos_err < position_tolerance and rot_err < rotation_tolerance:
                solutions.append(q.copy())
                break
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)
            J = pin.Jlog6(err_se3) @ J
            step = -J.T @ np.linalg.solve(J @ J.T + damping * np.eye(6), err)
            q = np.clip(q + step, lower, upper)
        if float(np.linalg.norm(err[:3])) + float(np.linalg.norm(err[3:])) < best_err + best_rot:
            best_err, best_rot = float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:]))
        if solutions and attempt == 0:
            return solutions[0]
    if not solutions:
        raise PlanningError(
            f"goal pose unreachable within the joint limits: best attempt misses it by {best_err:.3g} m in position "
            f"and {best_rot:.3g} rad in orientation after {len(guesses)} attempts",
            constraint="ik",
            amount=best_err,
        )
    q0 = guesses[0]
    return min(solutions, key=lambda s: float(np.linalg.norm(s - q0)))

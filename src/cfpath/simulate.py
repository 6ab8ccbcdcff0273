"""Closed-loop simulation: a controller tracking a planned trajectory on the nonlinear plant, and what it costs.

:func:`simulate` integrates the *plant's* rigid-body dynamics ``θ̈ = ABA(θ, θ̇, τ)`` (Pinocchio) under a
:class:`~cfpath.control.Controller` whose own robot is its *model*, so model mismatch is one argument
(``plant=robot.with_payload(1.0)`` or ``plant=robot.with_mass_scale(1.2)``).

Time grid and control
    ``t_k = k·dt`` for ``k = 0 … N`` with ``N = ⌈duration / dt⌉`` (the trajectory holds its goal at rest past its
    end). With ``hold="zoh"`` (default) the controller runs once per step on the state measured at ``t_k`` and its
    torque is held constant over ``[t_k, t_k + dt)`` (zero-order hold), as on a real digital controller. With
    ``hold="continuous"`` it is re-evaluated at every integrator stage (an idealised continuous-time controller): on
    an exact model the closed loop then *is* the linear error dynamics, up to integrator error, whereas the hold adds
    an O(dt) tracking error (the torque is frozen while θ, θ̇ — hence D, C, G — move: about 2.5·10⁻⁴ rad for a 1 rad,
    3 s move at 1 kHz with ω_n = 20 rad/s, halving with dt and shrinking as 1/ω_n²).

Integration
    ``integrator="rk4"`` (default): the classical fixed-step Runge–Kutta 4 on ``(θ, θ̇)`` (4 ABA calls per step),
    written in Runge–Kutta–Nyström form. ``"euler"``: semi-implicit (symplectic) Euler, 1 ABA call per step.

Saturation
    Commanded torques are clamped at the plant's effort limits ``±robot.effort_limit`` [N·m] before they reach the
    plant. Saturation is never silent: the rollout keeps both ``tau_command`` and the applied ``tau``, and the metrics
    report whether, where (per-joint step counts) and when (first time) it happened.

Measurement noise and initial offset
    Optional Gaussian noise (standard deviations ``q_noise`` [rad], ``qd_noise`` [rad/s], drawn once per step and held
    over its stages) corrupts what the controller sees, never the plant's state; any noise needs an explicit
    ``seed``. ``q0_offset`` / ``qd0_offset`` start the plant off the trajectory.

Metrics (:class:`RolloutMetrics`)
    Joint tracking error ``e = θ_d − θ`` (RMS and max, overall and per joint) [rad]; tool position error
    ``‖p(θ) − p(θ_d)‖`` max [m]; peak applied and commanded ``|τ|`` per joint [N·m] and the ratio to the effort limit;
    saturation; mechanical power ``P = τ ⊙ θ̇`` per joint [W] (peak per joint and peak of ``Σ_j |P_j|``); energy
    ``E = ∫ Σ_j |τ_j θ̇_j| dt`` [J] (drives are assumed not to regenerate), integrated per step as ``|τ̄_j Δθ_j|``
    with ``τ̄`` the held torque (exact for the zero-order hold, up to a sign change of θ̇ within a step) or the mean
    of the two end torques (continuous hold); the base reaction (below); velocity and position limit use; and the
    executed clearance.

Base reaction
    The wrench the arm exerts on its base, ``W = −Σ_{i: parent(i) = base} ⁰X_i* f_i`` with ``f_i`` the spatial force
    RNEA transmits through joint ``i`` (``data.f[i]``: the force the base applies to the arm, in joint ``i``'s frame),
    moved to the base frame by joint ``i``'s placement ``⁰M_i`` (``data.liMi[i]``, which for a joint on the base is
    ``data.oMi[i]``; RNEA updates ``liMi`` but not ``oMi``). ``W = [F; N]``: force [N] and moment about the
    base-frame origin [N·m], base-frame axes. It includes the actuator reaction of the first joint(s) and the arm's weight (a static
    arm pushes down on its base with ``F = M g``, M the mass of the moving bodies; the base link's own weight is not
    part of it). ``base_wrench_dynamic = W − [M g; c × M g]`` (c the centre of mass) removes the static weight at the
    same configuration: the inertial part a space arm's spacecraft would feel, which the paper wants kept small.

Executed clearance
    The scene distance along the *simulated* path (what really matters), from ``scene.checker(plant)``, computed on a
    decimated subset of samples: every ``round(clearance_dt / dt)``-th step (default every 10 ms) plus the last one.
    Its minimum and the time it occurs are in the metrics; the minimum over the continuous motion can be smaller by at
    most the distance the robot surface travels in ``clearance_dt / 2``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, cast

import numpy as np
import pinocchio as pin

from ._validate import MIN_STEP, per_joint, positive
from .control import Controller
from .errors import ArgumentTypeError, InvalidArgument, SimulationDiverged
from .robot import Robot
from .rollout import Hold, Integrator, Rollout, RolloutMetrics, _frozen
from .scene import Scene
from .trajectory import Trajectory

if TYPE_CHECKING:  # pragma: no cover
    from .planner import Plan

__all__ = [
    "DEFAULT_CLEARANCE_DT",
    "Hold",
    "Integrator",
    "Rollout",
    "RolloutMetrics",
    "SimulationDiverged",
    "simulate",
]


#: Default spacing [s] of the samples on which the executed clearance is computed.
DEFAULT_CLEARANCE_DT = 0.01
#: Longest rollout accepted, in steps (memory guard: a 7-joint Rollout keeps 600 B per step, 6 GB at this limit,
#: and the loop's records take another 336 B per step while it runs).
MAX_STEPS = 10_000_000
#: Fewest steps a rollout takes (a coarser ``dt`` gives meaningless metrics).
_MIN_STEPS = 10
#: The state is checked for finiteness every this many steps.
_CHECK_EVERY = 256


# -- inputs ------------------------------------------------------------------------------------------------------


def _is_trajectory(obj) -> bool:
    """A cfpath.Trajectory, or any object with its interface: ``obj(t) -> (q, qd, qdd)``, ``.duration``, ``.nq``."""
    return isinstance(obj, Trajectory) or (callable(obj) and hasattr(obj, "duration") and hasattr(obj, "nq"))


def _unpack(plan) -> tuple[Trajectory, Scene | None]:
    if _is_trajectory(plan) and not hasattr(plan, "trajectory"):
        return plan, None
    trajectory = getattr(plan, "trajectory", None)
    if not _is_trajectory(trajectory):
        raise ArgumentTypeError(
            f"plan must be a cfpath.Plan, a cfpath.Trajectory or an object with its interface "
            f"(__call__(t) -> (q, qd, qdd), duration, nq), got {type(plan).__name__}"
        )
    scene = getattr(plan, "scene", None)
    return cast("Trajectory", trajectory), scene if isinstance(scene, Scene) else None


def _same_arm(a: Robot, b: Robot) -> bool:
    """Whether ``a`` and ``b`` are the same arm, possibly one derived from the other (payload, mass scale, gravity)."""
    related = a.name == b.name or a.name.startswith(b.name) or b.name.startswith(a.name) or a.urdf_path == b.urdf_path
    return related and a.nq == b.nq and a.joint_names == b.joint_names


def _check_plan_robot(controller: Controller, plan) -> None:
    robot = getattr(plan, "robot", None)
    if isinstance(robot, Robot) and not _same_arm(controller.robot, robot):
        model = controller.robot
        raise InvalidArgument(
            f"the controller was built on robot {model.name!r} ({model.nq} joints: {', '.join(model.joint_names)}) "
            f"but the plan is for robot {robot.name!r} ({robot.nq} joints: {', '.join(robot.joint_names)})",
            argument="controller",
        )


def _check_plant(controller: Controller, plant: Robot, trajectory: Trajectory, saturate: bool) -> None:
    model = controller.robot
    if plant.nq != model.nq or plant.joint_names != model.joint_names:
        raise InvalidArgument(
            f"plant {plant.name!r} (joints {', '.join(plant.joint_names)}) does not match the controller's model "
            f"{model.name!r} (joints {', '.join(model.joint_names)})"
        )
    if trajectory.nq != plant.nq:
        raise InvalidArgument(f"trajectory has {trajectory.nq} joints but robot {plant.name!r} has {plant.nq}")
    if not saturate:
        return
    effort = plant.effort_limit
    bad = ~(effort > 0.0)
    if bad.any():
        j = int(np.flatnonzero(bad)[0])
        raise InvalidArgument(
            f"plant {plant.name!r}: effort limit of joint {plant.joint_names[j]} is {effort[j]} N·m; "
            "saturation needs limits > 0 (pass saturate=False to simulate without them)"
        )


# -- the loop ----------------------------------------------------------------------------------------------------


def _stage_matrices(h: float, integrator: Integrator) -> tuple[np.ndarray, ...]:
    """Matrices mapping the work array ``Y = [q; qd; 1; a1; a2; a3; a4]`` ``(7, nq)`` to stage and next states.

    Runge–Kutta–Nyström form of classical RK4 on ``(q, qd)``: stage 2 is ``(q + h/2 qd, qd + h/2 a1)``, stage 3
    ``(q + h/2 qd + h²/4 a1, qd + h/2 a2)``, stage 4 ``(q + h qd + h²/2 a2, qd + h a3)``, and the step
    ``q⁺ = q + h qd + h²/6 (a1 + a2 + a3)``, ``qd⁺ = qd + h/6 (a1 + 2a2 + 2a3 + a4)`` — algebraically identical to
    RK4 on the first-order system, with one small matrix product per stage.

    Row 2 of ``Y`` is all ones, so ``Y.reshape(-1)[: 2 nq + 1]`` is the homogeneous state ``[q; qd; 1]`` the control
    law takes. The stage matrices ``(3, 7)`` copy that row as their third output row (a stage state ``S`` ``(3, nq)``
    then flattens to a homogeneous ``[q_s; qd_s; 1; …]`` too); the step matrix ``(2, 7)`` writes ``q⁺, qd⁺`` only.
    """
    h2, hh = 0.5 * h, h * h
    ones = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]
    if integrator == "euler":  # semi-implicit: qd⁺ = qd + h a1, q⁺ = q + h qd⁺
        return (np.array([[1.0, h, 0, hh, 0, 0, 0], [0.0, 1.0, 0, h, 0, 0, 0]]),)
    m2 = np.array([[1.0, h2, 0, 0, 0, 0, 0], [0.0, 1.0, 0, h2, 0, 0, 0], ones])
    m3 = np.array([[1.0, h2, 0, hh / 4, 0, 0, 0], [0.0, 1.0, 0, 0, h2, 0, 0], ones])
    m4 = np.array([[1.0, h, 0, 0, hh / 2, 0, 0], [0.0, 1.0, 0, 0, 0, h, 0], ones])
    mf = np.array([[1.0, h, 0, hh / 6, hh / 6, hh / 6, 0], [0.0, 1.0, 0, h / 6, h / 3, h / 3, h / 6]])
    return m2, m3, m4, mf


def _integrate(
    law,
    plant: Robot,
    q0: np.ndarray,
    qd0: np.ndarray,
    n_steps: int,
    dt: float,
    integrator: Integrator,
    continuous: bool,
    lower: np.ndarray | None,
    upper: np.ndarray | None,
    noise: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run the closed loop. Returns records ``(n+1, 4, nq)`` of (q, qd, 1, qdd), applied and commanded torques.

    The law gets the homogeneous measured state ``x = [q; qd; 1]`` (:data:`~cfpath.control.ControlLaw`), a view of
    the work array. ``noise`` ``(n+1, 2 nq + 1)`` is added to it (its last column is 0). With ``continuous`` the
    law's reference index is ``2k`` at ``t_k`` and ``2k + 1`` at ``t_k + dt/2``.
    """
    nq = plant.nq
    n1, n2 = 2 * nq + 1, 2 * nq
    model, data = plant.model, plant.model.createData()
    aba, minimum, maximum, isfinite = pin.aba, np.minimum, np.maximum, np.isfinite
    mats = _stage_matrices(dt, integrator)
    rk4 = integrator == "rk4"
    if rk4:
        m2, m3, m4, mf = (m.dot for m in mats)
    else:
        (mf,) = (m.dot for m in mats)
    work = np.zeros((7, nq))  # rows: q, qd, 1, a1, a2, a3, a4
    work[0], work[1], work[2] = q0, qd0, 1.0
    x = work.reshape(-1)[:n1]  # persistent views of the live state: x = [q; qd; 1]
    q, qd = work[0], work[1]
    states = np.empty((n_steps + 1, 4, nq))  # rows of work[:4]: q, qd, 1, a1 = qdd
    tau_rec = np.empty((n_steps + 1, nq))
    cmd_rec = np.empty((n_steps + 1, nq))
    saturate = lower is not None and upper is not None
    if lower is None or upper is None:  # never read without saturation; arrays keep the loop's types simple
        lower = upper = np.zeros(nq)
    stride = 2 if continuous else 1

    def stage(j: int, s: np.ndarray, k: int) -> np.ndarray:
        """Acceleration at the stage state ``s`` ``(3, nq)`` (rows q, qd, 1) under the law at reference index ``j``."""
        qs, qds = s[0], s[1]
        xs = s.reshape(-1)[:n1]
        if noise is None:
            cmd = law(j, xs, qs, qds)
        else:
            xs = xs + noise[k]
            cmd = law(j, xs, xs[:nq], xs[nq:n2])
        return aba(model, data, qs, qds, minimum(maximum(cmd, lower), upper) if saturate else cmd)

    probe = np.asarray(law(0, x, q, qd))
    if probe.shape != (nq,):
        raise InvalidArgument(f"the controller's law returned shape {probe.shape}, expected ({nq},) torques [N·m]")

    def diverged(k: int) -> SimulationDiverged:
        rows = ~(isfinite(states[: k + 1]).all(axis=(1, 2)) & isfinite(tau_rec[: k + 1]).all(axis=1))
        when = float(np.flatnonzero(rows)[0] if rows.any() else k + 1) * dt
        return SimulationDiverged(
            f"the closed loop diverged: the state or torque is not finite at t = {when:.6g} s "
            f"(gains too high for dt = {dt:g} s, or an unstable controller)",
            time=when,
        )

    with np.errstate(all="ignore"):
        for k in range(n_steps + 1):
            if noise is None:
                cmd = law(stride * k, x, q, qd)
            else:
                xm = x + noise[k]
                cmd = law(stride * k, xm, xm[:nq], xm[nq:n2])
            tau = minimum(maximum(cmd, lower), upper) if saturate else cmd
            cmd_rec[k] = cmd
            tau_rec[k] = tau
            work[3] = aba(model, data, q, qd, tau)
            states[k] = work[:4]
            if k == n_steps:
                break
            if rk4:
                if continuous:
                    j = 2 * k + 1
                    work[4] = stage(j, m2(work), k)
                    work[5] = stage(j, m3(work), k)
                    work[6] = stage(j + 1, m4(work), k)
                else:
                    s = m2(work)
                    work[4] = aba(model, data, s[0], s[1], tau)
                    s = m3(work)
                    work[5] = aba(model, data, s[0], s[1], tau)
                    s = m4(work)
                    work[6] = aba(model, data, s[0], s[1], tau)
            work[:2] = mf(work)  # rows q, qd only: the ones row stays 1
            if not (k & (_CHECK_EVERY - 1)) and not isfinite(x).all():
                raise diverged(k)
    if not (isfinite(states).all() and isfinite(tau_rec).all()):
        raise diverged(n_steps)
    return states, tau_rec, cmd_rec


# -- post-processing ---------------------------------------------------------------------------------------------


def _base_wrenches(robot: Robot, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wrench of the arm on its base ``(n, 6)`` [N, N·m] and the arm's centre of mass ``(n, 3)`` [m]."""
    model, data = robot.model, robot.model.createData()
    roots = [i for i in range(1, model.njoints) if model.parents[i] == 0]
    rnea, com = pin.rnea, pin.centerOfMass
    # RNEA updates data.liMi but not data.oMi (Pinocchio 4.1); for a joint on the base, oMi = liMi.
    placement, forces = data.liMi, data.f
    n = q.shape[0]
    wrench = np.empty((n, 6))
    centre = np.empty((n, 3))
    single = roots[0] if len(roots) == 1 else None
    for i in range(n):
        rnea(model, data, q[i], qd[i], qdd[i])
        if single is not None:
            wrench[i] = placement[single].act(forces[single]).vector
        else:
            wrench[i] = sum(placement[r].act(forces[r]).vector for r in roots)
        centre[i] = com(model, data, q[i], False)
    return -wrench, centre


def _clearances(scene: Scene, plant: Robot, q: np.ndarray, t: np.ndarray, stride: int) -> tuple[np.ndarray, np.ndarray]:
    idx = np.arange(0, q.shape[0], stride)
    if idx[-1] != q.shape[0] - 1:
        idx = np.append(idx, q.shape[0] - 1)
    if len(scene) == 0:
        return t[idx], np.zeros((len(idx), 0))
    checker = scene.distance_model(plant)
    checker.reset()  # no warm start from earlier queries: the same rollout gives the same clearances, bitwise
    return t[idx], np.array([checker.distances(q[i], t[i]) for i in idx])  # moving obstacles at the times


def _metrics(
    *,
    t: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
    cmd: np.ndarray,
    q_des: np.ndarray,
    tool: np.ndarray,
    tool_des: np.ndarray,
    wrench: np.ndarray,
    wrench_dyn: np.ndarray,
    clearance_t: np.ndarray,
    clearance: np.ndarray,
    names: Sequence[str],
    has_scene: bool,
    plant: Robot,
    continuous: bool,
) -> RolloutMetrics:
    err = q_des - q
    abs_err = np.abs(err)
    held = 0.5 * (tau[:-1] + tau[1:]) if continuous else tau[:-1]
    work = np.abs(held * np.diff(q, axis=0))
    power = np.abs(tau * qd)
    peak_torque = np.abs(tau).max(axis=0)
    clamped = cmd != tau
    steps = clamped.sum(axis=0)
    first = np.flatnonzero(clamped.any(axis=1))
    beyond = np.maximum(np.maximum(q - plant.upper, plant.lower - q), 0.0)
    min_clearance = min_time = min_name = None
    if has_scene:
        if clearance.size:
            i, o = np.unravel_index(int(np.argmin(clearance)), clearance.shape)
            min_clearance, min_time, min_name = float(clearance[i, o]), float(clearance_t[i]), names[int(o)]
        else:
            min_clearance = math.inf
    return RolloutMetrics(
        tracking_error_rms=float(np.sqrt(np.mean(np.sum(err**2, axis=1)))),
        tracking_error_max=float(abs_err.max()),
        joint_error_rms=_frozen(np.sqrt(np.mean(err**2, axis=0))),
        joint_error_max=_frozen(abs_err.max(axis=0)),
        final_error=float(abs_err[-1].max()),
        tool_error_max=float(np.linalg.norm(tool - tool_des, axis=1).max()),
        peak_torque=_frozen(peak_torque),
        peak_torque_command=_frozen(np.abs(cmd).max(axis=0)),
        torque_ratio=_frozen(peak_torque / plant.effort_limit),
        saturated=bool(first.size),
        saturation_steps=_frozen(steps),
        saturation_time=float(t[first[0]]) if first.size else None,
        peak_power=_frozen(power.max(axis=0)),
        peak_total_power=float(power.sum(axis=1).max()),
        energy=float(work.sum()),
        energy_per_joint=_frozen(work.sum(axis=0)),
        base_force_peak=float(np.linalg.norm(wrench[:, :3], axis=1).max()),
        base_moment_peak=float(np.linalg.norm(wrench[:, 3:], axis=1).max()),
        base_force_dynamic_peak=float(np.linalg.norm(wrench_dyn[:, :3], axis=1).max()),
        base_moment_dynamic_peak=float(np.linalg.norm(wrench_dyn[:, 3:], axis=1).max()),
        peak_velocity_ratio=_frozen(np.abs(qd).max(axis=0) / plant.velocity_limit),
        position_limit_violation=float(beyond.max()),
        min_clearance=min_clearance,
        min_clearance_time=min_time,
        min_clearance_obstacle=min_name,
    )


# -- entry point -------------------------------------------------------------------------------------------------


def simulate(
    plan: Plan | Trajectory,
    controller: Controller,
    plant: Robot | None = None,
    dt: float = 1e-3,
    *,
    duration: float | None = None,
    integrator: Integrator = "rk4",
    hold: Hold = "zoh",
    saturate: bool = True,
    q0_offset=None,
    qd0_offset=None,
    q_noise=0.0,
    qd_noise=0.0,
    seed: int | None = None,
    scene: Scene | None = None,
    clearance_dt: float = DEFAULT_CLEARANCE_DT,
    replan=None,
) -> Rollout:
    """Track a plan's trajectory with ``controller`` on the nonlinear ``plant`` and measure the result.

    See the module docstring for the time grid, hold, integrator, saturation, metrics and base-reaction conventions.

    Args:
        plan: A :class:`~cfpath.Plan` (its ``trajectory`` is the reference, its ``scene`` gives the executed
            clearance) or a bare :class:`~cfpath.Trajectory` (no clearance unless ``scene`` is given).
        controller: The controller; its ``robot`` is its model of the arm.
        plant: The simulated robot; default the controller's model (exact-model simulation). Use e.g.
            ``robot.with_payload(1.0)`` or ``robot.with_mass_scale(1.2)`` for model mismatch.
        dt: Control and integration step [s].
        duration: Simulated time [s]; default the trajectory's duration.
        integrator: ``"rk4"`` (4 ABA per step) or ``"euler"`` (semi-implicit, 1 ABA per step).
        hold: ``"zoh"``: control once per step, held (default). ``"continuous"``: control at every integrator stage.
        saturate: Clamp torques at the plant's effort limits (default; always reported).
        q0_offset: Initial position offset from the trajectory's start, scalar or ``(nq,)`` [rad].
        qd0_offset: Initial velocity offset, scalar or ``(nq,)`` [rad/s].
        q_noise: Standard deviation of the position measurement noise, scalar or ``(nq,)`` [rad].
        qd_noise: Standard deviation of the velocity measurement noise, scalar or ``(nq,)`` [rad/s].
        seed: Seed of the noise generator; required when any noise is non-zero.
        scene: Obstacles for the executed clearance; default ``plan.scene``.
        clearance_dt: Spacing of the clearance samples [s] (rounded to a whole number of steps, at least one).
        replan: A :class:`cfpath.Replanner` (``plan`` must be a Plan): the reference is replanned every period
            against the observed obstacles and spliced (:mod:`cfpath.replan`); ``rollout.replan`` reports it, and
            the executed clearance is measured against ``plan.scene``, the true obstacles.

    Returns:
        The :class:`Rollout`, with its :class:`RolloutMetrics`.

    Raises:
        ValueError: An argument out of range or of the wrong shape (named), a plant that does not match the
            controller's model, or noise without a seed.
        TypeError: ``plan`` is neither a Plan nor a Trajectory, or ``controller``/``plant`` of the wrong type.
        SimulationDiverged: The state became non-finite (an unstable closed loop).
    """
    trajectory, plan_scene = _unpack(plan)
    replan_report = None
    if replan is not None:  # the replanner works from the desired state only: it runs ahead, causally
        if plan_scene is None:
            raise ArgumentTypeError("replan needs a cfpath.Plan (its robot, scene, goal and clearance)", argument="plan")
        replan_report = replan.run(plan, trajectory.duration if duration is None else float(duration))
        trajectory = replan_report.trajectory
    if not isinstance(controller, Controller):
        raise ArgumentTypeError(
            f"controller must be a cfpath Controller (e.g. ComputedTorque), got {type(controller).__name__}"
        )
    plant = controller.robot if plant is None else plant
    if not isinstance(plant, Robot):
        raise ArgumentTypeError(f"plant must be a cfpath.Robot, got {type(plant).__name__}")
    _check_plan_robot(controller, plan)
    _check_plant(controller, plant, trajectory, saturate)
    if integrator not in ("rk4", "euler"):
        raise InvalidArgument(f"integrator must be 'rk4' or 'euler', got {integrator!r}")
    if hold not in ("zoh", "continuous"):
        raise InvalidArgument(f"hold must be 'zoh' or 'continuous', got {hold!r}")
    if hold == "continuous" and integrator != "rk4":
        raise InvalidArgument(
            "hold='continuous' needs the multi-stage integrator 'rk4' (with 'euler' it is the zero-order hold)"
        )
    dt = positive(dt, "dt", "s", minimum=MIN_STEP)
    horizon = trajectory.duration if duration is None else positive(duration, "duration", "s")
    if dt > horizon / _MIN_STEPS:
        raise InvalidArgument(
            f"dt = {dt:g} s is too long for {horizon:g} s of simulated time: a rollout needs at least {_MIN_STEPS} "
            f"steps (dt <= {horizon / _MIN_STEPS:g} s)", argument="dt")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))):
        raise ArgumentTypeError(f"seed must be an int or None, got {seed!r}", argument="seed")
    if not isinstance(saturate, (bool, np.bool_)):
        raise ArgumentTypeError(f"saturate must be True or False, got {saturate!r}", argument="saturate")
    n_steps = max(1, math.ceil(horizon / dt - 1e-9))
    if n_steps > MAX_STEPS:
        raise InvalidArgument(
            f"duration / dt = {horizon:g} s / {dt:g} s = {n_steps} steps, more than the {MAX_STEPS} allowed"
        )
    clearance_stride = max(1, round(positive(clearance_dt, "clearance_dt", "s") / dt))
    scene = plan_scene if scene is None else scene
    if scene is not None and not isinstance(scene, Scene):
        raise ArgumentTypeError(f"scene must be a cfpath.Scene, got {type(scene).__name__}")
    nq = plant.nq
    q_std = per_joint(q_noise, nq, "q_noise", "rad", nonnegative=True)
    qd_std = per_joint(qd_noise, nq, "qd_noise", "rad/s", nonnegative=True)
    noisy = bool(q_std.any() or qd_std.any())
    if noisy and seed is None:
        raise InvalidArgument("measurement noise needs an explicit seed (pass seed=<int>) so rollouts are reproducible")
    continuous = hold == "continuous"

    t = np.arange(n_steps + 1) * dt
    if continuous:
        ref = trajectory(np.arange(2 * n_steps + 1) * (0.5 * dt))
        q_des, qd_des, qdd_des = (r[::2] for r in ref)
    else:
        ref = trajectory(t)
        q_des, qd_des, qdd_des = ref
    law = controller.bind(*ref)
    q0 = q_des[0] + (0.0 if q0_offset is None else per_joint(q0_offset, nq, "q0_offset", "rad"))
    qd0 = qd_des[0] + (0.0 if qd0_offset is None else per_joint(qd0_offset, nq, "qd0_offset", "rad/s"))
    noise = None
    if noisy:
        rng = np.random.default_rng(seed)
        noise = np.zeros((n_steps + 1, 2 * nq + 1))  # added to x = [q; qd; 1]: 0 on the homogeneous entry
        noise[:, :-1] = rng.standard_normal((n_steps + 1, 2 * nq)) * np.concatenate([q_std, qd_std])
    lower = upper = None
    if saturate:
        upper = np.array(plant.effort_limit, dtype=float)
        lower = -upper

    states, tau, cmd = _integrate(law, plant, q0, qd0, n_steps, dt, integrator, continuous, lower, upper, noise)
    q, qd, qdd = (np.ascontiguousarray(states[:, i]) for i in (0, 1, 3))

    tool = plant.tool_positions(q)
    tool_des = plant.tool_positions(q_des)
    wrench, centre = _base_wrenches(plant, q, qd, qdd)
    weight = plant.total_mass * np.array(plant.model.gravity.linear)
    wrench_dyn = wrench - np.hstack([np.broadcast_to(weight, centre.shape), np.cross(centre, weight)])
    if scene is not None:
        clearance_t, clearance = _clearances(scene, plant, q, t, clearance_stride)
        names = scene.names
    else:
        clearance_t, clearance, names = np.zeros(0), np.zeros((0, 0)), ()
    metrics = _metrics(
        t=t,
        q=q,
        qd=qd,
        tau=tau,
        cmd=cmd,
        q_des=q_des,
        tool=tool,
        tool_des=tool_des,
        wrench=wrench,
        wrench_dyn=wrench_dyn,
        clearance_t=clearance_t,
        clearance=clearance,
        names=names,
        has_scene=scene is not None,
        plant=plant,
        continuous=continuous,
    )
    records = (t, q, qd, qdd, tau, cmd, q_des, qd_des, qdd_des, tool, tool_des, wrench, wrench_dyn)
    t, q, qd, qdd, tau, cmd, q_des, qd_des, qdd_des, tool, tool_des, wrench, wrench_dyn, clearance_t, clearance = (
        _frozen(np.ascontiguousarray(a)) for a in (*records, clearance_t, clearance))
    return Rollout(
        t=t, q=q, qd=qd, qdd=qdd, tau=tau, tau_command=cmd, q_des=q_des, qd_des=qd_des, qdd_des=qdd_des,
        tool_position=tool, tool_position_des=tool_des, base_wrench=wrench, base_wrench_dynamic=wrench_dyn,
        clearance_t=clearance_t, clearance=clearance,
        obstacle_names=tuple(names),
        metrics=metrics,
        controller=controller,
        plant=plant,
        dt=dt,
        integrator=integrator,
        hold=hold,
        replan=replan_report,
    )

"""Closed-loop simulation: a controller tracking a planned trajectory on the nonlinear plant, and what it costs.

:func:`simulate` integrates the *plant's* rigid-body dynamics ``θ̈ = ABA(θ, θ̇, τ)`` (Pinocchio) under a
:class:`~cfpath.control.law.Controller` whose own robot is its *model*, so model mismatch is one argument
(``plant=robot.with_payload(1.0)`` or ``plant=robot.with_mass_scale(1.2)``). This module checks the inputs and
assembles the :class:`Rollout`; the closed loop is :mod:`cfpath.control.integrate`, the measurements
:mod:`cfpath.control.measure`, the replanning :mod:`cfpath.replan`.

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
from typing import TYPE_CHECKING, cast

import numpy as np

from .._validate import MIN_STEP, per_joint, positive
from ..errors import ArgumentTypeError, InvalidArgument, SimulationDiverged
from ..geometry.scene import Scene
from ..model import Robot
from ..trajectory import Trajectory
from .integrate import integrate
from .law import Controller
from .measure import base_wrenches, clearances
from .measure import metrics as measure_metrics
from .rollout import Hold, Integrator, Rollout, RolloutMetrics, _frozen

if TYPE_CHECKING:  # pragma: no cover
    from ..planning import Plan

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

    states, tau, cmd = integrate(law, plant, q0, qd0, n_steps, dt, integrator, continuous, lower, upper, noise)
    q, qd, qdd = (np.ascontiguousarray(states[:, i]) for i in (0, 1, 3))

    tool = plant.tool_positions(q)
    tool_des = plant.tool_positions(q_des)
    wrench, centre = base_wrenches(plant, q, qd, qdd)
    weight = plant.total_mass * np.array(plant.model.gravity.linear)
    wrench_dyn = wrench - np.hstack([np.broadcast_to(weight, centre.shape), np.cross(centre, weight)])
    if scene is not None:
        clearance_t, clearance = clearances(scene, plant, q, t, clearance_stride)
        names = scene.names
    else:
        clearance_t, clearance, names = np.zeros(0), np.zeros((0, 0)), ()
    metrics = measure_metrics(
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

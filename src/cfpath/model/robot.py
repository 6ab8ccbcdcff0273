"""Robots: kinematics and rigid-body dynamics (paper Eq. 1) from Pinocchio, and self-collision.

Everything is SI: joint positions [rad] (revolute) or [m] (prismatic), velocities [rad/s or m/s], accelerations
[rad/s² or m/s²], torques [N·m] or forces [N], lengths [m], masses [kg]. Vectors are shaped ``(nq,)`` and matrices
``(nq, nq)``. Revolute, prismatic and continuous joints are planned, one coordinate each (``nq == nv``): a continuous
joint is an unbounded angle [rad] (the chart of :mod:`cfpath.model.chart`; limits, units and configuration checks
live there too).

Dynamics follow Pinocchio's names and conventions: ``τ = D(q) q̈ + C(q, q̇) q̇ + G(q)`` with D from CRBA, C from
``computeCoriolisMatrix``, G from ``computeGeneralizedGravity``, inverse dynamics from RNEA and forward dynamics from ABA.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import FrameNotFound, RobotError
from .chart import JointSpace, continuous_mask
from .collision import DEFAULT_SELF_CLEARANCE, SelfCollision
from .limits import LimitSpec, motion_limits, resolve_limit

__all__ = ["Robot", "frame_id"]

_FRAME_PREFERENCE = {pin.FrameType.BODY: 0, pin.FrameType.OP_FRAME: 1, pin.FrameType.FIXED_JOINT: 2,
                     pin.FrameType.JOINT: 3, pin.FrameType.SENSOR: 4}


def frame_id(model: pin.Model, name: str) -> int:
    """Index of the frame called ``name``, selected by name *and* type.

    A URDF link and joint may share a name (the z1's ``gripperStator``, the so100's ``gripper``); Pinocchio then has
    two frames of that name and its own lookup raises "Several frames match the filter". Here the link's BODY frame is
    preferred, then an operational frame, then a fixed joint's, a joint's, a sensor's.

    Raises:
        FrameNotFound: No frame has that name (the message lists the model's frames).
    """
    matches = [k for k, f in enumerate(model.frames) if f.name == name]
    if not matches:
        raise FrameNotFound(name, list(dict.fromkeys(f.name for f in model.frames)))
    return min(matches, key=lambda k: (_FRAME_PREFERENCE.get(model.frames[k].type, 9), k))


class Robot(JointSpace):
    """A fixed-base serial arm: Pinocchio model, collision and visual geometry, limits and a tool frame.

    Build one with :func:`load_robot`. The Pinocchio objects are exposed (``model``, ``data``, ``collision_model``,
    ``visual_model``) for advanced use; treat them as read-only, and use :meth:`with_payload` or
    :meth:`with_mass_scale` to derive modified robots.

    A Robot owns one ``pinocchio.Data`` workspace, so one Robot must not be used from several threads at once.

    Joint coordinates (:class:`~cfpath.model.chart.JointSpace`): one per joint, ``nq == nv``; a continuous joint is an
    unbounded angle [rad] and ``model`` holds it as a revolute joint with infinite limits, so every method here and
    every Pinocchio call on ``model`` takes the same ``q`` (:mod:`cfpath.model.chart`).

    Self-collision: :attr:`self_collision_pairs` lists the link pairs that are checked (from the SRDF, else sampled
    once and cached), :meth:`self_distances` their signed distances, :meth:`check_self_collision` refuses a
    configuration closer than a self clearance (default :data:`DEFAULT_SELF_CLEARANCE`, 5 mm).
    """

    def __init__(
        self,
        model: pin.Model,
        collision_model: pin.GeometryModel,
        visual_model: pin.GeometryModel | Callable[[], pin.GeometryModel],
        *,
        name: str,
        tool_frame: str,
        home: np.ndarray,
        urdf_path: Path | None,
        srdf_path: Path | None = None,
        self_collision: SelfCollision | None = None,
        acceleration: np.ndarray | None = None,
        jerk: np.ndarray | None = None,
    ) -> None:
        if model.nq != model.nv:
            raise ValueError(
                f"robot {name!r}: nq={model.nq} but nv={model.nv}; cfpath plans one coordinate per joint (revolute, "
                "prismatic, and continuous joints as angles: load_robot converts those); lock the others (free-flyer, "
                "planar, spherical joints)"
            )
        if model.nq and not any(int(go.parentJoint) != 0 for go in collision_model.geometryObjects):
            where = "no collision geometry" if not collision_model.ngeoms else "no collision geometry on a moving link"
            raise RobotError(f"robot {name!r} has {where}: the planner could not keep it clear of anything (give its "
                             "moving links <collision> elements, or load it with visual_as_collision=[...])")
        self.model = model
        self.data = model.createData()
        self.collision_model = collision_model
        self._visual = visual_model
        self.name = name
        self.urdf_path = urdf_path
        self.srdf_path = srdf_path
        self._tool_id = frame_id(model, tool_frame)
        self.tool_frame = tool_frame
        self._self_collision = self_collision
        self._units = tuple("m" if j.shortname().startswith("JointModelP") else "rad" for j in model.joints[1:])
        self._shape = (model.nq,)
        self._lower = np.array(model.lowerPositionLimit, dtype=float)
        self._upper = np.array(model.upperPositionLimit, dtype=float)
        self._velocity = np.array(model.velocityLimit, dtype=float)
        self._effort = np.array(model.effortLimit, dtype=float)
        self._continuous = continuous_mask(model)
        self._home = self._checked(home, "home", True)
        # acceleration and jerk limits: given (checked by every plan) or the generic defaults (used by timing only)
        self._motion = motion_limits(model.nq, self._units, acceleration, jerk)
        for arr in (self._lower, self._upper, self._velocity, self._effort, self._home, self._continuous):
            arr.setflags(write=False)

    # -- description -------------------------------------------------------------------------------------------

    @property
    def visual_model(self) -> pin.GeometryModel:
        """Visual geometry (for the viewer), loaded from the URDF on first use; empty if its meshes cannot be read."""
        if callable(self._visual):
            self._visual = self._visual()
        return self._visual

    @property
    def tool_frame_id(self) -> int:
        """Index of :attr:`tool_frame` in ``model.frames`` (the link's frame when a joint shares its name)."""
        return self._tool_id

    @property
    def link_masses(self) -> np.ndarray:
        """Mass of the body moved by each joint ``(nq,)`` [kg]."""
        return np.array([self.model.inertias[j].mass for j in range(1, self.model.njoints)])

    @property
    def total_mass(self) -> float:
        """Mass of all moving bodies [kg]."""
        return float(self.link_masses.sum())

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq}, tool_frame={self.tool_frame!r})"

    # -- dynamics (Eq. 1) --------------------------------------------------------------------------------------

    def mass_matrix(self, q) -> np.ndarray:
        """Joint-space inertia matrix D(q) ``(nq, nq)`` [kg·m²], symmetric positive definite (CRBA)."""
        return pin.crba(self.model, self.data, self._vec(q, "q"))

    def coriolis(self, q, v) -> np.ndarray:
        """Coriolis and centrifugal matrix C(q, q̇) ``(nq, nq)`` [kg·m²/s], with Ḋ − 2C skew-symmetric."""
        return pin.computeCoriolisMatrix(self.model, self.data, self._vec(q, "q"), self._vec(v, "v"))

    def gravity(self, q) -> np.ndarray:
        """Generalised gravity G(q) ``(nq,)`` [N·m]."""
        return pin.computeGeneralizedGravity(self.model, self.data, self._vec(q, "q"))

    def inverse_dynamics(self, q, v, a) -> np.ndarray:
        """Joint torques τ = D a + C v + G ``(nq,)`` [N·m] (RNEA)."""
        return pin.rnea(self.model, self.data, self._vec(q, "q"), self._vec(v, "v"), self._vec(a, "a"))

    def forward_dynamics(self, q, v, tau) -> np.ndarray:
        """Joint accelerations q̈ = D⁻¹(τ − C v − G) ``(nq,)`` [rad/s²] (ABA)."""
        return pin.aba(self.model, self.data, self._vec(q, "q"), self._vec(v, "v"), self._vec(tau, "tau"))

    def nonlinear_effects(self, q, v) -> np.ndarray:
        """C(q, q̇) q̇ + G(q) ``(nq,)`` [N·m]."""
        return pin.nonLinearEffects(self.model, self.data, self._vec(q, "q"), self._vec(v, "v"))

    # -- kinematics --------------------------------------------------------------------------------------------

    def tool_pose(self, q) -> np.ndarray:
        """Pose of the tool frame in the base frame, a 4×4 homogeneous matrix [m]."""
        pin.framesForwardKinematics(self.model, self.data, self._vec(q, "q"))
        return self.data.oMf[self._tool_id].homogeneous

    def tool_position(self, q) -> np.ndarray:
        """Position of the tool frame in the base frame ``(3,)`` [m]."""
        pin.framesForwardKinematics(self.model, self.data, self._vec(q, "q"))
        return self.data.oMf[self._tool_id].translation.copy()

    def tool_positions(self, q) -> np.ndarray:
        """Tool-frame positions of many configurations ``q`` ``(n, nq)`` [rad] → ``(n, 3)`` [m], base frame (one
        forward-kinematics pass each, on a workspace of its own: unchecked input, the hot path of figures and
        rollouts)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        model = self.model
        data = model.createData()
        fk, place, frame = pin.forwardKinematics, pin.updateFramePlacement, self._tool_id
        out = np.empty((len(q), 3))
        for k in range(len(q)):
            fk(model, data, q[k])
            out[k] = place(model, data, frame).translation
        return out

    def jacobian(self, q) -> np.ndarray:
        """Tool-frame Jacobian ``(6, nq)``: linear rows first [m/rad], then angular [rad/rad], base-aligned axes."""
        return pin.computeFrameJacobian(
            self.model, self.data, self._vec(q, "q"), self._tool_id, pin.LOCAL_WORLD_ALIGNED
        )

    # -- self-collision ----------------------------------------------------------------------------------------

    def _self(self) -> SelfCollision:
        if self._self_collision is None:  # computed once: a function of the robot alone (seeded sampling)
            if self.srdf_path is not None:
                self._self_collision = SelfCollision.from_srdf(self.model, self.collision_model, self.srdf_path, self._home)
            else:
                self._self_collision = SelfCollision.from_sampling(self.model, self.collision_model, self._home)
        return self._self_collision

    @property
    def self_collision_pairs(self) -> tuple[tuple[str, str], ...]:
        """Link pairs checked for self-collision, ``(link_a, link_b)`` names sorted.

        From the robot's SRDF when it has one (every non-adjacent pair the SRDF does not disable), otherwise the pairs of links
        that are not adjacent and not in collision at every one of 300 seeded random configurations. Links fixed to
        each other are never paired, nor links closer than 5 mm at :attr:`home` (see
        ``self_collision.skipped_at_home``). Computed on first use and cached (deterministic).
        """
        return self._self().pairs

    @property
    def self_collision(self) -> SelfCollision:
        """The self-collision pairs with their Coal geometry (``geometry_model`` holds exactly those pairs)."""
        return self._self()

    def self_distances(self, q) -> np.ndarray:
        """Signed distance of each :attr:`self_collision_pairs` entry at ``q`` ``(len(pairs),)`` [m].

        Distances between convex hulls (Coal), negative by the penetration depth when they overlap.
        """
        return self._self().distances(self._vec(q, "q"))

    def check_self_collision(self, q, what: str = "q", clearance: float = DEFAULT_SELF_CLEARANCE) -> None:
        """Raise unless every self-collision pair is at least ``clearance`` apart at ``q``.

        Args:
            q: Configuration ``(nq,)`` [rad or m].
            what: Name used in the message (``"start"``, ``"goal"``, ``"via[0]"``).
            clearance: Required distance [m] (default 5 mm).

        Raises:
            PlanningError: ``constraint="self_collision"``, naming both links and the depth or gap; ``amount`` is
                by how much the clearance is missed [m].
        """
        self._self().check(self._vec(q, "q"), what, float(clearance))

    # -- derived robots ----------------------------------------------------------------------------------------

    def _derived(self, model: pin.Model, suffix: str, acceleration=None, jerk=None) -> Robot:
        m = self._motion
        return Robot(
            model,
            self.collision_model,
            self._visual,
            name=f"{self.name}{suffix}",
            tool_frame=self.tool_frame,
            home=self._home,
            urdf_path=self.urdf_path,
            srdf_path=self.srdf_path,
            self_collision=self._self_collision,
            acceleration=acceleration if acceleration is not None else (m.acceleration if m.given[0] else None),
            jerk=jerk if jerk is not None else (m.jerk if m.given[1] else None),
        )

    def with_limits(self, velocity: LimitSpec | None = None, effort: LimitSpec | None = None,
                    acceleration: LimitSpec | None = None, jerk: LimitSpec | None = None) -> Robot:
        """A new Robot with other velocity, effort, acceleration and/or jerk limits; this one is unchanged.

        Args:
            velocity: One number for every joint, ``(nq,)`` numbers, or ``{joint: value}`` [rad/s or m/s], > 0
                (``inf`` for unlimited).
            effort: Same for efforts [N·m or N].
            acceleration: Same for accelerations [rad/s² or m/s²]; once given, every plan checks them.
            jerk: Same for jerks [rad/s³ or m/s³]; once given, every plan of a C² trajectory checks them.
        """
        model = pin.Model(self.model)
        names = self.joint_names
        if velocity is not None:
            model.velocityLimit = resolve_limit("velocity", names, self._units, list(self._velocity), velocity,
                                                only_missing=False, robot=self.name)
        if effort is not None:
            model.effortLimit = resolve_limit("effort", names, self._units, list(self._effort), effort,
                                              only_missing=False, robot=self.name)
        acc = None if acceleration is None else resolve_limit(
            "acceleration", names, self._units, list(self._motion.acceleration), acceleration, only_missing=False,
            robot=self.name)
        jrk = None if jerk is None else resolve_limit(
            "jerk", names, self._units, list(self._motion.jerk), jerk, only_missing=False, robot=self.name)
        return self._derived(model, "", acc, jrk)

    def with_payload(self, mass: float, com: Sequence[float] = (0.0, 0.0, 0.0)) -> Robot:
        """A new Robot whose tool carries an extra point mass; this one is unchanged.

        Args:
            mass: Payload mass [kg], >= 0.
            com: Payload position in the tool frame [m].

        Returns:
            The loaded robot (same geometry, limits and home).
        """
        mass = float(mass)
        com_arr = np.asarray(com, dtype=float)
        if not np.isfinite(mass) or mass < 0.0:
            raise ValueError(f"payload mass must be a finite number >= 0 kg, got {mass}")
        if com_arr.shape != (3,) or not np.isfinite(com_arr).all():
            raise ValueError(f"payload com must be 3 finite numbers [m] in the tool frame, got {com!r}")
        model = pin.Model(self.model)
        frame = model.frames[self._tool_id]
        lever = frame.placement.act(com_arr)
        joint = frame.parentJoint
        model.inertias[joint] = model.inertias[joint] + pin.Inertia(mass, lever, np.zeros((3, 3)))
        return self._derived(model, f"+{mass:g}kg")

    def with_gravity(self, gravity: Sequence[float] = (0.0, 0.0, 0.0)) -> Robot:
        """A new Robot under another gravity vector (default: none, e.g. an arm on an orbiting spacecraft).

        Args:
            gravity: Gravitational acceleration in the base frame [m/s²] (Earth: ``(0, 0, -9.81)``).
        """
        g = np.asarray(gravity, dtype=float)
        if g.shape != (3,) or not np.isfinite(g).all():
            raise ValueError(f"gravity must be 3 finite numbers [m/s²] in the base frame, got {gravity!r}")
        model = pin.Model(self.model)
        model.gravity = pin.Motion(g, np.zeros(3))
        return self._derived(model, "-0g" if not g.any() else f"-g{np.linalg.norm(g):.3g}")

    def with_mass_scale(self, factor: float) -> Robot:
        """A new Robot whose link masses and inertias are all multiplied by ``factor`` (centres of mass unchanged).

        Args:
            factor: Scale factor, > 0 (e.g. 1.2 for a plant 20 % heavier than the model).
        """
        factor = float(factor)
        if not np.isfinite(factor) or factor <= 0.0:
            raise ValueError(f"mass scale factor must be a finite number > 0, got {factor}")
        model = pin.Model(self.model)
        for j in range(1, model.njoints):
            inertia = model.inertias[j]
            model.inertias[j] = pin.Inertia(inertia.mass * factor, inertia.lever.copy(), inertia.inertia * factor)
        return self._derived(model, f"x{factor:g}")

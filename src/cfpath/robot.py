"""Robots: kinematics and rigid-body dynamics (paper Eq. 1) from Pinocchio.

Everything is SI: joint positions [rad], velocities [rad/s], accelerations [rad/s²], torques [N·m], lengths [m],
masses [kg]. Vectors are shaped ``(nq,)`` and matrices ``(nq, nq)``. Only revolute and prismatic joints are supported
(``nq == nv``).

Dynamics follow Pinocchio's names and conventions: ``τ = D(q) q̈ + C(q, q̇) q̇ + G(q)`` with D from CRBA, C from
``computeCoriolisMatrix``, G from ``computeGeneralizedGravity``, inverse dynamics from RNEA and forward dynamics from ABA.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .dh import ARM6_HOME, ARM6_URDF_PATH
from .errors import FrameNotFound, RobotNotFound

__all__ = ["Robot", "load_robot", "example_robot_data_share", "ROBOT_NAMES"]


@dataclass(frozen=True)
class _Preset:
    urdf: str  # relative to example-robot-data's robots/ folder
    srdf: str | None
    tool_frame: str
    locked_joints: tuple[str, ...] = ()
    home_state: str | None = None


_PRESETS: dict[str, _Preset] = {
    "ur3": _Preset("ur_description/urdf/ur3_robot.urdf", None, "tool0"),
    "ur5": _Preset("ur_description/urdf/ur5_robot.urdf", "ur_description/srdf/ur5.srdf", "tool0"),
    "ur10": _Preset("ur_description/urdf/ur10_robot.urdf", None, "tool0"),
    "panda": _Preset(
        "panda_description/urdf/panda.urdf",
        "panda_description/srdf/panda.srdf",
        "panda_hand_tcp",
        ("panda_finger_joint1", "panda_finger_joint2"),
        "default",
    ),
}

#: Names ``load_robot`` accepts besides URDF paths.
ROBOT_NAMES: tuple[str, ...] = ("arm6", *_PRESETS)

_UR_HOME = np.array([0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])


def example_robot_data_share() -> Path:
    """The ``share`` folder of the installed example-robot-data (``package://`` URIs resolve against it).

    Raises:
        RobotNotFound: If example-robot-data is not installed in this environment.
    """
    for entry in sys.path:
        candidate = Path(entry) / "cmeel.prefix" / "share"
        if (candidate / "example-robot-data" / "robots").is_dir():
            return candidate
    raise RobotNotFound("example-robot-data", ROBOT_NAMES, "example-robot-data is not installed (pip install example-robot-data)")


class Robot:
    """A fixed-base serial arm: Pinocchio model, collision and visual geometry, limits and a tool frame.

    Build one with :func:`load_robot`. The Pinocchio objects are exposed (``model``, ``data``, ``collision_model``,
    ``visual_model``) for advanced use; treat them as read-only, and use :meth:`with_payload` or
    :meth:`with_mass_scale` to derive modified robots.

    A Robot owns one ``pinocchio.Data`` workspace, so one Robot must not be used from several threads at once.
    """

    def __init__(
        self,
        model: pin.Model,
        collision_model: pin.GeometryModel,
        visual_model: pin.GeometryModel,
        *,
        name: str,
        tool_frame: str,
        home: np.ndarray,
        urdf_path: Path | None,
    ) -> None:
        if model.nq != model.nv:
            raise ValueError(
                f"robot {name!r}: nq={model.nq} but nv={model.nv}; cfpath supports revolute and prismatic joints only "
                "(continuous and free-flyer joints have nq != nv)"
            )
        if not model.existFrame(tool_frame):
            raise FrameNotFound(tool_frame, [f.name for f in model.frames])
        self.model = model
        self.data = model.createData()
        self.collision_model = collision_model
        self.visual_model = visual_model
        self.name = name
        self.urdf_path = urdf_path
        self.tool_frame = tool_frame
        self._tool_id = model.getFrameId(tool_frame)
        self._shape = (model.nq,)
        self._lower = np.array(model.lowerPositionLimit, dtype=float)
        self._upper = np.array(model.upperPositionLimit, dtype=float)
        self._velocity = np.array(model.velocityLimit, dtype=float)
        self._effort = np.array(model.effortLimit, dtype=float)
        self._home = self.check_configuration(home, "home")
        for arr in (self._lower, self._upper, self._velocity, self._effort, self._home):
            arr.setflags(write=False)

    # -- description -------------------------------------------------------------------------------------------

    @property
    def nq(self) -> int:
        """Number of joints."""
        return self.model.nq

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the actuated joints, in configuration order."""
        return tuple(self.model.names[1:])

    @property
    def lower(self) -> np.ndarray:
        """Lower position limits ``(nq,)`` [rad or m]."""
        return self._lower

    @property
    def upper(self) -> np.ndarray:
        """Upper position limits ``(nq,)`` [rad or m]."""
        return self._upper

    @property
    def velocity_limit(self) -> np.ndarray:
        """Velocity limits ``(nq,)`` [rad/s or m/s]."""
        return self._velocity

    @property
    def effort_limit(self) -> np.ndarray:
        """Effort limits ``(nq,)`` [N·m or N]."""
        return self._effort

    @property
    def home(self) -> np.ndarray:
        """A documented configuration inside the joint limits ``(nq,)`` [rad]."""
        return self._home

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

    # -- input checks ------------------------------------------------------------------------------------------

    def _vec(self, x, what: str) -> np.ndarray:
        if x.__class__ is np.ndarray and x.shape == self._shape:
            return x
        arr = np.asarray(x, dtype=float)
        if arr.shape != self._shape:
            raise ValueError(f"{what} must have shape ({self.nq},) for robot {self.name!r}, got shape {arr.shape}")
        return arr

    def check_configuration(self, q, what: str = "q", *, within_limits: bool = True) -> np.ndarray:
        """Validate a joint vector: shape ``(nq,)``, finite and (optionally) inside the joint limits.

        Args:
            q: The joint vector [rad].
            what: Name used in error messages.
            within_limits: Also require ``lower <= q <= upper``.

        Returns:
            ``q`` as a new float array.

        Raises:
            ValueError: Naming the joint, the value and the violated bound.
        """
        arr = np.array(q, dtype=float)
        if arr.shape != self._shape:
            raise ValueError(f"{what} must have shape ({self.nq},) for robot {self.name!r}, got shape {arr.shape}")
        bad = ~np.isfinite(arr)
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            raise ValueError(f"{what}[{j}] ({self.model.names[j + 1]}) is {arr[j]}, not a finite number")
        if within_limits:
            lower, upper = self.model.lowerPositionLimit, self.model.upperPositionLimit
            for j in range(self.nq):
                if not lower[j] - 1e-12 <= arr[j] <= upper[j] + 1e-12:
                    raise ValueError(
                        f"{what}[{j}] ({self.model.names[j + 1]}) = {arr[j]:.6g} rad is outside the joint limits "
                        f"[{lower[j]:.6g}, {upper[j]:.6g}]"
                    )
        return arr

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

    def jacobian(self, q) -> np.ndarray:
        """Tool-frame Jacobian ``(6, nq)``: linear rows first [m/rad], then angular [rad/rad], base-aligned axes."""
        return pin.computeFrameJacobian(
            self.model, self.data, self._vec(q, "q"), self._tool_id, pin.LOCAL_WORLD_ALIGNED
        )

    # -- derived robots ----------------------------------------------------------------------------------------

    def _derived(self, model: pin.Model, suffix: str) -> Robot:
        return Robot(
            model,
            self.collision_model,
            self.visual_model,
            name=f"{self.name}{suffix}",
            tool_frame=self.tool_frame,
            home=self._home,
            urdf_path=self.urdf_path,
        )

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


# -- loading -----------------------------------------------------------------------------------------------------


def _convexify(geom_model: pin.GeometryModel) -> pin.GeometryModel:
    """Replace every mesh by its convex hull (exact, signed distances; never larger than the mesh distance)."""
    import coal

    out = geom_model.copy()
    for go in out.geometryObjects:
        geometry = go.geometry
        if isinstance(geometry, coal.BVHModelBase):
            geometry.buildConvexHull(True, "Qt")
            go.geometry = geometry.convex
    return out


def _home_from_srdf(model: pin.Model, srdf: Path, state: str) -> np.ndarray | None:
    try:
        pin.loadReferenceConfigurations(model, str(srdf), False)
    except Exception:  # pragma: no cover - malformed SRDF in a third-party package
        return None
    if state in model.referenceConfigurations:
        return np.array(model.referenceConfigurations[state], dtype=float)
    return None


def _default_home(model: pin.Model) -> np.ndarray:
    lower, upper = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
    home = np.zeros(model.nq)
    return np.clip(home, lower, upper) if np.all(lower <= upper) else home


def load_robot(spec: str | Path, tool_frame: str | None = None, *, convex_hulls: bool = True) -> Robot:
    """Load a robot by name or URDF path.

    Args:
        spec: ``"arm6"`` (the bundled Table 1 arm), an example-robot-data name (``"ur3"``, ``"ur5"``, ``"ur10"``,
            ``"panda"``; the Panda's finger joints are locked so it has 7 joints), or a path to a URDF file (mesh
            ``package://`` URIs resolve through example-robot-data's share folder and the URDF's own folder).
        tool_frame: Frame used as the tool. Defaults to ``tool`` (arm6), ``tool0`` (UR), ``panda_hand_tcp`` (Panda), or
            the last frame of a URDF.
        convex_hulls: Replace collision meshes by their convex hulls (exact signed distances, and fast).

    Returns:
        The Robot.

    Raises:
        RobotNotFound: Unknown name or unreadable URDF (the message lists the names that exist).
        FrameNotFound: Unknown tool frame (the message lists the model's frames).
    """
    name = str(spec)
    locked: tuple[str, ...] = ()
    home: np.ndarray | None = None
    package_dirs: list[str] = []
    preset: _Preset | None = None  # set only when spec is a preset name, never for a file path
    if name == "arm6":
        urdf, default_tool, home = ARM6_URDF_PATH, "tool", ARM6_HOME
    elif name in _PRESETS:
        preset = _PRESETS[name]
        share = example_robot_data_share()
        robots = share / "example-robot-data" / "robots"
        urdf, default_tool, locked = robots / preset.urdf, preset.tool_frame, preset.locked_joints
        package_dirs = [str(share)]
    else:
        urdf = Path(name).expanduser()
        if urdf.suffix.lower() != ".urdf" or not urdf.is_file():
            reason = "no such file" if urdf.suffix.lower() == ".urdf" else "not a known name nor a .urdf path"
            raise RobotNotFound(name, ROBOT_NAMES, reason)
        name = urdf.stem
        default_tool = None
        package_dirs = [str(urdf.parent)]
        try:
            package_dirs.insert(0, str(example_robot_data_share()))
        except RobotNotFound:
            pass
    try:
        model, collision_model, visual_model = pin.buildModelsFromUrdf(str(urdf), package_dirs=package_dirs)
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError with long C++ traces
        first = str(exc).strip().splitlines()
        raise RobotNotFound(str(spec), ROBOT_NAMES, f"could not read {urdf}: {first[-1] if first else exc}") from exc

    if locked:
        q_ref = pin.neutral(model)
        ids = [model.getJointId(j) for j in locked]
        model, (collision_model, visual_model) = pin.buildReducedModel(model, [collision_model, visual_model], ids, q_ref)
    if preset is not None:
        if preset.srdf is not None and preset.home_state is not None:
            home = _home_from_srdf(model, share / "example-robot-data" / "robots" / preset.srdf, preset.home_state)
        if home is None and preset.tool_frame == "tool0":
            home = _UR_HOME
    if home is None:
        home = _default_home(model)

    tool = tool_frame if tool_frame is not None else default_tool
    if tool is None:
        tool = model.frames[len(model.frames) - 1].name
    if not model.existFrame(tool):
        raise FrameNotFound(tool, [f.name for f in model.frames])
    if convex_hulls:
        collision_model = _convexify(collision_model)
    return Robot(
        model, collision_model, visual_model, name=name, tool_frame=tool, home=np.asarray(home, float), urdf_path=Path(urdf)
    )

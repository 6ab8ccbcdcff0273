"""Joint coordinates of a robot: units, limits, configuration checks, and the angle chart of continuous joints.

**Continuous joints** (a URDF ``type="continuous"``; Pinocchio's ``JointModelRUBX`` etc. with ``nq = 2``: cos θ, sin θ,
and ``nv = 1``) are planned in a *joint-angle chart*: one angle θ [rad] per joint, unbounded, exactly like a revolute
joint. cfpath converts once, when the robot is loaded: such a joint enters the robot's Pinocchio model as a revolute
joint about the same axis, with the same placement, inertia, velocity and effort limits, and position limits
``-inf``/``inf`` (:func:`unbounded_joints`). So every configuration, trajectory, controller error and CSV column has one
column per joint (``(len(t), nq)``, ``nq == nv``) in rad, and every Pinocchio/Coal call (kinematics, Jacobians, RNEA,
ABA, distances) takes the chart configuration as it is: the rotation of angle θ is the rotation of Pinocchio's (cos θ,
sin θ). Consequences, all documented here:

* position limit checks pass for every finite angle (``±inf``), velocity and effort limits are checked as for any
  revolute joint; :attr:`JointSpace.continuous` says which joints are continuous (``cfpath info`` shows "continuous");
* angles are not wrapped: θ and θ + 2π are the same pose but different configurations. A plan goes to the goal angle
  *as given* (0 → 4 rad turns 4 rad, not −2.28 rad); :meth:`JointSpace.nearest_equivalent` gives the equivalent goal
  the shortest way from a start when that is what is wanted. Control errors are plain differences of angles (the
  trajectory and the state are both in the chart, so no wrap is needed, and none is applied);
* the certificate's motion bound (:class:`cfpath.geometry.motion.MotionBounds`) treats the joint as the revolute joint
  it is (a tool speed per unit joint rate set by the distance from the axis);
* a configuration of the native Pinocchio model (``nq`` with cos/sin pairs, e.g. from ``pin.buildModelFromUrdf``) converts
  with :func:`native_configuration` and back with :func:`chart_configuration`.

``load_robot(..., continuous_range=(lo, hi))`` still loads continuous joints as bounded revolute joints instead
(back compatibility); they are then not :attr:`~JointSpace.continuous`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..errors import InvalidArgument
from .limits import MotionLimits, effort_unit, ordinal, velocity_unit

__all__ = ["JointSpace", "chart_configuration", "continuous_mask", "native_configuration", "unbounded_joints"]


def unbounded_joints(model: pin.Model, names: Sequence[str]) -> None:
    """Give the one-angle (revolute) joints ``names`` of ``model`` infinite position limits, in place.

    Raises:
        ValueError: A joint that is not in the model or is not a one-coordinate joint.
    """
    if not names:
        return
    lower, upper = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
    for name in names:
        if not model.existJointName(name):
            continue  # not in this (possibly reduced) model
        jm = model.joints[model.getJointId(name)]
        if jm.nq != 1 or jm.shortname().startswith("JointModelP"):
            raise ValueError(f"joint {name!r} ({jm.shortname()}) is not a revolute joint of the chart")
        lower[jm.idx_q], upper[jm.idx_q] = -np.inf, np.inf
    model.lowerPositionLimit, model.upperPositionLimit = lower, upper


def continuous_mask(model: pin.Model) -> np.ndarray:
    """Which configuration coordinates of a chart model (``nq == nv``) are continuous joints: revolute with both
    position limits infinite ``(nq,)`` bool."""
    mask = np.zeros(model.nq, dtype=bool)
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    for jm in model.joints[1:]:
        if jm.nq == 1 and not jm.shortname().startswith("JointModelP"):
            mask[jm.idx_q] = not math.isfinite(lower[jm.idx_q]) and not math.isfinite(upper[jm.idx_q])
    return mask


def native_configuration(native: pin.Model, joint_names: Sequence[str], q) -> np.ndarray:
    """The configuration of a native Pinocchio model (continuous joints as cos, sin) for chart angles ``q``.

    Args:
        native: A Pinocchio model with the same moving joints, e.g. ``pin.buildModelFromUrdf(robot.urdf_path)``
            (joints the robot locks must not move in it).
        joint_names: The chart's joint names in order (:attr:`cfpath.Robot.joint_names`).
        q: Chart configuration ``(len(joint_names),)`` [rad or m].

    Returns:
        ``(native.nq,)``: each joint's coordinates, (cos θ, sin θ) for a two-coordinate joint; the neutral value of
        joints not named.
    """
    q = np.asarray(q, dtype=float)
    out = pin.neutral(native)
    for value, name in zip(q, joint_names, strict=True):
        jm = native.joints[native.getJointId(name)]
        if jm.nq == 2:
            out[jm.idx_q:jm.idx_q + 2] = (math.cos(value), math.sin(value))
        else:
            out[jm.idx_q] = value
    return out


def chart_configuration(native: pin.Model, joint_names: Sequence[str], q_native) -> np.ndarray:
    """Chart angles of a native configuration (inverse of :func:`native_configuration`): θ = atan2(sin, cos) ∈
    (−π, π] for a two-coordinate joint [rad], the coordinate itself otherwise."""
    q_native = np.asarray(q_native, dtype=float)
    out = np.empty(len(joint_names))
    for k, name in enumerate(joint_names):
        jm = native.joints[native.getJointId(name)]
        i = jm.idx_q
        out[k] = math.atan2(q_native[i + 1], q_native[i]) if jm.nq == 2 else q_native[i]
    return out


class JointSpace:
    """The joint coordinates of a :class:`~cfpath.Robot`: names, units, limits, home and configuration checks.

    A base of :class:`cfpath.Robot` (which sets the attributes below); see the module docstring for continuous joints.
    """

    model: pin.Model
    name: str
    _units: tuple[str, ...]
    _shape: tuple[int]
    _lower: np.ndarray
    _upper: np.ndarray
    _velocity: np.ndarray
    _effort: np.ndarray
    _home: np.ndarray
    _continuous: np.ndarray
    _motion: MotionLimits

    @property
    def nq(self) -> int:
        """Number of joints (configuration coordinates, one per joint: ``nq == nv``)."""
        return self.model.nq

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the actuated joints, in configuration order."""
        return tuple(self.model.names[1:])

    @property
    def joint_units(self) -> tuple[str, ...]:
        """Position unit of each joint: ``"rad"`` (revolute, continuous) or ``"m"`` (prismatic)."""
        return self._units

    @property
    def continuous(self) -> np.ndarray:
        """Which joints are continuous ``(nq,)`` bool: unbounded angles [rad] (position limits ``±inf``)."""
        return self._continuous

    def joint_type(self, j: int) -> str:
        """``"revolute"``, ``"continuous"`` or ``"prismatic"`` for joint ``j`` (0-based)."""
        return "prismatic" if self._units[j] == "m" else "continuous" if self._continuous[j] else "revolute"

    def unit(self, j: int, derivative: int = 0) -> str:
        """Unit of joint ``j``'s position (0), velocity (1), acceleration (2) or effort (-1): e.g. ``"m/s"``."""
        base = self._units[j]
        if derivative == -1:
            return effort_unit(base)
        return {0: base, 1: velocity_unit(base), 2: f"{base}/s²", 3: f"{base}/s³"}[derivative]

    @property
    def lower(self) -> np.ndarray:
        """Lower position limits ``(nq,)`` [rad or m]; ``-inf`` for a continuous joint."""
        return self._lower

    @property
    def upper(self) -> np.ndarray:
        """Upper position limits ``(nq,)`` [rad or m]; ``inf`` for a continuous joint."""
        return self._upper

    @property
    def velocity_limit(self) -> np.ndarray:
        """Velocity limits ``(nq,)`` [rad/s or m/s]; ``inf`` where the URDF gives none (see :meth:`with_limits`)."""
        return self._velocity

    @property
    def effort_limit(self) -> np.ndarray:
        """Effort limits ``(nq,)`` [N·m or N]; ``inf`` where the URDF gives none (see :meth:`with_limits`)."""
        return self._effort

    @property
    def acceleration_limit(self) -> np.ndarray:
        """Acceleration limits ``(nq,)`` [rad/s² or m/s²]: the given ones (arm6: documented in :mod:`cfpath.model.dh`;
        :meth:`with_limits`, a scenario's ``[limits]``), else the generic default
        :data:`~cfpath.model.limits.DEFAULT_ACCELERATION` (see :attr:`motion_limits_given`)."""
        return self._motion.acceleration

    @property
    def jerk_limit(self) -> np.ndarray:
        """Jerk limits ``(nq,)`` [rad/s³ or m/s³], like :attr:`acceleration_limit` (default
        :data:`~cfpath.model.limits.DEFAULT_JERK`)."""
        return self._motion.jerk

    @property
    def motion_limits_given(self) -> tuple[bool, bool]:
        """Whether the acceleration and the jerk limits were given (True) or are the generic defaults (False).

        :func:`cfpath.plan` keeps both on every plan (the defaults unless
        :data:`cfpath.trajectory.limit_check.ENFORCE_DEFAULTS` is off; see :mod:`cfpath.trajectory.limit_check` for
        why)."""
        return self._motion.given

    @property
    def home(self) -> np.ndarray:
        """A documented configuration inside the joint limits ``(nq,)`` [rad or m]."""
        return self._home

    def sampling_bounds(self, *configurations, margin: float = math.pi) -> tuple[np.ndarray, np.ndarray]:
        """Finite bounds ``(nq,)`` of a box to sample configurations in [rad or m]: the joint limits, and for a
        continuous joint the span of the given configurations widened by ``margin`` [rad] each side (``±margin``
        around 0 without configurations)."""
        lower, upper = self._lower.copy(), self._upper.copy()
        if self._continuous.any():
            qs = np.array([self._vec(q, "configuration") for q in configurations] or [np.zeros(self.nq)])
            lo, hi = qs.min(axis=0), qs.max(axis=0)
            lower[self._continuous] = lo[self._continuous] - margin
            upper[self._continuous] = hi[self._continuous] + margin
        return lower, upper

    def nearest_equivalent(self, q, reference) -> np.ndarray:
        """``q`` with each continuous joint's angle moved by a whole number of turns to within π of ``reference``
        (the same pose, reached the shortest way from ``reference``); other joints unchanged.

        Plans take goals as given (no wrapping): pass ``robot.nearest_equivalent(goal, start)`` for the short way.

        Args:
            q: Configuration ``(nq,)`` [rad or m].
            reference: Configuration ``(nq,)`` to be near, e.g. the start.

        Returns:
            A new array ``(nq,)``: ``q_j + 2πk`` with ``−π < result_j − reference_j <= π`` for continuous joints (the
            angle of ``pin.difference`` between the two poses).
        """
        q = np.array(self._vec(q, "q"), dtype=float)
        ref = self._vec(reference, "reference")
        c = self._continuous
        d = q[c] - ref[c]
        q[c] = ref[c] + np.arctan2(np.sin(d), np.cos(d))
        return q

    # -- input checks ------------------------------------------------------------------------------------------

    def _vec(self, x, what: str) -> np.ndarray:
        if x.__class__ is np.ndarray and x.shape == self._shape:
            return x
        arr = np.asarray(x, dtype=float)
        if arr.shape != self._shape:
            raise InvalidArgument(f"{what} must have shape ({self.nq},) for robot {self.name!r}, got shape {arr.shape}",
                                  argument=what)
        return arr

    def joint_label(self, j: int) -> str:
        """How messages name joint ``j`` (a 0-based index): by its name and 1-based number, ``"joint 'elbow_joint' (3rd
        of 6)"``."""
        return f"joint {self.model.names[j + 1]!r} ({ordinal(j + 1)} of {self.nq})"

    def check_configuration(self, q, what: str = "q", *, within_limits: bool = True) -> np.ndarray:
        """Validate a joint vector: shape ``(nq,)``, finite and (optionally) inside the joint limits.

        Continuous joints accept every finite angle [rad] (taken as given, not wrapped).

        Args:
            q: The joint vector [rad or m per joint].
            what: Name used in error messages (they start with ``"{what}: "``).
            within_limits: Also require ``lower <= q <= upper``.

        Returns:
            ``q`` as a new float array.

        Raises:
            InvalidArgument: A ``ValueError`` naming the joint (its name and 1-based number), the value with its unit
                (rad or m) and the violated bound; or saying that the robot has no moving joint (everything locked).
        """
        if self.nq == 0:
            raise InvalidArgument(f"{what}: robot {self.name!r} has no moving joint (all locked or fixed): there is "
                                  "nothing to plan or check", argument=what)
        return self._checked(q, what, within_limits)

    def _checked(self, q, what: str, within_limits: bool) -> np.ndarray:
        try:
            arr = np.array(q, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidArgument(f"{what}: must be {self.nq} numbers [rad or m] for robot {self.name!r}, got {q!r} "
                                  f"({exc})", argument=what) from None
        if arr.shape != self._shape:
            raise InvalidArgument(f"{what}: must have shape ({self.nq},) for robot {self.name!r} (one value per joint: "
                                  f"{', '.join(self.joint_names)}), got shape {arr.shape}", argument=what)
        bad = ~np.isfinite(arr)
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            raise InvalidArgument(f"{what}: {self.joint_label(j)} is {arr[j]}, not a finite number [{self._units[j]}]",
                                  argument=what)
        if within_limits:
            lower, upper = self.model.lowerPositionLimit, self.model.upperPositionLimit
            for j in range(self.nq):
                if not lower[j] - 1e-12 <= arr[j] <= upper[j] + 1e-12:
                    u = self._units[j]
                    raise InvalidArgument(
                        f"{what}: {self.joint_label(j)} = {arr[j]:.6g} {u} is outside the joint limits "
                        f"[{lower[j]:.6g}, {upper[j]:.6g}] {u}", argument=what
                    )
        return arr

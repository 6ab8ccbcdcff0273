"""Joint limits: units per joint type, and velocity/effort limits the URDF does not give.

A URDF ``velocity`` or ``effort`` of zero, or none at all, means "not given" (urdfdom fills 0 for a missing attribute,
and no real actuator has a zero limit). Such a limit is taken from the override the caller passes
(``load_robot(..., velocity_limit=..., effort_limit=...)`` or :meth:`cfpath.Robot.with_limits`); without one it is
``inf`` — unlimited — and a warning names the joints. It is never a hard zero.

Acceleration and jerk limits (URDFs have none): arm6 carries documented values derived from its effort limits and
inertia (:data:`cfpath.model.dh.ARM6_ACCELERATION`, :data:`cfpath.model.dh.ARM6_JERK`); any robot can be given
others with :meth:`cfpath.Robot.with_limits` (``acceleration=``, ``jerk=``) or a scenario's ``[limits]`` table. A
robot without given ones gets the generic :data:`DEFAULT_ACCELERATION` and :data:`DEFAULT_JERK` (5 rad/s², 50 rad/s³;
m/s², m/s³ for prismatic joints). Every plan keeps them like velocity limits, the defaults included (see
:mod:`cfpath.trajectory.limit_check` for the measurement behind that, and its ``ENFORCE_DEFAULTS`` switch); a user who
knows the arm's limits gives them.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["DEFAULT_ACCELERATION", "DEFAULT_JERK", "LimitSpec", "MotionLimits", "effort_unit", "motion_limits",
           "ordinal", "resolve_limit", "velocity_unit"]

#: Generic acceleration limit of a robot without given ones [rad/s² or m/s²] (timing only, see the module docstring).
DEFAULT_ACCELERATION = 5.0
#: Generic jerk limit of a robot without given ones [rad/s³ or m/s³].
DEFAULT_JERK = 50.0

#: A limit override: one number for every joint, a sequence ``(nq,)``, or ``{joint name: value}``.
LimitSpec = float | Sequence[float] | Mapping[str, float]


def ordinal(n: int) -> str:
    """A 1-based number as messages say it: ``1st``, ``2nd``, ``3rd``, ``4th``, ... ``11th``, ``21st``."""
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def velocity_unit(position_unit: str) -> str:
    """``"m/s"`` for a prismatic joint (position unit ``"m"``), ``"rad/s"`` otherwise."""
    return f"{position_unit}/s"


def effort_unit(position_unit: str) -> str:
    """``"N"`` for a prismatic joint (position unit ``"m"``), ``"N·m"`` otherwise."""
    return "N" if position_unit == "m" else "N·m"


@dataclass(frozen=True)
class MotionLimits:
    """A robot's acceleration and jerk limits ``(nq,)`` and whether each was given (else the generic defaults)."""

    acceleration: np.ndarray
    jerk: np.ndarray
    given: tuple[bool, bool]


def motion_limits(nq: int, units: Sequence[str], acceleration, jerk) -> MotionLimits:
    """The acceleration and jerk limits of a robot: the given vectors ``(nq,)`` (> 0, ``inf`` for none), or the
    generic defaults where ``None``."""
    out = []
    for kind, value, default in (("acceleration", acceleration, DEFAULT_ACCELERATION), ("jerk", jerk, DEFAULT_JERK)):
        arr = np.full(nq, default) if value is None else np.array(value, dtype=float)
        if arr.shape != (nq,) or not (arr > 0.0).all():  # also refuses NaN
            raise ValueError(f"{kind} limits must be {nq} numbers > 0 (inf for none), got {value!r}")
        arr.setflags(write=False)
        out.append(arr)
    return MotionLimits(out[0], out[1], (acceleration is not None, jerk is not None))


def _unit(kind: str, position_unit: str) -> str:
    if kind == "velocity":
        return velocity_unit(position_unit)
    if kind == "effort":
        return effort_unit(position_unit)
    return f"{position_unit}/s²" if kind == "acceleration" else f"{position_unit}/s³"


def resolve_limit(
    kind: str,
    names: Sequence[str],
    units: Sequence[str],
    given: Sequence[float | None],
    override: LimitSpec | None,
    *,
    only_missing: bool,
    robot: str,
) -> np.ndarray:
    """One limit per joint, from the URDF values and an override.

    Args:
        kind: ``"velocity"``, ``"effort"``, ``"acceleration"`` or ``"jerk"`` (for messages).
        names: Joint names.
        units: Position unit per joint (``"rad"`` or ``"m"``).
        given: The URDF value per joint; ``None`` or 0 means not given.
        override: A number, a sequence ``(nq,)`` or a mapping joint name -> value (> 0; ``inf`` for unlimited).
        only_missing: A single number replaces only the limits that are not given (load time); otherwise every limit.
        robot: Robot name (for messages).

    Returns:
        Limits ``(nq,)`` [rad/s, m/s, N·m or N]: > 0, possibly ``inf``.

    Raises:
        ValueError: An override that is not > 0, of the wrong length, or naming an unknown joint.
    """
    def unit(position_unit: str) -> str:
        return _unit(kind, position_unit)

    out = np.array([np.nan if g is None or g == 0.0 else float(g) for g in given], dtype=float)

    def check(value, j: int) -> float:
        value = float(value)
        if not value > 0.0:  # also refuses NaN
            raise ValueError(f"{kind} limit of joint {names[j]!r} must be > 0 {unit(units[j])} (inf for none), got {value}")
        return value

    if isinstance(override, Mapping):
        for name, value in override.items():
            if name not in names:
                raise ValueError(f"{kind} limit for {name!r}: robot {robot!r} has no such joint; joints: {', '.join(names)}")
            j = list(names).index(name)
            out[j] = check(value, j)
    elif override is not None and np.ndim(override) == 0:
        for j in range(len(names)):
            if not only_missing or math.isnan(out[j]):
                out[j] = check(override, j)  # type: ignore[arg-type]
    elif override is not None:
        values = np.asarray(override, dtype=float)
        if values.shape != (len(names),):
            raise ValueError(f"{kind} limits must be one number or {len(names)} numbers, got shape {values.shape}")
        out = np.array([check(v, j) for j, v in enumerate(values)])
    missing = np.flatnonzero(np.isnan(out))
    if len(missing):
        listed = ", ".join(names[int(j)] for j in missing)
        warnings.warn(
            f"robot {robot!r}: the URDF gives no {kind} limit (missing or 0) for {listed}; treated as unlimited — "
            f"give one with {kind}_limit= or Robot.with_limits({kind}=...)",
            stacklevel=3,
        )
        out[missing] = np.inf
    return out

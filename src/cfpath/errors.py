"""Exceptions raised by cfpath. Each carries the context needed to fix the call."""

from __future__ import annotations

from collections.abc import Sequence

__all__ = [
    "ArgumentTypeError",
    "CfpathError",
    "FrameNotFound",
    "InvalidArgument",
    "OutputError",
    "PlanningError",
    "RobotError",
    "RobotNotFound",
    "ScenarioError",
    "SimulationDiverged",
]


class CfpathError(Exception):
    """Base class of every error cfpath raises on purpose."""


class InvalidArgument(CfpathError, ValueError):
    """An argument of a cfpath function out of range, of the wrong shape or not a number (the message names it).

    A ``ValueError`` too, so ``except ValueError`` keeps working.

    Attributes:
        argument: The argument's name, if known.
    """

    def __init__(self, message: str, *, argument: str | None = None) -> None:
        self.argument = argument
        super().__init__(message)


class ArgumentTypeError(CfpathError, TypeError):
    """An argument of the wrong type (e.g. a list where a :class:`~cfpath.Scene` goes). A ``TypeError`` too.

    Attributes:
        argument: The argument's name, if known.
    """

    def __init__(self, message: str, *, argument: str | None = None) -> None:
        self.argument = argument
        super().__init__(message)


class OutputError(CfpathError):
    """An output folder that cfpath must not or cannot write (not its own, busy with another run, read-only)."""


class RobotNotFound(CfpathError, ValueError):
    """A robot spec names no bundled robot, no example-robot-data robot and no readable URDF.

    Attributes:
        spec: What was asked for.
        available: The robot names that exist.
    """

    def __init__(self, spec: str, available: Sequence[str], reason: str = "") -> None:
        self.spec = spec
        self.available = tuple(available)
        detail = f" ({reason})" if reason else ""
        super().__init__(
            f"robot {spec!r} not found{detail}; available names: {', '.join(self.available)}, or a path to a URDF file"
        )


class RobotError(CfpathError, ValueError):
    """A robot description (URDF, SRDF, meshes) that loads but cannot be used as it is.

    Attributes:
        link: The link (or joint) concerned, if any.
    """

    def __init__(self, message: str, *, link: str | None = None) -> None:
        self.link = link
        super().__init__(message)


class FrameNotFound(CfpathError, ValueError):
    """A frame name that the model does not have.

    Attributes:
        frame: The name asked for.
        available: The frame names of the model.
    """

    def __init__(self, frame: str, available: Sequence[str]) -> None:
        self.frame = frame
        self.available = tuple(available)
        super().__init__(f"frame {frame!r} not in the model; frames: {', '.join(self.available)}")


class PlanningError(CfpathError, ValueError):
    """No admissible trajectory of the requested form exists.

    Attributes:
        constraint: Which constraint failed (e.g. ``"clearance"``, ``"joint_limit"``, ``"velocity_limit"``, ``"ik"``).
        obstacle: Name of the obstacle involved, if any (for a self-collision pair: ``"link_a/link_b"``).
        amount: By how much the constraint is violated, in the constraint's SI unit, if known.
        link: Name of the robot link involved, if known (a clearance error names the link closest to the obstacle).
    """

    def __init__(self, message: str, *, constraint: str, obstacle: str | None = None, amount: float | None = None,
                 link: str | None = None) -> None:
        self.constraint = constraint
        self.obstacle = obstacle
        self.amount = amount
        self.link = link
        super().__init__(message)


class ScenarioError(CfpathError, ValueError):
    """A scenario file or field is invalid.

    Attributes:
        field: Dotted path of the offending field (e.g. ``"obstacles[1].radius"``).
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        super().__init__(f"{field}: {message}")


class SimulationDiverged(CfpathError, ArithmeticError):
    """The closed loop blew up: the state became non-finite.

    Attributes:
        time: Simulated time at which it was detected [s].
    """

    def __init__(self, message: str, *, time: float) -> None:
        self.time = time
        super().__init__(message)

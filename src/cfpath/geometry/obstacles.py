"""Obstacle kinds: each carries its own Coal shape, placement, bounds and drawable surface.

Obstacles are frozen dataclasses validated on construction, expressed in the robot's base frame; lengths in metres,
angles in radians (roll, pitch, yaw about fixed x, y, z axes). Every kind derives from :class:`Obstacle` and
implements four methods, so that the distance model, the viewer and the figures never switch on the type:

* :meth:`Obstacle.shape` — the Coal geometry the distances are computed on,
* :meth:`Obstacle.placement` — its pose in the base frame,
* :meth:`Obstacle.bounds` — its axis-aligned bounding box in the base frame,
* :meth:`Obstacle.surface` — a closed, outward-oriented triangle mesh in the base frame (to draw it).

A new kind is a frozen dataclass deriving from :class:`Obstacle`, with the fields ``center`` [m], ``name`` (and ``rpy``
[rad] if it can turn), that implements :meth:`~Obstacle.shape`, :meth:`~Obstacle.bounds` and
:meth:`~Obstacle.local_surface` (the surface in its own frame; :meth:`~Obstacle.surface` places it). A
:class:`cfpath.Scene` accepts any :class:`Obstacle`.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from .._stderr import captured_stderr
from .._validate import MAX_COORDINATE, point, positive, real_array
from ..errors import InvalidArgument
from ..model._hull import convex_hull
from . import _surface
from .moving import Motion

__all__ = ["Box", "Capsule", "Cylinder", "Mesh", "Obstacle", "Sphere"]


def _zeros3() -> np.ndarray:
    """The default of a 3-vector field (the dataclass stores a fresh array; ``__post_init__`` validates it)."""
    return np.zeros(3)

#: Segments around a circle in :meth:`Obstacle.surface` unless told otherwise.
DEFAULT_RESOLUTION = 24


def _vector(value, n: int, what: str) -> np.ndarray:
    """``n`` finite real numbers, read-only (strings, booleans and complex numbers refused)."""
    arr = real_array(value, what)
    if arr.shape != (n,):
        raise InvalidArgument(f"{what} must be {n} numbers, got {value!r}", argument=what)
    if not np.isfinite(arr).all():
        raise InvalidArgument(f"{what} must be finite numbers, got {value!r}", argument=what)
    arr.setflags(write=False)
    return arr


def _length(value, what: str) -> float:
    """A length > 0 [m] within :data:`~cfpath._validate.MAX_COORDINATE` (the bound scenario files apply too)."""
    x = positive(value, what, "m")
    if x > MAX_COORDINATE:
        raise InvalidArgument(f"{what} = {x:g} m is beyond the {MAX_COORDINATE:g} m bound on scene lengths",
                              argument=what)
    return x


def _cpp_message(exc: Exception) -> str:
    """The message of a Coal/Pinocchio C++ exception without its file/function/line preamble."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    for i, line in enumerate(lines):
        if line.startswith("message:"):
            rest = [line[len("message:"):].strip(), *lines[i + 1 : i + 2]]
            return " ".join(r for r in rest if r and not r.startswith("Hint"))
    return lines[-1] if lines else str(exc)


@dataclass(frozen=True)
class Obstacle(abc.ABC):
    """The base of every obstacle kind (see the module docstring for what a kind implements).

    Every kind has ``center`` ``(3,)`` [m] and an optional ``name``; kinds that can turn also have ``rpy`` ``(3,)``
    [rad]. ``kind`` is the lower-case kind name (``"sphere"``, ``"box"``, …), used for default names.
    Every kind takes a keyword ``motion`` (:class:`~cfpath.geometry.moving.Linear` or
    :class:`~cfpath.geometry.moving.Waypoints`; default ``None``: fixed), see :mod:`cfpath.geometry.moving`; its
    fields then give the pose at t = 0.
    """

    motion: Motion | None = field(default=None, kw_only=True)
    kind = "obstacle"

    def __post_init__(self) -> None:
        name = getattr(self, "name", None)
        if name is not None and (not isinstance(name, str) or not name):
            raise InvalidArgument(f"{self.kind}.name must be a non-empty string or None, got {name!r}")
        # every kind declares center (and rpy if it turns) as its own dataclass fields, in its own order
        object.__setattr__(self, "center", point(self.__dict__["center"], f"{self.kind}.center"))  # within 1 km
        if "rpy" in self.__dict__:
            object.__setattr__(self, "rpy", _vector(self.__dict__["rpy"], 3, f"{self.kind}.rpy [rad]"))
        if self.motion is not None and not isinstance(self.motion, Motion):
            raise ValueError(f"{self.kind}.motion must be a cfpath.Linear or cfpath.Waypoints (or None), "
                             f"got {type(self.motion).__name__}")

    def placement(self) -> pin.SE3:
        """Pose of the obstacle's own frame in the robot's base frame."""
        rpy = self.__dict__.get("rpy", np.zeros(3))
        return pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(self.__dict__["center"]))

    def label(self, index: int) -> str:
        """The obstacle's name, or ``<kind><index>`` (e.g. ``sphere0``) if it has none."""
        name = self.given_name
        return name if name else f"{self.kind}{index}"

    @property
    def given_name(self) -> str | None:
        """The name it was given, or None (every kind declares ``name`` as a dataclass field of its own)."""
        return self.__dict__.get("name")

    def moved(self, offset) -> Obstacle:
        """The same obstacle with its centre moved by ``offset`` ``(3,)`` [m] (validated like any centre)."""
        center = self.__dict__["center"] + np.asarray(offset, dtype=float)
        return dataclasses.replace(self, center=center)  # type: ignore[call-arg]  # (each kind's own field)

    @abc.abstractmethod
    def shape(self) -> coal.CollisionGeometry:
        """The Coal geometry, in the obstacle's own frame."""

    @abc.abstractmethod
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The smallest axis-aligned box containing the obstacle: ``(lower, upper)``, each ``(3,)`` [m], base frame."""

    @abc.abstractmethod
    def local_surface(self, resolution: int = DEFAULT_RESOLUTION) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`surface` in the obstacle's own frame."""

    def surface(self, resolution: int = DEFAULT_RESOLUTION) -> tuple[np.ndarray, np.ndarray]:
        """A closed triangle mesh of the obstacle's surface, to draw it.

        Its vertices lie on the surface the distances are computed on (the convex hull for a :class:`Mesh`); round
        surfaces are polygonised with ``resolution`` segments around each circle (flat ones ignore it). Triangles
        run counter-clockwise seen from outside.

        Args:
            resolution: Segments around a circle (>= 3).

        Returns:
            Vertices ``(n, 3)`` [m] in the base frame and triangles ``(m, 3)`` (int vertex indices).
        """
        vertices, faces = self.local_surface(_surface.resolution_of(resolution))
        pose = self.placement()
        return vertices @ pose.rotation.T + pose.translation, faces


@dataclass(frozen=True)
class Sphere(Obstacle):
    """A sphere. Attributes: center [m], radius [m], optional name."""

    center: np.ndarray
    radius: float
    name: str | None = None
    kind = "sphere"

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "radius", _length(self.radius, "sphere.radius"))

    def shape(self) -> coal.CollisionGeometry:
        """The Coal geometry."""
        return coal.Sphere(self.radius)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Obstacle.bounds`."""
        return self.center - self.radius, self.center + self.radius

    def local_surface(self, resolution: int = DEFAULT_RESOLUTION) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Obstacle.surface`: ``resolution`` meridians, ``resolution // 2`` latitude bands."""
        phi = np.linspace(-0.5 * math.pi, 0.5 * math.pi, max(resolution // 2, 2) + 1)
        r = self.radius * np.cos(phi)
        r[0] = r[-1] = 0.0
        return _surface.revolved(r, self.radius * np.sin(phi), resolution)


@dataclass(frozen=True)
class Box(Obstacle):
    """A box. Attributes: center [m], size (full edge lengths x, y, z) [m], rpy [rad], optional name."""

    center: np.ndarray
    size: np.ndarray
    rpy: np.ndarray = field(default_factory=_zeros3)
    name: str | None = None
    kind = "box"

    def __post_init__(self) -> None:
        super().__post_init__()
        size = _vector(self.size, 3, "box.size [m]")
        if np.any(size <= 0.0) or np.any(size > MAX_COORDINATE):
            raise InvalidArgument(f"box.size [m] must be > 0 and at most {MAX_COORDINATE:g} m on every axis, "
                                  f"got {size.tolist()}", argument="box.size")
        object.__setattr__(self, "size", size)

    def shape(self) -> coal.CollisionGeometry:
        """The Coal geometry."""
        return coal.Box(*self.size)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Obstacle.bounds`."""
        extent = np.abs(self.placement().rotation) @ (0.5 * self.size)
        return self.center - extent, self.center + extent

    def local_surface(self, resolution: int = DEFAULT_RESOLUTION) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Obstacle.surface`: the 8 corners and 12 triangles."""
        return _surface.box(self.size)


@dataclass(frozen=True)
class _Elongated(Obstacle):
    center: np.ndarray
    radius: float
    length: float
    rpy: np.ndarray = field(default_factory=_zeros3)
    name: str | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "radius", _length(self.radius, f"{self.kind}.radius"))
        object.__setattr__(self, "length", _length(self.length, f"{self.kind}.length"))

    #: whether the ends are hemispheres (capsule) rather than flat discs (cylinder)
    _round_ends = False

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Obstacle.bounds`: the axis segment's half-widths plus the disc's (or the sphere's) [m]."""
        axis = self.placement().rotation[:, 2]
        radial = self.radius if self._round_ends else self.radius * np.sqrt(np.maximum(1.0 - axis * axis, 0.0))
        extent = 0.5 * self.length * np.abs(axis) + radial
        return self.center - extent, self.center + extent


@dataclass(frozen=True)
class Cylinder(_Elongated):
    """A cylinder along its local z axis. Attributes: center [m], radius [m], length [m], rpy [rad], name."""

    kind = "cylinder"

    def shape(self) -> coal.CollisionGeometry:
        """The Coal geometry."""
        return coal.Cylinder(self.radius, self.length)

    def local_surface(self, resolution: int = DEFAULT_RESOLUTION) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Obstacle.surface`: two rings of ``resolution`` vertices and the two cap centres."""
        h = 0.5 * self.length
        return _surface.revolved(np.array([0.0, self.radius, self.radius, 0.0]), np.array([-h, -h, h, h]), resolution)


@dataclass(frozen=True)
class Capsule(_Elongated):
    """A capsule: a cylinder of ``length`` along local z capped by hemispheres. Attributes as :class:`Cylinder`."""

    kind = "capsule"
    _round_ends = True

    def shape(self) -> coal.CollisionGeometry:
        """The Coal geometry."""
        return coal.Capsule(self.radius, self.length)

    def local_surface(self, resolution: int = DEFAULT_RESOLUTION) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Obstacle.surface`: two hemispheres of ``resolution // 4`` latitude bands each."""
        phi = np.linspace(0.0, 0.5 * math.pi, max(resolution // 4, 1) + 1)  # equator → pole
        r_cap, z_cap = self.radius * np.cos(phi), self.radius * np.sin(phi)
        r_cap[-1] = 0.0
        h = 0.5 * self.length
        r = np.concatenate([r_cap[::-1], r_cap])
        z = np.concatenate([-h - z_cap[::-1], h + z_cap])
        return _surface.revolved(r, z, resolution)


@dataclass(frozen=True)
class Mesh(Obstacle):
    """A mesh file (STL, OBJ, DAE, … anything Assimp reads), used through its convex hull.

    Attributes:
        path: Mesh file.
        center: Position of the mesh origin [m].
        rpy: Orientation [rad].
        scale: Uniform scale factor applied to the file's coordinates (e.g. 0.001 for a file in mm).
        name: Optional name.
    """

    path: Path
    center: np.ndarray = field(default_factory=_zeros3)
    rpy: np.ndarray = field(default_factory=_zeros3)
    scale: float = 1.0
    name: str | None = None
    kind = "mesh"

    def __post_init__(self) -> None:
        super().__post_init__()
        path = Path(self.path)
        if not path.is_file():
            raise InvalidArgument(f"mesh.path: no such file {str(path)!r}", argument="mesh.path")
        object.__setattr__(self, "path", path)
        object.__setattr__(self, "scale", positive(self.scale, "mesh.scale"))
        object.__setattr__(self, "_hull", self._build_hull())  # read now: a bad file fails here, not mid-plan

    def _build_hull(self) -> coal.CollisionGeometry:
        # Coal's loader prints its own complaints to fd 2 (e.g. "eigen: too many iterations" on NaN vertices): kept
        # out of the way when the file is refused (the error says why), shown when the hull is built after all
        with captured_stderr():
            try:
                bvh = coal.MeshLoader().load(str(self.path), np.full(3, self.scale))
            except Exception as exc:
                raise InvalidArgument(f"mesh.path: cannot read {str(self.path)!r} as a mesh: {_cpp_message(exc)}",
                                      argument="mesh.path") from exc
            return convex_hull(bvh, f"mesh.path {str(self.path)!r} (scale {self.scale:g})")

    def shape(self) -> coal.CollisionGeometry:
        """The convex hull of the mesh as a Coal ``Convex`` (built once, on construction)."""
        return self._hull  # type: ignore[attr-defined]

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Obstacle.bounds` (of the convex hull)."""
        vertices, _ = self.surface()
        return vertices.min(axis=0), vertices.max(axis=0)

    def local_surface(self, resolution: int = DEFAULT_RESOLUTION) -> tuple[np.ndarray, np.ndarray]:
        """See :meth:`Obstacle.surface`: the convex hull's triangles (``resolution`` is not used)."""
        hull = self.shape()
        triangles = np.array([[hull.polygons(k)[i] for i in range(3)] for k in range(hull.num_polygons)])
        return _surface.convex(np.array(hull.points(), dtype=float), triangles)

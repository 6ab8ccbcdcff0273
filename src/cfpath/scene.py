"""Obstacles and exact robot–obstacle distances (Coal, through Pinocchio's GeometryModel).

The paper's Eq. 13–14 measure the distance from one point of the manipulator to each obstacle's position; cfpath
measures the exact minimum signed distance between *every* robot collision geometry and each obstacle's surface
(negative when they penetrate). Robot meshes are used through their convex hulls (see :func:`cfpath.load_robot`), so
distances are exact for the hulls and never larger than the distance to the true mesh. Sphere and capsule pairs
are analytic; pairs involving boxes, cylinders or hulls go through GJK/EPA, accurate to about 1e-6 m.

Obstacles are frozen dataclasses validated on construction; lengths in metres, angles in radians (roll, pitch, yaw
about fixed x, y, z axes).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple, Union

import coal
import numpy as np
import pinocchio as pin

from ._hull import convex_hull
from ._validate import positive
from .robot import Robot

__all__ = [
    "Box",
    "Capsule",
    "Cylinder",
    "Mesh",
    "Obstacle",
    "ObstacleDistance",
    "Scene",
    "Sphere",
]


def _vector(value, n: int, what: str) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be {n} numbers, got {value!r}") from None
    if arr.shape != (n,):
        raise ValueError(f"{what} must be {n} numbers, got {value!r}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{what} must be finite numbers, got {value!r}")
    arr.setflags(write=False)
    return arr


def _cpp_message(exc: Exception) -> str:
    """The message of a Coal/Pinocchio C++ exception without its file/function/line preamble."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    for i, line in enumerate(lines):
        if line.startswith("message:"):
            rest = [line[len("message:"):].strip(), *lines[i + 1 : i + 2]]
            return " ".join(r for r in rest if r and not r.startswith("Hint"))
    return lines[-1] if lines else str(exc)


@dataclass(frozen=True)
class _Base:
    def __post_init__(self) -> None:
        name = getattr(self, "name", None)
        if name is not None and (not isinstance(name, str) or not name):
            raise ValueError(f"{self.kind}.name must be a non-empty string or None, got {name!r}")
        object.__setattr__(self, "center", _vector(self.center, 3, f"{self.kind}.center [m]"))
        if hasattr(self, "rpy"):
            object.__setattr__(self, "rpy", _vector(self.rpy, 3, f"{self.kind}.rpy [rad]"))

    kind = "obstacle"

    def placement(self) -> pin.SE3:
        """Pose of the obstacle in the robot's base frame."""
        rpy = getattr(self, "rpy", np.zeros(3))
        return pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(self.center))

    def shape(self) -> coal.CollisionGeometry:  # pragma: no cover - overridden
        raise NotImplementedError


@dataclass(frozen=True)
class Sphere(_Base):
    """A sphere. Attributes: center [m], radius [m], optional name."""

    center: np.ndarray
    radius: float
    name: str | None = None
    kind = "sphere"

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "radius", positive(self.radius, "sphere.radius", "m"))

    def shape(self) -> coal.CollisionGeometry:
        """The Coal geometry."""
        return coal.Sphere(self.radius)


@dataclass(frozen=True)
class Box(_Base):
    """A box. Attributes: center [m], size (full edge lengths x, y, z) [m], rpy [rad], optional name."""

    center: np.ndarray
    size: np.ndarray
    rpy: np.ndarray = field(default=(0.0, 0.0, 0.0))
    name: str | None = None
    kind = "box"

    def __post_init__(self) -> None:
        super().__post_init__()
        size = _vector(self.size, 3, "box.size [m]")
        if np.any(size <= 0.0):
            raise ValueError(f"box.size [m] must be > 0 on every axis, got {size.tolist()}")
        object.__setattr__(self, "size", size)

    def shape(self) -> coal.CollisionGeometry:
        """The Coal geometry."""
        return coal.Box(*self.size)


@dataclass(frozen=True)
class _Elongated(_Base):
    center: np.ndarray
    radius: float
    length: float
    rpy: np.ndarray = field(default=(0.0, 0.0, 0.0))
    name: str | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "radius", positive(self.radius, f"{self.kind}.radius", "m"))
        object.__setattr__(self, "length", positive(self.length, f"{self.kind}.length", "m"))


@dataclass(frozen=True)
class Cylinder(_Elongated):
    """A cylinder along its local z axis. Attributes: center [m], radius [m], length [m], rpy [rad], name."""

    kind = "cylinder"

    def shape(self) -> coal.CollisionGeometry:
        """The Coal geometry."""
        return coal.Cylinder(self.radius, self.length)


@dataclass(frozen=True)
class Capsule(_Elongated):
    """A capsule: a cylinder of ``length`` along local z capped by hemispheres. Attributes as :class:`Cylinder`."""

    kind = "capsule"

    def shape(self) -> coal.CollisionGeometry:
        """The Coal geometry."""
        return coal.Capsule(self.radius, self.length)


@dataclass(frozen=True)
class Mesh(_Base):
    """A mesh file (STL, OBJ, DAE, … anything Assimp reads), used through its convex hull.

    Attributes:
        path: Mesh file.
        center: Position of the mesh origin [m].
        rpy: Orientation [rad].
        scale: Uniform scale factor applied to the file's coordinates (e.g. 0.001 for a file in mm).
        name: Optional name.
    """

    path: Path
    center: np.ndarray = field(default=(0.0, 0.0, 0.0))
    rpy: np.ndarray = field(default=(0.0, 0.0, 0.0))
    scale: float = 1.0
    name: str | None = None
    kind = "mesh"

    def __post_init__(self) -> None:
        super().__post_init__()
        path = Path(self.path)
        if not path.is_file():
            raise ValueError(f"mesh.path: no such file {str(path)!r}")
        object.__setattr__(self, "path", path)
        object.__setattr__(self, "scale", positive(self.scale, "mesh.scale"))
        object.__setattr__(self, "_hull", self._build_hull())  # read now: a bad file fails here, not mid-plan

    def _build_hull(self) -> coal.CollisionGeometry:
        try:
            bvh = coal.MeshLoader().load(str(self.path), np.full(3, self.scale))
        except Exception as exc:
            raise ValueError(f"mesh.path: cannot read {str(self.path)!r} as a mesh: {_cpp_message(exc)}") from exc
        return convex_hull(bvh, f"mesh.path {str(self.path)!r} (scale {self.scale:g})")

    def shape(self) -> coal.CollisionGeometry:
        """The convex hull of the mesh as a Coal ``Convex`` (built once, on construction)."""
        return self._hull


Obstacle = Union[Sphere, Box, Cylinder, Capsule, Mesh]


class ObstacleDistance(NamedTuple):
    """The closest approach between the robot and one obstacle.

    Attributes:
        obstacle: Obstacle name.
        distance: Minimum signed distance [m] (negative when penetrating).
        link: Name of the robot link (body frame) that is closest.
        robot_point: Witness point on the robot, base frame ``(3,)`` [m].
        obstacle_point: Witness point on the obstacle, base frame ``(3,)`` [m].
        normal: Unit vector from the robot witness point towards the obstacle ``(3,)``.
        gradient: ∂distance/∂q ``(nq,)`` [m/rad], or ``None`` when not requested.
        geometry: Name of the closest robot collision geometry (a link may have several).
    """

    obstacle: str
    distance: float
    link: str
    robot_point: np.ndarray
    obstacle_point: np.ndarray
    normal: np.ndarray
    gradient: np.ndarray | None
    geometry: str = ""


class _Checker:
    """Robot geometries and obstacles as Pinocchio GeometryModels, one per obstacle with the pairs robot × obstacle.

    One model per obstacle lets ``pin.computeDistances`` return that obstacle's closest pair directly (one C++ call
    per obstacle, one result read), which is what makes a distance query cost a few microseconds. The pairs of
    robot geometries fixed to the base (parent joint 0) are computed once and then deactivated: their distance to
    a fixed obstacle never changes, and their results keep it (with its witness points) for every later read.
    """

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle], names: Sequence[str]) -> None:
        # the Pinocchio model, not the Robot: the scene's cache is keyed weakly by Robot and must not keep it alive
        self.model = robot.model
        base = robot.collision_model.copy()
        base.removeAllCollisionPairs()
        n_robot = len(base.geometryObjects)
        self.robot_geometry = [k for k in range(n_robot) if base.geometryObjects[k].parentJoint != 0]
        self.gmodels: list[pin.GeometryModel] = []
        self.gdatas: list[pin.GeometryData] = []
        self.results: list[list] = []
        for name, obstacle in zip(names, obstacles):
            gmodel = base.copy()
            oid = gmodel.addGeometryObject(
                pin.GeometryObject(f"obstacle/{name}", 0, 0, obstacle.placement(), obstacle.shape())
            )
            for k in range(n_robot):
                gmodel.addCollisionPair(pin.CollisionPair(k, oid))
            gdata = gmodel.createData()
            self.gmodels.append(gmodel)
            self.gdatas.append(gdata)
            self.results.append([gdata.distanceResults[p] for p in range(len(gmodel.collisionPairs))])
        self.base_model = base
        self._geometry_joint = [go.parentJoint for go in base.geometryObjects]  # = pair p's robot geometry's joint
        self.data = robot.model.createData()
        # fixed robot geometries vs fixed obstacles: once, then out of the hot path (pair k is robot geometry k)
        moving = set(self.robot_geometry)
        fixed = [k for k in range(n_robot) if k not in moving]
        self._fixed_pair: list[int | None] = []
        self._fixed_distance: list[float] = []
        for gmodel, gdata, results in zip(self.gmodels, self.gdatas, self.results):
            if not fixed or not self.robot_geometry:
                self._fixed_pair.append(None)
                self._fixed_distance.append(math.inf)
                continue
            pin.computeDistances(robot.model, self.data, gmodel, gdata, pin.neutral(robot.model))
            k = min(fixed, key=lambda k: results[k].min_distance)
            self._fixed_pair.append(k)
            self._fixed_distance.append(float(results[k].min_distance))
            for k in fixed:
                gdata.deactivateCollisionPair(k)
        self.n_obstacles = len(self.gmodels)
        self._jobs = list(zip(self.gmodels, self.gdatas, self.results))
        self._axes = self._joint_axes()
        self._spheres = {k: self._bounding_sphere(k) for k in self.robot_geometry}
        self.reach = self._reach()
        self._prepare_box_reach()

    def _joint_axes(self) -> dict[int, np.ndarray | None]:
        """Each joint's rotation axis in its own frame (unit), None for prismatic joints."""
        model = self.model
        data = model.createData()
        q0 = pin.neutral(model)
        axes: dict[int, np.ndarray | None] = {}
        for j in range(1, model.njoints):
            J = np.asarray(pin.computeJointJacobian(model, data, q0, j)).reshape(6, model.nv)  # LOCAL frame
            w = J[3:, model.joints[j].idx_v]
            axes[j] = w / np.linalg.norm(w) if np.linalg.norm(w) > 1e-12 else None
        return axes

    def _bounding_sphere(self, k: int) -> tuple[np.ndarray, float]:
        """Centre (in its joint's frame) and radius of a sphere containing robot geometry ``k`` [m]."""
        go = self.base_model.geometryObjects[k]
        go.geometry.computeLocalAABB()
        return go.placement.act(np.array(go.geometry.aabb_center)), float(go.geometry.aabb_radius)

    def _reach(self) -> np.ndarray:
        """Per joint j, a bound R_j on the distance from joint j's axis to any point of any geometry it moves [m].

        Configuration-independent, so that the speed of every robot point is at most Σ_j R_j |q̇_j| (revolute; 1 per
        unit of q̇_j for prismatic joints). Along the chain from joint j to a geometry, the first offset (joint j to
        its child, fixed in joint j's frame) counts only by its distance from j's axis, the rest by their lengths
        (triangle inequality); a prismatic joint adds its travel (the larger of its |limits|) to every chain
        through it.
        """
        model = self.model
        axes = self._axes

        def off_axis(j: int, p: np.ndarray) -> float:
            u = axes[j]
            return float(np.linalg.norm(p - (p @ u) * u)) if u is not None else float(np.linalg.norm(p))

        reach = np.zeros(model.nv)
        for k in self.robot_geometry:
            centre, radius = self._spheres[k]
            joint = self.base_model.geometryObjects[k].parentJoint
            tail = float(np.linalg.norm(centre)) + radius  # bound on |p − o_joint| for the points p of the geometry
            near = off_axis(joint, centre) + radius  # bound on their distance from the joint's axis
            while joint > 0:
                idx = model.joints[joint].idx_v
                is_prismatic = model.joints[joint].shortname().startswith("JointModelP")
                reach[idx] = max(reach[idx], 1.0 if is_prismatic else near)
                if is_prismatic:  # a slide moves everything beyond it by up to its travel
                    iq = model.joints[joint].idx_q
                    tail += max(abs(float(model.lowerPositionLimit[iq])), abs(float(model.upperPositionLimit[iq])))
                parent = model.parents[joint]
                if parent == 0:
                    break
                offset = np.array(model.jointPlacements[joint].translation)
                near = off_axis(parent, offset) + tail
                tail += float(np.linalg.norm(offset))
                joint = parent
        return reach

    def _prepare_box_reach(self) -> None:
        """What :meth:`reach_within` needs: every moving geometry's bounding sphere (centre in its joint's frame,
        radius), which joints move it, each revolute joint's axis in its own frame, and which joints descend from
        which."""
        model = self.model
        nv = model.nv
        self._box_data = model.createData()
        self._box_centres = np.zeros((len(self.robot_geometry), 3))
        self._box_radii = np.zeros(len(self.robot_geometry))
        self._box_parents = np.zeros(len(self.robot_geometry), dtype=int)
        for g, k in enumerate(self.robot_geometry):
            self._box_centres[g], self._box_radii[g] = self._spheres[k]
            self._box_parents[g] = self.base_model.geometryObjects[k].parentJoint
        self._box_joint = np.zeros(nv, dtype=int)  # joint index of each velocity index
        self._box_axis = np.zeros((nv, 3))  # the revolute joints' axes in their own frames (zero: not revolute)
        moved = np.zeros((nv, model.njoints), dtype=bool)  # [v, j]: joint v is joint j or lies above it
        for j in range(1, model.njoints):
            v = model.joints[j].idx_v
            self._box_joint[v] = j
            axis = self._axes[j]
            if axis is not None:
                self._box_axis[v] = axis
            joint = j
            while joint > 0:
                moved[model.joints[joint].idx_v, j] = True
                joint = model.parents[joint]
        self._box_moves = moved[:, self._box_parents]  # [v, g]: joint v moves geometry g
        descendant = moved[:, self._box_joint] & ~np.eye(nv, dtype=bool)  # [v, w]: joint w lies below joint v
        # a joint k below j moves every point it moves by at most R_k |Δq_k| relative to joint j's axis
        self._box_spread = descendant * self.reach[None, :]
        self._box_revolute = np.abs(self._box_axis).sum(axis=1) > 0.0

    def reach_within(self, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """A per-joint reach bound (as :attr:`reach`) valid for every configuration in the box ``[lower, upper]``
        ``(nq,)`` [rad], usually much tighter than the configuration-independent one for real arms.

        At the box's centre q_c, the distance of revolute joint j's axis from each geometry's bounding sphere is
        computed; anywhere in the box a point moves, relative to joint j's axis, by at most Σ_k R_k Δ_k over the
        joints k below j (Δ: the box's half-widths), so ``min(R_j, ρ_j(q_c) + Σ_k R_k Δ_k)`` bounds joint j's reach
        there. Prismatic joints keep 1.
        """
        centre = 0.5 * (lower + upper)
        half = 0.5 * (upper - lower)
        model, data = self.model, self._box_data
        pin.forwardKinematics(model, data, centre)
        oMi = data.oMi
        placements = np.array([oMi[j].homogeneous for j in range(model.njoints)])  # (njoints, 4, 4)
        parents = placements[self._box_parents]
        centres = (parents[:, :3, :3] @ self._box_centres[:, :, None])[:, :, 0] + parents[:, :3, 3]  # (G, 3) world
        joints = placements[self._box_joint]
        axes = (joints[:, :3, :3] @ self._box_axis[:, :, None])[:, :, 0]  # (nv, 3) world; zero if not revolute
        offset = centres[None, :, :] - joints[:, None, :3, 3]  # (nv, G, 3)
        along = offset @ axes[:, :, None]  # (nv, G, 1)
        off_axis = np.sqrt(np.maximum((offset * offset).sum(axis=2) - along[:, :, 0] ** 2, 0.0))
        rho = np.where(self._box_moves, off_axis + self._box_radii, 0.0).max(axis=1)
        return np.where(self._box_revolute, np.minimum(self.reach, rho + self._box_spread @ half), self.reach)

    def fill(self, qs: np.ndarray, out: np.ndarray, need: np.ndarray | None = None) -> None:
        """Write the distance to obstacle ``o`` at ``qs[k]`` into ``out[k, o]`` wherever ``need[k, o]`` (everywhere
        when ``need`` is None); the other entries of ``out`` are left as they are (hot path)."""
        column = self.distance_column
        if need is None or need.all():
            for o in range(self.n_obstacles):  # a column per obstacle: one comprehension, no call per row
                out[:, o] = column(qs, o)
            return
        for o in need.any(axis=0).nonzero()[0].tolist():
            rows = need[:, o].nonzero()[0]
            out[rows, o] = column(qs[rows], o)

    def distance_column(self, qs: np.ndarray, o: int) -> np.ndarray:
        """Minimum signed distance to obstacle ``o`` at each configuration of ``qs`` ``(n, nq)`` → ``(n,)`` [m]."""
        model, data = self.model, self.data
        gmodel, gdata, results = self._jobs[o]
        compute = pin.computeDistances
        d = np.array([results[compute(model, data, gmodel, gdata, q)].min_distance for q in qs])
        return np.minimum(d, self._fixed_distance[o], out=d)

    def distances(self, q: np.ndarray) -> np.ndarray:
        """Minimum signed distance to each obstacle ``(n_obstacles,)`` [m]."""
        out = np.empty((1, self.n_obstacles))
        self.fill(q[None, :], out)
        return out[0]

    def near_pairs(self, q: np.ndarray, o: int, band: float,
                   also: frozenset[int] = frozenset()) -> list[tuple[int, float, np.ndarray]]:
        """Pair index, distance and ∂d/∂q of every robot geometry within ``band`` [m] of obstacle ``o``'s closest
        one, and of the pairs ``also`` (robot geometry p is pair p).

        The distance to an obstacle is a minimum over robot geometries, so it has kinks where the closest geometry
        changes; an optimiser that sees all the near ones at once (and those that were near at its previous
        iterates, ``also``) does not oscillate between them.
        """
        model, data = self.model, self.data
        gmodel, gdata, results = self._jobs[o]
        pin.computeDistances(model, data, gmodel, gdata, q)
        pin.computeJointJacobians(model, data, q)
        d = [r.min_distance for r in results]
        near = min(d) + band
        joints = self._geometry_joint  # pair p is (robot geometry p, the obstacle)
        return [(p, d[p], self._gradient(results[p], joints[p])) for p in range(len(d)) if d[p] <= near or p in also]

    @staticmethod
    def _witness(res) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Witness points on the robot and the obstacle, and the unit normal from the robot towards the obstacle.

        From the witness points (Coal's ``normal`` is unreliable for some pairs), falling back on ``normal`` only
        when the points coincide.
        """
        p1, p2 = np.array(res.getNearestPoint1()), np.array(res.getNearestPoint2())
        gap = p2 - p1
        norm = math.sqrt(float(gap @ gap))
        if norm > 1e-9:
            normal = gap / norm if res.min_distance >= 0.0 else -gap / norm
        else:
            normal = np.array(res.normal, dtype=float)
        return p1, p2, normal

    def _gradient(self, res, joint: int) -> np.ndarray:
        """∂d/∂q = −nᵀ (J_lin − [r]ₓ J_ang) at the robot's witness point (needs ``computeJointJacobians``)."""
        model, data = self.model, self.data
        p1, _, normal = self._witness(res)
        if joint == 0:
            return np.zeros(model.nv)
        J = pin.getJointJacobian(model, data, joint, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        rx, ry, rz = (p1 - data.oMi[joint].translation).tolist()
        nx, ny, nz = normal.tolist()
        # −nᵀ (J_lin − [r]ₓ J_ang), with nᵀ [r]ₓ = (n × r)ᵀ
        return np.array([ny * rz - nz * ry, nz * rx - nx * rz, nx * ry - ny * rx]) @ J[3:] - normal @ J[:3]

    def closest(self, q: np.ndarray, names: Sequence[str], gradient: bool) -> list[ObstacleDistance]:
        model, data = self.model, self.data
        if gradient:
            pin.computeJointJacobians(model, data, q)
        out = []
        for o, (gmodel, gdata, results) in enumerate(self._jobs):
            p = pin.computeDistances(model, data, gmodel, gdata, q)
            if self._fixed_distance[o] < results[p].min_distance:
                p = self._fixed_pair[o]
            res = results[p]
            p1, p2, normal = self._witness(res)
            go = gmodel.geometryObjects[gmodel.collisionPairs[p].first]
            grad = self._gradient(res, go.parentJoint) if gradient else None
            frame = go.parentFrame if go.parentFrame < len(model.frames) else None
            link = model.frames[frame].name if frame is not None else model.names[go.parentJoint]
            out.append(ObstacleDistance(names[o], float(res.min_distance), link, p1, p2, normal, grad, go.name))
        return out


class Scene:
    """A set of fixed obstacles, expressed in the robot's base frame.

    Args:
        obstacles: The obstacles. Unnamed ones are called ``<kind><index>`` (e.g. ``sphere0``); names must be unique.
    """

    def __init__(self, obstacles: Sequence[Obstacle] = ()) -> None:
        self.obstacles: tuple[Obstacle, ...] = tuple(obstacles)
        names = []
        for i, ob in enumerate(self.obstacles):
            if not isinstance(ob, (Sphere, Box, Cylinder, Capsule, Mesh)):
                raise TypeError(f"obstacles[{i}] must be a Sphere, Box, Cylinder, Capsule or Mesh, got {type(ob).__name__}")
            names.append(ob.name if ob.name else f"{ob.kind}{i}")
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ValueError(f"obstacle names must be unique, repeated: {', '.join(duplicates)}")
        self.names: tuple[str, ...] = tuple(names)
        self._checkers: weakref.WeakKeyDictionary[Robot, _Checker] = weakref.WeakKeyDictionary()

    def __len__(self) -> int:
        return len(self.obstacles)

    def __repr__(self) -> str:
        return f"Scene({', '.join(self.names)})"

    def checker(self, robot: Robot) -> _Checker:
        """The cached distance checker of ``robot`` in this scene (internal; used by the planner)."""
        checker = self._checkers.get(robot)
        if checker is None:
            checker = _Checker(robot, self.obstacles, self.names)
            self._checkers[robot] = checker
        return checker

    def distances(self, robot: Robot, q) -> np.ndarray:
        """Minimum signed distance from the robot to each obstacle ``(len(scene),)`` [m]."""
        return self.checker(robot).distances(robot.check_configuration(q, within_limits=False))

    def distance(self, robot: Robot, q) -> float:
        """Minimum signed distance between any robot geometry and any obstacle [m] (``inf`` for an empty scene)."""
        d = self.distances(robot, q)
        return float(d.min()) if d.size else math.inf

    def closest(self, robot: Robot, q, *, gradient: bool = True) -> list[ObstacleDistance]:
        """Per obstacle: distance, closest robot geometry, witness points, normal and (optionally) ∂d/∂q."""
        return self.checker(robot).closest(robot.check_configuration(q, within_limits=False), self.names, gradient)

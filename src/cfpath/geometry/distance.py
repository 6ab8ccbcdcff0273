"""The distance model: exact robot–obstacle distances as constraint columns, with witness points, gradients and the
motion bounds the certificate needs.

The paper's Eq. 13–14 measure the distance from one point of the manipulator to each obstacle's position; cfpath
measures the exact minimum signed distance between *every* robot collision geometry and each obstacle's surface
(negative when they penetrate). Robot meshes are used through their convex hulls (see :func:`cfpath.load_robot`), so
distances are exact for the hulls and never larger than the distance to the true mesh. Sphere and capsule pairs
are analytic; pairs involving boxes, cylinders or hulls go through GJK/EPA, accurate to about 1e-6 m.

A :class:`DistanceModel` is a list of constraint columns (:mod:`cfpath.geometry.columns`): today one per obstacle;
robot–robot pairs or other constraints become more columns (``columns=``) without any change to the planner or the
certificate, which see only columns. Get one with :meth:`cfpath.Scene.distance_model`.

Moving obstacles (an obstacle with a ``motion``, :mod:`cfpath.geometry.moving`) are :class:`MovingColumn` columns:
their distances depend on time, so :meth:`DistanceModel.fill` and :meth:`DistanceModel.distance_column` take the
sample times ``t`` (required when the model has such a column; the other columns ignore it, and a scene without
moving obstacles runs exactly the code it ran before), and :attr:`DistanceModel.obstacle_speed` bounds how fast
they move (the certificate adds it to the robot's speed bound). The single-configuration queries
(:meth:`~DistanceModel.distances`, :meth:`~DistanceModel.closest`, :meth:`~DistanceModel.near_pairs`) take one
time ``t`` (default 0).

Determinism: Coal warm-starts GJK from the previous query of each pair, so a distance depends (at ~1e-6 m on GJK
pairs) on the queries made before it. :meth:`DistanceModel.reset` returns the model to its freshly built state;
:func:`cfpath.plan` calls it first, so a plan does not depend on what was computed before it.
"""

from __future__ import annotations

import copy
import math
import weakref
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from ..model import Robot
from .columns import Column, PairColumn, is_timed
from .motion import MotionBounds
from .moving_column import MovingColumn
from .obstacles import Obstacle

__all__ = ["DistanceModel", "ObstacleDistance"]


#: the robot's motion bounds, built once per robot (a pure function of its model: no result depends on the cache;
#: weakly keyed, so it does not keep a robot alive)
_MOTION_BOUNDS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _motion_bounds(robot: Robot, base) -> MotionBounds:
    bounds = _MOTION_BOUNDS.get(robot)
    if bounds is None:
        bounds = MotionBounds(robot.model, base)
        _MOTION_BOUNDS[robot] = bounds
    return bounds


class ObstacleDistance(NamedTuple):
    """The closest approach between the robot and one obstacle (one column).

    Attributes:
        obstacle: Obstacle (column) name.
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


class DistanceModel:
    """Minimum signed distances of one robot to a set of constraint columns, and what the planner needs of them.

    Built per robot and scene (:meth:`cfpath.Scene.distance_model` caches one). Columns are indexed ``0 …
    n_obstacles − 1`` in the order of ``obstacles`` then ``columns``. Queries take configurations ``(nq,)`` [rad]
    (unchecked: use the Scene's methods for checked input).

    Args:
        robot: The robot.
        obstacles: Fixed obstacles, one robot–obstacle column each.
        names: Their names (default: ``<kind><index>``).
        columns: More columns (see :mod:`cfpath.geometry.columns`) on the same robot model, after the obstacles'.
            A column whose ``rate`` exceeds 1 scales :attr:`reach` for all, which keeps the certificate sound.
        skip: Per obstacle, the robot geometries its column leaves out (see :mod:`cfpath.geometry.cell`).

    Attributes:
        model: The robot's Pinocchio model.
        columns: The columns.
        names: The columns' names.
        n_obstacles: Number of columns (every kind; the name the planner and the certificate use).
        reach: ``(nv,)`` [m]: every column's distance changes at most ``reach · |q̇|`` [m/s], for every
            configuration (the robot's :class:`~cfpath.geometry.motion.MotionBounds` times the largest column rate).
        obstacle_speed: [m/s] what moving obstacles add to that: every column's distance changes at most
            ``reach · |q̇| + obstacle_speed`` (the largest speed bound of a moving obstacle; 0 if none moves).
        column_weights: ``(n_obstacles, nv)``: column ``o``'s own bound is ``(reach · column_weights[o]) · |q̇| +
            column_speed[o]`` [m/s] (1 on the joints that move its two sides relative to each other — every joint
            for a robot–obstacle column, those between its links for a self pair — times its rate over the
            largest; 0 elsewhere). Also with a tighter reach (:meth:`reach_within`).
        column_speed: ``(n_obstacles,)`` [m/s]: the speed bound of each column's own moving obstacle (0 for still
            obstacles and robot–robot columns).
        timed: Whether a column needs the sample times (a moving obstacle).
        block_columns: The columns that :meth:`fill_block` computes together (the robot's self pairs).
    """

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle] = (), names: Sequence[str] | None = None,
                 *, columns: Sequence[Column] = (), skip: Sequence[frozenset[int]] | None = None) -> None:
        # the Pinocchio model, not the Robot: the scene's cache is keyed weakly by Robot and must not keep it alive
        self.model = robot.model
        names = [ob.label(i) for i, ob in enumerate(obstacles)] if names is None else list(names)
        if len(names) != len(obstacles):
            raise ValueError(f"names: {len(names)} names for {len(obstacles)} obstacles")
        base = robot.collision_model.copy()
        base.removeAllCollisionPairs()
        self.base_model = base
        self.data = robot.model.createData()
        skips = [frozenset()] * len(names) if skip is None else list(skip)
        built: list[Column] = [
            PairColumn.robot_obstacle(name, base, ob.placement(), ob.shape(), self.model, self.data, sk)
            if getattr(ob, "motion", None) is None else MovingColumn(name, base, ob, self.model, self.data, sk)
            for name, ob, sk in zip(names, obstacles, skips)
        ]
        self.columns: tuple[Column, ...] = (*built, *columns)
        self.names: tuple[str, ...] = tuple(c.name for c in self.columns)
        self.n_obstacles = len(self.columns)
        self._motion = _motion_bounds(robot, base)
        self.robot_geometry = self._motion.robot_geometry
        self._scale = np.ones(self.n_obstacles)
        self._offset = np.zeros(self.n_obstacles)
        self._views: dict[tuple[bytes, bytes], DistanceModel] = {}  # affine views, one per map
        self._prepare()

    def _prepare(self) -> None:
        """The reach and the hot path's per-column jobs, from the columns, their rates and :meth:`affine` maps."""
        rates = [c.rate * s for c, s in zip(self.columns, self._scale.tolist())]
        self._rate = max(rates, default=1.0)
        self.reach = self._motion.reach if self._rate == 1.0 else self._rate * self._motion.reach
        # columns that only some joints move (a self pair: the joints between its links), and their reach rows
        masks: list[Any] = [getattr(c, "joint_mask", None) for c in self.columns]
        self.masked: list[int] = [o for o, m in enumerate(masks) if m is not None]
        self.masked_reach: Any = np.array([self.reach * masks[o] for o in self.masked]) if self.masked else None
        # per column, the factor of the reach in its own rate bound: its rate over the largest, on its joints
        weights = np.ones((self.n_obstacles, self.model.nv))
        for o, rate in enumerate(rates):
            if masks[o] is not None:
                weights[o] = masks[o]
            if rate != self._rate:
                weights[o] *= rate / self._rate
        self.column_weights: np.ndarray = weights
        self.column_speed: np.ndarray = np.array([float(getattr(c, "speed", 0.0)) for c in self.columns])
        # the hot path: a pair column's Pinocchio objects inline (one call less per column), others through theirs
        self._jobs: list[tuple[Any, Any, Any, float, float, float]] = [
            (c.gmodel, c.gdata, c.results, c.fixed_distance, s, b) if type(c) is PairColumn
            else (None, c.distances_at, True, math.inf, s, b) if is_timed(c)
            else (None, c.distances, None, math.inf, s, b)
            for c, s, b in zip(self.columns, self._scale.tolist(), self._offset.tolist())]
        # the columns one query per configuration gives at once (a robot's self pairs, :class:`SelfBlock`)
        blocks = [getattr(c, "block", None) for c in self.columns]
        self.block_columns: list[int] = [o for o, b in enumerate(blocks) if b is not None]
        self._block: Any = blocks[self.block_columns[0]] if self.block_columns else None
        if any(blocks[o] is not self._block for o in self.block_columns):
            self.block_columns, self._block = [], None  # (columns of several robots' blocks: one at a time)
        if self._block is not None:
            self._block_index = [c.block_index for c in (self.columns[o] for o in self.block_columns)]  # type: ignore[attr-defined]
            self._block_scale = self._scale[self.block_columns]
            self._block_offset = self._offset[self.block_columns]
        self._moving = [c for c in self.columns if is_timed(c)]
        self.timed = bool(self._moving)
        self.obstacle_speed = float(self.column_speed.max(initial=0.0))

    def affine(self, scale: np.ndarray, offset: np.ndarray) -> DistanceModel:
        """A view of this model whose column ``o`` reports ``scale[o] · d_o + offset[o]`` (distances, witness
        distances and gradients alike; its rate becomes ``rate · scale``), sharing the columns (and their
        warm-start state: :meth:`reset` resets both).

        The planner maps a robot–robot column with required distance c_self onto its own clearance c by the shift
        ``d + c − c_self``: ``>= c`` exactly when ``d >= c_self``, and (rate 1, see
        :mod:`cfpath.geometry.self_columns`) no faster than an obstacle column, so the reach, the scan, the window
        bounds and the certificate need no per-column rate or clearance.
        Entries with scale 1 and offset 0 report the distance itself, bitwise. The same map twice gives the same view
        (built once: it holds nothing a query changes but the shared columns, which :meth:`reset` resets).
        """
        scale = np.asarray(scale, dtype=float)
        offset = np.asarray(offset, dtype=float)
        key = (scale.tobytes(), offset.tobytes())
        views = self._views
        view = views.get(key)
        if view is None:  # a view is a pure function of this model and the map: built once per map
            view = copy.copy(self)
            view._views = {}
            view._scale = scale.copy()
            view._offset = offset.copy()
            view._prepare()
            if len(views) < 16:
                views[key] = view
        return view

    def reset(self) -> None:
        """Return to exactly the state of a freshly built model (forget every column's warm-start guesses).

        The same queries after ``reset()`` give bitwise the same answers as on a new model. It computes nothing: it
        copies back what each column saved when it was built (about 1–3 µs per column).
        """
        for column in self.columns:
            column.reset()
        if self._block is not None:
            self._block.reset()

    def reach_within(self, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """A per-joint reach bound (as :attr:`reach`) valid for every configuration in the box ``[lower, upper]``
        ``(nq,)`` [rad], usually much tighter than the configuration-independent one for real arms.

        See :meth:`cfpath.geometry.motion.MotionBounds.reach_within`.
        """
        reach = self._motion.reach_within(lower, upper)
        return reach if self._rate == 1.0 else self._rate * reach

    def fill(self, qs: np.ndarray, out: np.ndarray, need: np.ndarray | None = None,
             t: np.ndarray | None = None) -> None:
        """Write column ``o``'s distance at ``qs[k]`` into ``out[k, o]`` [m] wherever ``need[k, o]`` (everywhere when
        ``need`` is None); the other entries of ``out`` are left as they are (hot path).

        Args:
            qs: Configurations ``(n, nq)`` [rad].
            out: ``(n, n_obstacles)`` [m], written in place.
            need: ``(n, n_obstacles)`` bool, or None.
            t: The times of the configurations ``(n,)`` [s] (the moving obstacles' clock): required if the model
                has a moving obstacle (:attr:`timed`), ignored otherwise.
        """
        column = self.distance_column
        if need is None or need.all():
            for o in range(self.n_obstacles):  # a column at a time: one comprehension, no call per row
                out[:, o] = column(qs, o, t)
            return
        for o in need.any(axis=0).nonzero()[0].tolist():
            rows = need[:, o].nonzero()[0]
            out[rows, o] = column(qs[rows], o, None if t is None else t[rows])

    def fill_block(self, qs: np.ndarray, out: np.ndarray) -> None:
        """Write every column of :attr:`block_columns` at ``qs`` ``(n, nq)`` [rad] into ``out[:, block_columns]``
        ``(n, n_obstacles)`` [m], one query per configuration for all of them (the robot's self pairs:
        :class:`~cfpath.geometry.self_columns.SelfBlock`); nothing if there are none."""
        if self._block is None or not len(qs):
            return
        d = self._block.distances(self.model, self.data, qs)[:, self._block_index]
        out[:, self.block_columns] = d * self._block_scale + self._block_offset

    def distance_column(self, qs: np.ndarray, o: int, t: np.ndarray | None = None) -> np.ndarray:
        """Column ``o``'s minimum signed distance at each configuration of ``qs`` ``(n, nq)`` → ``(n,)`` [m]; ``t``
        ``(n,)`` [s]: their times, required for a moving obstacle's column (ignored by the others)."""
        model, data = self.model, self.data
        gmodel, gdata, results, floor, scale, offset = self._jobs[o]
        if gmodel is None:  # not a PairColumn: gdata is its distances method (its distances_at if timed)
            if results is None:
                d = gdata(model, data, qs)
            elif t is None:
                raise ValueError(f"column {self.names[o]!r} is a moving obstacle: its distances need the times t")
            else:
                d = gdata(model, data, qs, t)
        else:  # PairColumn.distances, inlined
            compute = pin.computeDistances
            d = np.array([results[compute(model, data, gmodel, gdata, q)].min_distance for q in qs])
            np.minimum(d, floor, out=d)
        if scale != 1.0 or offset != 0.0:
            d = scale * d + offset
        return d

    def distances(self, q: np.ndarray, t: float | None = None) -> np.ndarray:
        """Every column's minimum signed distance at ``q`` ``(nq,)`` → ``(n_obstacles,)`` [m], the moving obstacles
        at time ``t`` [s] (default 0)."""
        out = np.empty((1, self.n_obstacles))
        self.fill(q[None, :], out, None, np.array([0.0 if t is None else float(t)]) if self.timed else None)
        return out[0]

    def at(self, t: float | None) -> None:
        """Put every moving obstacle where it is at time ``t`` [s] (None: 0) for the untimed column queries."""
        for column in self._moving:
            column.at(0.0 if t is None else t)

    def near_pairs(self, q: np.ndarray, o: int, band: float, also: frozenset[int] = frozenset(),
                   t: float | None = None) -> list[tuple[int, float, np.ndarray]]:
        """Pair index, distance [m] and ∂d/∂q ``(nv,)`` [m/rad] of every pair of column ``o`` within ``band`` [m]
        of its closest one, and of the pairs ``also`` (in a robot–obstacle column, pair p is robot geometry p).

        The distance of a column is a minimum over pairs, so it has kinks where the closest pair changes; an
        optimiser that sees all the near ones at once (and those that were near at its previous iterates,
        ``also``) does not oscillate between them. ``t`` [s]: the moving obstacles' time (default 0).
        """
        self.at(t)
        model, data = self.model, self.data
        column = self.columns[o]
        column.compute(model, data, q)
        pin.computeJointJacobians(model, data, q)
        results = column.results
        d = [r.min_distance for r in results]
        scale, offset = float(self._scale[o]), float(self._offset[o])
        if scale != 1.0 or offset != 0.0:
            d = [scale * x + offset for x in d]
        near = min(d) + band
        joints = column.joints
        pairs = [(p, d[p], self._gradient(results[p], joints(p))) for p in range(len(d)) if d[p] <= near or p in also]
        return pairs if scale == 1.0 else [(p, x, scale * g) for p, x, g in pairs]

    @staticmethod
    def witness(result) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Witness points of a Coal ``DistanceResult`` on its first and second geometry ``(3,)`` [m] (base frame),
        and the unit normal from the first towards the second.

        From the witness points (Coal's ``normal`` is unreliable for some pairs), falling back on ``normal`` only
        when the points coincide.
        """
        p1, p2 = np.array(result.getNearestPoint1()), np.array(result.getNearestPoint2())
        gap = p2 - p1
        norm = math.sqrt(float(gap @ gap))
        if norm > 1e-9:
            normal = gap / norm if result.min_distance >= 0.0 else -gap / norm
        else:
            normal = np.array(result.normal, dtype=float)
        return p1, p2, normal

    def _away_rate(self, joint: int, point: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """−nᵀ (J_lin − [r]ₓ J_ang): ∂(n · (c − p))/∂q for a fixed c and the ``point`` p moving with ``joint``
        (``(nv,)`` [m/rad]; needs ``computeJointJacobians``)."""
        model, data = self.model, self.data
        J = pin.getJointJacobian(model, data, joint, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        rx, ry, rz = (point - data.oMi[joint].translation).tolist()
        nx, ny, nz = normal.tolist()
        # −nᵀ (J_lin − [r]ₓ J_ang), with nᵀ [r]ₓ = (n × r)ᵀ
        return np.array([ny * rz - nz * ry, nz * rx - nx * rz, nx * ry - ny * rx]) @ J[3:] - normal @ J[:3]

    def _gradient(self, result, joints: tuple[int, int]) -> np.ndarray:
        """∂d/∂q ``(nv,)`` [m/rad] of a pair, d = n · (p₂ − p₁) at its witness points p₁ (first geometry, moving
        with ``joints[0]``) and p₂ (second, ``joints[1]``; 0: fixed)."""
        first, second = joints
        if first == 0 and second == 0:
            return np.zeros(self.model.nv)
        p1, p2, normal = self.witness(result)
        if second == 0:  # robot–fixed obstacle
            return self._away_rate(first, p1, normal)
        if first == 0:
            return -self._away_rate(second, p2, normal)
        return self._away_rate(first, p1, normal) - self._away_rate(second, p2, normal)

    def closest(self, q: np.ndarray, names: Sequence[str] | None = None, gradient: bool = True,
                t: float | None = None) -> list[ObstacleDistance]:
        """Per column: distance, closest robot geometry, witness points, normal and (optionally) ∂d/∂q.

        Args:
            q: Configuration ``(nq,)`` [rad].
            names: Names to report the columns by (default :attr:`names`).
            gradient: Whether to compute ∂d/∂q.
            t: The moving obstacles' time [s] (default 0).
        """
        self.at(t)
        model, data = self.model, self.data
        names = self.names if names is None else names
        if gradient:
            pin.computeJointJacobians(model, data, q)
        return [self._closest_of(o, q, names[o], gradient) for o in range(self.n_obstacles)]

    def column_closest(self, q: np.ndarray, o: int, gradient: bool = True, t: float | None = None) -> ObstacleDistance:
        """:meth:`closest` of column ``o`` alone."""
        self.at(t)
        if gradient:
            pin.computeJointJacobians(self.model, self.data, q)
        return self._closest_of(o, q, self.names[o], gradient)

    def _closest_of(self, o: int, q: np.ndarray, name: str, gradient: bool) -> ObstacleDistance:
        model = self.model
        column = self.columns[o]
        p = column.compute(model, self.data, q)
        res = column.results[p]
        p1, p2, normal = self.witness(res)
        go = column.geometry(p)
        grad = self._gradient(res, column.joints(p)) if gradient else None
        frame = go.parentFrame if go.parentFrame < len(model.frames) else None
        link = model.frames[frame].name if frame is not None else model.names[go.parentJoint]
        distance = float(res.min_distance)
        scale, offset = float(self._scale[o]), float(self._offset[o])
        if scale != 1.0 or offset != 0.0:
            distance = scale * distance + offset
            grad = None if grad is None else scale * grad
        return ObstacleDistance(name, distance, link, p1, p2, normal, grad, go.name)

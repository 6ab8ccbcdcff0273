"""The constraint column of a moving obstacle: every robot geometry against one obstacle that moves along a known
:class:`~cfpath.geometry.moving.Motion` (:mod:`cfpath.geometry.moving`), queried at the sample times.
"""

from __future__ import annotations

import dataclasses
import math

import coal
import numpy as np
import pinocchio as pin

from .columns import PairColumn, _copy_requests

__all__ = ["MovingColumn", "shape_radius"]


def shape_radius(shape: coal.CollisionGeometry) -> float:
    """The largest distance of a point of ``shape`` from its frame's origin (a bound, from its local AABB) [m]."""
    shape.computeLocalAABB()
    return float(np.linalg.norm(np.array(shape.aabb_center))) + float(shape.aabb_radius)


class MovingColumn(PairColumn):
    """Every robot geometry (but the allowed links', ``skip``) against one obstacle that moves along a known
    :class:`~cfpath.geometry.moving.Motion`.

    Its distances need the times: :meth:`distances_at`. Without a time (:meth:`compute`, :meth:`distances`) the
    obstacle stands where the last timed query (or :meth:`at`) put it; :meth:`reset` puts it back at t = 0.
    :meth:`repose` gives it another pose and motion of the same body (a replanner's next prediction) without
    building it again.

    Attributes:
        speed: A bound on the speed of every point of the obstacle [m/s] (added to the robot's by the certificate).
    """

    timed = True

    def __init__(self, name: str, robot_geometry: pin.GeometryModel, obstacle, model: pin.Model,
                 data: pin.Data, skip: frozenset[int] = frozenset()) -> None:
        gmodel = robot_geometry.copy()
        n_robot = len(gmodel.geometryObjects)
        shape = obstacle.shape()
        self._base = obstacle.placement()
        self._motion = obstacle.motion
        self._oid = gmodel.addGeometryObject(pin.GeometryObject(f"obstacle/{name}", 0, 0,
                                                                self._motion.placement(self._base, 0.0), shape))
        self._object = gmodel.geometryObjects[self._oid]
        # the allowed links' geometries are left out, as in a still obstacle's column (all of them, if every one is)
        pairs = [(k, self._oid) for k in range(n_robot) if k not in skip] or [(k, self._oid) for k in range(n_robot)]
        super().__init__(name, "obstacle", gmodel, pairs, model, data, rate=1.0)
        self._obstacle = obstacle
        # what construction did before it saved the fresh state (see :meth:`repose`): a Pinocchio data never
        # queried has the requests and functors a new one starts from, and PairColumn queried every pair once at the
        # neutral configuration if some pairs are fixed to the base
        pristine = gmodel.createData()
        self._pristine = (_copy_requests(pristine.distanceRequests),
                          type(pristine.distance_functors)(pristine.distance_functors))
        self._neutral_query = self.fixed_pair is not None
        # robot geometries fixed to the base are not fixed relative to a moving obstacle: keep their pairs active
        if self.fixed_pair is not None:
            for p, (a, b) in enumerate(self._joints):
                if a == 0 and b == 0:
                    self.gdata.activateCollisionPair(p)
            self.fixed_pair, self.fixed_distance = None, math.inf
        self._r_max = shape_radius(shape)
        self.speed = self._motion.speed_bound(self._r_max)
        self._time: float | None = 0.0
        # the hot path moves the obstacle by writing its centre into the geometry model's placement in place
        # (Pinocchio hands out its translation as a writable view): checked here, else it builds poses
        view = self._object.placement.translation
        before = np.array(view)
        view[:] = before + 1.0
        self._in_place = bool(np.array_equal(self._object.placement.translation, before + 1.0))
        self._object.placement = self._motion.placement(self._base, 0.0)

    def same_body(self, obstacle) -> bool:
        """Whether ``obstacle`` is this column's body (kind, name and every field but the centre, the orientation
        and the motion equal, bitwise) with a motion: then :meth:`repose` can take it."""
        if getattr(obstacle, "motion", None) is None or type(obstacle) is not type(self._obstacle):
            return False
        for f in dataclasses.fields(obstacle):
            if f.name in ("center", "motion", "rpy") or not f.compare:
                continue
            x, y = getattr(obstacle, f.name), getattr(self._obstacle, f.name)
            if not (np.array_equal(x, y) if isinstance(x, np.ndarray) or isinstance(y, np.ndarray) else x == y):
                return False
        return True

    def repose(self, obstacle, model: pin.Model, data: pin.Data) -> None:
        """Take ``obstacle``'s pose and motion (the same body, :meth:`same_body`): the column is then in the state a
        column built for ``obstacle`` would be in (its speed bound, the obstacle at t = 0, and the fresh
        warm-start state :meth:`reset` restores, made as construction makes it), so its queries after a
        :meth:`reset` give bitwise the answers of a new column. ``model``, ``data``: the robot's (as built).

        Raises:
            ValueError: ``obstacle`` is another body or has no motion.
        """
        if not self.same_body(obstacle):
            raise ValueError(f"column {self.name!r}: cannot repose onto {obstacle!r}: another body (kind, name, "
                             "shape) or no motion")
        self._obstacle = obstacle
        self._base = obstacle.placement()
        self._motion = obstacle.motion
        self.speed = self._motion.speed_bound(self._r_max)
        self._object.placement = self._motion.placement(self._base, 0.0)
        self._time = 0.0
        gdata = self.gdata
        gdata.distanceRequests, gdata.distance_functors = self._pristine  # assigned by value: they stay pristine
        if self._neutral_query:
            pin.computeDistances(model, data, self.gmodel, gdata, pin.neutral(model))
        self._fresh_requests = _copy_requests(gdata.distanceRequests)
        self._fresh_functors = type(gdata.distance_functors)(gdata.distance_functors)

    def at(self, t: float) -> None:
        """Put the obstacle where it is at time ``t`` [s] (for the untimed queries that follow)."""
        t = float(t)
        if t != self._time:
            self._object.placement = self._motion.placement(self._base, t)
            self._time = t

    def distances_at(self, model: pin.Model, data: pin.Data, qs: np.ndarray, ts: np.ndarray) -> np.ndarray:
        """The column's distance at each configuration ``qs[k]`` ``(n, nq)`` with the obstacle at time ``ts[k]``
        ``(n,)`` [s] → ``(n,)`` [m]."""
        gmodel, gdata, results, obj = self.gmodel, self.gdata, self._results, self._object
        compute = pin.computeDistances
        ts = np.asarray(ts, dtype=float)
        out = np.empty(len(qs))
        translations = getattr(self._motion, "translations", None) if self._in_place else None
        centres = None if translations is None else translations(self._base, ts)
        if centres is not None:  # the orientation stays the base one: write the centres in place (~5x cheaper)
            view = obj.placement.translation
            for k, (q, c) in enumerate(zip(qs, centres)):
                view[:] = c
                out[k] = results[compute(model, data, gmodel, gdata, q)].min_distance
            if len(ts):
                self._time = float(ts[-1])
            return out
        placements = getattr(self._motion, "placements", None)
        poses = placements(self._base, ts) if placements is not None else \
            [self._motion.placement(self._base, t) for t in ts.tolist()]
        for k, (q, pose) in enumerate(zip(qs, poses)):
            obj.placement = pose
            out[k] = results[compute(model, data, gmodel, gdata, q)].min_distance
        if len(ts):
            self._time = float(ts[-1])
        return out

    def reset(self) -> None:
        """See :meth:`PairColumn.reset`; also puts the obstacle back at t = 0."""
        super().reset()
        self.at(0.0)

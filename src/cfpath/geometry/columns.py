"""Constraint columns: the minimum signed distance over one set of geometry pairs, one column per constraint.

A :class:`~cfpath.geometry.distance.DistanceModel` is a list of columns; the planner and the certificate see only
columns (``n_obstacles`` of them, column ``o`` at index ``o``), never what is behind one. Today each obstacle of a
scene is a column (:meth:`PairColumn.robot_obstacle`: every robot geometry against that obstacle).

How a new kind plugs in:

* **Robot–robot (self-collision)**: a :class:`PairColumn` over the robot's collision model with the pairs to check
  (e.g. all pairs minus an SRDF's disabled ones), ``kind="self"``, passed to the ``DistanceModel`` with
  ``columns=``; :mod:`cfpath.geometry.self_columns` builds one per link pair, with ``rate=1`` (the distance of two
  links changes only through the joints between them, each counted once: see that module). :class:`PairColumn`
  handles pairs of two moving geometries (gradients use both Jacobians); its default rate stays the safe 2.
* **Moving obstacles**: :class:`~cfpath.geometry.moving_column.MovingColumn` (a :class:`PairColumn` with
  ``timed = True`` and a ``speed`` bound [m/s]): ``DistanceModel.fill`` passes it the sample times, and the certificate
  adds its ``speed`` to the robot's speed bound (a ``rate`` multiplies the robot's; an obstacle's speed adds).
* **Anything else** (analytic fields, …): an object with the attributes and methods of :class:`Column`.

Hidden state: Pinocchio turns Coal's GJK warm start on (``enable_cached_gjk_guess``) for every pair, so each query
starts from the previous query's result stored in the ``GeometryData``. :meth:`PairColumn.reset` restores the state
the column had when it was built, so that the same queries after a reset give bitwise the same answers.

Coal 3.0.3 also keeps one process-wide value: its box support function's ``inflate`` factor (1 + 1e-10 or 1; a
function-local ``static const`` in the released sources, made non-static upstream since) is set by the *first* box
support query of the process, from whether that query's direction had a zero component, and shifts every later box
distance by ~1e-11 m (measured: one rotated cylinder–box query anywhere before a plan changed its low bits). This module makes that first
query itself, on import, with an axis-aligned direction (:func:`_pin_box_support`), so the value no longer depends
on what ran before a plan; it cannot help if Coal computed a box distance before cfpath was imported.
"""

from __future__ import annotations

import math
from typing import Protocol, TypeGuard

import coal
import numpy as np
import pinocchio as pin

__all__ = ["Column", "PairColumn", "TimedColumn", "is_timed"]


class Column(Protocol):
    """What a :class:`~cfpath.geometry.distance.DistanceModel` needs from a constraint column.

    Attributes:
        name: The column's name (an obstacle's name for robot–obstacle columns).
        kind: ``"obstacle"`` (robot–fixed obstacle) or ``"self"`` (robot–robot); new kinds add names.
        rate: The column's distance changes at most ``rate · Σ_j reach_j |q̇_j|`` [m/s] (``reach`` of the robot's
            :class:`~cfpath.geometry.motion.MotionBounds`): 1 when one side is fixed, 2 when both sides move.
    """

    name: str
    kind: str
    rate: float

    def distances(self, model: pin.Model, data: pin.Data, qs: np.ndarray) -> np.ndarray:
        """The column's minimum signed distance at each configuration of ``qs`` ``(n, nq)`` → ``(n,)`` [m]."""
        ...

    def compute(self, model: pin.Model, data: pin.Data, q: np.ndarray) -> int:
        """Every pair's distance at ``q`` (readable in :attr:`results`); returns the closest pair's index."""
        ...

    @property
    def results(self) -> list:
        """Per pair, the Coal ``DistanceResult`` of the last :meth:`compute` (witness points in the base frame)."""
        ...

    def joints(self, p: int) -> tuple[int, int]:
        """The parent joints of pair ``p``'s two geometries (0: fixed to the base)."""
        ...

    def geometry(self, p: int) -> pin.GeometryObject:
        """Pair ``p``'s first geometry (the robot's; the closest-link report names it)."""
        ...

    def reset(self) -> None:
        """Return to the state the column had when it was built (no warm start from earlier queries)."""
        ...


class TimedColumn(Column, Protocol):
    """A column whose geometry moves in time (a moving obstacle: :class:`~cfpath.geometry.moving_column.MovingColumn`).

    Attributes:
        timed: True.
        speed: A bound on how fast its geometry moves [m/s] (the certificate adds it to the robot's speed bound).
    """

    timed: bool
    speed: float

    def distances_at(self, model: pin.Model, data: pin.Data, qs: np.ndarray, t: np.ndarray) -> np.ndarray:
        """The distance at each configuration of ``qs`` ``(n, nq)`` with the geometry where it is at ``t`` ``(n,)``."""
        ...

    def at(self, t: float) -> None:
        """Put the geometry where it is at time ``t`` [s] for the untimed queries (``distances``, ``compute``)."""
        ...


def is_timed(column: Column) -> TypeGuard[TimedColumn]:
    """Whether ``column`` moves in time (it then has :class:`TimedColumn`'s attributes)."""
    return bool(getattr(column, "timed", False))


class PairColumn:
    """The minimum signed distance over a set of pairs of a Pinocchio ``GeometryModel`` (Coal, exact).

    Pairs of two geometries fixed to the base (parent joint 0 on both sides) are computed once, on construction, and
    then deactivated: their distance never changes, so their minimum is a constant floor of the column and their
    results (with witness points) stay readable for every later query.

    Args:
        name: Column name.
        kind: Column kind (see :class:`Column`).
        geometry: The geometry model; the column owns it (pass a copy) and creates its data.
        pairs: The pairs ``(first, second)`` of geometry indices; pair ``p`` is ``pairs[p]``.
        model: The robot's kinematic model.
        data: A data of ``model`` used for the one-off computation of the fixed pairs.
        rate: See :class:`Column` (default: 1 if every pair has a fixed side, else 2).
    """

    def __init__(self, name: str, kind: str, geometry: pin.GeometryModel, pairs: list[tuple[int, int]],
                 model: pin.Model, data: pin.Data, rate: float | None = None) -> None:
        self.name, self.kind = name, kind
        self.gmodel = geometry
        for first, second in pairs:
            geometry.addCollisionPair(pin.CollisionPair(first, second))
        parent = [go.parentJoint for go in geometry.geometryObjects]
        self._joints = [(parent[a], parent[b]) for a, b in pairs]
        self.rate = float(rate) if rate is not None else (1.0 if all(0 in j for j in self._joints) else 2.0)
        self.gdata = geometry.createData()
        self._results = [self.gdata.distanceResults[p] for p in range(len(pairs))]
        fixed = [p for p, (a, b) in enumerate(self._joints) if a == 0 and b == 0]
        moving = len(fixed) < len(pairs)
        self.fixed_pair: int | None = None
        self.fixed_distance = math.inf
        if fixed and moving:  # the fixed pairs once, then out of the hot path
            pin.computeDistances(model, data, geometry, self.gdata, pin.neutral(model))
            self.fixed_pair = min(fixed, key=lambda p: self._results[p].min_distance)
            self.fixed_distance = float(self._results[self.fixed_pair].min_distance)
            for p in fixed:
                self.gdata.deactivateCollisionPair(p)
        # what a query leaves behind for the next one: Coal's warm-start guesses (the requests, which Pinocchio
        # builds with enable_cached_gjk_guess) and the GJK solvers in the distance functors (which copy them in)
        self._fresh_requests = _copy_requests(self.gdata.distanceRequests)
        self._fresh_functors = type(self.gdata.distance_functors)(self.gdata.distance_functors)

    @classmethod
    def robot_obstacle(cls, name: str, robot_geometry: pin.GeometryModel, placement: pin.SE3,
                       shape: coal.CollisionGeometry, model: pin.Model, data: pin.Data,
                       skip: frozenset[int] = frozenset()) -> PairColumn:
        """Every robot geometry (pair p: robot geometry p, without ``skip``) against one obstacle fixed in the base
        frame.

        Args:
            name: The obstacle's name.
            robot_geometry: The robot's collision geometries, without pairs (copied here).
            placement: The obstacle's pose in the base frame.
            shape: Its Coal geometry.
            model: The robot's kinematic model.
            data: A data of ``model``.
            skip: Robot geometries not paired with the obstacle (allowed contacts; see :mod:`cfpath.geometry.cell`).
        """
        gmodel = robot_geometry.copy()
        n_robot = len(gmodel.geometryObjects)
        oid = gmodel.addGeometryObject(pin.GeometryObject(f"obstacle/{name}", 0, 0, placement, shape))
        pairs = [(k, oid) for k in range(n_robot) if k not in skip] or [(k, oid) for k in range(n_robot)]
        return cls(name, "obstacle", gmodel, pairs, model, data, rate=1.0)

    @property
    def results(self) -> list:
        """See :attr:`Column.results` (the fixed pairs keep their construction-time results)."""
        return self._results

    @property
    def n_pairs(self) -> int:
        """Number of pairs."""
        return len(self._results)

    def distances(self, model: pin.Model, data: pin.Data, qs: np.ndarray) -> np.ndarray:
        """See :meth:`Column.distances` (hot path: one Pinocchio call and one result read per configuration)."""
        gmodel, gdata, results = self.gmodel, self.gdata, self._results
        compute = pin.computeDistances
        d = np.array([results[compute(model, data, gmodel, gdata, q)].min_distance for q in qs])
        return np.minimum(d, self.fixed_distance, out=d)

    def compute(self, model: pin.Model, data: pin.Data, q: np.ndarray) -> int:
        """See :meth:`Column.compute` (the fixed floor's pair when it is the closest)."""
        p = pin.computeDistances(model, data, self.gmodel, self.gdata, q)
        if self.fixed_pair is not None and self.fixed_distance < self._results[p].min_distance:
            return self.fixed_pair
        return p

    def joints(self, p: int) -> tuple[int, int]:
        """See :meth:`Column.joints`."""
        return self._joints[p]

    def geometry(self, p: int) -> pin.GeometryObject:
        """See :meth:`Column.geometry`."""
        return self.gmodel.geometryObjects[self.gmodel.collisionPairs[p].first]

    def reset(self) -> None:
        """See :meth:`Column.reset`: restores the requests and the functors saved on construction.

        The rest of the ``GeometryData`` needs nothing: every query rewrites the placements before it uses them and
        clears each active pair's result before it writes it; the fixed pairs' results are never recomputed.
        """
        self.gdata.distanceRequests = self._fresh_requests  # assigned by value: the saved copies stay fresh
        self.gdata.distance_functors = self._fresh_functors


def _pin_box_support() -> None:
    """Make the process's first GJK box support query, along +x (see the module docstring): a cylinder beside an
    axis-aligned box, the start direction of GJK (1, 0, 0) has zero components."""
    coal.distance(coal.Cylinder(0.1, 0.2), coal.Transform3s(), coal.Box(0.2, 0.2, 0.2),
                  coal.Transform3s(np.eye(3), np.array([1.0, 0.0, 0.0])), coal.DistanceRequest(), coal.DistanceResult())


_pin_box_support()


def _copy_requests(requests) -> coal.StdVec_DistanceRequest:
    copy = coal.StdVec_DistanceRequest()
    copy.extend([requests[i] for i in range(len(requests))])
    return copy

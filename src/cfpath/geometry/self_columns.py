"""Robot–robot (self-collision) columns: one :class:`~cfpath.geometry.columns.PairColumn` per link pair of
``robot.self_collision_pairs``, and the map that lets the planner keep its own clearance for them.

One column per link pair (rather than one for all pairs): the planner's windows serve columns by index, so the
optimiser gets each pair's own gradient n·(J₁ − J₂) and, above all, the lazy evaluation of the scan, the window grid
and the certificate (``DistanceModel.fill(need=...)`` with the reach bound) skips every pair whose distance is far
above its clearance at nearby samples, as it does for far obstacles: only the few pairs that come near are queried.
Column names are ``"link_a/link_b"``, kind ``"self"``.

Rate 1, not 2: a distance between two links is invariant under a rigid motion of both, so it changes only through
the joints on the kinematic path between them, and at most as fast as the points of one link move relative to the
other's frame. For a joint j on that path, every point it moves (on the far link, or on the near one for a joint on
the near link's side of a common ancestor) is within ``reach_j`` of its axis, so ``|ḋ| <= Σ_{j on the path}
reach_j |q̇_j| <= Σ_j reach_j |q̇_j|``: the same bound as a robot–obstacle distance (each joint counts once, on
whichever side of the path it lies), also with the box reach of :meth:`MotionBounds.reach_within`. Each column
carries ``joint_mask`` ``(nv,)`` (1 on the joints of that path): the window bounds use ``reach · joint_mask``.

Every column of a robot also carries ``block`` (a :class:`SelfBlock`, shared) and ``block_index``: the block holds
every pair of the robot in one geometry model, so that one query per configuration gives every self column at once
(the planner's end distances and its scan of the nominal need all of them at the same configurations; a query per
column and configuration costs a Python call each). Its distances are the columns' (the same pairs and geometries;
they may differ from a column's own query at ~1e-6 m on GJK pairs, whose warm starts differ).
"""

from __future__ import annotations

import weakref

import numpy as np
import pinocchio as pin

from ..model import Robot
from .columns import PairColumn

__all__ = ["SelfBlock", "planning_map", "self_columns"]


#: per robot, its self columns (built once: they depend on the robot only; the cache does not keep it alive)
_BUILT: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def self_columns(robot: Robot, data: pin.Data) -> list[PairColumn]:
    """One column per self-collision link pair of ``robot`` (empty if it has none).

    The columns are built once per robot and shared by every scene's distance model of that robot (a replan
    builds a new scene every period; the self columns are the same for all of them). They share their warm-start
    state too: :meth:`~cfpath.geometry.distance.DistanceModel.reset` (which :func:`cfpath.plan` calls) restores
    the state they were built with, so a plan does not depend on what any scene queried before it.
    """
    columns = _BUILT.get(robot)
    if columns is None:
        columns = _build(robot, data)
        _BUILT[robot] = columns
    return list(columns)


def _build(robot: Robot, data: pin.Data) -> list[PairColumn]:
    """The columns of :func:`self_columns`, newly built."""
    sc = robot.self_collision
    gm = sc.geometry_model
    base = gm.copy()
    base.removeAllCollisionPairs()
    pairs_of: dict[int, list[tuple[int, int]]] = {}
    for p, k in zip(gm.collisionPairs, sc.pair_of.tolist()):
        pairs_of.setdefault(int(k), []).append((int(p.first), int(p.second)))
    block = SelfBlock(robot, base, pairs_of, data)
    columns = []
    for k, (a, b) in enumerate(sc.pairs):
        # a geometry model of this pair's geometries only: a query places 2–3 geometries, not all of the robot's
        sub = pin.GeometryModel()
        index: dict[int, int] = {}
        for g in sorted({g for pair in pairs_of[k] for g in pair}):
            index[g] = sub.addGeometryObject(base.geometryObjects[g])
        pairs = [(index[first], index[second]) for first, second in pairs_of[k]]
        column = PairColumn(f"{a}/{b}", "self", sub, pairs, robot.model, data, rate=1.0)
        mask = np.zeros(robot.model.nv)
        for p in range(column.n_pairs):
            for j in path_joints(robot.model, *column.joints(p)):
                mask[robot.model.joints[j].idx_v] = 1.0
        column.joint_mask = mask  # type: ignore[attr-defined]
        column.block, column.block_index = block, k  # type: ignore[attr-defined]
        columns.append(column)
    return columns


class SelfBlock:
    """Every self-collision pair of a robot in one :class:`~cfpath.geometry.columns.PairColumn`: one query per
    configuration gives the distance of every self column (see the module docstring).

    Args:
        robot: The robot.
        geometry: Its self-collision geometries without pairs (copied here).
        pairs_of: Per self column ``k``, its pairs of geometry indices.
        data: A data of the robot's model.
    """

    def __init__(self, robot: Robot, geometry: pin.GeometryModel, pairs_of: dict[int, list[tuple[int, int]]],
                 data: pin.Data) -> None:
        pairs = [pair for k in sorted(pairs_of) for pair in pairs_of[k]]
        owner = np.array([k for k in sorted(pairs_of) for _ in pairs_of[k]], dtype=int)
        self.column = PairColumn("self", "self", geometry.copy(), pairs, robot.model, data, rate=1.0)
        self.n_columns = len(pairs_of)
        #: where each column's pairs start in the pair order (sorted by column: ``np.minimum.reduceat``)
        self._starts = np.searchsorted(owner, np.arange(self.n_columns))

    def distances(self, model: pin.Model, data: pin.Data, qs: np.ndarray) -> np.ndarray:
        """Every self column's distance at each configuration of ``qs`` ``(n, nq)`` → ``(n, n_columns)`` [m]
        (one query per configuration)."""
        column = self.column
        gmodel, gdata, results = column.gmodel, column.gdata, column.results
        compute = pin.computeDistances
        pairs = np.empty((len(qs), len(results)))
        for i, q in enumerate(qs):
            compute(model, data, gmodel, gdata, q)
            pairs[i] = [r.min_distance for r in results]  # (the fixed pairs keep their construction-time result)
        return np.minimum.reduceat(pairs, self._starts, axis=1)

    def reset(self) -> None:
        """See :meth:`PairColumn.reset`."""
        self.column.reset()


def path_joints(model: pin.Model, first: int, second: int) -> set[int]:
    """The joints on the kinematic path between joints ``first`` and ``second`` (those that move one relative to
    the other: the ancestors of either, themselves included, that are not ancestors of both)."""
    def chain(j: int) -> set[int]:
        out = set()
        while j > 0:
            out.add(j)
            j = model.parents[j]
        return out
    return chain(first) ^ chain(second)


def planning_map(kinds: tuple[str, ...], clearance: float, self_clearance: float) -> tuple[np.ndarray, np.ndarray]:
    """Scale and offset per column (see :meth:`~cfpath.geometry.distance.DistanceModel.affine`) that map a self
    column's distance d onto ``d + clearance − self_clearance`` (its margin over the self clearance, measured from
    the plan's clearance) and leave the others as they are."""
    is_self = np.array([k == "self" for k in kinds], dtype=bool)
    scale = np.ones(len(kinds))
    offset = np.where(is_self, clearance - self_clearance, 0.0)
    return scale, offset

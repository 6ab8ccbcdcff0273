"""Robot–robot (self-collision) columns: one :class:`~cfpath.geometry.columns.PairColumn` per link pair of
``robot.self_collision_pairs``, and the map that lets the planner keep its own clearance for them.

One column per link pair (rather than one for all pairs): the planner's windows serve columns by index, so the
optimiser gets each pair's own gradient n·(J₁ − J₂) and, above all, the lazy evaluation of the scan, the window grid
and the certificate (``DistanceModel.fill(need=...)`` with the reach bound) skips every pair whose distance is far
above its clearance at nearby samples, as it does for far obstacles: only the few pairs that come near are queried.
Column names are ``"link_a/link_b"``, kind ``"self"``, rate 2 (both witness points move).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..robot import Robot
from .columns import PairColumn

__all__ = ["planning_map", "self_columns"]


def self_columns(robot: Robot, data: pin.Data) -> list[PairColumn]:
    """One column per self-collision link pair of ``robot`` (empty if it has none)."""
    sc = robot.self_collision
    gm = sc.geometry_model
    base = gm.copy()
    base.removeAllCollisionPairs()
    pairs_of: dict[int, list[tuple[int, int]]] = {}
    for p, k in zip(gm.collisionPairs, sc.pair_of.tolist()):
        pairs_of.setdefault(int(k), []).append((int(p.first), int(p.second)))
    return [PairColumn(f"{a}/{b}", "self", base.copy(), pairs_of[k], robot.model, data, rate=2.0)
            for k, (a, b) in enumerate(sc.pairs)]


def planning_map(kinds: tuple[str, ...], clearance: float, self_clearance: float) -> tuple[np.ndarray, np.ndarray]:
    """Scale and offset per column (see :meth:`~cfpath.geometry.distance.DistanceModel.affine`) that map a self
    column's distance d onto ``clearance + (d − self_clearance) / 2`` and leave the others as they are."""
    is_self = np.array([k == "self" for k in kinds], dtype=bool)
    scale = np.where(is_self, 0.5, 1.0)
    offset = np.where(is_self, clearance - 0.5 * self_clearance, 0.0)
    return scale, offset

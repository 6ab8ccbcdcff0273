"""The global route's checks as one Coal collision query per configuration (issue 18).

:class:`MergedValidity` answers what :class:`cfpath.planning.route_checks.Validity` answers — is a configuration
valid, does a straight joint-space motion keep every column at least ``clearance`` away — with the same thresholds
and the same kind of proof, but through **one** Pinocchio/Coal call per configuration over every pair of every
column (the robot–obstacle and the self-collision pairs in one merged ``GeometryModel``, the broad phase culling the
far ones) instead of one Python call per column and configuration. On fresh clutter-30 scenes (seeds 1000–1003,
arm6/UR5/Panda) it proves the same routes (same extensions, same shortcuts) with 4–5× fewer queries than the
per-column checker's evaluations, at about the cost of one column evaluation per query.

* **Levels.** A Coal collision query with a pair's ``security_margin`` set to m says whether that pair is at least m
  apart (no distance is computed). The checker keeps ``LEVELS`` copies of the merged model's data: at level k every
  pair of column o has the margin ``threshold_o + extra_k`` (its column's threshold — clearance + padding, mapped
  back to the pair's own distance for the self pairs — plus :data:`OBSTACLE_EXTRAS` or :data:`SELF_EXTRAS` [k]
  obstacle paddings, + :data:`SAFETY`). Level 0 is the state validity. The self pairs' extras start finer: their
  padding is 10× smaller (1 mm) and routes often pass near self contact; with one ladder for both (self extras = the
  obstacles'), a self pair gave the smallest step of every motion on arm6 clutter-30 scenes (seeds 0–4), which
  took 72k queries against 49k with these.
* **Motions** (q(s) = a + s (b − a)): column o's distance changes by at most ``L_o`` per unit of s (the same bound
  as ``Validity``: the distance model's reach over the segment's box, on the column's joints), so a configuration
  that passes level k keeps every column at least ``clearance`` away on ``[s − ρ_k, s + ρ_k]``, ``ρ_k = min_o
  (threshold_o + extra_ok − clearance) / L_o``. The midpoint is queried first at level 0 (most rejected motions
  fail there); then the uncovered gaps are visited breadth-first, each gap's midpoint at the lowest level whose
  radius covers the gap but at most one above the level of the point that bounded it (distances are continuous),
  then at lower levels until one passes (its interval splits the gap) or level 0 fails (the motion is rejected:
  that configuration is closer than its threshold). An accepted motion therefore keeps every column at least
  ``clearance`` away over its whole continuous length, and every configuration it queried is valid.
* **Pairs** come from the distance model's own columns (the cell rule's skipped pairs stay out); pairs of two
  geometries fixed to the base are constant and stay out of the queries: a column whose fixed floor is below a
  level's margin caps the levels (below level 0 every configuration is invalid; start and goal were then already
  refused by :func:`cfpath.planning.global_route.find_route`).

Only static pair columns (``gmodel``) of kind ``"obstacle"`` or ``"self"`` are supported: :func:`merged_validity`
returns None otherwise (a moving obstacle, another column kind), and the per-column checker is used.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pinocchio as pin

from ..geometry.columns import is_timed

__all__ = ["LEVELS", "OBSTACLE_EXTRAS", "SELF_EXTRAS", "MergedValidity", "merged_validity"]

#: Per level, the extra margin of the robot–obstacle pairs and of the self pairs over their thresholds, in obstacle
#: paddings. Both rise from level to level (so does what a pass proves); level 0 is the validity. The self pairs'
#: first steps are finer: their own padding is 10× smaller, and routes often pass near self contact.
OBSTACLE_EXTRAS = (0.0, 0.0, 0.0, 0.0, 1.0, 3.0, 7.0, 15.0)
SELF_EXTRAS = (0.0, 0.2, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)
LEVELS = len(OBSTACLE_EXTRAS)
#: [m] added to every pair's margin: a pass then proves its margin despite Coal's tolerance (GJK's, ~1e-6 m)
SAFETY = 1e-5


def _merged_pairs(model, columns: list[int]) -> tuple[pin.GeometryModel, list[tuple[int, int, int]], np.ndarray]:
    """The merged geometry model of the moving pairs of ``columns`` (robot–obstacle and self columns of ``model``):
    the geometry model, the pairs ``(first, second, column)``, and per column its fixed floor [m, its own distance]
    (inf if none)."""
    base = model.base_model.copy()
    names = {go.name: k for k, go in enumerate(base.geometryObjects)}
    pairs: list[tuple[int, int, int]] = []
    floors = np.full(len(columns), math.inf)
    for i, o in enumerate(columns):
        column = model.columns[o]
        objects = column.gmodel.geometryObjects
        own: dict[int, int] = {}
        floors[i] = float(getattr(column, "fixed_distance", math.inf))
        for cp in column.gmodel.collisionPairs:
            ga, gb = int(cp.first), int(cp.second)
            if objects[ga].parentJoint == 0 and objects[gb].parentJoint == 0:
                continue  # constant: the column's floor
            index = []
            for g in (ga, gb):
                go = objects[g]
                if go.name in names:  # a robot geometry: the base model's, by name
                    index.append(names[go.name])
                else:  # the obstacle: added once per column, placed in the base frame
                    if g not in own:
                        own[g] = base.addGeometryObject(go)
                    index.append(own[g])
            pairs.append((index[0], index[1], i))
    return base, pairs, floors


class MergedValidity:
    """Configuration and straight-motion validity in one collision query per configuration and level (module
    docstring).

    Same interface as :class:`cfpath.planning.route_checks.Validity` (``state``, ``motion``, ``evaluations``);
    per-call state only (the data copies, a cache of each configuration's known levels).

    Args:
        model: The distance model (self columns mapped, as the route's scene gives it).
        clearance: The clearance every motion keeps [m].
        paddings: Per column of ``model``, its padding [m] (a configuration keeps clearance + padding).
        scale: Per column, the scale of the model's map of its own distance (``d = scale · raw + offset``, see
            :meth:`cfpath.geometry.distance.DistanceModel.affine`); default 1.
        offset: Per column, the map's offset [m]; default 0.
        broadphase: Cull pairs by their margin-inflated boxes (Coal's naive manager), else every pair's narrow phase.

    Attributes:
        evaluations: Collision queries (one configuration, one level, every pair).
    """

    def __init__(self, model, clearance: float, paddings: np.ndarray, scale: np.ndarray | None = None,
                 offset: np.ndarray | None = None, broadphase: bool = True) -> None:
        self.model = model
        self.clearance = c = float(clearance)
        n = int(model.n_obstacles)
        paddings = np.broadcast_to(np.asarray(paddings, dtype=float), (n,))
        scale = np.ones(n) if scale is None else np.asarray(scale, dtype=float)
        offset = np.zeros(n) if offset is None else np.asarray(offset, dtype=float)
        is_self = np.array([col.kind == "self" for col in model.columns], dtype=bool)
        gmodel, pairs, floors = _merged_pairs(model, list(range(n)))
        thresholds = c + paddings
        # the levels' step: the obstacles' padding (the self pairs' if there are no obstacles)
        pad = float(paddings[~is_self].min()) if bool(np.any(~is_self)) else float(paddings.max(initial=0.0))
        extras = pad * np.where(is_self[:, None], np.array(SELF_EXTRAS)[None, :], np.array(OBSTACLE_EXTRAS)[None, :])
        over = thresholds[:, None] + extras - c  # (column, level): what a pass proves over the clearance [m]
        raw = (thresholds[:, None] + extras - offset[:, None]) / scale[:, None] + SAFETY  # its pairs' margin [m]
        usable = [k for k in range(LEVELS) if bool(np.all(floors >= raw[:, k]))]
        self.blocked = not (usable and usable[0] == 0)
        self.levels = 1 if self.blocked else max(k for k in range(len(usable)) if usable[k] == k) + 1
        # the columns' joint masks (all joints for an obstacle, those between its links for a self pair), grouped
        nv = int(model.model.nv)
        masks = np.array([np.ones(nv) if getattr(col, "joint_mask", None) is None else
                          np.asarray(col.joint_mask, dtype=float) for col in model.columns]).reshape(n, nv)
        groups: dict[bytes, list[int]] = {}
        for o in range(n):
            groups.setdefault(masks[o].tobytes(), []).append(o)
        self._masks = np.array([masks[g[0]] for g in groups.values()]).reshape(len(groups), nv)
        #: per mask group and level, the least margin over the clearance its columns keep after a pass [m]
        self._over = np.array([over[g, : self.levels].min(axis=0) for g in groups.values()]
                              ).reshape(len(groups), self.levels)
        for a, b, _ in pairs:
            gmodel.addCollisionPair(pin.CollisionPair(a, b))
        self._kin = model.model
        self._data = model.model.createData()
        self._gmodel = gmodel
        self._pairs = pairs
        self._raw = raw
        self._broadphase = broadphase
        # each level's data and broad-phase manager, built on its first query (a data costs ~5 ms for 500 pairs)
        self._checks: list[tuple[pin.GeometryData, object] | None] = [None] * self.levels
        self.n_pairs = len(pairs)
        self.evaluations = 0
        self._known: dict[bytes, list[int]] = {}  # per configuration: [highest level passed, lowest level failed]

    def _level(self, k: int) -> tuple[pin.GeometryData, object]:
        """Level ``k``'s geometry data (every pair's margin set) and its broad-phase manager (None without)."""
        gdata = self._gmodel.createData()
        margins = self._raw[:, k].tolist()
        for request, (_, _, o) in zip(gdata.collisionRequests, self._pairs):
            request.security_margin = margins[o]
        manager = pin.BroadPhaseManager_NaiveCollisionManager(self._kin, self._gmodel, gdata) if self._broadphase \
            else None
        return gdata, manager

    def _passes(self, q: np.ndarray, k: int) -> bool:
        """Whether ``q`` passes level ``k`` (every pair at least its level-k margin apart); cached per
        configuration as the levels known to pass and to fail."""
        key = q.tobytes()
        known = self._known.get(key)
        if known is None:
            known = self._known[key] = [-1, self.levels]
        if k <= known[0]:
            return True
        if k >= known[1]:
            return False
        check = self._checks[k]
        if check is None:
            check = self._checks[k] = self._level(k)
        gdata, manager = check
        self.evaluations += 1
        if manager is not None:
            hit = pin.computeCollisions(self._kin, self._data, manager, q, True)
        else:
            hit = pin.computeCollisions(self._kin, self._data, self._gmodel, gdata, q, True)
        known[1 if hit else 0] = k
        return not hit

    def state(self, q: np.ndarray) -> bool:
        """Every column at least its clearance + padding away."""
        if self.blocked:
            return False
        return self.n_pairs == 0 or self._passes(np.ascontiguousarray(q, dtype=float), 0)

    def motion(self, a: np.ndarray, b: np.ndarray) -> bool:
        """The straight segment a → b keeps every column at least ``clearance`` away (and ``a``, ``b`` are valid)."""
        if self.blocked:
            return False
        if self.n_pairs == 0:
            return True
        a = np.ascontiguousarray(a, dtype=float)
        b = np.ascontiguousarray(b, dtype=float)
        if not (self._passes(b, 0) and self._passes(a, 0)):
            return False
        delta = b - a
        if not self._passes(a + 0.5 * delta, 0):  # most rejected motions fail in the middle: before the reach
            return False
        reach = np.asarray(self.model.reach_within(np.minimum(a, b), np.maximum(a, b)), dtype=float)
        rates = self._masks @ (reach * np.abs(delta))
        moving = rates > 0.0
        if not np.any(moving):
            return True
        # what a pass at each level covers on both sides (in s): the least over the columns
        radius = (self._over[moving] / rates[moving][:, None]).min(axis=0).tolist()
        k_a, k_b = self._known[a.tobytes()][0], self._known[b.tobytes()][0]
        lo, hi = radius[k_a], 1.0 - radius[k_b]
        # the open gaps (start, end, the highest level passed at either of the points that bound it)
        gaps = deque([(lo, hi, max(k_a, k_b))]) if lo < hi else deque()
        top = self.levels - 1
        while gaps:
            lo, hi, near = gaps.popleft()
            x = 0.5 * (lo + hi)
            half = 0.5 * (hi - lo)
            # the lowest level that covers the gap, but at most one above its neighbours' (distances are continuous:
            # a level far above theirs would likely fail)
            k = 0
            while k < top and k <= near and radius[k] < half:
                k += 1
            q = a + x * delta
            while not self._passes(q, k):
                if k == 0:
                    return False
                k -= 1
            r = radius[k]
            if x - r > lo:
                gaps.append((lo, x - r, k))
            if x + r < hi:
                gaps.append((x + r, hi, k))
        return True


def merged_validity(model, clearance: float, paddings: np.ndarray, scale: np.ndarray | None = None,
                    offset: np.ndarray | None = None, broadphase: bool = True) -> MergedValidity | None:
    """A :class:`MergedValidity` on ``model`` (arguments as the class's), or None if a column is neither a static
    robot–obstacle pair column nor a self column."""
    for column in model.columns:
        if is_timed(column) or not hasattr(column, "gmodel") or column.kind not in ("obstacle", "self"):
            return None
    return MergedValidity(model, clearance, paddings, scale, offset, broadphase)

"""The peers' state validity: cfpath's own constraints, as one Pinocchio collision query per configuration.

:class:`ValidityChecker` answers "may the robot be at q?" with exactly the pairs and distances ``cfpath.plan``
certifies (issue 13: the OMPL comparison runs "on the same scenes and validity model"):

* **Obstacle pairs**, taken from the scene's own distance model (:meth:`cfpath.Scene.distance_model`): every robot
  geometry against every obstacle *except* the pairs cfpath's cell rule leaves out (``Scene(allowed=...)``, and
  world-fixed robot geometry resting on a static obstacle, see :mod:`cfpath.geometry.cell`), each padded by the
  clearance d0.
* **Self-collision pairs** (``robot.self_collision_pairs``, the geometry pairs of cfpath's ``"self"`` columns), each
  padded by ``self_clearance`` (cfpath.plan's default 5 mm; ``None``: not checked, as ``plan(self_clearance=None)``).

q is valid iff every pair's distance exceeds its padding, i.e. no pair collides under Coal's ``security_margin``
(the padding, per pair; exact for any shape): one ``pin.computeCollisions`` call on a geometry model that holds
exactly those pairs, stopping at the first collision. By default through Pinocchio's broad-phase manager on Coal's
``NaiveCollisionManager``: every object's AABB, inflated by half the largest margin of its pairs, is tested against
every other's and only the pairs whose inflated boxes overlap get GJK (a disjoint pair of inflated boxes is farther
apart than its margin, so nothing is missed). That costs 5–30 µs per state here against 8–50 µs for every pair's
GJK (hull–hull self pairs cost ~1.2 µs each; the UR5 has 16, the Panda 44). Coal's ``SaPCollisionManager`` and
``DynamicAABBTreeArrayCollisionManager`` missed collisions in a comparison here (coal 3.0.3); the naive one and
the plain loop agreed with cfpath's distances on 18,000 states. ``broadphase=False``: the plain loop, obstacle
pairs first, distal links first (where a collision is most likely). Pairs of two world-fixed geometries (a fixed link and a static obstacle farther than cfpath's
contact distance) never change: they are measured once, on construction, and if one is closer than its padding
every state is invalid (cfpath refuses such a scene too, naming the link), :attr:`ValidityChecker.blocked` says why.

``same_model=False`` gives the checker the OMPL peer had before: every robot geometry × every obstacle, padded by
d0, no cell rule and no self-collision pairs.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

import cfpath
from cfpath.geometry.columns import is_timed
from cfpath.model.collision import DEFAULT_SELF_CLEARANCE

__all__ = ["DEFAULT_SELF_CLEARANCE", "ValidityChecker"]


class ValidityChecker:
    """State validity of ``robot`` in ``scene`` under cfpath's constraints (see the module docstring).

    Args:
        robot: The robot (its ``collision_model``: the convex hulls cfpath plans with).
        scene: The obstacles, with their ``allowed`` contacts (static obstacles only).
        clearance: d0, the padding of every robot–obstacle pair [m].
        self_clearance: The padding of every self-collision pair [m]; ``None``: no self-collision pairs.
        same_model: ``False``: the old obstacle-only checker (all robot geometries × all obstacles, padded by
            ``clearance``; ``self_clearance`` ignored).
        broadphase: Whether to cull pairs by their AABBs first (Pinocchio's broad-phase manager over Coal's naive
            manager, AABBs inflated by the pairs' margins; see the module docstring), else every pair's narrow
            phase.

    Attributes:
        gmodel: The geometry model: the robot's geometries, the obstacles, and exactly the checked moving pairs.
        gdata: Its data, with each pair's ``security_margin`` set to its padding.
        margins: Per collision pair of :attr:`gmodel`, its padding ``(n_pairs,)`` [m].
        kinds: Per collision pair, ``"obstacle"`` or ``"self"``.
        blocked: Why every state is invalid (a world-fixed pair closer than its padding), or ``None``.
        checks: Number of :meth:`is_valid` calls so far.

    Raises:
        NotImplementedError: A moving obstacle (its distance depends on time, a state does not carry one) or a
            column kind this checker does not know.
    """

    def __init__(self, robot: cfpath.Robot, scene: cfpath.Scene, clearance: float,
                 self_clearance: float | None = DEFAULT_SELF_CLEARANCE, *, same_model: bool = True,
                 broadphase: bool = True) -> None:
        self.model = robot.model
        self.data = robot.model.createData()
        gmodel = robot.collision_model.copy()
        gmodel.removeAllCollisionPairs()
        n_robot = gmodel.ngeoms
        robot_index = {go.name: k for k, go in enumerate(gmodel.geometryObjects)}
        if len(robot_index) != n_robot:
            raise ValueError(f"robot {robot.name!r}: collision geometry names are not unique")
        pairs: list[tuple[int, int, float, str]] = []  # (first, second, padding, kind)
        if not same_model:
            for name, ob in zip(scene.names, scene.obstacles):
                if getattr(ob, "motion", None) is not None:
                    raise NotImplementedError(f"obstacle {name!r} moves: a state validity checker has no time")
                oid = gmodel.addGeometryObject(pin.GeometryObject(f"obstacle/{name}", 0, 0, ob.placement(), ob.shape()))
                pairs += [(k, oid, float(clearance), "obstacle") for k in range(n_robot)]
        else:
            with_self = self_clearance is not None and bool(robot.self_collision_pairs)
            # a copy's model: building it leaves nothing in the caller's scene cache (a cfpath run timed on that
            # scene must not find its self-collision model built by the peer: 1.2–2.4 ms here)
            own = cfpath.Scene(scene.obstacles, allowed=scene.allowed)
            for column in own.distance_model(robot, self_collision=with_self).columns:
                if is_timed(column):
                    raise NotImplementedError(f"column {column.name!r} is a moving obstacle: a state validity "
                                              f"checker has no time")
                if column.kind == "obstacle":
                    padding = float(clearance)
                elif column.kind == "self":
                    padding = float(self_clearance)  # type: ignore[arg-type]
                else:
                    raise NotImplementedError(f"column {column.name!r}: kind {column.kind!r} is not supported")
                pairs += [(a, b, padding, column.kind) for a, b in _merged_pairs(column, gmodel, robot_index)]
        objects = gmodel.geometryObjects
        parent = [int(go.parentJoint) for go in objects]
        self.blocked: str | None = None
        moving = []
        for a, b, padding, kind in pairs:
            if parent[a] == 0 and parent[b] == 0:  # constant: measured once
                d = _fixed_distance(objects[a], objects[b])
                if d < padding and self.blocked is None:
                    self.blocked = (f"{objects[a].name!r} and {objects[b].name!r} are fixed {d:.4g} m apart, closer "
                                    f"than {padding:.4g} m")
            else:
                moving.append((a, b, padding, kind))
        # early exit on the first collision: obstacle pairs first, the most distal robot geometry first
        moving.sort(key=lambda p: (p[3] != "obstacle", -max(parent[p[0]], parent[p[1]])))
        for a, b, _, _ in moving:
            gmodel.addCollisionPair(pin.CollisionPair(a, b))
        self.gmodel = gmodel
        self.gdata = gmodel.createData()
        for request, (_, _, padding, _) in zip(self.gdata.collisionRequests, moving):
            request.security_margin = padding
        self.margins = np.array([p[2] for p in moving])
        self.kinds = tuple(p[3] for p in moving)
        self.checks = 0
        self.broadphase = bool(broadphase)
        self._manager = pin.BroadPhaseManager_NaiveCollisionManager(self.model, gmodel, self.gdata) if broadphase \
            else None

    def is_valid(self, q: np.ndarray) -> bool:
        """Whether every checked pair is farther apart than its padding at ``q`` ``(nq,)`` [rad] (stops at the
        first pair that is not)."""
        self.checks += 1
        if self.blocked is not None:
            return False
        if self._manager is not None:
            return not pin.computeCollisions(self.model, self.data, self._manager, q, True)
        return not pin.computeCollisions(self.model, self.data, self.gmodel, self.gdata, q, True)


def _merged_pairs(column, gmodel: pin.GeometryModel, robot_index: dict[str, int]) -> list[tuple[int, int]]:
    """``column``'s collision pairs as indices of ``gmodel`` (the robot's geometries first, then the obstacles):
    robot geometries by name, the column's own geometries (its obstacle) added to ``gmodel``."""
    objects = column.gmodel.geometryObjects
    n_robot = len(robot_index)
    own: dict[int, int] = {}

    def index(g: int) -> int:
        go = objects[g]
        if go.name in robot_index and (column.kind == "self" or g < n_robot):
            return robot_index[go.name]
        if g not in own:
            own[g] = gmodel.addGeometryObject(go)
        return own[g]

    return [(index(int(cp.first)), index(int(cp.second))) for cp in column.gmodel.collisionPairs]


def _fixed_distance(first: pin.GeometryObject, second: pin.GeometryObject) -> float:
    """Signed distance [m] between two geometries fixed to the world (their placements are their world poses)."""
    t1 = coal.Transform3s(first.placement.rotation, first.placement.translation)
    t2 = coal.Transform3s(second.placement.rotation, second.placement.translation)
    return float(coal.distance(first.geometry, t1, second.geometry, t2, coal.DistanceRequest(), coal.DistanceResult()))

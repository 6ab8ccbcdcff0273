"""Independent re-checks used by the tests: plain Coal queries on poses computed here, not cfpath's checker."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin


def obstacle_objects(scene) -> list[tuple[coal.CollisionGeometry, coal.Transform3s]]:
    out = []
    for ob in scene.obstacles:
        M = ob.placement()
        out.append((ob.shape(), coal.Transform3s(M.rotation, M.translation)))
    return out


def dense_distances(robot, scene, q_samples: np.ndarray) -> np.ndarray:
    """Minimum distance per obstacle at each configuration ``(n, n_obstacles)``, by direct coal.distance calls.

    Uses the robot's collision model (convex hulls for mesh robots), Pinocchio only for the link poses.
    """
    model = robot.model
    data = model.createData()
    gmodel = robot.collision_model
    gdata = gmodel.createData()
    obstacles = obstacle_objects(scene)
    request = coal.DistanceRequest()
    out = np.full((len(q_samples), len(obstacles)), np.inf)
    for k, q in enumerate(q_samples):
        pin.updateGeometryPlacements(model, data, gmodel, gdata, q)
        for g, go in enumerate(gmodel.geometryObjects):
            M = gdata.oMg[g]
            tf = coal.Transform3s(M.rotation, M.translation)
            for o, (shape, otf) in enumerate(obstacles):
                result = coal.DistanceResult()
                d = coal.distance(go.geometry, tf, shape, otf, request, result)
                out[k, o] = min(out[k, o], d)
    return out


def dense_self_distances(robot, q_samples: np.ndarray) -> np.ndarray:
    """The smallest signed distance over the robot's self-collision pairs at each configuration ``(n,)`` [m], by
    direct coal.distance calls on the pairs of ``robot.self_collision.geometry_model`` (fresh Pinocchio data)."""
    model = robot.model
    data = model.createData()
    gmodel = robot.self_collision.geometry_model
    gdata = gmodel.createData()
    request = coal.DistanceRequest()
    out = np.full(len(q_samples), np.inf)
    for k, q in enumerate(q_samples):
        pin.updateGeometryPlacements(model, data, gmodel, gdata, q)
        for pair in gmodel.collisionPairs:
            a, b = int(pair.first), int(pair.second)
            Ma, Mb = gdata.oMg[a], gdata.oMg[b]
            d = coal.distance(gmodel.geometryObjects[a].geometry, coal.Transform3s(Ma.rotation, Ma.translation),
                              gmodel.geometryObjects[b].geometry, coal.Transform3s(Mb.rotation, Mb.translation),
                              request, coal.DistanceResult())
            out[k] = min(out[k], d)
    return out


def dense_moving_distances(robot, scene, times: np.ndarray, q_samples: np.ndarray) -> np.ndarray:
    """Minimum distance per obstacle at each configuration ``(n, n_obstacles)`` with every obstacle where its
    (true) motion puts it at the configuration's time (``times`` ``(n,)`` [s]), by direct coal.distance calls."""
    from cfpath.geometry.moving import placement_at

    model = robot.model
    data = model.createData()
    gmodel = robot.collision_model
    gdata = gmodel.createData()
    request = coal.DistanceRequest()
    out = np.full((len(q_samples), len(scene.obstacles)), np.inf)
    for k, (t, q) in enumerate(zip(times, q_samples)):
        pin.updateGeometryPlacements(model, data, gmodel, gdata, q)
        for o, ob in enumerate(scene.obstacles):
            M = placement_at(ob, float(t))
            otf = coal.Transform3s(M.rotation, M.translation)
            for g, go in enumerate(gmodel.geometryObjects):
                G = gdata.oMg[g]
                d = coal.distance(go.geometry, coal.Transform3s(G.rotation, G.translation), ob.shape(), otf, request,
                                  coal.DistanceResult())
                out[k, o] = min(out[k, o], d)
    return out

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

"""``Scene(allowed=...)`` applies to moving obstacles as to still ones: the allowed link's geometries are not paired
with the obstacle; and the world-fixed contact rule (a still obstacle touching the base is left out) does not apply
to an obstacle that moves. Checked against independent per-geometry Coal distances."""

import warnings

import coal
import numpy as np
import pinocchio as pin
import pytest

import cfpath


def _per_geometry(robot: cfpath.Robot, q: np.ndarray, sphere: cfpath.Sphere, centre: np.ndarray) -> dict[str, float]:
    """Each robot geometry's exact distance to ``sphere`` moved to ``centre`` (plain Pinocchio + Coal)."""
    data, gdata = robot.model.createData(), robot.collision_model.createData()
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, gdata, q)
    out = {}
    for k, go in enumerate(robot.collision_model.geometryObjects):
        M = gdata.oMg[k]
        d = coal.distance(go.geometry, coal.Transform3s(M.rotation, M.translation), coal.Sphere(sphere.radius),
                          coal.Transform3s(np.eye(3), centre), coal.DistanceRequest(), coal.DistanceResult())
        out[go.name] = float(d)
    return out


def test_an_allowed_link_is_left_out_of_a_moving_obstacles_column():
    robot = cfpath.load_robot("arm6")
    q = robot.home
    tool = robot.tool_position(q)
    v = np.array([0.0, 0.1, 0.0])
    t = 0.3
    ball = cfpath.Sphere(tool - t * v, 0.03, motion=cfpath.Linear(velocity=v))  # at the tool at time t
    exact = _per_geometry(robot, q, ball, tool)
    plain = cfpath.Scene([ball], allowed=()).distances(robot, q, t)[0]
    allowed = cfpath.Scene([ball], allowed=[("link_6", "sphere0")]).distances(robot, q, t)[0]
    others = min(d for name, d in exact.items() if not name.startswith("link_6"))
    assert plain < 0.0  # the tool is inside the ball
    assert abs(plain - min(exact.values())) < 1e-6
    assert others > plain + 0.01
    assert abs(allowed - others) < 1e-6


def test_the_world_fixed_contact_rule_is_for_still_obstacles_only():
    """A still obstacle touching the base link is left out with a warning (the contact cannot change); a moving
    one at the same place at t = 0 is not: it moves, so the base's distance to it changes."""
    robot = cfpath.load_robot("arm6")
    q = robot.home
    exact0 = _per_geometry(robot, q, cfpath.Sphere([0.0, 0.0, 0.0], 0.02), np.zeros(3))
    assert exact0["base_link_0"] < 0.0
    with pytest.warns(UserWarning, match="fixed to the world"):
        cfpath.Scene([cfpath.Sphere([0.0, 0.0, 0.0], 0.02)]).distances(robot, q)
    moving = cfpath.Sphere([0.0, 0.0, 0.0], 0.02, motion=cfpath.Linear(velocity=[0.0, 0.0, -1.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "fixed to the world" warning for a moving obstacle
        scene = cfpath.Scene([moving])
        d0 = scene.distances(robot, q, 0.0)[0]
    assert abs(d0 - min(exact0.values())) < 1e-6
    later = _per_geometry(robot, q, moving, np.array([0.0, 0.0, -0.5]))
    assert abs(scene.distances(robot, q, 0.5)[0] - min(later.values())) < 1e-6

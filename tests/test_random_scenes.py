"""The random-scene generator of the headline benchmark (benchmarks/_tasks.random_scene, issue 13): every start and
goal clears every obstacle by d0 + 1 cm over *all* robot geometries (the world-fixed base included, so cfpath's cell
rule never drops a pair from these scenes) and every self-collision pair by 5 mm + 1 cm, re-measured here by direct
Coal calls (tests/independent.py), not by the distance model the generator uses."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from .independent import dense_distances

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks._tasks import RANDOM_CLEARANCE, random_scene

#: UR5 seeds 5, 6, 14 and 23 were in self-collision at the start or goal, Panda's 131 had a box in the base link
SEEDS = {"ur5": (0, 5, 6, 14, 23), "panda": (130, 131)}


def _self_distance(robot, q) -> float:
    """Smallest distance over the robot's self-collision geometry pairs, by coal.distance on the link poses."""
    gm = robot.self_collision.geometry_model
    data, gdata = robot.model.createData(), gm.createData()
    pin.updateGeometryPlacements(robot.model, data, gm, gdata, q)
    out = np.inf
    for cp in gm.collisionPairs:
        tf = [coal.Transform3s(gdata.oMg[g].rotation, gdata.oMg[g].translation) for g in (cp.first, cp.second)]
        d = coal.distance(gm.geometryObjects[cp.first].geometry, tf[0], gm.geometryObjects[cp.second].geometry, tf[1],
                          coal.DistanceRequest(), coal.DistanceResult())
        out = min(out, d)
    return out


@pytest.mark.parametrize("name", sorted(SEEDS))
def test_random_scene_starts_and_goals_clear_every_pair(name, request):
    robot = request.getfixturevalue(name)
    for seed in SEEDS[name]:
        task = random_scene(robot, seed)
        ends = np.array([task.start, task.goal])
        assert dense_distances(robot, task.scene(), ends).min() >= RANDOM_CLEARANCE + 0.01, seed
        assert min(_self_distance(robot, q) for q in ends) >= 0.005 + 0.01, seed
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no contact of the base with an obstacle for the cell rule to drop
            task.scene().distance_model(robot)

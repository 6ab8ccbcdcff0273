"""The OMPL peer's state validity (benchmarks/_validity.py) is cfpath's validity model: on UR5 with one obstacle,
its answer equals "every obstacle >= d0 and every self-collision pair >= the self clearance" measured with cfpath's
public distances (``Scene.distances``, ``Robot.self_distances``: Coal distance queries, not the checker's collision
queries with security margins), also 1 mm either side of both paddings; the cell rule and ``allowed`` apply."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import cfpath

pytest.importorskip("ompl")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks._peers import OmplPlanner

D0 = 0.03
SELF = 0.005
#: a UR5 configuration and a box on its forearm–wrist region
Q0 = np.array([0.3, -1.2, 1.6, -1.9, -1.5, 0.4])


def _scene(ur5: cfpath.Robot) -> cfpath.Scene:
    centre = ur5.tool_position(Q0) + np.array([0.0, 0.0, 0.08])
    return cfpath.Scene([cfpath.Box(centre, [0.06, 0.04, 0.05], rpy=[0.3, -0.2, 0.5])])


def _truth(ur5, scene, q) -> tuple[float, float]:
    return scene.distance(ur5, q), float(ur5.self_distances(q).min())


def _boundary(f, qa, qb, target: float) -> np.ndarray:
    """A point of the segment qa–qb where f = target (bisection; f(qa) < target < f(qb))."""
    lo, hi = 0.0, 1.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if f(qa + mid * (qb - qa)) < target:
            lo = mid
        else:
            hi = mid
    return qa + hi * (qb - qa)


def _configurations(ur5, scene) -> list[np.ndarray]:
    """20 random configurations, 16 at ±1 mm of the self clearance, 16 at ±1 mm of d0 (and the segment ends)."""
    rng = np.random.default_rng(13)
    lo, hi = np.maximum(ur5.lower, -np.pi), np.minimum(ur5.upper, np.pi)
    qs = [rng.uniform(lo, hi) for _ in range(20)]

    def self_d(q):
        return float(ur5.self_distances(q).min())

    def obstacle_d(q):
        return scene.distance(ur5, q)

    pools = {"self": [], "obstacle": []}
    while len(pools["self"]) < 8 or len(pools["obstacle"]) < 8:
        q = rng.uniform(lo, hi)
        if self_d(q) < SELF - 0.002 and len(pools["self"]) < 8:
            pools["self"].append(q)
        near = np.clip(Q0 + rng.normal(0.0, 0.25, 6), lo, hi)
        if obstacle_d(near) < D0 - 0.002 and self_d(near) > SELF + 0.01 and len(pools["obstacle"]) < 8:
            pools["obstacle"].append(near)
    for kind, f, pad in (("self", self_d, SELF), ("obstacle", obstacle_d, D0)):
        for qa in pools[kind]:
            while True:  # a free end: far from this constraint
                qb = Q0 + rng.normal(0.0, 0.1, 6) if kind == "self" else np.clip(qa + rng.normal(0.0, 0.8, 6), lo, hi)
                if f(qb) > pad + 0.005:
                    break
            qs += [_boundary(f, qa, qb, pad - 0.001), _boundary(f, qa, qb, pad + 0.001)]
    return qs


def test_ompl_validity_is_cfpaths_distance_model(ur5):
    scene = _scene(ur5)
    qs = _configurations(ur5, scene)
    planners = [OmplPlanner(ur5, scene, D0, 5.0, None), OmplPlanner(ur5, scene, D0, 5.0, None, broadphase=False)]
    obstacle_only = OmplPlanner(ur5, scene, D0, 5.0, None, same_model=False)
    counts = {"valid": 0, "obstacle": 0, "self_only": 0}
    for q in qs:
        d_ob, d_self = _truth(ur5, scene, q)
        assert abs(d_ob - D0) > 1e-5 and abs(d_self - SELF) > 1e-5  # not at a boundary (GJK is good to ~1e-6 m)
        expected = d_ob >= D0 and d_self >= SELF
        for p in planners:
            assert p.is_valid(q) == expected, (q.tolist(), d_ob, d_self, p.validity.broadphase)
        assert obstacle_only.is_valid(q) == (d_ob >= D0)  # the old checker: blind to self-collision
        counts["valid"] += expected
        counts["obstacle"] += d_ob < D0
        counts["self_only"] += d_ob >= D0 and d_self < SELF
    # every case is exercised: valid, too near the obstacle, and in self-collision only (within 1 mm of 5 mm too)
    assert counts["valid"] >= 10 and counts["obstacle"] >= 8 and counts["self_only"] >= 8, counts
    assert len(qs) >= 50


def test_ompl_refuses_a_start_in_self_collision(ur5):
    scene = _scene(ur5)
    rng = np.random.default_rng(5)
    while True:
        start = rng.uniform(-np.pi, np.pi, 6)
        if float(ur5.self_distances(start).min()) < 0.0 and scene.distance(ur5, start) > D0:
            break
    res = OmplPlanner(ur5, scene, D0, 5.0, None, timeout=0.5).plan(start, Q0, seed=1)
    assert res.trajectory is None


def test_ompl_validity_follows_the_cell_rule(ur5):
    """A table the (world-fixed) base link sinks into and a fixture the wrist may touch (``allowed``) are left out
    as in cfpath's scene; the obstacle-only checker calls the same state invalid."""
    q, d0 = ur5.home, 0.02
    table = cfpath.Box([0.0, 0.0, -0.011], [0.4, 0.4, 0.02], name="table")  # top at z = -1 mm: the base sinks in
    fixture = cfpath.Sphere(ur5.tool_position(q), 0.02, name="fixture")
    assert cfpath.DistanceModel(ur5, [table, fixture]).distances(q).max() < 0.0  # both touch the robot
    with pytest.warns(UserWarning, match="base_link"):  # cfpath's cell rule, once
        scene = cfpath.Scene([table, fixture], allowed=[(link, "fixture") for link in ("wrist_3_link", "ee_link",
                                                                                        "wrist_2_link")])
        assert scene.distance(ur5, q) >= d0  # cfpath's model: neither contact counts
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the peer's own copy of the scene warns about the table too
        assert OmplPlanner(ur5, scene, d0, 5.0, None).is_valid(q)
        assert OmplPlanner(ur5, scene, d0, 5.0, None, broadphase=False).is_valid(q)
        assert not OmplPlanner(ur5, scene, d0, 5.0, None, same_model=False).is_valid(q)
        near = cfpath.Scene([table, fixture])  # without ``allowed`` the wrist's contact counts again
        assert not OmplPlanner(ur5, near, d0, 5.0, None).is_valid(q)

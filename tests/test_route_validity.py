"""The global route's merged checker (one Coal collision query per configuration and margin level,
``cfpath.planning.route_validity``) on the test wall with the robot's self-collision pairs:

* a configuration is valid exactly when an independent dense check (plain Coal distances to the obstacles,
  ``tests/independent.py``, and the robot's own self-pair distances) finds every obstacle at least clearance +
  padding away and every self pair at least self clearance + self padding apart (configurations within 0.1 mm of a
  threshold left out);
* an accepted motion keeps the clearance and the self clearance at every point of a dense sampling, and the
  checker accepts and rejects the same random segments as the per-column checker it replaces;
* the route it proves is the one the per-column checker proves (same search, same shortcuts) on the test wall.
"""

from __future__ import annotations

import numpy as np
import pytest

import cfpath
from cfpath.planning import global_route as gr
from cfpath.planning import route_checks, route_validity

from .independent import dense_distances
from .test_global_route import CLEARANCE, GOAL, wall

SELF_CLEARANCE = 0.005


@pytest.fixture(scope="module")
def scene() -> cfpath.Scene:
    return cfpath.Scene(wall())


@pytest.fixture(scope="module")
def checkers(arm6, scene):
    """The merged and the per-column checker on the route's model (self columns mapped), default paddings."""
    stages = gr._route_scene(arm6, scene, CLEARANCE, SELF_CLEARANCE)
    model = stages.checker(arm6)
    n_scene = len(scene)
    paddings = np.where(np.arange(model.n_obstacles) < n_scene, gr.DEFAULT_PADDING, gr.DEFAULT_SELF_PADDING)
    merged = route_validity.merged_validity(model, CLEARANCE, paddings, stages.scale, stages.offset)
    assert merged is not None and merged.levels >= 5  # (a fixed pair of the robot caps the top level)
    return merged, route_checks.Validity(model, CLEARANCE, paddings)


def _margins(arm6, scene, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per configuration, the least obstacle distance over clearance + padding, and the least self distance over
    self clearance + self padding [m] (independent obstacle distances)."""
    obstacle = dense_distances(arm6, scene, q).min(axis=1) - CLEARANCE - gr.DEFAULT_PADDING
    own = np.array([arm6.self_distances(x).min() for x in q]) - SELF_CLEARANCE - gr.DEFAULT_SELF_PADDING
    return obstacle, own


def test_merged_state_validity_is_the_padded_clearance_on_an_independent_check(arm6, scene, checkers):
    merged, _ = checkers
    rng = np.random.default_rng(11)
    lo, hi = np.minimum(arm6.home, GOAL) - 1.0, np.maximum(arm6.home, GOAL) + 1.0
    q = rng.uniform(np.maximum(lo, arm6.lower), np.minimum(hi, arm6.upper), (300, 6))
    obstacle, own = _margins(arm6, scene, q)
    clear = np.minimum(np.abs(obstacle), np.abs(own)) > 1e-4
    expected = (obstacle > 0.0) & (own > 0.0)
    got = np.array([merged.state(x) for x in q])
    assert np.array_equal(got[clear], expected[clear])
    # both answers, and refusals by either kind of pair alone, are exercised
    assert expected[clear].sum() >= 30 and (~expected[clear]).sum() >= 30
    assert np.sum(clear & (obstacle > 0) & (own < 0)) >= 3 and np.sum(clear & (obstacle < 0) & (own > 0)) >= 3


def test_merged_motions_are_sound_on_a_dense_check_and_agree_with_the_per_column_checker(arm6, scene, checkers):
    merged, columns = checkers
    rng = np.random.default_rng(5)
    accepted = rejected = 0
    while accepted + rejected < 20:
        # short segments around the query, and ones from near the start to near the goal (the wall blocks most)
        if (accepted + rejected) % 2:
            a, b = arm6.home + rng.uniform(-0.3, 0.3, 6), GOAL + rng.uniform(-0.3, 0.3, 6)
        else:
            a = rng.uniform(np.minimum(arm6.home, GOAL) - 0.5, np.maximum(arm6.home, GOAL) + 0.5)
            b = a + rng.uniform(-0.8, 0.8, 6)
        a, b = np.clip(a, arm6.lower, arm6.upper), np.clip(b, arm6.lower, arm6.upper)
        if not (merged.state(a) and merged.state(b) and columns.state(a) and columns.state(b)):
            continue
        ok = merged.motion(a, b)
        assert ok == columns.motion(a, b)
        if not ok:
            rejected += 1
            continue
        accepted += 1
        # every robot point moves < 4 mm between samples (reach norm ~1.2 m, steps < 3e-3 rad); the self pairs every 8th
        n = int(np.ceil(np.abs(b - a).sum() / 3e-3)) + 1
        q = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        assert dense_distances(arm6, scene, q).min() >= CLEARANCE - 1e-9
        assert min(arm6.self_distances(x).min() for x in q[::8]) >= SELF_CLEARANCE - 1e-9
    assert accepted >= 5 and rejected >= 5


def test_the_merged_checker_proves_the_per_column_checkers_route(arm6, scene):
    kwargs = dict(seed=0, self_clearance=None)  # (with the self pairs this wall takes thousands of extensions)
    merged = gr.find_route(arm6, scene, arm6.home, GOAL, CLEARANCE, checker="merged", **kwargs)
    columns = gr.find_route(arm6, scene, arm6.home, GOAL, CLEARANCE, checker="columns", **kwargs)
    assert (merged.checker, columns.checker) == ("merged", "columns")
    assert merged.waypoints.tobytes() == columns.waypoints.tobytes()
    assert merged.iterations == columns.iterations
    with pytest.raises(cfpath.InvalidArgument, match="checker"):
        gr.find_route(arm6, scene, arm6.home, GOAL, CLEARANCE, checker="fast")

"""The global route's motion checks, candidate routes and gravity work (issue 18, second round).

* The two-sided, batched motion check accepts only segments that a dense independent check (plain Coal distances,
  ``tests/independent.py``) finds at least ``clearance`` away everywhere, and it accepts and rejects the same
  segments as the one-sided reference on random segments near the test wall.
* ``gravity_work`` against Pinocchio's potential energy: ``∫ |g · dq| ≥ |ΔV|``, with equality where only one joint
  moves and its gravity torque keeps its sign.
* ``find_route(candidates=k)`` returns the k-th search's route (the same route ``candidates=1`` with that seed
  gives) of least gravity work, deterministically.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import cfpath
from cfpath.planning import global_route as gr
from cfpath.planning import route_checks

from .independent import dense_distances
from .test_global_route import CLEARANCE, GOAL, wall


@pytest.fixture(scope="module")
def scene() -> cfpath.Scene:
    return cfpath.Scene(wall())


def _validity(arm6, scene, **kwargs) -> route_checks.Validity:
    return route_checks.Validity(scene.checker(arm6), CLEARANCE, gr.DEFAULT_PADDING, **kwargs)


def _segments(arm6, scene, n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Random segments between valid configurations (both ends valid with the padding): short ones around the query
    (each joint moves < 1 rad), and ones from near the start to near the goal, which the wall mostly blocks."""
    rng = np.random.default_rng(seed)
    check = _validity(arm6, scene)
    lo, hi = np.minimum(arm6.home, GOAL) - 0.8, np.maximum(arm6.home, GOAL) + 0.8
    lo, hi = np.maximum(lo, arm6.lower), np.minimum(hi, arm6.upper)
    out: list[tuple[np.ndarray, np.ndarray]] = []
    while len(out) < n:
        if len(out) % 2:
            a = arm6.home + rng.uniform(-0.3, 0.3, 6)
            b = GOAL + rng.uniform(-0.3, 0.3, 6)
        else:
            a = rng.uniform(lo, hi)
            b = a + rng.uniform(-1.0, 1.0, a.shape)
        a, b = np.clip(a, arm6.lower, arm6.upper), np.clip(b, arm6.lower, arm6.upper)
        if check.state(a) and check.state(b):
            out.append((a, b))
    return out


def test_two_sided_motion_checks_are_sound_on_a_dense_independent_check_and_agree_with_one_sided(arm6, scene):
    two, one = _validity(arm6, scene), _validity(arm6, scene, two_sided=False)
    accepted = rejected = 0
    for a, b in _segments(arm6, scene, 24, seed=3):
        ok = two.motion(a, b)
        assert ok == one.motion(a, b)
        if ok:
            accepted += 1
            # every robot point moves < 4 mm between samples (reach norm ~1.2 m, steps < 3e-3 rad)
            n = int(np.ceil(np.abs(b - a).sum() / 3e-3)) + 1
            q = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
            assert dense_distances(arm6, scene, q).min() >= CLEARANCE - 1e-9
        else:
            rejected += 1
    assert accepted >= 5 and rejected >= 5  # both answers are exercised
    assert two.evaluations < one.evaluations  # the point of the two-sided placement


def test_gravity_work_bounds_the_potential_energy_change_and_equals_it_for_one_joint(arm6):
    model = arm6.model
    data = model.createData()

    def potential(q: np.ndarray) -> float:
        return float(pin.computePotentialEnergy(model, data, q))

    # only joint_2 moves, from 0 to 0.6 rad about the home posture: its gravity torque keeps one sign there
    a = np.array(arm6.home, dtype=float)
    b = a.copy()
    b[1] += 0.6
    torque = [pin.computeGeneralizedGravity(model, data, a + s * (b - a))[1] for s in np.linspace(0, 1, 50)]
    assert min(torque) > 0.0 or max(torque) < 0.0
    work = route_checks.gravity_work(arm6, np.array([a, b]), samples=64)
    assert work == pytest.approx(abs(potential(b) - potential(a)), rel=1e-3)
    # there and back costs twice (drives that do not regenerate), and a general polyline costs at least |ΔV|
    assert route_checks.gravity_work(arm6, np.array([a, b, a]), samples=64) == pytest.approx(2.0 * work, rel=1e-9)
    path = np.array([arm6.home, [0.4, -0.5, 1.2, 0.3, 0.2, 0.1], GOAL])
    assert route_checks.gravity_work(arm6, path) >= abs(potential(GOAL) - potential(arm6.home)) - 1e-9


def test_candidates_keep_the_route_of_least_gravity_work_deterministically(arm6, scene):
    best = gr.find_route(arm6, scene, arm6.home, GOAL, CLEARANCE, seed=0, candidates=3, self_clearance=None)
    again = gr.find_route(arm6, scene, arm6.home, GOAL, CLEARANCE, seed=0, candidates=3, self_clearance=None)
    assert again.waypoints.tobytes() == best.waypoints.tobytes() and again.chosen_seed == best.chosen_seed
    singles = [gr.find_route(arm6, scene, arm6.home, GOAL, CLEARANCE, seed=s, self_clearance=None) for s in range(3)]
    works = [r.gravity_work for r in singles]
    k = int(np.argmin(works))
    assert best.chosen_seed == k
    assert best.waypoints.tobytes() == singles[k].waypoints.tobytes()
    assert best.gravity_work == pytest.approx(min(works), rel=1e-12)
    assert best.iterations == sum(r.iterations for r in singles)
    with pytest.raises(cfpath.InvalidArgument, match="candidates"):
        gr.find_route(arm6, scene, arm6.home, GOAL, CLEARANCE, candidates=0, self_clearance=None)

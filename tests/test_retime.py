"""TOPP-RA retiming keeps the path and its clearance (issue 16, item 5).

Checked independently: the retimed configurations lie on a dense sampling of the planned path, the clearance of
the retimed motion is re-measured with plain Coal queries, derivatives against finite differences, limits at the
TOPP-RA grid, and time-optimality against the uniform scaling under the same limits.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import cfpath
from cfpath.trajectory import retime, timing

from .independent import dense_distances


@pytest.fixture(scope="module")
def planned(arm6):
    scene = cfpath.Scene([cfpath.Sphere([0.35, 0.25, 0.40], 0.05)])
    plan = cfpath.plan(arm6, scene, arm6.home, [1.2, 0.4, 1.9, 0, 0.5, 0], 10.0, 0.05, bump_kind="smooth")
    limits = timing.JointLimits.of(arm6, acceleration=3.0, jerk=30.0)
    return plan, limits, retime.retime(arm6, plan.trajectory, limits)


def test_retimed_motion_stays_on_the_planned_path(planned):
    plan, _, fast = planned
    t = np.linspace(0.0, fast.duration, 3001)
    q, qd, _ = fast(t)
    np.testing.assert_allclose(q[[0, -1]], [plan.start, plan.goal], atol=1e-12)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-9)  # rest at both ends
    dense = plan.trajectory(np.linspace(0.0, plan.duration, 20001))[0]
    # each retimed configuration is (to within the dense path's spacing) a configuration of the planned path
    nearest = np.array([np.min(np.linalg.norm(dense - qi, axis=1)) for qi in q[::20]])
    assert nearest.max() < 1e-3
    s, _, _ = fast.warp(t)
    assert np.all(np.diff(s) >= 0.0)  # the path is traversed once, forwards


def test_retimed_clearance_is_the_planned_one(arm6, planned):
    plan, _, fast = planned
    q = fast(np.linspace(0.0, fast.duration, 4001))[0]
    assert dense_distances(arm6, plan.scene, q).min() >= plan.min_clearance - 1e-9


def test_retimed_derivatives_are_consistent(planned):
    _, _, fast = planned
    t = np.linspace(0.05, fast.duration - 0.05, 997)
    h = 1e-6
    _, qd, _ = fast(t)
    np.testing.assert_allclose(qd, (fast(t + h)[0] - fast(t - h)[0]) / (2 * h), atol=1e-5)


def test_retiming_respects_the_limits_at_its_grid_and_beats_uniform_scaling(arm6, planned):
    plan, limits, fast = planned
    qd = fast(fast.t)[1]
    assert np.all(np.abs(qd) <= limits.velocity * (1 + 1e-6))
    mid = 0.5 * (fast.t[1:] + fast.t[:-1])
    _, qd_mid, qdd_mid = fast(mid)
    assert np.all(np.abs(qdd_mid) <= limits.acceleration * 1.05)  # TOPP-RA's collocation: grid-accurate only
    data = arm6.model.createData()
    q_mid = fast(mid)[0]
    tau = np.array([pin.rnea(arm6.model, data, a, b, c) for a, b, c in zip(q_mid, qd_mid, qdd_mid)])
    assert np.all(np.abs(tau) <= limits.effort * 1.05)
    no_jerk = timing.JointLimits(limits.velocity, limits.acceleration, np.full(arm6.nq, np.inf), limits.effort)
    uniform, _ = timing.min_time(arm6, plan.trajectory, no_jerk)
    assert fast.duration <= uniform * 1.01

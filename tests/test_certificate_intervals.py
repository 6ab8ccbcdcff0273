"""The certificate's per-interval acceleration bound (a window's term counts only on the intervals it overlaps),
checked against the trajectory's own accelerations at dense samples and, end to end, against a dense independent
re-check of the distance (plain Coal queries, ``tests/independent.py``)."""

from __future__ import annotations

import numpy as np
import pytest

import cfpath
from cfpath.planning.certify import AccelerationBounds, certified_samples

from .independent import dense_distances

GOAL = np.array([1.2, 0.4, 1.9, 0.0, 0.5, 0.0])


def windowed(arm6: cfpath.Robot, bump: str) -> cfpath.Trajectory:
    """The paper's 10 s query with one long gentle window and one short sharp one (its 1/T'² term dominates)."""
    nominal = cfpath.Trajectory.quintic(arm6.home, GOAL, 10.0)
    return nominal.with_windows([
        cfpath.Window(2.0, 3.0, np.array([0.0, 0.1, -0.05, 0.0, 0.0, 0.0]), bump),
        cfpath.Window(5.6, 0.3, np.array([0.05, -0.12, 0.08, 0.0, 0.1, 0.0]), bump),
    ])


@pytest.mark.parametrize("bump", ["cosine", "smooth"])
def test_every_interval_bound_holds_at_dense_samples(arm6, bump):
    traj = windowed(arm6, bump)
    t = np.concatenate([np.linspace(0.0, 10.0, 41), [1.99, 2.0, 5.0, 5.6, 5.75, 5.9, 5.95]])
    t = np.unique(t)
    reach = cfpath.Scene([]).distance_model(arm6).reach
    bounds = AccelerationBounds(traj, reach)
    acc = bounds.per_interval(t)
    assert acc.shape == (len(t) - 1, arm6.nq)
    # the certificate's per-interval sum Σ_j reach_j A_j (column_sums, one row: the reach) is that of these bounds
    np.testing.assert_allclose(bounds.column_sums(t, reach[None, :])[:, 0], acc @ reach, rtol=1e-12)
    worst = np.zeros(len(t) - 1)
    for k in range(len(t) - 1):
        dense = np.linspace(t[k], t[k + 1], 201)
        qdd = np.abs(traj(dense)[2])
        worst[k] = (qdd / np.maximum(acc[k], 1e-300)).max()
    assert worst.max() <= 1.0 + 1e-12
    # the sharp window's term is left out away from it (else the test above could not fail for the others)
    sharp = traj.windows[1]
    far = (t[1:] < sharp.t_start) | (t[:-1] > sharp.t_end)
    assert np.all(acc[far].sum(axis=1) < 0.5 * acc[~far].sum(axis=1).min())


def test_certificate_is_below_the_dense_independent_minimum(arm6):
    traj = windowed(arm6, "cosine")
    # a sphere 4 cm beside the tool where the sharp window deviates most
    centre = arm6.tool_position(traj.position(5.75)) + np.array([0.0, 0.0, 0.04 + 0.03])
    scene = cfpath.Scene([cfpath.Sphere(centre, 0.03)])
    checker = scene.checker(arm6)
    checker.reset()
    samples = certified_samples(checker, traj, tolerance=1e-4)
    cert = cfpath.certify(checker, traj, tolerance=1e-4)
    t = np.linspace(0.0, 10.0, 20001)
    dense = dense_distances(arm6, scene, traj(t)[0]).min()
    assert cert.lower_bound <= dense
    assert cert.lower_bound >= dense - 5e-4  # and tight (not trivially low)
    # the samples are denser in the sharp window than outside it
    inside = (samples.t >= 5.6) & (samples.t <= 5.9)
    assert inside.sum() / 0.3 > 2.0 * (~inside).sum() / 9.7

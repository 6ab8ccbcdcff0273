"""What a replan reuses from the last one and the margin it plans with (issue 17): the window solver's first iterate
from the last replan's overlapping window (a function of the observations: bitwise reproducible), and replans at
d0 + margin held at d0."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import cfpath
from cfpath.replan.strategy import WarmStart

from .test_moving import dense_moving
from .test_replan import crossing  # noqa: F401  (the fixture)

D0 = 0.05


def test_the_first_iterate_is_the_most_overlapping_earlier_window():
    calls = []

    def inner(problem, served, clearance, low, high, names, **options):
        calls.append(options.get("start"))
        return np.zeros(2), served

    a, b = np.array([0.1, 0.2]), np.array([-0.3, 0.4])
    warm = WarmStart(inner, ((1.0, 2.0, a), (1.8, 3.0, b)), clock=0.5)
    problem = type("P", (), {"t_s": 0.6, "period": 1.0})()  # [1.1, 2.1] on the earlier clock: overlaps a most
    warm(problem, set(), D0, 0.0, 1.0, ())
    warm(problem, set(), D0, 0.0, 1.0, (), start=b)  # a given start (a re-optimisation) is kept
    late = type("P", (), {"t_s": 2.6, "period": 0.5})()  # [3.1, 3.6]: overlaps none
    warm(late, set(), D0, 0.0, 1.0, ())
    assert calls[0] is a and calls[1] is b and calls[2] is None
    assert warm.first_iterate(1.4, 1.0) is b  # [1.9, 2.9]: overlaps b most


def test_noisy_replans_start_from_the_last_windows_and_are_reproducible(arm6, crossing):  # noqa: F811
    """Seeded noisy sensing: later replans' solvers get a first iterate; two runs give bitwise the same reference;
    without the warm start the replans differ (the first iterate is used)."""
    sensing = cfpath.Sensing(position_noise=0.001, velocity_noise=0.005, seed=3)
    starts: list = []

    def spy(problem, served, clearance, low, high, names, **options):
        starts.append(options.get("start") is not None)
        return cfpath.planning.solver.optimise_window(problem, served, clearance, low, high, names, **options)

    strategy = dataclasses.replace(cfpath.planning.strategy.DEFAULT_STRATEGY, solver=spy)
    runs = [cfpath.Replanner(period=0.05, sensing=sensing, strategy=strategy).run(crossing, 3.0) for _ in range(2)]
    cold = cfpath.Replanner(period=0.05, sensing=sensing, warm_start=False).run(crossing, 3.0)
    assert runs[0].replans >= 3 and any(starts)
    t = np.linspace(0.0, 3.0, 601)
    assert all(np.array_equal(x, y) for x, y in zip(runs[0].trajectory(t), runs[1].trajectory(t)))
    assert not all(np.array_equal(x, y) for x, y in zip(runs[0].trajectory(t), cold.trajectory(t)))


@pytest.mark.parametrize("margin", [0.0, 4e-3])
def test_replans_keep_the_margin_and_hold_at_d0(arm6, crossing, margin):  # noqa: F811
    """Exact sensing: the first replan's reference is certified against the true motion, so a dense independent
    check of it against the true sphere stays >= d0 + margin (with margin 0 it lands within 2 mm of d0, so the
    margin is what keeps it farther); the other periods hold."""
    report = cfpath.Replanner(period=0.05, margin=margin).run(crossing, crossing.duration)
    assert report.replans == 1 and report.failures == 0 and report.held >= 80
    t_first = next(e.t for e in report.events if e.outcome == "replanned")
    t = np.linspace(t_first, crossing.duration, 2001)
    dense = dense_moving(arm6, crossing.scene, report.trajectory, t).min()
    assert dense >= D0 + margin - 1e-6
    if margin == 0.0:
        assert dense < D0 + 2e-3

"""The window solver returns a least amplitude, not just one in the band (the optimality check of
:func:`cfpath.planning.solver.optimise_window`), checked with independent math: the window minimum m(a) from plain
Coal distances on a dense time grid (:mod:`tests.independent`), its gradient by central finite differences. With one
binding constraint and the limit box inactive, a least amplitude a* of ``min ‖a‖² s.t. m(a) >= d`` is parallel to
∇m(a*) (KKT); an a* at an angle θ to it can be shrunk to about ``‖a*‖ cos θ`` keeping m (to first order)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

import cfpath

from .independent import dense_distances

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks._tasks import random_scene


def _window_minimum(robot, scene, nominal, window, a: np.ndarray, t: np.ndarray) -> float:
    s = (t - window.t_start) / window.period
    b = 1.0 - np.cos(2.0 * math.pi * s)  # the cosine bump of the paper's Eq. 12, written out here
    return float(dense_distances(robot, scene, nominal(t)[0] + b[:, None] * a).min())


def test_a_window_amplitude_is_parallel_to_the_gradient_of_its_window_minimum():
    """arm6 random scene 2031 (one box): before the optimality check the solver returned the first in-band iterate,
    |a| = 0.112 rad at cos θ = 0.78 to ∇m (so ~0.087 rad would do); now a* ∥ ∇m within cos θ >= 0.95 (0.090 rad;
    the joint limits are far, the box does not bind)."""
    robot = cfpath.load_robot("arm6")
    task = random_scene(robot, 2031)
    scene = task.scene()
    plan = cfpath.plan(robot, scene, task.start, task.goal, task.duration, task.clearance)
    (window,) = plan.windows
    a = np.asarray(window.amplitude, dtype=float)
    t = np.linspace(window.t_start, window.t_start + window.period, 201)
    d = [_window_minimum(robot, scene, plan.nominal, window, a, t[k:k + 1]) for k in range(len(t))]
    k = int(np.argmin(d))
    fine = np.linspace(t[max(k - 2, 0)], t[min(k + 2, len(t) - 1)], 81)  # around the (single) minimum in time
    m0 = _window_minimum(robot, scene, plan.nominal, window, a, fine)
    assert task.clearance <= m0 <= task.clearance + 1e-3  # in the band (independently)
    h = 1e-4
    grad = np.array([(_window_minimum(robot, scene, plan.nominal, window, a + h * e, fine)
                      - _window_minimum(robot, scene, plan.nominal, window, a - h * e, fine)) / (2.0 * h)
                     for e in np.eye(len(a))])
    cos = float(a @ grad / (np.linalg.norm(a) * np.linalg.norm(grad)))
    assert cos >= 0.95, f"|a| = {np.linalg.norm(a):.4f} rad at cos θ = {cos:.3f} to the window minimum's gradient"

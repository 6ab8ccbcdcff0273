"""The window SQP ends once its feasible iterates stop getting smaller (``STAGNATION``), and the band search from the
smallest one still lands in the band."""

from types import SimpleNamespace

import numpy as np

from cfpath.planning import solver
from cfpath.planning.solver import optimise_window

W = np.array([0.5, 0.3, 0.2])  # the served obstacle's window minimum is -0.01 + W · a [m]
LOW, HIGH = 0.0204, 0.0209


class TwoObstacles:
    """A stand-in window: obstacle 0's minimum is linear in a; obstacle 1 is always 10-12 mm farther (so the two
    are never in the band together, which the SQP keeps trying for) and reports a gradient that changes from
    call to call (seeded), so that the iterates wander instead of repeating a 2- or 3-cycle."""

    robot = SimpleNamespace(nq=3)
    b = np.linspace(0.0, 1.0, 33)
    t_s, period = 0.0, 1.0

    def __init__(self) -> None:
        self.rng = np.random.default_rng(1)
        self.checker = self
        self.calls = 0
        self.gap = 0.01

    def amplitude_box(self):
        return np.full(3, -10.0), np.full(3, 10.0)

    def minima(self, a, threshold, skip=None):
        self.calls += 1
        m0 = -0.01 + float(W @ a)
        self.gap = 0.01 + 0.002 * float(self.rng.random())
        mins = np.array([m0, m0 + self.gap])
        return mins, [(o, float(mins[o]), a.copy(), 1.0, True, None) for o in (0, 1)]

    def near_pairs(self, q, o, band, also=frozenset()):
        d = -0.01 + float(W @ q) + (self.gap if o else 0.0)
        g = W if o == 0 else W + 0.3 * self.rng.standard_normal(3)
        return [(0, d, g)]


def test_wandering_feasible_iterates_end_early_in_the_band():
    problem = TwoObstacles()
    a, served = optimise_window(problem, {0, 1}, 0.02, LOW, HIGH, ("near", "far"))
    m0 = -0.01 + float(W @ a)
    assert LOW <= m0 <= HIGH  # the window minimum (obstacle 0's) is in the band, obstacle 1 clears it
    assert served == {0, 1}
    # the first feasible iterate comes within a few steps; then at most STAGNATION more, plus the band search's
    assert problem.calls <= 4 + solver.STAGNATION + 4, problem.calls


def test_without_the_rule_the_same_window_runs_out_of_iterations(monkeypatch):
    """The stand-in does wander (so the test above checks the rule, not the cycle exit)."""
    monkeypatch.setattr(solver, "STAGNATION", 10**6)
    problem = TwoObstacles()
    a, _ = optimise_window(problem, {0, 1}, 0.02, LOW, HIGH, ("near", "far"))
    assert problem.calls >= 30
    assert LOW - 1e-12 <= -0.01 + float(W @ a)


def test_the_cycle_exit_sees_two_to_four_cycles_only():
    """``_cycling`` as the SQP calls it (``history``: the iterates before, at most LONGEST_CYCLE - 1 kept): an iterate
    back at the one 2, 3 or 4 steps before is a cycle; one back at the last iterate (a step of ~0, which ends the
    iterations on its own) or 5 steps before is not."""
    from cfpath.planning.solver import LONGEST_CYCLE, _cycling

    assert LONGEST_CYCLE == 4
    points = [np.array([1.0, 0.0]), np.array([0.0, 1.0]), np.array([-1.0, 0.0]), np.array([0.0, -1.0]),
              np.array([0.5, 0.5])]
    for period in (2, 3, 4, 5):
        history: list = []
        seen = False
        for k in range(12):
            a = points[k % period] * (1.0 + 1e-3 * k)  # within CYCLE (2 %) of the point one period before
            seen = seen or _cycling(a, history)
            history = [*history[-(LONGEST_CYCLE - 1):], a.copy()]
        assert seen == (period <= LONGEST_CYCLE), period

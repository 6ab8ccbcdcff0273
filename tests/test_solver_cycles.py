"""The window SQP's cycle exit (:func:`cfpath.planning.solver._cycling`)."""

import numpy as np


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

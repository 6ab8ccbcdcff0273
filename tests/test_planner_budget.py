"""The local pass's work budget with a fallback (issue 18's early exit): counted in window grid queries (never wall
time), charged by the window solver, and a local plan within it is the plan without a fallback."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import cfpath
from cfpath.planning.plan import LOCAL_BUDGET
from cfpath.planning.solver import SolverBudget, optimise_window
from cfpath.planning.window import WindowProblem

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks._tasks import random_scene


def _window_problem(robot: cfpath.Robot, seed: int):
    """A random scene's first optimised window, as its problem (obstacles only) and its plan."""
    task = random_scene(robot, seed)
    plan = cfpath.plan(robot, task.scene(), task.start, task.goal, task.duration, task.clearance, self_clearance=None)
    w = plan.windows[0]
    served = {plan.scene.names.index(name) for name in w.obstacles}
    low = plan.clearance + 2.5e-4 + 1e-4
    high = plan.clearance + 9e-4
    make = lambda: WindowProblem(robot, plan.scene, plan.nominal, w.t_start, w.period, w.bump, 33)  # noqa: E731
    return make, served, plan, low, high


def test_the_budget_counts_the_solver_queries_without_changing_its_answer(arm6):
    make, served, plan, low, high = _window_problem(arm6, 5000)
    names = plan.scene.names
    free = optimise_window(make(), set(served), plan.clearance, low, high, names)
    budget = SolverBudget(10**9)
    counted = optimise_window(make(), set(served), plan.clearance, low, high, names, budget=budget)
    assert np.array_equal(free[0], counted[0]) and free[1] == counted[1]
    assert 0 < budget.spent < budget.queries and not budget.exhausted


def test_a_spent_budget_stops_the_solver_with_a_clearance_failure(arm6):
    make, served, plan, low, high = _window_problem(arm6, 5000)
    budget = SolverBudget(1)
    problem = make()
    with pytest.raises(cfpath.PlanningError) as info:
        optimise_window(problem, set(served), plan.clearance, low, high, plan.scene.names, budget=budget)
    assert info.value.constraint == "clearance"
    assert budget.exhausted and budget.spent == int(problem.last[3].sum())  # one evaluation, then it stopped
    with pytest.raises(cfpath.PlanningError, match="budget"):  # nothing left: not even a first evaluation
        optimise_window(make(), set(served), plan.clearance, low, high, plan.scene.names, budget=budget)


@pytest.mark.parametrize("seed", [5001, 5002, 5004])
def test_with_a_fallback_a_local_plan_is_the_plan_without_one(ur5, seed):
    """The budget only ends a local pass that would have spent more: below it the plan is bitwise the same."""
    assert LOCAL_BUDGET < 10**9
    task = random_scene(ur5, seed)
    scene = task.scene()
    alone = cfpath.plan(ur5, scene, task.start, task.goal, task.duration, task.clearance)
    with_fallback = cfpath.plan(ur5, scene, task.start, task.goal, task.duration, task.clearance, fallback="ompl")
    assert with_fallback.route == "local"
    assert len(alone.windows) == len(with_fallback.windows)
    for a, b in zip(alone.windows, with_fallback.windows):
        assert (a.t_start, a.period, a.obstacles) == (b.t_start, b.period, b.obstacles)
        assert np.array_equal(a.amplitude, b.amplitude)
    assert alone.min_clearance == with_fallback.min_clearance

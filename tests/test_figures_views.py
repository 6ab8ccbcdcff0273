"""What the figures show, checked against the plan's own numbers: clearance over time with d0 and the certified
bound, joint limits and scale floors, the orthographic path views in depth order, far obstacles kept out of scale."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pytest

import cfpath
from cfpath import figures
from cfpath._validate import MAX_COORDINATE
from cfpath.figures.common import LIMIT_ZOOM_OUT, SCALE_FLOOR_RELATIVE
from cfpath.figures.workspace import robot_reach, workspace

from .conftest import window_plan

ARM6_START = np.array([0.0, 0.0, 1.5708, 0.0, 0.0, 0.0])
ARM6_GOAL = np.array([1.2, 0.4, 1.9, 0.0, 0.5, 0.0])
PLANNED_COLOR = "#1f77b4"


class ClearanceRollout(NamedTuple):
    """The attributes the figures read from a rollout, with clearance samples (like cfpath.Rollout)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    q_des: np.ndarray
    qd_des: np.ndarray
    clearance_t: np.ndarray
    clearance: np.ndarray
    obstacle_names: tuple[str, ...]


@pytest.fixture(scope="module")
def planned(arm6) -> cfpath.Plan:
    """The paper's optimised single-sphere study, really planned (with its certificate)."""
    scene = cfpath.Scene([cfpath.Sphere([0.35, 0.25, 0.40], 0.05, name="sphere"),
                          cfpath.Box([0.6, -0.5, 0.2], [0.1, 0.1, 0.1], name="box")])
    return cfpath.plan(arm6, scene, ARM6_START, ARM6_GOAL, 10.0, 0.05)


@pytest.fixture(scope="module")
def rollout(planned) -> ClearanceRollout:
    t, q, qd, qdd = planned.trajectory.sample(0.02)
    q_run = q + 2e-3 * np.sin(t)[:, None]
    tau = np.array([planned.robot.inverse_dynamics(*row) for row in zip(q_run, qd, qdd)])
    clearance = np.array([planned.scene.distances(planned.robot, qk) for qk in q_run[::5]])
    # stored in the other order than the scene's: the figure must match them by name
    return ClearanceRollout(t, q_run, qd, qdd, tau, q, qd, t[::5], clearance[:, ::-1], planned.scene.names[::-1])


def _lines(ax, color: str) -> list:
    return [line for line in ax.get_lines() if line.get_color() == color and len(line.get_xdata()) > 2]


def _levels(ax, color: str) -> list[float]:
    return [float(line.get_ydata()[0]) for line in ax.get_lines()
            if line.get_color() == color and len(set(np.asarray(line.get_ydata(), float))) == 1]


# -- clearance over time ---------------------------------------------------------------------------------------------


def test_clearance_figure_draws_the_distances_d0_and_the_certified_bound(planned, rollout, tmp_path):
    fig = figures.clearance_figure(planned, rollout)
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == len(planned.scene)
    robot, certificate = planned.robot, planned.certificate
    assert certificate is not None
    for o, (ax, name) in enumerate(zip(axes, planned.scene.names)):
        assert ax.get_title().startswith(name)
        (line,) = _lines(ax, PLANNED_COLOR)
        t, d = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
        # The drawn distance is the robot-obstacle distance at those times (re-measured through Scene.closest).
        for k in range(0, len(t), 60):
            q = planned.trajectory(t[k])[0]
            closest = {c.obstacle: c.distance for c in planned.scene.closest(robot, q, gradient=False)}
            assert d[k] == pytest.approx(closest[name], abs=1e-6)
        # Its minimum agrees with the plan's, and never goes below the certified bound.
        assert d.min() >= certificate.obstacle_lower_bound[o] - 1e-9
        assert d.min() == pytest.approx(planned.obstacle_clearance[name], abs=2e-3)
        assert planned.clearance in _levels(ax, "#d62728")
        assert float(certificate.obstacle_lower_bound[o]) in _levels(ax, "#2ca02c")
        assert 0.0 in _levels(ax, "black")
        lo, hi = ax.get_ylim()
        assert lo <= 0.0 and hi >= planned.clearance  # contact and d0 always in view
        # The executed clearance is the rollout's, matched by obstacle name.
        (executed,) = _lines(ax, "#ff7f0e")
        column = list(rollout.obstacle_names).index(name)
        np.testing.assert_array_equal(executed.get_ydata(), rollout.clearance[:, column])
    fig.savefig(tmp_path / "clearance.png", dpi=60)


def test_clearance_figure_shows_the_nearest_obstacles(arm6):
    """Panels for the nearest obstacles in the workspace; the farther ones and those outside it are listed."""
    ring = [cfpath.Sphere([0.0, -0.5 - 0.06 * k, 0.2], 0.02, name=f"ring{k}") for k in range(8)]
    scene = cfpath.Scene([*ring, cfpath.Sphere([0.35, 0.1, 0.45], 0.05, name="near"),
                          cfpath.Sphere([MAX_COORDINATE, 0, 0], 1, name="moon")])
    plan = window_plan(arm6, scene, ARM6_GOAL)
    fig = figures.clearance_figure(plan)
    titles = [ax.get_title().split(":")[0] for ax in fig.axes if ax.get_visible()]
    assert len(titles) == figures.clearance.MAX_OBSTACLE_PANELS
    distances = {name: float(np.min(figures.clearance.planned_clearance(plan, np.linspace(0, 5, 100))[:, k]))
                 for k, name in enumerate(scene.names)}
    nearest = sorted((d, name) for name, d in distances.items() if name != "moon")[: len(titles)]
    assert set(titles) == {name for _, name in nearest}
    hidden = [name for name in scene.names if name not in titles and name != "moon"]
    assert all(name in fig.get_suptitle() for name in hidden)  # listed as not shown
    assert "moon" in fig.get_suptitle() and "outside the robot's workspace" in fig.get_suptitle()
    empty = figures.clearance_figure(window_plan(arm6, cfpath.Scene(), ARM6_GOAL))
    assert "no obstacles" in " ".join(t.get_text() for ax in empty.axes for t in ax.texts)
    only_far = figures.clearance_figure(window_plan(arm6, cfpath.Scene([scene.obstacles[-1]]), ARM6_GOAL))
    assert "moon" in " ".join(t.get_text() for ax in only_far.axes for t in ax.texts)


# -- joint figures: limits and scale ---------------------------------------------------------------------------------


def test_joint_figure_floors_the_scale_of_joints_that_do_not_move(arm6, tmp_path):
    """Round-off of 1e-7 rad on a joint that does not move is drawn flat: its axis spans the scale floor."""
    plan = window_plan(arm6, cfpath.Scene(), ARM6_GOAL)  # joints 4 and 6 do not move
    t, q, qd, qdd = plan.trajectory.sample(0.01)
    noise = np.zeros_like(q)
    noise[:, 5] = 1e-7 * np.sin(7.0 * t)
    fake = ClearanceRollout(t, q + noise, qd, qdd, np.zeros_like(q), q, qd, t, np.zeros((len(t), 0)), ())
    fig = figures.joint_figure(plan, "position", fake)
    spans = [np.ptp(plan.trajectory(t)[0][:, j]) for j in range(arm6.nq)]
    floor = SCALE_FLOOR_RELATIVE * max(spans)
    lo, hi = fig.axes[5].get_ylim()
    assert hi - lo >= floor  # 1e-7 rad would otherwise fill the axis
    assert 1e-7 / (hi - lo) < 1e-3
    lo, hi = fig.axes[0].get_ylim()  # a moving joint: its own span (and a limit within reach)
    assert hi - lo < 1.15 * LIMIT_ZOOM_OUT * spans[0]
    for ax in fig.axes[: arm6.nq]:
        assert not ax.yaxis.get_offset_text().get_text()  # no "−1.57"-style offset label
        assert not ax.yaxis.get_major_formatter().get_useOffset()
    fig.savefig(tmp_path / "floor.png", dpi=60)


def test_joint_figures_state_and_draw_the_limits(arm6):
    """Position limits (lower/upper) and velocity limits (±) are in every title, and drawn where within reach."""
    goal = np.array(arm6.upper) - 0.05  # near the upper limit of every joint: lines must show
    goal = np.minimum(goal, np.array(arm6.home) + 1.5)
    plan = window_plan(arm6, cfpath.Scene(), goal)
    fig = figures.joint_figure(plan, "position")
    drawn = 0
    for j, ax in enumerate(fig.axes[: arm6.nq]):
        title = ax.get_title()
        if np.isclose(-arm6.lower[j], arm6.upper[j]):
            assert f"±{arm6.upper[j]:.3g} rad" in title
        else:
            assert f"{arm6.lower[j]:.3g} … {arm6.upper[j]:.3g} rad".replace("-", "−") in title
        levels = _levels(ax, "#d62728")
        q = plan.trajectory(np.linspace(0.0, 5.0, 200))[0][:, j]
        if arm6.upper[j] <= q.max() + 0.5 * max(np.ptp(q), 1e-4):  # well within reach: the line is there
            assert arm6.upper[j] in levels
        drawn += arm6.upper[j] in levels
        assert all(arm6.lower[j] <= level <= arm6.upper[j] for level in levels)
    assert drawn >= 3
    fig = figures.joint_figure(plan, "velocity")
    for j, ax in enumerate(fig.axes[: arm6.nq]):
        assert f"±{arm6.velocity_limit[j]:.3g} rad/s" in ax.get_title()
    fig = figures.joint_figure(plan, "acceleration")  # arm6's acceleration limits are given (cfpath.model.dh)
    assert arm6.motion_limits_given[0]
    for j, ax in enumerate(fig.axes[: arm6.nq]):
        assert f"±{arm6.acceleration_limit[j]:.3g} rad/s²" in ax.get_title()
        assert all(abs(abs(level) - arm6.acceleration_limit[j]) < 1e-9 for level in _levels(ax, "#d62728"))
    ur5 = cfpath.load_robot("ur5")  # the generic defaults: enforced on every plan, drawn and named as defaults
    fig = figures.joint_figure(window_plan(ur5, cfpath.Scene(), np.array(ur5.home) + 0.3), "acceleration")
    assert "generic default acceleration limits" in fig.get_suptitle()
    for ax in fig.axes[: ur5.nq]:
        assert "±5 rad/s²" in ax.get_title()


# -- the path figure -------------------------------------------------------------------------------------------------


def _view_axes(fig) -> dict[str, object]:
    return {ax.get_title().split(" ")[0]: ax for ax in fig.axes if ax.name != "3d" and ax.get_title()}


def test_path_views_project_the_tool_path(planned, tmp_path):
    fig = figures.path_figure(planned)
    views = _view_axes(fig)
    assert set(views) == {"top", "front", "side"}
    t = np.linspace(0.0, planned.duration, 300)
    tool = planned.robot.tool_positions(planned.trajectory(t)[0])
    for name, (h, v) in (("top", (0, 1)), ("front", (0, 2)), ("side", (1, 2))):
        ax = views[name]
        pieces = _lines(ax, PLANNED_COLOR)
        x = np.concatenate([p.get_xdata() for p in pieces])
        y = np.concatenate([p.get_ydata() for p in pieces])
        drawn = np.unique(np.round(np.column_stack([x, y]), 12), axis=0)
        expected = np.unique(np.round(tool[:, [h, v]], 12), axis=0)
        np.testing.assert_allclose(drawn, expected, atol=1e-12)
        assert ax.get_aspect() == 1.0  # one scale on both axes
    fig.savefig(tmp_path / "path.png", dpi=60)


def test_path_views_draw_in_depth_order(ur5):
    """In the top view, path pieces above the sphere's centre are drawn over it, those below under it."""
    goal = ur5.home + np.array([1.2, 0.4, -0.5, 0.3, 0.5, 0.0])
    mid = ur5.tool_position(cfpath.Trajectory.quintic(ur5.home, goal, 5.0)(2.5)[0])
    center = mid + np.array([0.0, 0.0, 0.15])
    plan = window_plan(ur5, cfpath.Scene([cfpath.Sphere(center, 0.05)]), goal)
    views = _view_axes(figures.path_figure(plan))
    above = below = 0
    for name, axis, sign in (("top", 2, 1.0), ("front", 1, -1.0), ("side", 0, 1.0)):
        ax = views[name]
        (sphere,) = ax.patches
        for piece in _lines(ax, PLANNED_COLOR):
            x, y = np.asarray(piece.get_xdata()), np.asarray(piece.get_ydata())
            t = np.linspace(0.0, 5.0, 300)
            tool = ur5.tool_positions(plan.trajectory(t)[0])
            h, v = {"top": (0, 1), "front": (0, 2), "side": (1, 2)}[name]
            k = [int(np.argmin(np.hypot(tool[:, h] - xi, tool[:, v] - yi))) for xi, yi in zip(x, y)]
            depth = sign * (tool[k, axis].mean() - center[axis])  # towards the viewer
            if abs(depth) > 1e-3:
                assert (piece.get_zorder() > sphere.get_zorder()) == (depth > 0), (name, depth)
                above += depth > 0
                below += depth < 0
    assert above >= 1 and below >= 1, (above, below)  # the path passes in front of and behind the sphere


def test_far_obstacle_leaves_the_path_figure_at_the_robots_scale(arm6, tmp_path):
    scene = cfpath.Scene([cfpath.Sphere([0.35, 0.1, 0.45], 0.05), cfpath.Sphere([MAX_COORDINATE, 0.0, 0.0], 0.5, name="moon")])
    plan = window_plan(arm6, scene, ARM6_GOAL, [0.0, -0.12, 0.1, 0.0, 0.0, 0.0])
    fig = figures.path_figure(plan)
    half = workspace(arm6).half
    for ax in fig.axes:
        for lim in (ax.get_xlim(), ax.get_ylim()):
            assert max(abs(lim[0]), abs(lim[1])) <= half
    assert "moon" in fig.get_suptitle() and "outside the robot's workspace" in fig.get_suptitle()
    assert all(len(ax.patches) == 1 for ax in _view_axes(fig).values())  # only the near sphere is drawn
    for name, made in (("path", fig), ("clearance", figures.clearance_figure(plan))):  # the figures with obstacles
        made.savefig(tmp_path / f"{name}.png", dpi=50)
        assert (tmp_path / f"{name}.png").stat().st_size < 400_000


def test_robot_reach_bounds_every_point_of_the_robot(any_robot):
    """No joint origin nor tool position is farther from the base than the reach bound, in any configuration."""
    from cfpath.figures.workspace import joint_origins

    from .conftest import random_configurations

    reach = robot_reach(any_robot)
    for q in random_configurations(any_robot, 50, seed=3):
        assert np.linalg.norm(joint_origins(any_robot, q), axis=1).max() <= reach + 1e-9
    assert reach < 3.0  # and it is a tight enough bound to frame by (these arms reach about 1 m)

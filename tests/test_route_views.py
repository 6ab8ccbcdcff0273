"""The global route's waypoints (issue 18) in the figures, the MeshCat scene / HTML replay and the CLI's table: a plan
on the wall of ``test_global_route`` (which the local method cannot clear) made with ``fallback="ompl"``.

The marker positions are checked against the waypoints themselves and their tool positions computed here with
Pinocchio's forward kinematics of the tool frame (not the drawing code's), and the times the joint figure marks
against the trajectory evaluated at those times.
"""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

import cfpath
from cfpath import cli, viz
from cfpath.figures import joint_figure, path_figure
from cfpath.figures.path import VIEWS
from cfpath.planning import global_route as gr
from cfpath.viz.controls import REPLAY_PROPERTY

from .conftest import window_plan
from .test_global_route import CLEARANCE, GOAL, wall
from .test_viz import by_type, commands

LABEL = "global route waypoints"


@pytest.fixture(scope="module")
def scene() -> cfpath.Scene:
    return cfpath.Scene(wall())


@pytest.fixture(scope="module")
def duration(arm6, scene) -> float:
    route = gr.find_route(arm6, scene, arm6.home, GOAL, CLEARANCE, seed=0, self_clearance=None)
    return round(max(10.0, 1.05 * gr.route_duration(arm6, route.waypoints)), 3)


@pytest.fixture(scope="module")
def plan(arm6, scene, duration) -> cfpath.Plan:
    found = cfpath.plan(arm6, scene, arm6.home, GOAL, duration, CLEARANCE, fallback="ompl", self_clearance=None)
    assert found.route == "global" and found.route_waypoints is not None and len(found.route_waypoints) >= 3
    return found


@pytest.fixture(scope="module")
def local_plan(arm6) -> cfpath.Plan:
    return window_plan(arm6, cfpath.Scene([cfpath.Sphere([0.35, 0.1, 0.45], 0.05)]), GOAL, [0.0, -0.12, 0.1, 0, 0, 0])


def tool_points(robot: cfpath.Robot, q: np.ndarray) -> np.ndarray:
    """Tool-frame origins ``(k, 3)`` [m] by Pinocchio's forward kinematics, independent of the drawing code."""
    model = robot.model
    data = model.createData()
    frame = model.getFrameId(robot.tool_frame)
    out = []
    for row in q:
        pin.framesForwardKinematics(model, data, row)
        out.append(data.oMf[frame].translation.copy())
    return np.array(out)


def route_lines(fig) -> list:
    return [line for ax in fig.axes for line in ax.get_lines() if line.get_label() == LABEL]


def legend_labels(fig) -> list[str]:
    return [text.get_text() for legend in fig.legends for text in legend.get_texts()]


def test_tool_points_agree_with_the_robot(arm6, plan):
    np.testing.assert_allclose(tool_points(arm6, plan.route_waypoints),
                               [arm6.tool_position(q) for q in plan.route_waypoints], atol=1e-12)


def test_path_figure_marks_the_route_waypoints_at_their_tool_positions(arm6, plan, local_plan):
    expected = tool_points(arm6, np.asarray(plan.route_waypoints))
    fig = path_figure(plan)
    lines = route_lines(fig)
    assert len(lines) == 1 + len(VIEWS)  # the perspective and every orthographic view
    assert LABEL in legend_labels(fig)
    three_d = [line for line in lines if hasattr(line, "get_data_3d")]
    assert len(three_d) == 1
    np.testing.assert_allclose(np.column_stack(three_d[0].get_data_3d()), expected, atol=1e-9)
    flat = [line for line in lines if not hasattr(line, "get_data_3d")]
    for line, (_, (h, v), _) in zip(flat, VIEWS, strict=True):
        np.testing.assert_allclose(np.column_stack(line.get_data()), expected[:, [h, v]], atol=1e-9)
        assert line.get_linestyle() == "None" and line.get_marker() not in (None, "None", "")
    local = path_figure(local_plan)
    assert not route_lines(local) and LABEL not in legend_labels(local)


def test_position_figure_marks_the_waypoints_where_the_trajectory_passes_them(arm6, plan, local_plan):
    wp = np.asarray(plan.route_waypoints)
    fig = joint_figure(plan, "position")
    lines = route_lines(fig)
    assert len(lines) == arm6.nq and LABEL in legend_labels(fig)
    for j, line in enumerate(lines):
        t, y = (np.asarray(a, dtype=float) for a in line.get_data())
        np.testing.assert_allclose(y, wp[:, j], atol=1e-12)
        assert t[0] == 0.0 and abs(t[-1] - plan.duration) < 1e-9 and np.all(np.diff(t) > 0.0)
        np.testing.assert_allclose(plan.trajectory(t)[0][:, j], wp[:, j], atol=1e-9)  # it passes them then
    assert not route_lines(joint_figure(plan, "velocity"))  # configurations: the position figure only
    local = joint_figure(local_plan, "position")
    assert not route_lines(local) and LABEL not in legend_labels(local)


def _translations(cmds: list[dict], prefix: str) -> dict[str, np.ndarray]:
    return {path: np.array(c["matrix"]).reshape(4, 4).T[:3, 3]
            for path, c in by_type(cmds, "set_transform").items() if path.startswith(prefix)}


def test_scene_html_has_the_route_markers_at_the_tool_positions(arm6, plan, local_plan, tmp_path):
    expected = tool_points(arm6, np.asarray(plan.route_waypoints))
    page = viz.write_scene_html(plan, tmp_path / "scene.html").read_text(encoding="utf-8")
    cmds = commands(page)
    objects = by_type(cmds, "set_object")
    markers = [f"/meshcat/route/waypoint_{k}" for k in range(len(expected))]
    for path in markers:
        assert path in objects, path
    assert f"/meshcat/route/waypoint_{len(expected)}" not in objects
    assert "/meshcat/route/polyline" in objects
    placed = _translations(cmds, "/meshcat/route/waypoint_")
    np.testing.assert_allclose(np.array([placed[p] for p in markers]), expected, atol=1e-9)
    caption = json.loads(next(c["value"] for c in cmds if c["type"] == "set_property" and c["property"] == REPLAY_PROPERTY))
    assert LABEL in caption["info"]  # the caption's legend
    local = commands(viz.scene_html(local_plan))
    assert not [c for c in local if c.get("path", "").startswith("/meshcat/route")]


def test_cli_table_shows_the_global_route(arm6, duration, tmp_path, monkeypatch, capsys):
    boxes = "\n".join(
        f"[[obstacles]]\ntype = \"box\"\ncenter = {list(map(float, b.center))}\nsize = {list(map(float, b.size))}\n"
        f"rpy = {list(map(float, b.rpy))}\n" for b in wall())
    scenario = tmp_path / "wall.toml"
    scenario.write_text(
        f'robot = "arm6"\nstart = "home"\ngoal = {GOAL.tolist()}\nduration = {duration}\nclearance = {CLEARANCE}\n'
        f'self_clearance = false\nfallback = "ompl"\nseed = 0\n\n{boxes}', encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    code = cli.main(["plan", str(scenario), "--out", "out", "--no-figures", "--no-html", "--csv-rate", "0"])
    out = capsys.readouterr().out
    assert code == 0
    lines = out.splitlines()
    header = next(k for k, line in enumerate(lines) if line.split()[:3] == ["run", "mode", "route"])
    row = lines[header + 1].split()
    assert row[0] == "wall" and row[2] == "global"
    report = json.loads(next((tmp_path / "out").rglob("report.json")).read_text())
    assert report["plan"]["route"] == "global"
    route = gr.find_route(arm6, cfpath.Scene(wall()), arm6.home, GOAL, CLEARANCE, seed=0, self_clearance=None)
    np.testing.assert_allclose(report["plan"]["route_waypoints_rad"], route.waypoints, rtol=0.0, atol=1e-12)

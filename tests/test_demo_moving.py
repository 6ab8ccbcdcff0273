"""``cfpath demo --moving`` (issue 17, item 5): a sphere crossing the arm's path at 0.2 m/s; the static plan collides,
the replanned rollout clears it; the figures and the HTML replay, whose obstacle moves. In-process, checked against
independent Coal queries and the sphere's own kinematics."""

from __future__ import annotations

import csv
import json
import math
import re
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

import cfpath
from cfpath import cli, viz
from cfpath.cli.demo import MOVING_SCENARIO, frozen
from cfpath.io.scenario import load_scenario, parse_scenario
from cfpath.viz.controls import REPLAY_NODE, REPLAY_PROPERTY

from .test_moving import dense_moving
from .test_viz import _red, animation, browser, by_type, commands  # noqa: F401  (browser: the fixture)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


class _Rows:
    """Configurations at given times as a callable trajectory (positions only)."""

    def __init__(self, q):
        self.q = q

    def __call__(self, t):
        return self.q, None, None


def test_the_sphere_crosses_the_nominal_tool_path_at_mid_time():
    scenario = parse_scenario(MOVING_SCENARIO)
    robot = scenario.load_robot()
    args = scenario.plan_arguments(robot)
    nominal = cfpath.Trajectory.quintic(args["start"], args["goal"], args["duration"])
    ball = scenario.scene().obstacles[0]
    centre = np.array(ball.center) + 2.5 * np.array(ball.motion.velocity)  # c + v t, by hand
    assert np.linalg.norm(centre - robot.tool_position(nominal(2.5)[0])) < 1e-3
    assert math.isclose(np.linalg.norm(ball.motion.velocity), 0.2)
    still = frozen(scenario.scene(), 1.0).obstacles[0]
    assert still.motion is None
    np.testing.assert_allclose(still.center, np.array(ball.center) + np.array(ball.motion.velocity), atol=1e-12)


def test_the_example_file_is_the_demo_scenario():
    demo, example = parse_scenario(MOVING_SCENARIO), load_scenario(EXAMPLES / "moving_crossing.toml")
    robot = demo.load_robot()
    a, b = demo.plan_arguments(robot), example.plan_arguments(robot)
    for key in a:
        if a[key] is None or isinstance(a[key], str):
            assert a[key] == b[key], key
        else:
            np.testing.assert_allclose(a[key], b[key], err_msg=key)
    x, y = demo.obstacles[0], example.obstacles[0]
    assert type(x) is type(y) and x.name == y.name and demo.controller == example.controller
    np.testing.assert_allclose(x.center, y.center)
    np.testing.assert_allclose(x.motion.velocity, y.motion.velocity)


@pytest.fixture(scope="module")
def demo_out(tmp_path_factory) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("demo-moving") / "out"
    import contextlib
    import io

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        code = cli.main(["demo", "--moving", "--out", str(out), "--quiet"])
    assert code == 0
    return out, buffer.getvalue()


def _csv(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_demo_moving_static_collides_and_replanned_clears(demo_out, arm6):
    out, stdout = demo_out
    lines = {m.group(1): m.group(0) for m in re.finditer(r"^(static|replanned) +-?\d.*$", stdout, re.MULTILINE)}
    assert "collides" in lines["static"] and "clear" in lines["replanned"]
    assert "replanned / static: energy" in stdout
    report = json.loads((out / "report.json").read_text())
    static, replanned = report["runs"]
    d0 = MOVING_SCENARIO["clearance"]
    assert static["executed min [m]"] < 0.0 and replanned["replans"] >= 1 \
        and replanned["replans"] + replanned["held"] >= 80 and replanned["stops"] == 0
    truth = parse_scenario(MOVING_SCENARIO).scene()
    for run, row in (("static", static), ("replanned", replanned)):
        header, rows = _csv(out / run / "rollout.csv")
        t = rows[:, header.index("t")]
        q = rows[:, [header.index(f"q_{n}") for n in arm6.joint_names]]
        dense = dense_moving(arm6, truth, _Rows(q), t)[:, 0]  # independent Coal, the sphere at c + v t
        np.testing.assert_allclose(dense, rows[:, header.index("d_ball")], atol=1e-6)
        assert abs(dense.min() - row["executed min [m]"]) < 5e-3  # 10 ms clearance samples vs 10 ms CSV rows
    header, rows = _csv(out / "replanned" / "rollout.csv")
    err = np.abs(rows[:, [header.index(f"q_des_{n}") for n in arm6.joint_names]]
                 - rows[:, [header.index(f"q_{n}") for n in arm6.joint_names]]).max(axis=0)
    slack = float(truth.checker(arm6).reach @ err)  # what the tracking error can move the arm's surface by
    assert replanned["executed min [m]"] >= d0 - slack - 1e-3  # 1 mm: the continuous motion between samples
    assert replanned["executed min [m]"] > static["executed min [m]"] + 0.1


def test_demo_moving_writes_the_distance_figure_and_both_runs(demo_out):
    out, _ = demo_out
    image = mpimg.imread(out / "distance.png")
    assert image.shape[0] > 300 and image[..., :3].std() > 0.05
    for run in ("static", "replanned"):
        for name in ("trajectory.csv", "rollout.csv", "report.json", "scene.html", "path.png", "clearance.png"):
            assert (out / run / name).is_file(), f"{run}/{name}"
    assert sorted(p.name for p in out.parent.iterdir()) == ["out"], "no temporary folder or lock left behind"


def test_demo_moving_replay_animates_the_sphere(demo_out):
    out, _ = demo_out
    cmds = commands((out / "replanned" / "scene.html").read_text(encoding="utf-8"))
    keys = animation(cmds)["/meshcat/obstacles/ball"][".position"]
    ball = parse_scenario(MOVING_SCENARIO).scene().obstacles[0]
    times = np.array([k["time"] for k in keys]) / 30.0  # frames at 30 fps from t = 0
    expected = np.array(ball.center) + np.outer(times, ball.motion.velocity)
    np.testing.assert_allclose([k["value"] for k in keys], expected, atol=1e-9)
    assert times[-1] == pytest.approx(MOVING_SCENARIO["duration"], abs=1.0 / 30.0)


def test_moving_obstacles_get_animation_tracks_and_a_timed_closest_approach(arm6):
    goal = np.array(MOVING_SCENARIO["goal"])
    nominal = cfpath.Trajectory.quintic(arm6.home, goal, 5.0)
    mid = arm6.tool_position(nominal(2.5)[0])
    v, w = np.array([0.0, 0.2, 0.0]), np.array([0.0, 0.0, 0.5])
    ball = cfpath.Sphere(mid - 2.5 * v + [0.0, 0.0, 0.2], 0.05, name="ball", motion=cfpath.Linear(velocity=v))
    bar = cfpath.Box([0.6, -0.4, 0.3], [0.2, 0.04, 0.04], name="bar", motion=cfpath.Linear(angular_velocity=w))
    post = cfpath.Cylinder([-0.5, 0.5, 0.3], 0.03, 0.3, name="post")
    scene = cfpath.Scene([ball, bar, post])
    plan = cfpath.plan(arm6, scene, arm6.home, goal, 5.0, 0.05, bump_kind="smooth")
    page = viz.scene_html(plan, fps=10.0)
    cmds = commands(page)
    tracks = animation(cmds)
    assert "/meshcat/obstacles/post" not in tracks  # a fixed obstacle is not animated
    t = np.arange(51) / 10.0
    np.testing.assert_allclose([k["value"] for k in tracks["/meshcat/obstacles/ball"][".position"]],
                               np.array(ball.center) + np.outer(t, v), atol=1e-9)
    # the bar turns about z at 0.5 rad/s: its quaternion (x, y, z, w) is that of a rotation by 0.5 t about z
    quat = np.array([k["value"] for k in tracks["/meshcat/obstacles/bar"][".quaternion"]])
    np.testing.assert_allclose(np.abs(quat), np.abs(np.column_stack(
        [np.zeros((51, 2)), np.sin(0.25 * t), np.cos(0.25 * t)])), atol=1e-9)
    # the closest approach shown: brute force over the frames, every obstacle where it is at the frame's time
    q = plan.trajectory(t)[0]
    dense = dense_moving(arm6, scene, _Rows(q), t)
    k = int(np.argmin(dense.min(axis=1)))
    marker = np.array(by_type(cmds, "set_transform")["/meshcat/closest/obstacle_point"]["matrix"]).reshape(4, 4).T
    centre = np.array(ball.center) + t[k] * v
    assert int(np.argmin(dense[k])) == 0  # on the ball: a point of its surface at that time
    assert abs(np.linalg.norm(marker[:3, 3] - centre) - 0.05) < 1e-6
    replay = next(json.loads(c["value"]) for c in cmds
                  if c["type"] == "set_property" and c["path"] == REPLAY_NODE and c["property"] == REPLAY_PROPERTY)
    caption = re.search(r"closest approach along the replay ([\d.-]+) mm at t = ([\d.]+) s", replay["info"])
    assert caption, "the caption names the closest approach along the replay"
    assert float(caption.group(1)) == pytest.approx(1e3 * dense.min(), abs=0.06)
    assert float(caption.group(2)) == pytest.approx(t[k], abs=1e-9)
    assert replay["closest"] == pytest.approx(t[k], abs=1e-9)  # the slider's mark and the page's opening frame


def test_browser_shows_the_sphere_moving(browser, demo_out):  # noqa: F811 (the fixture imported above)
    """In Chromium, the replanned demo's page at the first and the last frame: the red sphere is elsewhere."""
    import io
    import time

    page = demo_out[0] / "replanned" / "scene.html"
    browser.get(page.as_uri())
    deadline = time.monotonic() + 20.0
    while not browser.execute_script("return window.cfpathSceneLoaded === true"):
        assert time.monotonic() < deadline, "the scene did not load"
        time.sleep(0.05)
    frames = "var done = arguments[0]; requestAnimationFrame(() => requestAnimationFrame(() => done(true)));"
    centroids = []
    for t in (0.0, MOVING_SCENARIO["duration"]):
        browser.execute_script(f"window.cfpathControls.seek({t});")
        browser.execute_async_script(frames)
        image = mpimg.imread(io.BytesIO(browser.get_screenshot_as_png()))[..., :3]
        mask = _red(image)
        assert mask.mean() > 0.0005, f"no red sphere on screen at t = {t} s"
        rows, cols = np.nonzero(mask)
        centroids.append((rows.mean(), cols.mean()))
    moved = np.hypot(centroids[1][0] - centroids[0][0], centroids[1][1] - centroids[0][1])
    assert moved > 20.0, f"the sphere moved {moved:.1f} px on screen over the replay"

"""MeshCat views: the static page carries the scene and the replay animation, renders in a real browser, and the live
server listens on 127.0.0.1 only and is cleaned up."""

from __future__ import annotations

import base64
import io
import math
import os
import re
import subprocess
import sys
import time
import urllib.request
import warnings
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest
import umsgpack

import cfpath
from cfpath import viz
from cfpath._validate import MAX_COORDINATE
from cfpath.figures.workspace import obstacle_points, workspace

from .conftest import window_plan

ARM6_GOAL = np.array([1.2, 0.4, 1.9, 0.0, 0.5, 0.0])
FPS = 30.0


make_plan = window_plan


@pytest.fixture(scope="module")
def arm6_plan(arm6) -> cfpath.Plan:
    scene = cfpath.Scene([cfpath.Sphere([0.35, 0.1, 0.45], 0.05)])
    return make_plan(arm6, scene, ARM6_GOAL, [0.0, -0.12, 0.1, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def ur5_plan(ur5) -> cfpath.Plan:
    goal = ur5.home + np.array([1.2, 0.4, -0.5, 0.3, 0.5, 0.0])
    mid = ur5.tool_position(cfpath.Trajectory.quintic(ur5.home, goal, 5.0)(2.5)[0])
    return make_plan(ur5, cfpath.Scene([cfpath.Sphere(mid + np.array([0.0, 0.0, 0.15]), 0.05)]), goal)


@pytest.fixture(scope="module")
def arm6_html(arm6_plan) -> str:
    return viz.scene_html(arm6_plan, fps=FPS)


@pytest.fixture(scope="module")
def ur5_html(ur5_plan) -> str:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # every UR5 mesh must load
        return viz.scene_html(ur5_plan, fps=FPS)


def commands(page: str) -> list[dict]:
    """The MeshCat commands embedded in a scene_html page, decoded."""
    match = re.search(r"var cfpathCommands = \[\n(.*?)\n\];", page, re.DOTALL)
    assert match, "no command list in the page"
    return [umsgpack.unpackb(base64.b64decode(blob)) for blob in re.findall(r'"([A-Za-z0-9+/=]+)"', match.group(1))]


def by_type(cmds: list[dict], kind: str) -> dict[str, dict]:
    return {c["path"]: c for c in cmds if c["type"] == kind}


def animation(cmds: list[dict]) -> dict[str, dict]:
    """Animated node path → {track name: keys}."""
    anims = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anims) == 1
    return {a["path"]: {t["name"]: t["keys"] for t in a["clip"]["tracks"]} for a in anims[0]["animations"]}


def visual_paths(robot: cfpath.Robot, group: str = "visuals") -> list[str]:
    model = robot.visual_model if group == "visuals" else robot.collision_model
    return [f"/meshcat/{viz.ROBOT_NODE}/{group}/{go.name}" for go in model.geometryObjects]


# -- the static page -------------------------------------------------------------------------------------------------


def test_scene_html_is_a_self_contained_page(arm6_html):
    assert arm6_html.lstrip().startswith("<!DOCTYPE html>") and arm6_html.rstrip().endswith("</html>")
    assert "new MeshCat.Viewer" in arm6_html
    assert "<script src" not in arm6_html and "http://" not in arm6_html.split("<script>")[0]  # nothing to fetch
    assert "cfpath — arm6" in arm6_html


def test_scene_html_draws_robot_obstacles_paths_and_closest_approach(arm6_plan, arm6_html):
    cmds = commands(arm6_html)
    objects = by_type(cmds, "set_object")
    for path in visual_paths(arm6_plan.robot):
        assert path in objects, path
    obstacle = objects["/meshcat/obstacles/sphere0"]
    material = obstacle["object"]["materials"][0]
    assert material["transparent"] is True and 0.0 < material["opacity"] < 1.0
    assert material["color"] == viz.OBSTACLE_COLOR
    for path in ("paths/nominal", "paths/planned", "closest/robot_point", "closest/obstacle_point", "closest/segment"):
        assert f"/meshcat/{path}" in objects, path
    assert "/meshcat/paths/replayed" not in objects
    closest = min(arm6_plan.scene.closest(arm6_plan.robot, arm6_plan.trajectory(2.5)[0]), key=lambda c: c.distance)
    transforms = by_type(cmds, "set_transform")
    marker = np.array(transforms["/meshcat/closest/obstacle_point"]["matrix"]).reshape(4, 4).T
    np.testing.assert_allclose(marker[:3, 3], closest.obstacle_point, atol=1e-9)


def test_scene_html_carries_the_replay_animation(arm6_plan, arm6_html):
    cmds = commands(arm6_html)
    assert cmds[-1]["type"] == "set_animation"  # after every object it animates
    assert cmds[-1]["options"]["play"] is False
    tracks = animation(cmds)
    n_frames = math.floor(arm6_plan.duration * FPS + 1e-9) + 1
    for path in [*visual_paths(arm6_plan.robot), "/meshcat/markers/tool"]:
        assert set(tracks[path]) == {".position", ".quaternion"}, path
        assert [k["time"] for k in tracks[path][".position"]] == list(range(n_frames))
    tool = tracks["/meshcat/markers/tool"][".position"]
    np.testing.assert_allclose(tool[0]["value"], arm6_plan.robot.tool_position(arm6_plan.start), atol=1e-9)
    np.testing.assert_allclose(tool[-1]["value"], arm6_plan.robot.tool_position(arm6_plan.goal), atol=1e-9)
    # The robot's last keyframe is the goal configuration.
    robot = arm6_plan.robot
    model, data = robot.model, robot.model.createData()
    gdata = robot.visual_model.createData()
    import pinocchio as pin

    pin.forwardKinematics(model, data, arm6_plan.goal)
    pin.updateGeometryPlacements(model, data, robot.visual_model, gdata)
    last = robot.visual_model.geometryObjects[-1]
    keys = tracks[visual_paths(robot)[-1]][".position"]
    np.testing.assert_allclose(keys[-1]["value"], gdata.oMg[len(robot.visual_model.geometryObjects) - 1].translation)
    assert last.name in visual_paths(robot)[-1]


def test_scene_html_frames_the_camera(arm6_plan):
    cmds = commands(viz.scene_html(arm6_plan, camera_target=[0.0, 0.0, 0.3], camera_position=[1.0, 1.0, 1.0]))
    transforms = by_type(cmds, "set_transform")
    shift = np.array(transforms["/meshcat"]["matrix"]).reshape(4, 4).T
    np.testing.assert_allclose(shift[:3, 3], [0.0, 0.0, -0.3])  # the orbit target is moved to the origin
    for node in ("/Grid", "/Axes"):
        np.testing.assert_allclose(np.array(transforms[node]["matrix"]).reshape(4, 4).T, shift)
    camera = [c for c in cmds if c["type"] == "set_property" and c["path"] == "/Cameras/default/rotated/<object>"]
    assert camera[-1]["property"] == "position"
    np.testing.assert_allclose(camera[-1]["value"], [1.0, 0.7, -1.0])  # (x, z, -y) of position - target
    with pytest.raises(ValueError, match="camera"):
        viz.scene_html(arm6_plan, camera_target=[0.0, 0.0])


def _camera(cmds: list[dict]) -> tuple[np.ndarray, np.ndarray, float]:
    """Orbit target, camera position (base frame [m]) and vertical field of view [deg] of a page's commands."""
    transforms = by_type(cmds, "set_transform")
    target = -np.array(transforms["/meshcat"]["matrix"]).reshape(4, 4).T[:3, 3]
    props = {
        c["property"]: c["value"]
        for c in cmds
        if c["type"] == "set_property" and c["path"] == "/Cameras/default/rotated/<object>"
    }
    x, y, z = props["position"]  # MeshCat's y-up camera frame: (x, z, -y) of the base frame
    return target, target + np.array([x, -z, y]), float(props.get("fov", 75.0))


def _scene_points(plan: cfpath.Plan) -> np.ndarray:
    """Obstacles, tool paths and the robot's joints over the motion, base frame [m]."""
    t = np.linspace(0.0, plan.duration, 60)
    robot = plan.robot
    points = [obstacle_points(o) for o in plan.scene.obstacles]
    for traj in (plan.nominal, plan.trajectory):
        points.append(np.array([robot.tool_position(q) for q in traj(t)[0]]))
    data = robot.model.createData()
    import pinocchio as pin

    for q in plan.trajectory(t)[0]:
        pin.forwardKinematics(robot.model, data, q)
        points.append(np.array([data.oMi[j].translation for j in range(robot.model.njoints)]))
    return np.concatenate(points)


@pytest.mark.parametrize("name", ["arm6_plan", "ur5_plan"])
def test_default_camera_frames_the_whole_scene_from_above(name, request):
    plan = request.getfixturevalue(name)
    cmds = commands(viz.scene_html(plan))
    target, position, fov = _camera(cmds)
    transforms = by_type(cmds, "set_transform")
    shift = np.array(transforms["/meshcat"]["matrix"]).reshape(4, 4).T
    # The grid and the axes move with the scene: in the base frame the grid lies in the z = 0 plane, under the robot.
    for node in ("/Grid", "/Axes"):
        np.testing.assert_allclose(np.array(transforms[node]["matrix"]).reshape(4, 4).T, shift)
    grid = by_type(cmds, "set_object")["/Grid"]["object"]
    vertices = np.frombuffer(grid["geometries"][0]["data"]["attributes"]["position"]["array"].data, np.float32)
    vertices = vertices.reshape(-1, 3)
    assert np.all(vertices[:, 2] == 0.0)
    points = _scene_points(plan)
    lo, hi = points.min(axis=0), points.max(axis=0)
    assert (vertices[:, :2].min(axis=0) < lo[:2]).all() and (vertices[:, :2].max(axis=0) > hi[:2]).all()
    # A raised view: the camera is above the ground and looks down on the scene by 20-40°.
    offset = position - target
    elevation = math.degrees(math.asin(offset[2] / np.linalg.norm(offset)))
    assert position[2] > hi[2] and 20.0 <= elevation <= 40.0, (position, elevation)
    # Every point is inside the view frustum (for any window at least 4:3 wide), with a margin, and fills a fair
    # part of it; a narrow field of view and a distant camera keep the perspective distortion small.
    assert fov <= 45.0
    forward = -offset / np.linalg.norm(offset)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = points - position
    depth = rel @ forward
    half = math.tan(math.radians(fov) / 2.0)
    x, y = (rel @ right) / (depth * half * 4.0 / 3.0), (rel @ up) / (depth * half)  # in [-1, 1] on screen
    assert depth.min() > 0.5 * np.linalg.norm(offset)
    assert np.abs(x).max() < 0.95 and np.abs(y).max() < 0.95, (np.abs(x).max(), np.abs(y).max())
    assert y.max() < 0.75  # below the caption at the top left
    assert max(np.ptp(x), np.ptp(y)) > 0.8


def test_far_obstacle_does_not_blow_up_the_page(arm6, arm6_plan, arm6_html):
    """A sphere at the 1 km scene bound is drawn where it is, but the grid and the camera still fit the robot's
    workspace (beyond the bound an obstacle is refused: test_hardening)."""
    near = cfpath.Sphere([0.35, 0.1, 0.45], 0.05)
    far = cfpath.Sphere([MAX_COORDINATE, 0.0, 0.0], 0.5, name="far")
    plan = make_plan(arm6, cfpath.Scene([near, far]), ARM6_GOAL, [0.0, -0.12, 0.1, 0.0, 0.0, 0.0])
    page = viz.scene_html(plan, fps=FPS)
    assert len(page) < 1.05 * len(arm6_html)  # one more small sphere; same grid, same replay
    cmds = commands(page)
    transforms = by_type(cmds, "set_transform")
    pose = np.array(transforms["/meshcat/obstacles/far"]["matrix"]).reshape(4, 4).T
    np.testing.assert_allclose(pose[:3, 3], [MAX_COORDINATE, 0.0, 0.0])
    half = workspace(arm6).half
    grid = by_type(cmds, "set_object")["/Grid"]["object"]
    vertices = np.frombuffer(grid["geometries"][0]["data"]["attributes"]["position"]["array"].data, np.float32)
    vertices = vertices.reshape(-1, 3)
    assert np.abs(vertices).max() <= 1.5 * half + 0.6 + 0.5 and len(vertices) <= 2 * 2 * 81 * 80
    target, position, _ = _camera(cmds)
    assert np.linalg.norm(target) < half and np.linalg.norm(position - target) < 10.0 * half
    near_target, near_position, _ = _camera(commands(arm6_html))
    np.testing.assert_allclose(target, near_target, atol=1e-9)  # framed exactly as without the far sphere
    np.testing.assert_allclose(position, near_position, atol=1e-9)


def test_grid_size_is_capped():
    """Whatever it is asked to cover, the ground grid has at most 40 cells each side of the base."""
    from cfpath.viz.framing import GRID_MAX_CELLS, _grid

    for reach in (0.5, 3.0, 1e9):
        grid, cell = _grid(np.array([[reach, 0.0, 0.0], [-reach, 0.0, 0.0]]))
        vertices = grid.geometry.position.T
        assert len(vertices) <= 2 * 2 * (2 * GRID_MAX_CELLS + 1) * 2 * GRID_MAX_CELLS
        assert np.abs(vertices).max() <= GRID_MAX_CELLS * cell + 1e-6
        assert np.abs(vertices).max() >= min(1.5 * reach, GRID_MAX_CELLS * cell) - 1e-6  # and it covers what it can


def test_ur5_meshes_load_whole(ur5_plan, ur5_html):
    """example-robot-data .dae meshes become vertex-coloured triangle meshes (MeshCat drops multi-material ones)."""
    objects = by_type(commands(ur5_html), "set_object")
    colours = set()
    for path in visual_paths(ur5_plan.robot):
        obj = objects[path]["object"]
        geometry = obj["geometries"][0]
        assert geometry["type"] == "BufferGeometry", path
        attributes = geometry["data"]["attributes"]
        assert "color" in attributes, path
        assert np.frombuffer(geometry["data"]["index"]["array"].data, dtype=np.uint32).size > 300, path
        rgb = np.frombuffer(attributes["color"]["array"].data, dtype=np.float32).reshape(-1, 3)
        colours |= {tuple(np.round(c, 3)) for c in np.unique(rgb, axis=0)}
    assert len(colours) >= 3  # the UR5's grey, black and blue parts


def test_replay_a_rollout_path(arm6_plan):
    t, q, _, _ = arm6_plan.trajectory.sample(0.05)
    q = q + 1e-3
    cmds = commands(viz.scene_html(arm6_plan, q, times=t, fps=20.0))
    assert "/meshcat/paths/replayed" in by_type(cmds, "set_object")
    tool = animation(cmds)["/meshcat/markers/tool"][".position"]
    assert len(tool) == round(arm6_plan.duration * 20.0) + 1
    np.testing.assert_allclose(tool[0]["value"], arm6_plan.robot.tool_position(q[0]), atol=1e-12)
    frames = animation(commands(viz.scene_html(arm6_plan, q[:10])))  # rows taken as frames
    assert len(frames["/meshcat/markers/tool"][".position"]) == 10


def test_bad_replay_input_is_rejected(arm6_plan):
    with pytest.raises(ValueError, match=r"q_path must be shaped \(n, 6\)"):
        viz.scene_html(arm6_plan, np.zeros((5, 3)))
    with pytest.raises(ValueError, match="times"):
        viz.scene_html(arm6_plan, np.zeros((5, 6)), times=[0.0, 1.0, 1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="fps"):
        viz.scene_html(arm6_plan, fps=0.0)


def test_collision_geometry_is_optional(arm6_plan):
    cmds = commands(viz.scene_html(arm6_plan, collision=True))
    objects, tracks = by_type(cmds, "set_object"), animation(cmds)
    for path in visual_paths(arm6_plan.robot, "collisions"):
        assert path in objects and path in tracks, path


def test_every_obstacle_kind_is_drawn(arm6):
    share = cfpath.model.example_robot_data_share()
    stl = share / "example-robot-data" / "robots" / "ur_description" / "meshes" / "ur5" / "collision" / "wrist3.stl"
    scene = cfpath.Scene(
        [
            cfpath.Sphere([0.35, 0.1, 0.45], 0.05),
            cfpath.Box([0.2, -0.25, 0.2], [0.1, 0.1, 0.2], rpy=[0.0, 0.0, 0.3]),
            cfpath.Cylinder([0.0, 0.35, 0.3], 0.04, 0.2),
            cfpath.Capsule([0.45, -0.1, 0.2], 0.03, 0.15, rpy=[1.0, 0.0, 0.0]),
            cfpath.Mesh(stl, center=[-0.2, 0.2, 0.3], name="part/with slash"),
        ]
    )
    objects = by_type(commands(viz.scene_html(make_plan(arm6, scene, ARM6_GOAL))), "set_object")
    for name in scene.names:
        assert f"/meshcat/obstacles/{name.replace('/', '_')}" in objects, name
    empty = by_type(commands(viz.scene_html(make_plan(arm6, cfpath.Scene(), ARM6_GOAL))), "set_object")
    assert not any(path.startswith("/meshcat/closest") for path in empty)


def test_write_scene_html(arm6_plan, tmp_path):
    path = viz.write_scene_html(arm6_plan, tmp_path / "sub" / "scene.html", title="demo")
    assert path.is_file() and "<title>demo</title>" in path.read_text(encoding="utf-8")


def test_import_starts_no_process():
    code = (
        "import os, cfpath.viz\n"
        "kids = []\n"
        "for task in os.listdir('/proc/self/task'):\n"
        "    kids += open(f'/proc/self/task/{task}/children').read().split()\n"
        "print(len(kids))\n"
    )
    if not Path("/proc/self/task").is_dir():
        pytest.skip("needs Linux /proc")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.strip() == "0"


# -- live server -----------------------------------------------------------------------------------------------------


def _listeners(port: int) -> list[tuple[str, str]]:
    """(table, local address hex) of the LISTEN sockets on ``port``."""
    found = []
    for table in ("tcp", "tcp6"):
        path = Path("/proc/net") / table
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            address, port_hex = fields[1].split(":")
            if fields[3] == "0A" and int(port_hex, 16) == port:
                found.append((table, address))
    return found


def test_live_view_serves_on_localhost_only(arm6_plan, capfd):
    view = viz.live_view(arm6_plan, fps=10.0)
    try:
        assert re.fullmatch(r"http://127\.0\.0\.1:\d+/static/", view.url), view.url
        assert not view.closed
        page = urllib.request.urlopen(view.url, timeout=10).read().decode("utf-8")
        assert "MeshCat" in page
        port = int(view.url.split(":")[2].split("/")[0])
        if Path("/proc/net/tcp").exists():
            assert _listeners(port) == [("tcp", "0100007F")]  # 127.0.0.1, not 0.0.0.0 nor [::]
            zmq_port = int(view._window.zmq_url.rsplit(":", 1)[1])
            assert _listeners(zmq_port) == [("tcp", "0100007F")]
        view.visualizer.display(arm6_plan.goal)  # the live viewer still takes commands
    finally:
        view.close()
    assert view.closed and view.process.returncode is not None
    view.close()  # idempotent
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_live_view_context_manager(arm6_plan):
    with viz.live_view(arm6_plan, fps=5.0, play=False) as view:
        process = view.process
        assert process.poll() is None
    assert process.poll() is not None


# -- a real browser --------------------------------------------------------------------------------------------------

CHROMIUM = os.environ.get("CFPATH_CHROMIUM", "/usr/bin/chromium")
CHROMEDRIVER = os.environ.get("CFPATH_CHROMEDRIVER", "/usr/bin/chromedriver")
# Headless Chromium has no GPU here: WebGL runs on SwiftShader (Vulkan) through ANGLE. Checked with Chromium 156:
# without a flag it still falls back to SwiftShader but logs that this automatic fallback is deprecated;
# --enable-unsafe-swiftshader opts in explicitly (the page is our own file, so "unsafe" is acceptable) and
# --use-angle=swiftshader picks the backend. --use-gl=swiftshader and --disable-software-rasterizer leave no WebGL.
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--window-size=1200,800",
)


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    missing = []
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.options import Options
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        missing.append("selenium is not installed")
    for path in (CHROMIUM, CHROMEDRIVER):
        if not Path(path).is_file():
            missing.append(f"{path} not found")
    if missing:
        reason = "browser test needs Chromium, chromedriver and selenium: " + "; ".join(missing)
        if os.environ.get("CI"):
            pytest.fail(reason)
        pytest.skip(reason)
    options = Options()
    options.binary_location = CHROMIUM
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}")
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    driver.set_page_load_timeout(30)
    driver.set_script_timeout(20)
    yield driver
    driver.quit()


def _render(driver, page: Path) -> tuple[np.ndarray, np.ndarray]:
    """Screenshots (RGB in [0, 1]) of the page with and without cfpath's scene (same background, grid, overlay)."""
    driver.get(page.as_uri())
    deadline = time.monotonic() + 20.0
    while not driver.execute_script("return window.cfpathSceneLoaded === true"):
        assert time.monotonic() < deadline, "the scene did not load"
        time.sleep(0.05)
    assert driver.execute_script("return !!document.createElement('canvas').getContext('webgl')"), "no WebGL"
    frames = "var done = arguments[0]; requestAnimationFrame(() => requestAnimationFrame(() => done(true)));"
    driver.execute_async_script(frames)
    full = mpimg.imread(io.BytesIO(driver.get_screenshot_as_png()))[..., :3]
    # The replay is live in the page: at the last keyframe the robot stands elsewhere.
    assert driver.execute_script("return viewer.animator.duration") > 0.0
    driver.execute_script("viewer.animator.seek(viewer.animator.duration);")
    driver.execute_async_script(frames)
    end = mpimg.imread(io.BytesIO(driver.get_screenshot_as_png()))[..., :3]
    assert (np.abs(end - full).max(axis=2) > 0.1).mean() > 0.005, "seeking the animation does not move the robot"
    driver.execute_script("viewer.animator.seek(0);")
    driver.execute_script('viewer.scene_tree.find(["meshcat"]).set_property("visible", false); viewer.set_dirty();')
    driver.execute_async_script(frames)
    empty = mpimg.imread(io.BytesIO(driver.get_screenshot_as_png()))[..., :3]
    errors = [entry for entry in driver.get_log("browser") if entry["level"] == "SEVERE"]
    assert not errors, errors
    return full, empty


def _fraction(mask: np.ndarray) -> float:
    return float(mask.mean())


def _red(img: np.ndarray) -> np.ndarray:  # the semi-transparent obstacle
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 0.6) & (r - g > 0.25) & (np.abs(g - b) < 0.12)


def _distinct_colours(img: np.ndarray) -> int:
    packed = (img.reshape(-1, 3) * 255).astype(np.uint32) @ np.array([1 << 16, 1 << 8, 1], dtype=np.uint32)
    return int(np.unique(packed).size)


def _render_page(browser, html: str, tmp_path, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Screenshots of the page with and without the scene (saved for a look), and where they differ."""
    page = tmp_path / "scene.html"
    page.write_text(html, encoding="utf-8")
    full, empty = _render(browser, page)
    mpimg.imsave(tmp_path / f"{name}.png", full)
    return full, empty, np.abs(full - empty).max(axis=2) > 0.1


def test_browser_renders_arm6_and_obstacle(browser, arm6_html, tmp_path):
    full, empty, changed = _render_page(browser, arm6_html, tmp_path, "arm6")
    assert _fraction(changed) > 0.03, "the scene barely differs from the empty canvas"
    assert _distinct_colours(full) > 1000
    assert _fraction(_red(full)) > 0.002 and _fraction(_red(empty)) < 0.0005  # the obstacle
    r, g, b = full[..., 0], full[..., 1], full[..., 2]
    orange = (r > 0.8) & (g > 0.35) & (g < 0.7) & (b < 0.3)  # arm6's orange links
    assert _fraction(orange & changed) > 0.001


def test_browser_renders_ur5_meshes(browser, ur5_html, tmp_path):
    full, _empty, changed = _render_page(browser, ur5_html, tmp_path, "ur5")
    assert _fraction(changed) > 0.03
    assert _fraction(_red(full)) > 0.002
    dark = (full < 0.3).all(axis=2) & changed  # the UR5's black and blue-grey housings
    assert _fraction(dark) > 0.01


def _load(driver, page: Path) -> None:
    driver.get(page.as_uri())
    deadline = time.monotonic() + 20.0
    while not driver.execute_script("return window.cfpathSceneLoaded === true"):
        assert time.monotonic() < deadline, "the scene did not load"
        time.sleep(0.05)


_TOOL_MARKER = (
    "var o = viewer.scene_tree.find(['meshcat', 'markers', 'tool']).object; o.updateMatrixWorld(true);"
    "var m = viewer.scene_tree.find(['meshcat']).object.matrixWorld.clone().invert().multiply(o.matrixWorld);"
    "return [m.elements[12], m.elements[13], m.elements[14]];"
)


def test_browser_play_pause_and_slider(browser, arm6_plan, tmp_path):
    """The page has a visible play/pause button and time slider, opens at the closest approach, and plays."""

    page = tmp_path / "scene.html"
    page.write_text(viz.scene_html(arm6_plan, fps=FPS), encoding="utf-8")
    browser.set_window_size(800, 500)  # software WebGL: a small window renders (and answers WebDriver) faster
    try:
        _check_controls(browser, page, arm6_plan)
    finally:
        browser.set_window_size(1200, 800)


def _check_controls(browser, page: Path, arm6_plan: cfpath.Plan) -> None:
    from selenium.webdriver.common.by import By

    _load(browser, page)
    button = browser.find_element(By.ID, "cfpath-play")
    slider = browser.find_element(By.ID, "cfpath-slider")
    closest = browser.find_element(By.ID, "cfpath-closest")
    height = browser.execute_script("return window.innerHeight")
    for element in (button, slider, closest):
        assert element.is_displayed() and element.size["width"] > 20, element.get_attribute("id")
        assert 0 <= element.location["y"] <= height - element.size["height"]  # inside the window
    assert float(slider.get_attribute("max")) == pytest.approx(math.floor(arm6_plan.duration * FPS) / FPS, abs=1e-6)
    # Paused at the closest approach: the arm (its tool marker) stands where the plan is at that time.
    t_star = round(arm6_plan.min_clearance_time * FPS) / FPS
    assert not browser.execute_script("return cfpathControls.playing()")
    assert float(slider.get_attribute("value")) == pytest.approx(t_star, abs=1e-6)
    assert f"t = {t_star:.2f} s" in browser.find_element(By.ID, "cfpath-time").text
    tool = arm6_plan.robot.tool_position(arm6_plan.trajectory(t_star)[0])
    np.testing.assert_allclose(browser.execute_script(_TOOL_MARKER), tool, atol=1e-5)
    # The slider moves the arm.
    browser.execute_script(
        "var s = document.getElementById('cfpath-slider'); s.value = 1.0; s.dispatchEvent(new Event('input'));"
    )
    tool = arm6_plan.robot.tool_position(arm6_plan.trajectory(1.0)[0])
    np.testing.assert_allclose(browser.execute_script(_TOOL_MARKER), tool, atol=1e-5)
    # Play, then pause: time advances while playing and stands still once paused. Software WebGL renders about a
    # frame a second here and every WebDriver call waits for one, so the waiting happens inside the page (slowed down).
    state = "[cfpathControls.time(), cfpathControls.playing(), document.getElementById('cfpath-play').textContent]"
    browser.execute_script("viewer.animator.mixer.timeScale = 0.1;")
    button.click()
    playing, paused = browser.execute_async_script(
        "var done = arguments[0], t0 = cfpathControls.time();"
        "(function wait() {"
        "  if (cfpathControls.time() <= t0) return requestAnimationFrame(wait);"
        f"  var playing = {state};"
        "  document.getElementById('cfpath-play').click();"
        f"  done([playing, {state}]);"
        "})();"
    )
    assert playing[0] > 1.0 and playing[1] and "pause" in playing[2], playing
    assert not paused[1] and "play" in paused[2] and paused[0] >= playing[0], paused
    time.sleep(0.3)
    assert browser.execute_script(f"return {state}")[0] == paused[0]
    assert float(slider.get_attribute("value")) == pytest.approx(paused[0], abs=1e-3)
    # Played to the end (fast), the replay stops there; play again starts from the beginning.
    end = browser.execute_async_script(
        "var done = arguments[0]; viewer.animator.mixer.timeScale = 25;"
        "document.getElementById('cfpath-play').click();"
        f"(function wait() {{ if (cfpathControls.playing()) return requestAnimationFrame(wait); done({state}); }})();"
    )
    assert end[0] == pytest.approx(float(slider.get_attribute("max")), abs=1e-6) and "play" in end[2], end
    browser.execute_script("viewer.animator.mixer.timeScale = 0;")  # frozen: play shows the restart at 0
    button.click()
    assert browser.execute_script(f"return {state}")[:2] == [0, True]
    button.click()
    # The closest-approach button returns there.
    closest.click()
    assert browser.execute_script("return cfpathControls.time()") == pytest.approx(t_star, abs=1e-9)
    errors = [entry for entry in browser.get_log("browser") if entry["level"] == "SEVERE"]
    assert not errors, errors


def test_browser_live_view_has_the_controls(browser, arm6_plan):
    """The live viewer's page shows the caption and the replay controls once the scene arrives over its websocket."""
    from selenium.webdriver.common.by import By

    with viz.live_view(arm6_plan, fps=10.0, play=False) as view:
        browser.get(view.url)
        deadline = time.monotonic() + 30.0
        while not browser.execute_script("return !!window.cfpathControls && cfpathControls.ready()"):
            assert time.monotonic() < deadline, "the live scene did not arrive"
            time.sleep(0.1)
        for name in ("cfpath-play", "cfpath-slider", "cfpath-closest"):
            assert browser.find_element(By.ID, name).is_displayed(), name
        assert "closest approach" in browser.find_element(By.ID, "cfpath-info").text
        t_star = round(arm6_plan.min_clearance_time * 10.0) / 10.0
        assert browser.execute_script("return cfpathControls.time()") == pytest.approx(t_star, abs=1e-9)
        tool = arm6_plan.robot.tool_position(arm6_plan.trajectory(t_star)[0])
        np.testing.assert_allclose(browser.execute_script(_TOOL_MARKER), tool, atol=1e-5)
        browser.execute_script("viewer.animator.mixer.timeScale = 0.1;")
        browser.find_element(By.ID, "cfpath-play").click()
        deadline = time.monotonic() + 10.0
        while browser.execute_script("return cfpathControls.time()") <= t_star:
            assert time.monotonic() < deadline, "the live replay does not advance"
            time.sleep(0.05)
        assert browser.execute_script("return cfpathControls.playing()")


def test_live_view_listens_on_the_port_asked_for_and_refuses_bad_addresses(arm6_plan):
    import socket

    with socket.socket() as probe:  # a port that is free now
        probe.bind(("127.0.0.1", 0))
        free = probe.getsockname()[1]
    with viz.live_view(arm6_plan, fps=5.0, play=False, port=free) as view:
        assert view.url == f"http://127.0.0.1:{free}/static/"
        assert "MeshCat" in urllib.request.urlopen(view.url, timeout=10).read().decode("utf-8")
    with pytest.raises(cfpath.InvalidArgument, match="port"):
        viz.live_view(arm6_plan, port=70000)
    with pytest.raises(cfpath.InvalidArgument, match="host"):
        viz.live_view(arm6_plan, host="")

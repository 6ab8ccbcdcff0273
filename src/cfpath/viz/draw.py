"""Drawing a plan into a MeshCat viewer: robot, obstacles, tool paths, closest approach, camera, grid, replay."""

from __future__ import annotations

import html
import itertools
import json
import math
import warnings
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..figures.workspace import obstacle_points, workspace
from ..geometry import ObstacleDistance
from ..planning.approach import closest_approach_along
from ._meshcat import Animation, MeshcatVisualizer, meshcat, mg
from .collada import _Visualizer
from .controls import REPLAY_NODE, REPLAY_PROPERTY
from .framing import _CAMERA_FOV, _default_camera, _grid, _local_boxes
from .moving import closest_along_replay, frame_times, has_motion, obstacle_poses
from .shapes import _node_name, _obstacle_geometry, _translation, _tube
from .style import (
    BACKGROUND_BOTTOM,
    BACKGROUND_TOP,
    CLOSEST_COLOR,
    COLLISION_RGBA,
    NOMINAL_COLOR,
    OBSTACLE_COLOR,
    OBSTACLE_OPACITY,
    PLANNED_COLOR,
    REPLAY_COLOR,
    ROBOT_NODE,
    ROUTE_COLOR,
    ROUTE_NODE,
    TOOL_COLOR,
)

if TYPE_CHECKING:
    from ..planning import Plan

__all__ = ["draw_plan"]

_PATH_SAMPLES = 400


def _frames(plan: Plan, q_path: ArrayLike | None, times: ArrayLike | None, fps: float) -> np.ndarray:
    """Configurations ``(n, nq)`` [rad] at ``0, 1/fps, 2/fps, …`` (after :func:`replay_start`)."""
    if not (math.isfinite(fps) and fps > 0.0):
        raise ValueError(f"fps must be a finite number > 0 frames/s, got {fps}")
    nq = plan.robot.nq
    if q_path is None:
        n = math.floor(plan.duration * fps + 1e-9) + 1
        t = np.arange(n) / fps
        if plan.duration - t[-1] > 1e-9:
            t = np.append(t, plan.duration)
        return np.atleast_2d(plan.trajectory(t)[0])
    q = np.asarray(q_path, dtype=float)
    if q.ndim != 2 or q.shape[1] != nq or len(q) == 0:
        raise ValueError(f"q_path must be shaped (n, {nq}) [rad] for robot {plan.robot.name!r}, got {q.shape}")
    if not np.isfinite(q).all():
        raise ValueError("q_path must contain finite joint values [rad]")
    if times is None:
        return q
    t = np.asarray(times, dtype=float)
    if t.shape != (len(q),) or np.any(np.diff(t) <= 0.0) or not np.isfinite(t).all():
        raise ValueError(f"times must be {len(q)} strictly increasing finite times [s] matching q_path, got {t.shape}")
    grid = t[0] + np.arange(math.floor((t[-1] - t[0]) * fps + 1e-9) + 1) / fps
    return np.column_stack([np.interp(grid, t, q[:, j]) for j in range(nq)])


def replay_start(q_path: ArrayLike | None, times: ArrayLike | None) -> float:
    """The trajectory time of the replay's first frame [s]: ``times[0]`` if given, else 0."""
    if q_path is None or times is None:
        return 0.0
    return float(np.asarray(times, dtype=float).ravel()[0])


def closest_frame(plan: Plan, n_frames: int, fps: float, start: float) -> int | None:
    """The replay frame nearest to the plan's closest approach (``plan.min_clearance_time``), or None without one."""
    if len(plan.scene) == 0 or not math.isfinite(plan.min_clearance_time):
        return None
    return int(np.clip(round((plan.min_clearance_time - start) * fps), 0, n_frames - 1))


def _closest_approach(plan: Plan) -> ObstacleDistance | None:
    """Witness points of the plan's minimum distance, or None without obstacles: at ``plan.min_clearance_time`` in a
    scene where nothing moves, else measured with every obstacle where it is at each time
    (:func:`cfpath.planning.approach.closest_approach_along`; the replay itself uses
    :func:`.moving.closest_along_replay`)."""
    approach = closest_approach_along(plan)
    return None if approach is None else approach.distance


def _swatch(color: int, label: str) -> str:
    return f'<span class="cfpath-swatch" style="background:#{color:06x}"></span>{html.escape(label)}'


_ROUTE_SEGMENT_SAMPLES = 24


def _route_points(plan: Plan) -> tuple[np.ndarray, np.ndarray] | None:
    """Tool positions ``(k, 3)`` [m] of the global route's waypoints (``plan.route_waypoints``) and the tool path of
    the route's straight joint-space segments between them (what the route searched and checked), None for a local
    plan."""
    wp = getattr(plan, "route_waypoints", None)
    if getattr(plan, "route", "local") != "global" or wp is None or len(wp) == 0:
        return None
    q = np.atleast_2d(np.asarray(wp, dtype=float))
    s = np.linspace(0.0, 1.0, _ROUTE_SEGMENT_SAMPLES)[:-1, None]
    along = np.vstack([*(a + s * (b - a) for a, b in itertools.pairwise(q)), q[-1:]])
    return np.atleast_2d(plan.robot.tool_positions(q)), np.atleast_2d(plan.robot.tool_positions(along))


def _draw_route(viewer: meshcat.Visualizer, route: tuple[np.ndarray, np.ndarray], tube_radius: float) -> None:
    """The route's waypoints as small spheres at their tool positions and a thin line along its segments' tool
    path."""
    points, along = route
    material = mg.MeshLambertMaterial(color=ROUTE_COLOR)
    for k, point in enumerate(points):
        viewer[ROUTE_NODE][f"waypoint_{k}"].set_object(mg.Sphere(3.0 * tube_radius), material)
        viewer[ROUTE_NODE][f"waypoint_{k}"].set_transform(_translation(point))
    polyline = _tube(along, 0.5 * tube_radius)
    if polyline is not None:
        viewer[ROUTE_NODE]["polyline"].set_object(polyline, material)


def _info_html(plan: Plan, closest: ObstacleDistance | None, replayed: bool, title: str,
               closest_time: float, moving: bool, route: bool = False) -> str:
    lines = [f"<b>{html.escape(title)}</b>"]
    lines.append(
        html.escape(
            f"{plan.robot.name} · {plan.mode} · d₀ = {1e3 * plan.clearance:.1f} mm · "
            f"duration {plan.duration:.2f} s"
        )
    )
    if closest is not None:
        lines.append(
            html.escape(
                f"closest approach{' along the replay' if moving else ''} {1e3 * closest.distance:.1f} mm at "
                f"t = {closest_time:.2f} s ({closest.link} ↔ {closest.obstacle}); "
                f"{'the plan was ' if moving else ''}certified ≥ {1e3 * plan.min_clearance:.1f} mm"
            )
        )
    legend = [_swatch(NOMINAL_COLOR, "nominal"), _swatch(PLANNED_COLOR, "planned")]
    if replayed:
        legend.append(_swatch(REPLAY_COLOR, "replayed"))
    if route:
        legend.append(_swatch(ROUTE_COLOR, "global route waypoints"))
    legend += [_swatch(OBSTACLE_COLOR, "obstacles (moving ones animated)" if moving else "obstacles"),
               _swatch(CLOSEST_COLOR, "closest approach")]
    lines.append("".join(legend))
    lines.append(html.escape("Replay: ▶ play below, or drag the time slider; the page opens at the closest approach"
                             if closest is not None else "Replay: ▶ play below, or drag the time slider"))
    return "<br>".join(lines)


def draw_plan(
    viewer: meshcat.Visualizer,
    plan: Plan,
    q_path: ArrayLike | None = None,
    *,
    times: ArrayLike | None = None,
    fps: float = 30.0,
    play: bool = False,
    collision: bool = False,
    camera_target: ArrayLike | None = None,
    camera_position: ArrayLike | None = None,
    title: str | None = None,
) -> MeshcatVisualizer:
    """Draw a plan into any MeshCat viewer (a live one or a recording one) and set its replay animation.

    Args:
        viewer: The MeshCat visualizer to draw into (its root path, normally ``/meshcat``).
        plan: The plan: robot, obstacles, nominal and collision-free trajectories, closest approach (and, on the
            global route, its waypoints).
        q_path: Configurations to replay ``(n, nq)`` [rad] instead of ``plan.trajectory`` (e.g. a rollout's ``q``);
            its tool path is drawn in orange. Rows are frames ``1/fps`` apart unless ``times`` is given.
        times: Times of the rows of ``q_path`` ``(n,)`` [s]; the path is then resampled at ``fps`` (linear).
        fps: Animation frame rate [frames/s]; the animation plays in real time.
        play: Start playing as soon as the scene loads.
        collision: Also show the robot's collision geometry (semi-transparent green).
        camera_target: Point the camera orbits around, base frame [m]; default: near the centre of the scene.
        camera_position: Camera position, base frame [m]; default: a raised three-quarter view (30° above the ground,
            35° vertical field of view) from the distance at which the robot over the whole motion, the obstacles and
            the tool paths fit in the view with a margin, below the page's caption.
        title: The caption's title; default ``"cfpath — <robot>"``.

    Returns:
        The Pinocchio MeshcatVisualizer bound to ``viewer`` (use ``display(q)`` to pose the robot).
    """
    robot = plan.robot
    frames = _frames(plan, q_path, times, float(fps))
    target = None if camera_target is None else np.asarray(camera_target, dtype=float)
    position = None if camera_position is None else np.asarray(camera_position, dtype=float)
    if (target is not None and target.shape != (3,)) or (position is not None and position.shape != (3,)):
        raise ValueError(
            f"camera_target and camera_position must be 3 numbers [m], got {camera_target!r} and {camera_position!r}"
        )
    pviz = _Visualizer(robot.model, robot.collision_model if collision else None, robot.visual_model)
    pviz.initViewer(viewer=viewer)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        pviz.loadViewerModel(rootNodeName=ROBOT_NODE, collision_color=list(COLLISION_RGBA) if collision else None)
    problems = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
    if problems:
        warnings.warn(
            f"robot {robot.name!r}: some geometry could not be shown: " + "; ".join(problems), UserWarning, stacklevel=2
        )
    if collision:
        pviz.displayCollisions(True)
    # The still pose is the closest approach (the witness markers touch the arm), else the first frame. With moving
    # obstacles it is the closest approach along the replay, each obstacle where it is at each frame's time.
    start = replay_start(q_path, times)
    times_of_frames = frame_times(len(frames), float(fps), start)
    moving = has_motion(plan)
    closest: ObstacleDistance | None
    if moving:
        found = closest_along_replay(plan, frames, times_of_frames)
        closest, closest_time = found if found is not None else (None, math.nan)
        k_closest = None if found is None else int(np.argmin(np.abs(times_of_frames - closest_time)))
    else:
        closest, closest_time = _closest_approach(plan), plan.min_clearance_time
        k_closest = closest_frame(plan, len(frames), float(fps), start)
    still = k_closest or 0
    pviz.display(frames[still])

    viewer["/Background"].set_property("top_color", list(BACKGROUND_TOP))
    viewer["/Background"].set_property("bottom_color", list(BACKGROUND_BOTTOM))

    # Obstacles: all drawn; those reaching into the robot's workspace framed by their part inside it.
    space = workspace(robot)
    scene_points = [np.zeros((1, 3))]
    moving_poses: dict[str, np.ndarray] = {}  # node name → pose at every frame (moving obstacles only)
    for name, obstacle in zip(plan.scene.names, plan.scene.obstacles):
        geometry, pose = _obstacle_geometry(obstacle)
        material = mg.MeshPhongMaterial(
            color=OBSTACLE_COLOR, opacity=OBSTACLE_OPACITY, transparent=True, depthWrite=False
        )
        node = viewer["obstacles"][_node_name(name)]
        node.set_object(geometry, material)
        bounds = obstacle_points(obstacle)
        if getattr(obstacle, "motion", None) is not None:  # where it is in the still frame; framed along its motion
            poses = obstacle_poses(obstacle, times_of_frames)
            moving_poses[_node_name(name)] = poses
            pose = poses[still]
            sweep = poses[:: max(1, len(poses) // 40), :3, 3] - obstacle.placement().translation
            bounds = np.concatenate([bounds + d for d in sweep], axis=0)
        node.set_transform(pose)
        if space.reaches(bounds):
            scene_points.append(space.clip(bounds))

    # Tool paths.
    t = np.linspace(0.0, plan.duration, _PATH_SAMPLES)
    nominal = robot.tool_positions(plan.nominal(t)[0])
    planned = robot.tool_positions(plan.trajectory(t)[0])
    paths = {"nominal": (nominal, NOMINAL_COLOR), "planned": (planned, PLANNED_COLOR)}
    tool_frames = robot.tool_positions(frames)
    if q_path is not None:
        paths["replayed"] = (tool_frames, REPLAY_COLOR)
    route = _route_points(plan)
    scene_points += [space.clip(p) for p in (nominal, planned, tool_frames)]

    # Robot extent over the replay (joint origins), to size the tubes, and its bodies, to frame the camera.
    model, data = pviz.model, pviz.data
    boxes = _local_boxes(pviz.visual_model)
    body_points = []
    for q in frames[:: max(1, len(frames) // 40)]:
        pin.forwardKinematics(model, data, q)
        scene_points.append(space.clip(np.array([data.oMi[j].translation for j in range(model.njoints)])))
        pin.updateGeometryPlacements(model, data, pviz.visual_model, pviz.visual_data)
        for k, corners in boxes:
            placement = pviz.visual_data.oMg[k]
            body_points.append(space.clip(corners @ placement.rotation.T + placement.translation))
    points = np.concatenate(scene_points, axis=0)
    size = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    framed = np.concatenate([points, *body_points], axis=0)
    tube_radius = max(0.002, 0.003 * size)

    # Radius factor and opacity of each tube. A replayed path usually lies on the planned one: it is drawn as an
    # opaque core inside a translucent planned sleeve, so that neither hides the other (no z-fighting either).
    looks = {
        "nominal": (0.8, 1.0),
        "planned": (1.8, 0.3) if q_path is not None else (1.0, 1.0),
        "replayed": (0.7, 1.0),
    }
    for name, (path, color) in paths.items():
        factor, opacity = looks[name]
        tube = _tube(path, factor * tube_radius)
        if tube is not None:
            material = mg.MeshLambertMaterial(color=color, opacity=opacity, transparent=opacity < 1.0)
            viewer["paths"][name].set_object(tube, material)

    # Closest approach.
    if closest is not None:
        marker = mg.MeshLambertMaterial(color=CLOSEST_COLOR)
        for label, point in (("robot_point", closest.robot_point), ("obstacle_point", closest.obstacle_point)):
            viewer["closest"][label].set_object(mg.Sphere(4.0 * tube_radius), marker)
            viewer["closest"][label].set_transform(_translation(point))
        segment = _tube(np.array([closest.robot_point, closest.obstacle_point]), 1.2 * tube_radius)
        if segment is not None:
            viewer["closest"]["segment"].set_object(segment, marker)

    if route is not None:
        _draw_route(viewer, route, tube_radius)

    # Tool marker.
    viewer["markers"]["tool"].set_object(mg.Sphere(2.0 * tube_radius), mg.MeshLambertMaterial(color=TOOL_COLOR))
    viewer["markers"]["tool"].set_transform(_translation(tool_frames[still]))

    # Camera.
    default_target, default_position = _default_camera(framed)
    target = default_target if target is None else target
    position = default_position if position is None else position
    # MeshCat's orbit controls always orbit (and look at) the world origin, so the scene is shifted to put the
    # target there: everything cfpath draws lives under /meshcat, which is translated by -target, and so are the grid
    # and the axes (they stay at the robot's base).
    shift = _translation(-target)
    grid, _ = _grid(framed)
    viewer["/Grid"].set_object(grid)  # replaces MeshCat's 20 m grid of 0.5 m cells
    for node in (viewer, viewer["/Grid"], viewer["/Axes"]):
        node.set_transform(shift)
    offset = position - target
    camera = viewer["/Cameras/default/rotated/<object>"]
    camera.set_property("fov", math.degrees(_CAMERA_FOV))
    # The camera lives in a y-up frame rotated by +90° about x: world (x, y, z) is (x, z, -y) there.
    camera.set_property(
        "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
    )

    # Animation: every geometry node's pose at every frame.
    anim = Animation(default_framerate=float(fps))
    groups: list[tuple[pin.GeometryModel, pin.GeometryData, pin.GeometryType]] = [
        (pviz.visual_model, pviz.visual_data, pin.GeometryType.VISUAL)
    ]
    if collision:
        groups.append((pviz.collision_model, pviz.collision_data, pin.GeometryType.COLLISION))
    for i, q in enumerate(frames):
        frame = anim.at_frame(viewer, i)
        pin.forwardKinematics(model, data, q)
        for gmodel, gdata, gtype in groups:
            pin.updateGeometryPlacements(model, data, gmodel, gdata)
            for k, go in enumerate(gmodel.geometryObjects):
                # Rotation and translation only: the static transform set above already carries any mesh scale.
                frame[pviz.getViewerNodeName(go, gtype)].set_transform(gdata.oMg[k].homogeneous)
        frame["markers"]["tool"].set_transform(_translation(tool_frames[i]))
        for node_name, poses in moving_poses.items():
            frame["obstacles"][node_name].set_transform(poses[i])
    viewer.set_animation(anim, play=play, repetitions=1)

    # What the page's controls and caption show (see .controls).
    caption = _info_html(plan, closest, q_path is not None, title if title is not None else f"cfpath — {robot.name}",
                         closest_time, moving, route is not None)
    replay = {
        "duration": (len(frames) - 1) / fps,
        "start": start,
        "closest": None if k_closest is None else k_closest / fps,
        "info": caption,
    }
    viewer[REPLAY_NODE].set_property(REPLAY_PROPERTY, json.dumps(replay))
    return pviz


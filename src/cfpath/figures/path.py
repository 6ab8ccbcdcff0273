"""The Cartesian tool path with the obstacles (Fig. 2, 6, 12): a perspective view and three orthographic views.

A single perspective view misleads: a path passing behind a sphere seems to cross it. The figure therefore adds the
top (x–y), front (x–z) and side (y–z) projections on one scale, and in every panel draws each piece of a path and
each obstacle in the order of their depth along the line of sight, so that what is behind an obstacle is seen
through its tinted surface and what is in front of it is drawn over it.

Only what lies in the robot's workspace is drawn (:mod:`.workspace`): farther obstacles are listed under the figure.
"""

from __future__ import annotations

import bisect
import dataclasses
import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon
from matplotlib.ticker import MaxNLocator
from mpl_toolkits.mplot3d.art3d import Poly3DCollection
from scipy.spatial import ConvexHull, QhullError

from ..geometry import Obstacle, ObstacleDistance
from ..geometry.moving import placement_at, shifted
from ..planning.approach import certificate_note
from .common import (
    CLOSEST_STYLE,
    NOMINAL_STYLE,
    OBSTACLE_COLOR,
    PLANNED_STYLE,
    ROLLOUT_STYLE,
    ROUTE_LABEL,
    ROUTE_STYLE,
    WINDOW_COLOR,
    RolloutLike,
    _check_rollout,
    _closest_approach,
    _mode_label,
    _new_figure,
    route_waypoints,
)
from .workspace import joint_origins, split_obstacles, workspace

if TYPE_CHECKING:
    from ..planning import Plan

__all__ = ["path_figure"]

_PATH_SAMPLES = 300
_PIECES = 60  # each path is drawn as this many pieces, each at its own depth
_ELEVATION, _AZIMUTH_OFFSET = 25.0, -60.0  # perspective view [deg]
#: The orthographic views: title, (horizontal, vertical) coordinate, and the direction towards the viewer.
VIEWS: tuple[tuple[str, tuple[int, int], tuple[float, float, float]], ...] = (
    ("top view (from +z)", (0, 1), (0.0, 0.0, 1.0)),
    ("front view (from −y)", (0, 2), (0.0, -1.0, 0.0)),
    ("side view (from +x)", (1, 2), (1.0, 0.0, 0.0)),
)
_AXIS = ("x [m]", "y [m]", "z [m]")
_ARM_STYLE: dict[str, Any] = {"color": "#555555", "linewidth": 2.2, "marker": "o", "markersize": 3, "alpha": 0.7}
_WITNESS_STYLE: dict[str, Any] = {"color": CLOSEST_STYLE["color"], "linewidth": 2.0, "marker": "o", "markersize": 4}
_TRACK_STYLE: dict[str, Any] = {"color": "#8c1c1c", "linestyle": ":", "linewidth": 1.2}
_WINDOW_STYLE: dict[str, Any] = {"color": WINDOW_COLOR, "linewidth": 5.0, "alpha": 0.45, "solid_capstyle": "butt"}


@dataclass(frozen=True)
class _PathData:
    """What every panel of one plan draws, computed once (base frame [m])."""

    paths: list[tuple[str, np.ndarray, dict[str, Any]]]  # label, points (n, 3), style
    windows: list[np.ndarray]  # stretches of the planned path inside avoidance windows
    start: np.ndarray
    goal: np.ndarray
    obstacles: list[tuple[str, Obstacle, np.ndarray]]  # name, obstacle, surface points (k, 3)
    far: list[tuple[str, float]]  # obstacles outside the workspace: name, distance from the base [m]
    arm: np.ndarray | None  # joint origins at the closest approach
    approach: ObstacleDistance | None
    lo: np.ndarray  # axis limits, same scale on every axis
    hi: np.ndarray
    tracks: list[np.ndarray]  # centre of each moving obstacle over the plan (n, 3)
    moving_at: float | None  # the time the moving obstacles are drawn at [s] (None: nothing moves)
    route: np.ndarray | None = None  # tool positions of the global route's waypoints (k, 3) (None: a local plan)


#: Segments around each circle of a round obstacle in the figures.
_FIGURE_RESOLUTION = 24


def _surface_points(obstacle: Obstacle) -> np.ndarray:
    """The vertices of the obstacle's triangulated surface (its kind's :meth:`~cfpath.Obstacle.surface`), base frame
    ``(k, 3)`` [m]."""
    return obstacle.surface(_FIGURE_RESOLUTION)[0]


def _triangles(obstacle: Obstacle) -> np.ndarray:
    """The obstacle's surface triangles ``(m, 3, 3)`` [m], base frame."""
    vertices, faces = obstacle.surface(_FIGURE_RESOLUTION)
    return vertices[faces]


def _path_data(plan: Plan, rollout: RolloutLike | None) -> _PathData:
    robot = plan.robot
    t = np.linspace(0.0, plan.duration, _PATH_SAMPLES)
    planned = robot.tool_positions(plan.trajectory(t)[0])
    paths = [("nominal (no avoidance)", robot.tool_positions(plan.nominal(t)[0]), NOMINAL_STYLE),
             ("collision-free (planned)", planned, PLANNED_STYLE)]
    if rollout is not None:
        q = np.asarray(rollout.q)
        paths.append(("simulated (CTC)", robot.tool_positions(q[:: max(1, len(q) // 400)]), ROLLOUT_STYLE))
    windows = [planned[(t >= w.t_start) & (t <= w.t_end)] for w in plan.windows]
    space = workspace(robot)
    near, far = split_obstacles(plan, space)
    closest = _closest_approach(plan)
    arm = approach = None
    t_star = 0.0 if closest is None else closest.t
    # a moving obstacle is drawn where it is at the closest approach (the witness segment touches it), with the
    # track of its centre over the plan
    moving = [(name, o) for name, o in near if getattr(o, "motion", None) is not None]
    tracks = [_centre_track(o, plan.duration) for _, o in moving]
    near = [(name, _frozen_at(o, t_star)) for name, o in near]
    obstacles = [(name, o, _surface_points(o)) for name, o in near]
    route_q = route_waypoints(plan)
    route = None if route_q is None else robot.tool_positions(route_q)
    clouds = [np.zeros((1, 3))] + [p for _, p, _ in paths] + [space.clip(track) for track in tracks]
    if closest is not None:
        approach, q_star = closest.distance, closest.q
        arm = joint_origins(robot, q_star)
        clouds.append(arm)
        if space.reaches(approach.obstacle_point[None, :]):
            clouds.append(approach.obstacle_point[None, :])
    clouds += [space.clip(points) for _, _, points in obstacles]
    points = np.concatenate(clouds)
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = float(np.max(hi - lo))
    center = 0.5 * (lo + hi)
    half = 0.5 * max(span, 0.1) * 1.08  # one scale on every axis: a cube around the scene
    return _PathData(paths, windows, planned[0], planned[-1], obstacles, far, arm, approach,
                     center - half, center + half, tracks, t_star if moving else None, route)


def _frozen_at(obstacle: Obstacle, t: float) -> Obstacle:
    """``obstacle`` fixed where it is at time ``t`` [s] (itself if it does not move)."""
    if getattr(obstacle, "motion", None) is None:
        return obstacle
    return dataclasses.replace(shifted(obstacle, t), motion=None)


def _centre_track(obstacle: Obstacle, duration: float, n: int = 60) -> np.ndarray:
    """The centre of a moving obstacle at ``n`` times over ``[0, duration]`` ``(n, 3)`` [m]."""
    return np.array([placement_at(obstacle, t).translation for t in np.linspace(0.0, duration, n)])


def _pieces(points: np.ndarray, n: int = _PIECES) -> list[np.ndarray]:
    """A polyline cut into ``n`` pieces that share their end points."""
    edges = np.linspace(0, len(points) - 1, min(n, len(points) - 1) + 1).round().astype(int)
    return [points[a : b + 1] for a, b in itertools.pairwise(edges) if b > a]


def _depth(data: _PathData, toward: np.ndarray) -> Any:
    """The mean depth of a point set towards the viewer (larger: nearer)."""
    center = 0.5 * (data.lo + data.hi)

    def depth(points: np.ndarray) -> float:
        return float(np.mean((points - center) @ toward))

    return depth


def _merged_by_layer(pieces: list[np.ndarray], layers: list[int]) -> list[tuple[np.ndarray, int]]:
    """Consecutive pieces in the same depth layer joined into one polyline (fewer artists, same picture)."""
    out: list[tuple[np.ndarray, int]] = []
    for piece, layer in zip(pieces, layers):
        if out and out[-1][1] == layer:
            out[-1] = (np.concatenate([out[-1][0], piece[1:]]), layer)
        else:
            out.append((piece, layer))
    return out


def _draw_depth_sorted(ax: Any, data: _PathData, toward: np.ndarray, project: Any, draw_obstacle: Any) -> None:
    """Paths, window stretches and obstacles in the order of their depth along ``toward``.

    Obstacles are sorted by the depth of their centres; each piece of a path is put in the layer between the
    obstacles just behind and just in front of it (consecutive pieces of one layer are drawn as one line).
    """
    depth = _depth(data, toward)
    centres = sorted(depth(np.asarray(o.placement().translation)[None, :]) for _, o, _ in data.obstacles)

    def layer(piece: np.ndarray) -> int:
        return bisect.bisect(centres, depth(piece))

    for stretch in data.windows:
        pieces = _pieces(stretch, _PIECES // 3)
        for line, k in _merged_by_layer(pieces, [layer(p) for p in pieces]):
            ax.plot(*project(line), zorder=2.0 + k - 0.01, **_WINDOW_STYLE)
    for _, points, style in data.paths:
        pieces = _pieces(points)
        for line, k in _merged_by_layer(pieces, [layer(p) for p in pieces]):
            ax.plot(*project(line), zorder=2.0 + k, **style)
    if data.arm is not None:  # the arm at the closest approach, segment by segment
        segments = [data.arm[k : k + 2] for k in range(len(data.arm) - 1)]
        for line, k in _merged_by_layer(segments, [layer(p) for p in segments]):
            ax.plot(*project(line), zorder=2.0 + k + 0.02, **_ARM_STYLE)
    for name, obstacle, surface in data.obstacles:
        rank = bisect.bisect_left(centres, depth(np.asarray(obstacle.placement().translation)[None, :]))
        draw_obstacle(name, obstacle, surface, 2.5 + rank)


def _draw_markers(ax: Any, data: _PathData, project: Any) -> None:
    """Start, goal, the moving obstacles' tracks and the witness segment of the closest approach, above everything."""
    for track in data.tracks:
        ax.plot(*project(track), zorder=20, **_TRACK_STYLE)
        ax.plot(*project(track[:1]), zorder=20, color=_TRACK_STYLE["color"], marker="o", markersize=3,
                linestyle="")
    if data.approach is not None:
        segment = np.array([data.approach.robot_point, data.approach.obstacle_point])
        ax.plot(*project(segment), zorder=21, **_WITNESS_STYLE)
    if data.route is not None:
        ax.plot(*project(data.route), zorder=21.5, label=ROUTE_LABEL, **ROUTE_STYLE)
    ax.plot(*project(data.start[None, :]), color="#2ca02c", marker="o", markersize=6, linestyle="", zorder=22)
    ax.plot(*project(data.goal[None, :]), color="black", marker="X", markersize=7, linestyle="", zorder=22)


def _draw_perspective(ax: Any, data: _PathData) -> None:
    """The 3-D panel: depth-sorted paths and obstacles, no tick labels (the orthographic views carry the scale)."""
    center = 0.5 * (data.lo + data.hi)
    azimuth = _AZIMUTH_OFFSET
    if np.linalg.norm(center[:2]) > 1e-3:
        azimuth += math.degrees(math.atan2(center[1], center[0]))
    ax.view_init(elev=_ELEVATION, azim=azimuth)
    ax.computed_zorder = False  # the zorders below are the depths along the line of sight
    e, a = math.radians(_ELEVATION), math.radians(azimuth)
    toward = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])

    def project(points: np.ndarray) -> tuple[np.ndarray, ...]:
        return points[:, 0], points[:, 1], points[:, 2]

    def draw_obstacle(name: str, obstacle: Obstacle, surface: np.ndarray, zorder: float) -> None:
        ax.add_collection3d(Poly3DCollection(_triangles(obstacle), facecolor=OBSTACLE_COLOR, alpha=0.3,
                                             edgecolor="none", linewidth=0.0, zorder=zorder), axlim_clip=True)
        top = min(surface[:, 2].max(), data.hi[2])
        anchor = surface[np.argmax(surface[:, 2])]
        ax.text(anchor[0], anchor[1], top, f" {name}", color="#8c1c1c", fontsize=8, zorder=30)

    _draw_depth_sorted(ax, data, toward, project, draw_obstacle)
    _draw_markers(ax, data, project)
    ax.set_xlim(data.lo[0], data.hi[0])
    ax.set_ylim(data.lo[1], data.hi[1])
    ax.set_zlim(data.lo[2], data.hi[2])
    ax.set_box_aspect((1.0, 1.0, 1.0), zoom=1.15)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(nbins=4))
        axis.set_ticklabels([])
    ax.set_xlabel("x", labelpad=-12)
    ax.set_ylabel("y", labelpad=-12)
    ax.set_zlabel("z", labelpad=-12)
    ax.set_title("perspective", fontsize=10)


def _outline(points: np.ndarray) -> np.ndarray:
    """The convex outline of 2-D points (the projection of a convex obstacle)."""
    try:
        return np.asarray(points[ConvexHull(points).vertices])
    except (QhullError, ValueError):  # a flat projection (e.g. a box seen edge-on): its extreme points
        return np.asarray(points[[np.argmin(points[:, 0]), np.argmax(points[:, 0])]])


def _draw_orthographic(ax: Any, data: _PathData, view: tuple[str, tuple[int, int], tuple[float, float, float]],
                       labels: bool = True) -> None:
    title, (h, v), toward = view

    def project(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return points[:, h], points[:, v]

    def draw_obstacle(name: str, obstacle: Obstacle, surface: np.ndarray, zorder: float) -> None:
        outline = _outline(surface[:, [h, v]])
        ax.add_patch(Polygon(outline, closed=True, facecolor=OBSTACLE_COLOR, alpha=0.3, edgecolor="#8c1c1c",
                             linewidth=0.6, zorder=zorder))
        if labels:
            top = outline[np.argmax(outline[:, 1])]
            ax.annotate(name, top, xytext=(0, 2), textcoords="offset points", ha="center", va="bottom",
                        color="#8c1c1c", fontsize=7, zorder=30, annotation_clip=True)

    _draw_depth_sorted(ax, data, np.asarray(toward), project, draw_obstacle)
    _draw_markers(ax, data, project)
    ax.set_xlim(data.lo[h], data.hi[h])
    ax.set_ylim(data.lo[v], data.hi[v])
    ax.set_aspect("equal", adjustable="box")
    ax.xaxis.set_major_locator(MaxNLocator(nbins=5))
    ax.yaxis.set_major_locator(MaxNLocator(nbins=5))
    ax.grid(True, alpha=0.3)
    ax.set_xlabel(_AXIS[h])
    ax.set_ylabel(_AXIS[v])
    ax.set_title(title, fontsize=10)


def _legend_handles(data: _PathData) -> list[Any]:
    handles: list[Any] = [Line2D([], [], label=label, **style) for label, _, style in data.paths]
    if data.windows:
        handles.append(Line2D([], [], label="avoidance window", **_WINDOW_STYLE))
    handles += [Line2D([], [], color="#2ca02c", marker="o", linestyle="", label="start"),
                Line2D([], [], color="black", marker="X", linestyle="", label="goal")]
    if data.route is not None:
        handles.append(Line2D([], [], label=ROUTE_LABEL, **ROUTE_STYLE))
    if data.approach is not None:
        handles += [Line2D([], [], label="arm at the closest approach", **_ARM_STYLE),
                    Line2D([], [], label="closest approach", **_WITNESS_STYLE)]
    if data.obstacles:
        label = "obstacles" if data.moving_at is None else f"obstacles (moving: at {data.moving_at:.2f} s)"
        handles.append(Line2D([], [], color=OBSTACLE_COLOR, linewidth=6.0, alpha=0.35, label=label))
    if data.tracks:
        handles.append(Line2D([], [], label="moving centre's track (dot: t = 0)", **_TRACK_STYLE))
    return handles


def _far_note(data: _PathData) -> str:
    if not data.far:
        return ""
    listed = ", ".join(f"{name} ({distance:.3g} m away)" for name, distance in data.far[:4])
    more = f" and {len(data.far) - 4} more" if len(data.far) > 4 else ""
    return f"not drawn, outside the robot's workspace: {listed}{more}"


def _approach_text(plan: Plan, data: _PathData) -> str:
    if data.approach is None:
        return "no obstacles"
    a = data.approach
    if data.moving_at is None:
        return (f"closest approach {1e3 * a.distance:.1f} mm ({a.link} ↔ {a.obstacle}) at t = "
                f"{plan.min_clearance_time:.2f} s; certified ≥ {1e3 * plan.min_clearance:.1f} mm")
    return (f"closest approach {1e3 * a.distance:.1f} mm ({a.link} ↔ {a.obstacle}) at t = {data.moving_at:.2f} s, "
            f"obstacles moving (drawn where they are then)\n{certificate_note(plan, a.distance)}")


def path_figure(plan: Plan, rollout: RolloutLike | None = None) -> Figure:
    """The Cartesian tool path with the obstacles: a perspective view and the top, front and side views (Fig. 2, 6, 12).

    Shows the nominal (grey dashed) and collision-free (blue) tool paths, the simulated one if a rollout is given
    (orange), the stretches inside avoidance windows (yellow), start and goal, the obstacles (spheres, boxes,
    cylinders and capsules, meshes as their convex hull), the arm's joint origins at the closest approach and the
    witness segment of that closest approach, and for a plan on the global route the tool positions of its waypoints
    (``plan.route_waypoints``, purple diamonds). Every panel has one scale on all axes [m] and draws paths and
    obstacles in depth order. Obstacles outside the robot's workspace are not drawn but listed.

    Args:
        plan: The plan.
        rollout: Optional simulated rollout (its ``q``).

    Returns:
        The figure.
    """
    if rollout is not None:
        rollout = _check_rollout(rollout, plan.robot.nq)
    data = _path_data(plan, rollout)
    fig = _new_figure(11.0, 10.0)
    grid = fig.add_gridspec(2, 2)
    _draw_perspective(fig.add_subplot(grid[0, 0], projection="3d"), data)
    for k, view in enumerate(VIEWS):
        row, col = divmod(k + 1, 2)
        _draw_orthographic(fig.add_subplot(grid[row, col]), data, view, labels=k == 0)
    handles = _legend_handles(data)
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 5), fontsize=9, frameon=False)
    note = _far_note(data)
    fig.suptitle(f"Cartesian tool path — {_mode_label(plan)}\n{_approach_text(plan, data)}"
                 + (f"\n{note}" if note else ""), fontsize=11)
    return fig


def draw_path_row(fig: Figure, grid: Any, row: int, plan: Plan, rollout: RolloutLike | None,
                  label: str) -> list[Any]:
    """Draw one run as a row of the four panels of :func:`path_figure` into ``grid``; return its legend handles."""
    data = _path_data(plan, rollout)
    ax3 = fig.add_subplot(grid[row, 0], projection="3d")
    _draw_perspective(ax3, data)
    ax3.set_title(f"{label}\n{_mode_label(plan)}", fontsize=10)
    for k, view in enumerate(VIEWS):
        _draw_orthographic(fig.add_subplot(grid[row, k + 1]), data, view, labels=k == 0)
    return _legend_handles(data)


"""The Cartesian tool path with the obstacles (Fig. 2, 6, 12)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from ..scene import Box, Capsule, Cylinder, Obstacle, Sphere
from .common import (
    _SAMPLES,
    CLOSEST_STYLE,
    NOMINAL_STYLE,
    OBSTACLE_COLOR,
    PLANNED_STYLE,
    ROLLOUT_STYLE,
    WINDOW_COLOR,
    RolloutLike,
    _check_rollout,
    _closest_approach,
    _mode_label,
    _new_figure,
)

if TYPE_CHECKING:
    from mpl_toolkits.mplot3d import Axes3D

    from ..planner import Plan

__all__ = ["path_figure"]


def _revolved(radius: np.ndarray, z: np.ndarray, pose: pin.SE3, sides: int = 28) -> tuple[np.ndarray, ...]:
    """Grids X, Y, Z of the surface swept by the profile (radius, z) about the local z axis, placed by ``pose``."""
    theta = np.linspace(0.0, 2.0 * math.pi, sides)
    local = np.stack(
        [np.outer(radius, np.cos(theta)), np.outer(radius, np.sin(theta)), np.outer(z, np.ones_like(theta))], axis=-1
    )
    world = local @ pose.rotation.T + pose.translation
    return world[..., 0], world[..., 1], world[..., 2]


def _obstacle_profile(obstacle: Obstacle) -> tuple[np.ndarray, np.ndarray] | None:
    if isinstance(obstacle, Sphere):
        phi = np.linspace(-math.pi / 2.0, math.pi / 2.0, 16)
        return obstacle.radius * np.cos(phi), obstacle.radius * np.sin(phi)
    if isinstance(obstacle, Cylinder):
        r, h = obstacle.radius, obstacle.length / 2.0
        return np.array([0.0, r, r, 0.0]), np.array([-h, -h, h, h])
    if isinstance(obstacle, Capsule):
        phi = np.linspace(-math.pi / 2.0, 0.0, 8)
        r = np.concatenate([obstacle.radius * np.cos(phi), obstacle.radius * np.cos(phi[::-1])])
        h = obstacle.length / 2.0
        z = np.concatenate([-h + obstacle.radius * np.sin(phi), h - obstacle.radius * np.sin(phi[::-1])])
        return r, z
    return None


def _obstacle_polygons(obstacle: Obstacle) -> np.ndarray:
    """Faces ``(k, m, 3)`` of a box or of a mesh's convex hull, base frame [m]."""
    pose = obstacle.placement()
    if isinstance(obstacle, Box):
        hx, hy, hz = 0.5 * np.asarray(obstacle.size)
        corners = np.array([[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        faces = np.array([[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]])
        local = corners[faces]
    else:
        hull = obstacle.shape()
        points = np.array(hull.points(), dtype=float)
        triangles = np.array([[hull.polygons(k)[i] for i in range(3)] for k in range(hull.num_polygons)])
        local = points[triangles]
    return local @ pose.rotation.T + pose.translation


def _draw_obstacles(ax: Axes3D, plan: Plan) -> list[np.ndarray]:
    """Draw every obstacle; return point sets that bound them (for the axis limits)."""
    bounds = []
    for name, obstacle in zip(plan.scene.names, plan.scene.obstacles):
        profile = _obstacle_profile(obstacle)
        if profile is not None:
            X, Y, Z = _revolved(*profile, obstacle.placement())
            ax.plot_surface(X, Y, Z, color=OBSTACLE_COLOR, alpha=0.35, linewidth=0, shade=True)
            bounds.append(np.column_stack([X.ravel(), Y.ravel(), Z.ravel()]))
        else:
            polygons = _obstacle_polygons(obstacle)
            ax.add_collection3d(
                Poly3DCollection(
                    list(polygons), facecolor=OBSTACLE_COLOR, alpha=0.3, edgecolor="#8c1c1c", linewidth=0.3
                )
            )
            bounds.append(polygons.reshape(-1, 3))
        top = bounds[-1][np.argmax(bounds[-1][:, 2])]
        ax.text(*top, f" {name}", color="#8c1c1c", fontsize=8)
    return bounds


def _tool_path(plan: Plan, q: np.ndarray) -> np.ndarray:
    return np.array([plan.robot.tool_position(qk) for qk in q])


def _skeleton(plan: Plan, q: np.ndarray) -> np.ndarray:
    """Joint origins then the tool position at ``q``, base frame ``(njoints + 1, 3)`` [m]."""
    model = plan.robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    joints = [data.oMi[j].translation.copy() for j in range(1, model.njoints)]
    return np.array([np.zeros(3), *joints, plan.robot.tool_position(q)])


def _draw_path(ax: Axes3D, plan: Plan, rollout: RolloutLike | None) -> None:
    t = np.linspace(0.0, plan.duration, _SAMPLES // 2)
    nominal = _tool_path(plan, plan.nominal(t)[0])
    planned = _tool_path(plan, plan.trajectory(t)[0])
    clouds = [nominal, planned, np.zeros((1, 3))]
    clouds += _draw_obstacles(ax, plan)
    ax.plot(*nominal.T, label="nominal (no avoidance)", **NOMINAL_STYLE)
    ax.plot(*planned.T, label="collision-free (planned)", **PLANNED_STYLE)
    if rollout is not None:
        executed = _tool_path(plan, np.asarray(rollout.q)[:: max(1, len(rollout.q) // 400)])
        ax.plot(*executed.T, label="simulated (CTC)", **ROLLOUT_STYLE)
        clouds.append(executed)
    for w in plan.windows:  # the stretch of the planned path inside each avoidance window
        inside = (t >= w.t_start) & (t <= w.t_end)
        if inside.any():
            ax.plot(*planned[inside].T, color=WINDOW_COLOR, linewidth=4.0, alpha=0.45, zorder=1)
    ax.scatter(*planned[0], color="#2ca02c", s=30, marker="o", label="start", depthshade=False)
    ax.scatter(*planned[-1], color="black", s=40, marker="X", label="goal", depthshade=False)
    closest = _closest_approach(plan)
    if closest is not None:
        approach, q_star = closest
        arm = _skeleton(plan, q_star)
        ax.plot(*arm.T, color="#555555", linewidth=2.2, marker="o", markersize=3, alpha=0.7,
                label=f"arm at t = {plan.min_clearance_time:.2f} s")
        segment = np.array([approach.robot_point, approach.obstacle_point])
        ax.plot(*segment.T, color=CLOSEST_STYLE["color"], linewidth=2.0, marker="o", markersize=4,
                label=f"closest approach {1e3 * approach.distance:.1f} mm")
        clouds += [arm, segment]
    if plan.windows:
        ax.plot([], [], color=WINDOW_COLOR, linewidth=4.0, alpha=0.45, label="avoidance window")
    if len(plan.scene):
        ax.plot([], [], color=OBSTACLE_COLOR, linewidth=6.0, alpha=0.35, label="obstacles")

    points = np.concatenate(clouds, axis=0)
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = np.maximum(hi - lo, 0.05 * max(float(np.max(hi - lo)), 0.1))
    lo, hi = lo - 0.05 * span, hi + 0.05 * span
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))  # same scale on every axis
    center = 0.5 * (lo + hi)
    azimuth = math.degrees(math.atan2(center[1], center[0])) - 60.0 if np.linalg.norm(center[:2]) > 1e-3 else -60.0
    ax.view_init(elev=25.0, azim=azimuth)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(nbins=5))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")


def path_figure(plan: Plan, rollout: RolloutLike | None = None) -> Figure:
    """The Cartesian tool path in 3-D with the obstacles (Fig. 2, 6, 12).

    Shows the nominal (grey dashed) and collision-free (blue) tool paths, the simulated one if a rollout is given
    (orange), the stretches inside avoidance windows, start and goal, the obstacles (spheres, boxes, cylinders and
    capsules as surfaces, meshes as their convex hull), the arm's joint origins at the closest approach and the
    witness segment of that closest approach. Axes share one scale [m].

    Args:
        plan: The plan.
        rollout: Optional simulated rollout (its ``q``).

    Returns:
        The figure.
    """
    if rollout is not None:
        rollout = _check_rollout(rollout, plan.robot.nq)
    fig = _new_figure(10.0, 7.0)
    ax = fig.add_subplot(projection="3d")
    _draw_path(ax, plan, rollout)
    fig.legend(*ax.get_legend_handles_labels(), loc="outside right center", fontsize=9, frameon=False)
    fig.suptitle(f"Cartesian tool path — {_mode_label(plan)}")
    return fig



"""3-D views of a plan with MeshCat: a self-contained HTML replay, or a live viewer served on 127.0.0.1.

What is drawn (all in the robot's base frame, metres):

* the robot's visual model, through :class:`pinocchio.visualize.MeshcatVisualizer` (mesh files ``.dae``/``.stl``/
  ``.obj`` of example-robot-data robots, coloured primitives of the bundled ``arm6``), optionally its collision model
  (the convex hulls the planner measures distances to);
* the obstacles, semi-transparent red (meshes as the convex hull the planner uses); an obstacle with a ``motion``
  moves in the replay (its pose at each frame's time), and the closest approach shown is then the replayed path's
  against the obstacles where they are at each frame (:mod:`.moving`);
* the tool path of the nominal trajectory (grey), of the collision-free trajectory (blue) and, when a replayed path is
  given (e.g. a simulated rollout), of that path (orange), drawn as thin tubes;
* the closest approach of the plan (green): small spheres on both witness points and a segment between them;
* for a plan on the global route (``plan.route == "global"``), its waypoints (``plan.route_waypoints``) as small brown
  spheres at their tool positions (``route/waypoint_<k>``) and a thin line along the tool path of the route's straight
  joint-space segments between them (``route/polyline``: what the route's search checked);
* the motion as a MeshCat ``Animation`` (one keyframe per frame at ``fps``), with a tool marker;
* a ground grid of 0.1 m cells in the base's z = 0 plane (instead of MeshCat's 20 m grid of 0.5 m cells), under a
  camera looking down on the whole scene from a raised three-quarter view.

The grid and the camera frame the robot's workspace (:mod:`cfpath.figures.workspace`: a cube of 1.25 × the robot's
reach + 0.1 m around its base) and the parts of obstacles inside it, not the farthest obstacle: an obstacle 1e9 m
away is drawn where it is but sets neither. The grid has at most 40 cells each side of the base (coarser cells for
large robots), so the page's size depends on the robot's meshes and the replay's length, not on the obstacles.

:func:`scene_html` builds the page without any server: the MeshCat commands are recorded in the scene tree a MeshCat
server would keep and written, with the viewer's JavaScript, into one HTML file that opens in any browser from
``file://``, with a play/pause button and a time slider, opened at the closest approach. :func:`live_view` starts a MeshCat server bound to
127.0.0.1 only (stock ``meshcat-server`` serves HTTP on every interface) and returns its URL; close it when done.

This package is a leaf: nothing in cfpath's core imports it, and importing it starts no process.

Modules: :mod:`.draw` (drawing a plan into any MeshCat viewer), :mod:`.moving` (moving obstacles), :mod:`.shapes` (obstacle and tube geometry),
:mod:`.collada` (a COLLADA reader for robot meshes), :mod:`.framing` (camera and ground grid), :mod:`.page` (the
self-contained HTML page), :mod:`.server` (the live server).
"""

from __future__ import annotations

from .draw import draw_plan
from .page import scene_html, write_scene_html
from .server import LiveView, live_view
from .style import OBSTACLE_COLOR, ROBOT_NODE

__all__ = [
    "OBSTACLE_COLOR",
    "ROBOT_NODE",
    "LiveView",
    "draw_plan",
    "live_view",
    "scene_html",
    "write_scene_html",
]

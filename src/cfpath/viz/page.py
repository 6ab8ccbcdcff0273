"""The self-contained HTML page: MeshCat commands recorded without a server and embedded with the viewer's script."""

from __future__ import annotations

import base64
import html
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import umsgpack
from numpy.typing import ArrayLike

from ._meshcat import VIEWER_ROOT, SceneTree, find_node, meshcat, walk
from .controls import page
from .draw import draw_plan

if TYPE_CHECKING:
    from ..planning import Plan

__all__ = ["scene_html", "write_scene_html"]


class _SceneRecorder:
    """Stands in for MeshCat's ZMQ window: keeps the scene tree a MeshCat server would keep, with no server."""

    def __init__(self) -> None:
        self.tree = SceneTree()
        self.zmq_url = ""
        self.web_url = ""

    def send(self, command: Any) -> None:
        data = command.lower()
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        packed = umsgpack.packb(data)
        if kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_transform":
            node.transform = packed
        elif kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        else:  # pragma: no cover - meshcat has no other scene commands
            raise ValueError(f"unsupported MeshCat command {kind!r}")

    def commands(self) -> list[bytes]:
        """The scene as MeshCat command blobs, objects before their properties and transforms, animations last."""
        out: list[bytes] = []
        animations: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                animations.append(node.animation)
        return out + animations

    def close(self) -> None:
        """Nothing to release."""


_BODY = """var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var cfpathCommands = [
%s
];
(function () {
  for (var k = 0; k < cfpathCommands.length; k++) {
    var raw = atob(cfpathCommands[k]);
    var bytes = new Uint8Array(raw.length);
    for (var i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
    viewer.handle_command_bytearray(bytes);
  }
  cfpathStartControls(viewer).poll();
  window.cfpathSceneLoaded = true;
})();"""


def scene_html(
    plan: Plan,
    q_path: ArrayLike | None = None,
    *,
    times: ArrayLike | None = None,
    fps: float = 30.0,
    collision: bool = False,
    title: str | None = None,
    camera_target: ArrayLike | None = None,
    camera_position: ArrayLike | None = None,
) -> str:
    """A self-contained HTML page showing the plan in 3-D with its replay animation (no server needed).

    The page embeds MeshCat's viewer (about 0.9 MB) and the robot's meshes (a few MB for example-robot-data arms);
    it opens in any WebGL browser from a ``file://`` URL. A bar at the bottom holds a play/pause button, a time slider
    (marked at the closest approach), the time and a *closest approach* button. The page opens paused with the arm
    at the plan's closest approach (where the green witness markers touch it), or at the first frame without
    obstacles. The page's script sets ``window.cfpathSceneLoaded = true`` once every command is applied, and
    ``window.cfpathControls`` (``toggle()``, ``seek(t)``, ``time()``, ``playing()``; times [s] from the first frame)
    drives the same controls.

    Args:
        plan: The plan to show.
        q_path: Configurations to replay ``(n, nq)`` [rad] instead of ``plan.trajectory`` (e.g. a rollout's ``q``).
        times: Times of the rows of ``q_path`` ``(n,)`` [s]; the path is then resampled at ``fps``.
        fps: Animation frame rate [frames/s].
        collision: Also show the robot's collision geometry.
        title: Page title and caption; default ``"cfpath — <robot>"``.
        camera_target: Point the camera orbits around, base frame [m].
        camera_position: Camera position, base frame [m].

    Returns:
        The HTML document.
    """
    recorder = _SceneRecorder()
    viewer = meshcat.Visualizer(window=recorder)
    draw_plan(
        viewer,
        plan,
        q_path,
        times=times,
        fps=fps,
        play=False,
        collision=collision,
        camera_target=camera_target,
        camera_position=camera_position,
        title=title,
    )
    title = title if title is not None else f"cfpath — {plan.robot.name}"
    mainminjs = Path(VIEWER_ROOT, "main.min.js").read_text(encoding="utf-8")
    commands = ",\n".join(f'"{base64.b64encode(blob).decode("ascii")}"' for blob in recorder.commands())
    return page(html.escape(title), _BODY % commands, main_script=mainminjs)


def write_scene_html(plan: Plan, path: str | os.PathLike[str], q_path: ArrayLike | None = None, **kwargs: Any) -> Path:
    """Write :func:`scene_html` to a file (parent folders created) and return its path.

    Args:
        plan: The plan to show.
        path: Output file, conventionally ``*.html``.
        q_path: Configurations to replay ``(n, nq)`` [rad], or None for ``plan.trajectory``.
        **kwargs: Passed to :func:`scene_html` (``times``, ``fps``, ``collision``, ``title``, camera).

    Returns:
        The path written.
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(scene_html(plan, q_path, **kwargs), encoding="utf-8")
    return out


"""The self-contained HTML page: MeshCat commands recorded without a server and embedded with the viewer's script."""

from __future__ import annotations

import base64
import html
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import umsgpack
from numpy.typing import ArrayLike

from ..scene import ObstacleDistance
from ._meshcat import VIEWER_ROOT, SceneTree, find_node, meshcat, walk
from .draw import _closest_approach, _frames, closest_frame, draw_plan, replay_start
from .style import (
    CLOSEST_COLOR,
    NOMINAL_COLOR,
    OBSTACLE_COLOR,
    PLANNED_COLOR,
    REPLAY_COLOR,
)

if TYPE_CHECKING:
    from ..planner import Plan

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


_HTML = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; overflow: hidden; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#cfpath-info {{ position: absolute; left: 8px; top: 8px; max-width: 46vw; padding: 6px 10px; border-radius: 4px;
  background: rgba(255, 255, 255, 0.85); color: #222; font: 13px/1.45 sans-serif; pointer-events: none; }}
#cfpath-info b {{ font-size: 14px; }}
.cfpath-swatch {{ display: inline-block; width: 11px; height: 11px; margin: 0 4px 0 8px; vertical-align: -1px;
  border-radius: 2px; }}
#cfpath-controls {{ position: absolute; left: 50%; bottom: 12px; transform: translateX(-50%); width: min(760px, 92vw);
  display: flex; align-items: center; gap: 10px; padding: 6px 12px; border-radius: 6px;
  background: rgba(255, 255, 255, 0.9); box-shadow: 0 1px 4px rgba(0, 0, 0, 0.25); font: 13px sans-serif; color: #222; }}
#cfpath-controls button {{ font: 13px sans-serif; padding: 3px 10px; border: 1px solid #888; border-radius: 4px;
  background: #f4f4f4; cursor: pointer; white-space: nowrap; }}
#cfpath-play {{ min-width: 78px; }}
#cfpath-track {{ position: relative; flex: 1; }}
#cfpath-slider {{ width: 100%; margin: 0; }}
#cfpath-mark {{ position: absolute; top: -7px; width: 2px; height: 8px; margin-left: -1px; background: #{closest_color};
  pointer-events: none; }}
#cfpath-time {{ min-width: 118px; text-align: right; font-variant-numeric: tabular-nums; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="cfpath-info">{info}</div>
<div id="cfpath-controls">
<button id="cfpath-play" type="button" title="play / pause the replay">&#9654; play</button>
<div id="cfpath-track"><input id="cfpath-slider" type="range" min="0" max="{duration}" step="any" value="0"
 aria-label="replay time"><div id="cfpath-mark" hidden title="closest approach"></div></div>
<span id="cfpath-time"></span>
<button id="cfpath-closest" type="button" hidden title="show the arm at the closest approach">closest approach</button>
</div>
<script>
{mainminjs}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var cfpathCommands = [
{commands}
];
var cfpathReplay = {replay};
(function () {{
  for (var k = 0; k < cfpathCommands.length; k++) {{
    var raw = atob(cfpathCommands[k]);
    var bytes = new Uint8Array(raw.length);
    for (var i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
    viewer.handle_command_bytearray(bytes);
  }}
  var animator = viewer.animator, R = cfpathReplay;
  var play = document.getElementById("cfpath-play"), slider = document.getElementById("cfpath-slider");
  var label = document.getElementById("cfpath-time"), closest = document.getElementById("cfpath-closest");
  var mark = document.getElementById("cfpath-mark");
  var current = 0;
  function show(t) {{  // t: replay time [s] from the first frame
    current = Math.max(0, Math.min(R.duration, t));
    slider.value = current;
    label.textContent = "t = " + (R.start + current).toFixed(2) + " s / " + (R.start + R.duration).toFixed(2) + " s";
    play.innerHTML = animator.playing ? "&#10074;&#10074; pause" : "&#9654; play";
  }}
  function seek(t) {{ animator.pause(); animator.seek(t); animator.display_progress(t); show(t); }}
  function toggle() {{
    if (animator.playing) {{ animator.pause(); show(animator.time); return; }}
    var from = current >= R.duration - 1e-6 ? 0 : current;
    animator.seek(from);
    animator.play();
    show(from);
  }}
  play.addEventListener("click", toggle);
  slider.addEventListener("input", function () {{ seek(parseFloat(slider.value)); }});
  if (R.closest !== null) {{
    closest.hidden = false;
    mark.hidden = false;
    mark.style.left = (R.duration > 0 ? 100 * R.closest / R.duration : 0) + "%";
    closest.addEventListener("click", function () {{ seek(R.closest); }});
  }}
  var wasPlaying = false;
  (function tick() {{  // follow the replay while it plays, and notice when MeshCat stops it at the end
    if (animator.playing) {{ show(animator.time); wasPlaying = true; }}
    else if (wasPlaying) {{ wasPlaying = false; show(animator.time); }}
    requestAnimationFrame(tick);
  }})();
  // Enable the replay's actions without starting them, then stand at the closest approach (or the start).
  if (animator.actions.length) {{
    animator.play();
    seek(R.closest !== null ? R.closest : 0);
  }} else {{
    document.getElementById("cfpath-controls").hidden = true;
  }}
  window.cfpathControls = {{ toggle: toggle, seek: seek, time: function () {{ return current; }},
    playing: function () {{ return animator.playing; }} }};
  window.cfpathSceneLoaded = true;
}})();
</script>
</body>
</html>
"""


def _swatch(color: int, label: str) -> str:
    return f'<span class="cfpath-swatch" style="background:#{color:06x}"></span>{html.escape(label)}'


def _info_html(plan: Plan, closest: ObstacleDistance | None, replayed: bool, title: str) -> str:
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
                f"closest approach {1e3 * closest.distance:.1f} mm at t = {plan.min_clearance_time:.2f} s "
                f"({closest.link} ↔ {closest.obstacle}); certified ≥ {1e3 * plan.min_clearance:.1f} mm"
            )
        )
    legend = [_swatch(NOMINAL_COLOR, "nominal"), _swatch(PLANNED_COLOR, "planned")]
    if replayed:
        legend.append(_swatch(REPLAY_COLOR, "replayed"))
    legend += [_swatch(OBSTACLE_COLOR, "obstacles"), _swatch(CLOSEST_COLOR, "closest approach")]
    lines.append("".join(legend))
    lines.append(html.escape("Replay: ▶ play below, or drag the time slider; the page opens at the closest approach"
                             if closest is not None else "Replay: ▶ play below, or drag the time slider"))
    return "<br>".join(lines)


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
    )
    title = title if title is not None else f"cfpath — {plan.robot.name}"
    mainminjs = Path(VIEWER_ROOT, "main.min.js").read_text(encoding="utf-8")
    commands = ",\n".join(f'"{base64.b64encode(blob).decode("ascii")}"' for blob in recorder.commands())
    info = _info_html(plan, _closest_approach(plan), q_path is not None, title)
    n_frames = len(_frames(plan, q_path, times, float(fps)))
    start = replay_start(q_path, times)
    k = closest_frame(plan, n_frames, float(fps), start)
    replay = {"duration": (n_frames - 1) / fps, "start": start, "closest": None if k is None else k / fps}
    return _HTML.format(
        title=html.escape(title), info=info, mainminjs=mainminjs, commands=commands, replay=json.dumps(replay),
        duration=f"{replay['duration']:.6f}", closest_color=f"{CLOSEST_COLOR:06x}",
    )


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


"""The replay controls both pages show (the self-contained scene.html and the live viewer's page).

A bar at the bottom: a play/pause button, a time slider marked at the closest approach, the time, and a *closest
approach* button. The page opens paused with the arm at the closest approach (unless the replay autoplays). What the
controls need to know about the plan travels in the MeshCat scene itself, as the property ``cfpath_replay`` (a JSON
string) of the node ``/cfpath/replay`` (:data:`REPLAY_NODE`): the static page has it among its recorded commands, the
live server keeps it in its scene tree for every browser that connects.
"""

from __future__ import annotations

__all__ = ["CONTROLS_CSS", "CONTROLS_HTML", "CONTROLS_JS", "REPLAY_NODE", "REPLAY_PROPERTY", "page"]

REPLAY_NODE = "/cfpath/replay"
REPLAY_PROPERTY = "cfpath_replay"

CONTROLS_CSS = """
body { margin: 0; overflow: hidden; }
#meshcat-pane { width: 100vw; height: 100vh; overflow: hidden; }
#cfpath-info { position: absolute; left: 8px; top: 8px; max-width: 46vw; padding: 6px 10px; border-radius: 4px;
  background: rgba(255, 255, 255, 0.85); color: #222; font: 13px/1.45 sans-serif; pointer-events: none; }
#cfpath-info:empty { display: none; }
#cfpath-info b { font-size: 14px; }
.cfpath-swatch { display: inline-block; width: 11px; height: 11px; margin: 0 4px 0 8px; vertical-align: -1px;
  border-radius: 2px; }
#cfpath-controls { position: absolute; left: 50%; bottom: 12px; transform: translateX(-50%); width: min(760px, 92vw);
  display: flex; align-items: center; gap: 10px; padding: 6px 12px; border-radius: 6px;
  background: rgba(255, 255, 255, 0.9); box-shadow: 0 1px 4px rgba(0, 0, 0, 0.25); font: 13px sans-serif; color: #222; }
#cfpath-controls[hidden] { display: none; }
#cfpath-controls button { font: 13px sans-serif; padding: 3px 10px; border: 1px solid #888; border-radius: 4px;
  background: #f4f4f4; cursor: pointer; white-space: nowrap; }
#cfpath-play { min-width: 78px; }
#cfpath-track { position: relative; flex: 1; }
#cfpath-slider { width: 100%; margin: 0; }
#cfpath-mark { position: absolute; top: -7px; width: 2px; height: 8px; margin-left: -1px; background: #2ca02c;
  pointer-events: none; }
#cfpath-time { min-width: 118px; text-align: right; font-variant-numeric: tabular-nums; }
"""

CONTROLS_HTML = """<div id="cfpath-controls" hidden>
<button id="cfpath-play" type="button" title="play / pause the replay">&#9654; play</button>
<div id="cfpath-track"><input id="cfpath-slider" type="range" min="0" max="0" step="any" value="0"
 aria-label="replay time"><div id="cfpath-mark" hidden title="closest approach"></div></div>
<span id="cfpath-time"></span>
<button id="cfpath-closest" type="button" hidden title="show the arm at the closest approach">closest approach</button>
</div>"""

#: Defines ``cfpathStartControls(viewer)``: it waits (every animation frame) until the scene carries the replay's
#: animation and its ``cfpath_replay`` description, then wires the bar; returns the API also set as
#: ``window.cfpathControls`` (``toggle()``, ``seek(t)``, ``time()``, ``playing()``, ``ready()``, ``poll()``).
CONTROLS_JS = """
function cfpathStartControls(viewer) {
  var animator = viewer.animator, R = null, current = 0, wasPlaying = false;
  var bar = document.getElementById("cfpath-controls"), play = document.getElementById("cfpath-play");
  var slider = document.getElementById("cfpath-slider"), label = document.getElementById("cfpath-time");
  var closest = document.getElementById("cfpath-closest"), mark = document.getElementById("cfpath-mark");
  function show(t) {  // t: replay time [s] from the first frame
    current = Math.max(0, Math.min(R.duration, t));
    slider.value = current;
    label.textContent = "t = " + (R.start + current).toFixed(2) + " s / " + (R.start + R.duration).toFixed(2) + " s";
    play.innerHTML = animator.playing ? "&#10074;&#10074; pause" : "&#9654; play";
  }
  function seek(t) { animator.pause(); animator.seek(t); animator.display_progress(t); show(t); }
  function toggle() {
    if (animator.playing) { animator.pause(); show(animator.time); return; }
    var from = current >= R.duration - 1e-6 ? 0 : current;
    animator.seek(from);
    animator.play();
    show(from);
  }
  function describe() {
    var node = viewer.scene_tree.find(["cfpath", "replay"]).object;
    return node && typeof node.cfpath_replay === "string" ? JSON.parse(node.cfpath_replay) : null;
  }
  function start() {
    R.duration = R.duration === null ? animator.duration : R.duration;
    slider.max = R.duration;
    if (R.info) document.getElementById("cfpath-info").innerHTML = R.info;
    if (R.closest !== null) {
      closest.hidden = false;
      mark.hidden = false;
      mark.style.left = (R.duration > 0 ? 100 * R.closest / R.duration : 0) + "%";
    }
    bar.hidden = false;
    if (animator.playing) { show(animator.time); return; }
    animator.play();  // enable the actions, then stand at the closest approach (or the start)
    seek(R.closest !== null ? R.closest : 0);
  }
  function poll() {
    if (R === null) {
      if (!animator.actions.length) return;
      R = describe();
      if (R !== null) start();
    } else if (animator.playing) { show(animator.time); wasPlaying = true; }
    else if (wasPlaying) { wasPlaying = false; show(animator.time); }  // MeshCat stopped it at the end
  }
  play.addEventListener("click", toggle);
  slider.addEventListener("input", function () { seek(parseFloat(slider.value)); });
  closest.addEventListener("click", function () { seek(R.closest); });
  (function tick() { poll(); requestAnimationFrame(tick); })();
  window.cfpathControls = { toggle: toggle, seek: seek, poll: poll, time: function () { return current; },
    playing: function () { return animator.playing; }, ready: function () { return R !== null; } };
  return window.cfpathControls;
}
"""


def page(title: str, body_script: str, main_script: str = "", main_src: str = "") -> str:
    """An HTML page with MeshCat's pane, the caption, the controls and the scripts.

    Args:
        title: Page title (HTML-escaped by the caller).
        body_script: The script that creates ``viewer`` and starts the controls.
        main_script: MeshCat's viewer script inlined, or
        main_src: its URL (relative to the page).
    """
    main = f'<script src="{main_src}"></script>' if main_src else f"<script>\n{main_script}\n</script>"
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{title}</title>\n<style>{CONTROLS_CSS}</style>\n</head>\n<body>\n"
        '<div id="meshcat-pane"></div>\n<div id="cfpath-info"></div>\n'
        f"{CONTROLS_HTML}\n{main}\n<script>{CONTROLS_JS}</script>\n<script>\n{body_script}\n</script>\n"
        "</body>\n</html>\n"
    )

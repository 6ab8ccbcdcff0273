"""A live MeshCat server bound to 127.0.0.1, started in a subprocess and stopped with its window."""

from __future__ import annotations

import queue
import subprocess
import sys
import threading
import time
import weakref
import webbrowser
from typing import TYPE_CHECKING

import zmq
from numpy.typing import ArrayLike

from ..errors import InvalidArgument
from ._meshcat import MeshcatVisualizer, ViewerWindow, meshcat
from .controls import page
from .draw import draw_plan

if TYPE_CHECKING:
    from ..planning import Plan

__all__ = ["LiveView", "ServerWindow", "live_view"]

#: Runs MeshCat's ZMQ/websocket bridge with its HTTP server bound to one address (stock meshcat-server calls
#: ``app.listen(port)``, which listens on every interface), serving cfpath's page (read from stdin: MeshCat's viewer
#: with the replay controls) at ``/static/`` instead of MeshCat's bare index.
_SERVER_CODE = r"""
import os, sys
import tornado.web
from meshcat.servers.zmqserver import ZMQWebSocketBridge

HOST = sys.argv[1]
PORT = int(sys.argv[2]) if len(sys.argv) > 2 and sys.argv[2] else None
PAGE = sys.stdin.read()
sys.stdin.close()


class PageHandler(tornado.web.RequestHandler):
    def get(self):
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.set_header("Cache-Control", "no-store, no-cache, must-revalidate, max-age=0")
        self.write(PAGE)


class LocalBridge(ZMQWebSocketBridge):
    def make_app(self):
        app = super().make_app()
        app.add_handlers(r".*", [(r"/static/", PageHandler)])  # tried before MeshCat's own routes
        listen = app.listen

        def listen_local(port, **kwargs):
            kwargs["address"] = HOST
            return listen(port, **kwargs)

        app.listen = listen_local
        return app


bridge = LocalBridge(host=HOST, port=PORT)

# Exit with the process that started us, even if it dies without closing us (e.g. SIGKILL).
import tornado.ioloop

PARENT = os.getppid()


def watch_parent():
    if os.getppid() != PARENT:
        os._exit(0)


tornado.ioloop.PeriodicCallback(watch_parent, 1000).start()
sys.stdout.write("zmq_url=%s\nweb_url=%s\n" % (bridge.zmq_url, bridge.web_url))
sys.stdout.flush()
devnull = open(os.devnull, "w")
sys.stdout = sys.stderr = devnull
os.dup2(devnull.fileno(), 1)
os.dup2(devnull.fileno(), 2)
bridge.run()
"""

_LOCALHOST = "127.0.0.1"
#: The live page: MeshCat's viewer script from the server, connected to its websocket, with cfpath's controls.
_LIVE_PAGE = page(
    "cfpath — live view",
    'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n'
    "viewer.connect();\n"
    "cfpathStartControls(viewer);\n"
    "window.cfpathLivePage = true;",
    main_src="main.min.js",
)


def _stop_process(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:  # pragma: no cover - a server that ignores SIGTERM
            proc.kill()
            proc.wait(timeout=5.0)
    if proc.stdout is not None:
        proc.stdout.close()


def _start_server(timeout: float, host: str = _LOCALHOST, port: int | None = None
                  ) -> tuple[subprocess.Popen[bytes], str, str]:
    """Start the bridge subprocess on ``host`` (web page on ``port``, or the first free port from 7000) and read its
    ZMQ and web URLs."""
    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", _SERVER_CODE, host, "" if port is None else str(port)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    assert proc.stdin is not None
    try:
        proc.stdin.write(_LIVE_PAGE.encode("utf-8"))
        proc.stdin.close()
    except BrokenPipeError:  # the server died at once: reported below
        pass
    lines: queue.Queue[str] = queue.Queue()

    def reader() -> None:
        assert proc.stdout is not None
        for raw in proc.stdout:
            lines.put(raw.decode("utf-8", "replace").strip())
            if raw.startswith(b"web_url="):
                return

    threading.Thread(target=reader, daemon=True).start()
    urls: dict[str, str] = {}
    deadline = time.monotonic() + timeout
    while len(urls) < 2:
        remaining = deadline - time.monotonic()
        if remaining <= 0.0 or proc.poll() is not None:
            _stop_process(proc)
            raise RuntimeError(
                f"the MeshCat server did not start within {timeout:g} s (exit code {proc.returncode}); "
                "is meshcat installed in this interpreter?"
            )
        try:
            line = lines.get(timeout=min(remaining, 0.2))
        except queue.Empty:
            continue
        key, _, value = line.partition("=")
        if key in ("zmq_url", "web_url"):
            urls[key] = value
    return proc, urls["zmq_url"], urls["web_url"]


class ServerWindow(ViewerWindow):
    """MeshCat's client window, connected to a server we started, silent, and closable."""

    def __init__(self, proc: subprocess.Popen[bytes], zmq_url: str, web_url: str, timeout: float) -> None:
        self.server_proc = proc
        self.zmq_url = zmq_url
        self.web_url = web_url
        self._timeout_ms = int(1000 * timeout)
        # Stops the server when the window is closed, garbage-collected, or at interpreter exit.
        self._finalizer = weakref.finalize(self, _stop_process, proc)
        self.connect_zmq()

    def connect_zmq(self) -> None:
        self.zmq_socket = self.context.socket(zmq.REQ)
        self.zmq_socket.setsockopt(zmq.LINGER, 0)
        self.zmq_socket.setsockopt(zmq.RCVTIMEO, self._timeout_ms)
        self.zmq_socket.connect(self.zmq_url)

    def close(self) -> None:
        """Close the socket and stop the server process."""
        socket = getattr(self, "zmq_socket", None)
        if socket is not None and not socket.closed:
            socket.close(linger=0)
        self._finalizer()


class LiveView:
    """A MeshCat server on 127.0.0.1 showing a plan. Close it (or use it as a context manager) to stop the server.

    Attributes:
        url: The page to open in a browser (``http://127.0.0.1:<port>/static/``).
        viewer: The ``meshcat.Visualizer`` (draw more into it, or ``set_animation`` again).
        visualizer: The Pinocchio ``MeshcatVisualizer`` of the robot (``display(q)`` poses it).
        process: The server subprocess.
    """

    def __init__(
        self, url: str, viewer: meshcat.Visualizer, visualizer: MeshcatVisualizer, window: ServerWindow
    ) -> None:
        self.url = url
        self.viewer = viewer
        self.visualizer = visualizer
        self._window = window
        self.process = window.server_proc

    @property
    def closed(self) -> bool:
        """Whether the server has stopped."""
        return self.process.poll() is not None

    def close(self) -> None:
        """Stop the server (idempotent)."""
        self._window.close()

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"LiveView({self.url!r}, {'closed' if self.closed else 'running'})"


def live_view(
    plan: Plan,
    q_path: ArrayLike | None = None,
    *,
    times: ArrayLike | None = None,
    fps: float = 30.0,
    play: bool = True,
    collision: bool = False,
    open_browser: bool = False,
    timeout: float = 30.0,
    camera_target: ArrayLike | None = None,
    camera_position: ArrayLike | None = None,
    host: str = _LOCALHOST,
    port: int | None = None,
) -> LiveView:
    """Start a MeshCat server (on 127.0.0.1 unless ``host`` says otherwise), draw the plan in it and replay the
    trajectory.

    Nothing is printed: show ``view.url`` to the user. The server runs in a subprocess until ``view.close()`` (also
    called at interpreter exit). A browser connecting later receives the whole scene, animation included. The page
    at ``view.url`` is MeshCat's viewer with cfpath's caption and replay controls (play/pause, time slider, closest
    approach; see :mod:`.controls`); with ``play=False`` it opens paused at the closest approach.

    Args:
        plan: The plan to show.
        q_path: Configurations to replay ``(n, nq)`` [rad] instead of ``plan.trajectory``.
        times: Times of the rows of ``q_path`` ``(n,)`` [s]; the path is then resampled at ``fps``.
        fps: Animation frame rate [frames/s].
        play: Start the replay when a browser loads the page.
        collision: Also show the robot's collision geometry.
        open_browser: Open the URL in the default web browser.
        timeout: How long to wait for the server to start and to answer each command [s].
        camera_target: Point the camera orbits around, base frame [m].
        camera_position: Camera position, base frame [m].
        host: Address the server listens on (default loopback: only this machine can connect; ``"0.0.0.0"`` opens
            it to the network, without authentication).
        port: Port of the web page (default: the first free one from 7000; its ZMQ port is chosen freely).

    Returns:
        The running :class:`LiveView`.

    Raises:
        RuntimeError: If the server does not start in time.
    """
    if not isinstance(host, str) or not host or any(c.isspace() for c in host):
        raise InvalidArgument(f"host must be an address such as 127.0.0.1, got {host!r}")
    if port is not None and (isinstance(port, bool) or not isinstance(port, int) or not 0 < port < 65536):
        raise InvalidArgument(f"port must be an integer in [1, 65535], got {port!r}")
    proc, zmq_url, web_url = _start_server(timeout, host, port)
    window = ServerWindow(proc, zmq_url, web_url, timeout)
    try:
        viewer = meshcat.Visualizer(window=window)
        pviz = draw_plan(
            viewer,
            plan,
            q_path,
            times=times,
            fps=fps,
            play=play,
            collision=collision,
            camera_target=camera_target,
            camera_position=camera_position,
        )
    except BaseException:
        window.close()
        raise
    view = LiveView(web_url, viewer, pviz, window)
    if open_browser:
        webbrowser.open(view.url, new=2)
    return view

"""MeshCat, imported once with its import-time deprecation warning silenced (meshcat 0.3.2 imports
``zmq.eventloop.ioloop``, deprecated since pyzmq 17; nothing cfpath can act on)."""

from __future__ import annotations

import warnings

with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    from meshcat.animation import Animation
    from meshcat.servers.tree import SceneTree, find_node, walk
    from meshcat.servers.zmqserver import VIEWER_ROOT
    from meshcat.visualizer import ViewerWindow
    from pinocchio.visualize import MeshcatVisualizer

__all__ = [
    "VIEWER_ROOT",
    "Animation",
    "MeshcatVisualizer",
    "SceneTree",
    "ViewerWindow",
    "find_node",
    "meshcat",
    "mg",
    "walk",
]

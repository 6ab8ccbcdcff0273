"""Joint-space trajectories and their timing: the paper's quintic segments and companion-curve windows
(:mod:`cfpath.trajectory.trajectory`, re-exported here), their evaluation bounds (``_curves``, ``_motion``,
``_trajectory_bounds``), timing a path within the robot's limits (:mod:`cfpath.trajectory.timing`,
:mod:`cfpath.trajectory.retime`) and checking a plan's peaks against them (:mod:`cfpath.trajectory.limit_check`;
its switch :data:`cfpath.trajectory.limit_check.ENFORCE_DEFAULTS` is set on that module).
"""

from ._motion import WindowMotion
from .trajectory import Bump, Trajectory, Window, bump, hermite, paper_amplitude, quintic

# WindowMotion: the return type of the window problem's ``motion`` (the public Strategy / WindowSolver protocol)
__all__ = ["Bump", "Trajectory", "Window", "WindowMotion", "bump", "hermite", "paper_amplitude", "quintic"]

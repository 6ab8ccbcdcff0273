"""The paper's figures (Seddaoui & Saaj, Fig. 2–12) for any plan and rollout, as matplotlib Figures saved to PNG.

* :func:`path_figure` — 3-D Cartesian tool path with the obstacles, the nominal path and the closest approach
  (Fig. 2, 6, 12).
* :func:`joint_figure` — joint displacement, velocity or acceleration, nominal vs collision-free, one subplot per
  joint, avoidance windows shaded (Fig. 3–5, 9).
* :func:`torque_figure` — joint torques with the effort limits dashed (Fig. 7–8).
* :func:`power_figure` — power per joint and cumulative energy (Fig. 10–11).
* :func:`tracking_figure` — tracking error of a rollout.
* :func:`clearance_figure` — distance to each obstacle over time (planned, nominal, executed) with d0 and the
  certified lower bound.
* :func:`compare_figure` — several runs side by side (e.g. fixed vs optimised) for any of the above quantities.
* :func:`save_figures` / :func:`save_comparison` — write the standard sets as PNG files.

A *rollout* is any object with the attributes ``t (n,)`` [s] and ``q, qd, qdd, tau, q_des, qd_des (n, nq)``
[rad, rad/s, rad/s², N·m, rad, rad/s] (e.g. a :class:`cfpath.Rollout`); this module only reads them. Where a
figure takes an optional rollout and none is given, torques and power are those of the ideal controller, i.e. the
inverse dynamics τ = D(q) q̈ + C(q, q̇) q̇ + G(q) along the planned trajectory.

Power of joint j is ``P_j = τ_j q̇_j`` [W]. The energy *consumed* is ``∫ |P_j| dt`` [J] (actuators that cannot
regenerate: braking costs energy too); pass ``regenerative=True`` for the net mechanical work ``∫ P_j dt``.

Moving obstacles (:mod:`cfpath.planning.approach`): every distance at time t is to each obstacle where it is at time t;
the closest approach is searched along the plan with the obstacles moving (a plan's own ``min_clearance_time`` may be
against another prediction), a certified bound a measured distance falls below is said not to hold, and the path figure
draws a moving obstacle where it is at the closest approach with the track of its centre.

Figures are built on the Agg canvas directly (no pyplot): nothing opens a window, nothing is printed, and figures are
freed when no longer referenced. Units are SI throughout.
"""


from .clearance import clearance_figure
from .common import CompareKind, Quantity, RolloutLike
from .compare import compare_figure
from .joints import joint_figure, torque_figure, tracking_figure
from .path import path_figure
from .power import power_figure
from .save import save_comparison, save_figures

__all__ = [
    "CompareKind",
    "Quantity",
    "RolloutLike",
    "clearance_figure",
    "compare_figure",
    "joint_figure",
    "path_figure",
    "power_figure",
    "save_comparison",
    "save_figures",
    "torque_figure",
    "tracking_figure",
]

"""What every figure shares: styles, the rollout protocol, time grids, labels, window shading, joint grids."""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator

from ..planning.approach import Approach, closest_approach_along, has_motion

if TYPE_CHECKING:
    from ..planning import Plan

Quantity = Literal["position", "velocity", "acceleration"]
CompareKind = Literal["path", "position", "velocity", "acceleration", "torque", "power", "energy"]

NOMINAL_STYLE: dict[str, Any] = {"color": "#7f7f7f", "linestyle": "--", "linewidth": 1.3}
PLANNED_STYLE: dict[str, Any] = {"color": "#1f77b4", "linestyle": "-", "linewidth": 1.8}
ROLLOUT_STYLE: dict[str, Any] = {"color": "#ff7f0e", "linestyle": "-", "linewidth": 1.1}
LIMIT_STYLE: dict[str, Any] = {"color": "#d62728", "linestyle": "--", "linewidth": 1.0}
CLOSEST_STYLE: dict[str, Any] = {"color": "#2ca02c", "linestyle": ":", "linewidth": 1.2}
WINDOW_COLOR = "#ffbf00"
OBSTACLE_COLOR = "#d62728"
#: The global route's waypoints (``plan.route == "global"``): markers, no line.
ROUTE_STYLE: dict[str, Any] = {"color": "#9467bd", "marker": "D", "markersize": 5, "linestyle": "",
                               "markeredgecolor": "white", "markeredgewidth": 0.6}
ROUTE_LABEL = "global route waypoints"
_SAMPLES = 600



class RolloutLike(Protocol):
    """What the figures read from a rollout (all arrays; ``t`` is ``(n,)``, the others ``(n, nq)``)."""

    @property
    def t(self) -> np.ndarray: ...
    @property
    def q(self) -> np.ndarray: ...
    @property
    def qd(self) -> np.ndarray: ...
    @property
    def qdd(self) -> np.ndarray: ...
    @property
    def tau(self) -> np.ndarray: ...
    @property
    def q_des(self) -> np.ndarray: ...
    @property
    def qd_des(self) -> np.ndarray: ...



def _new_figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _check_rollout(rollout: Any, nq: int) -> RolloutLike:
    missing = [name for name in ("t", "q", "qd", "qdd", "tau", "q_des", "qd_des") if not hasattr(rollout, name)]
    if missing:
        raise TypeError(f"rollout lacks the attributes {', '.join(missing)} (need t, q, qd, qdd, tau, q_des, qd_des)")
    n = np.shape(rollout.t)
    if len(n) != 1 or n[0] < 2:
        raise ValueError(f"rollout.t must be a 1-D array of >= 2 times [s], got shape {n}")
    for name in ("q", "qd", "qdd", "tau", "q_des", "qd_des"):
        shape = np.shape(getattr(rollout, name))
        if shape != (n[0], nq):
            raise ValueError(f"rollout.{name} must have shape ({n[0]}, {nq}), got {shape}")
    return rollout


def _is_prismatic(plan: Plan) -> list[bool]:
    model = plan.robot.model
    return [model.joints[j].shortname().startswith("JointModelP") for j in range(1, model.njoints)]


def _units(plan: Plan, quantity: str) -> list[str]:
    table = {
        "position": ("rad", "m"),
        "velocity": ("rad/s", "m/s"),
        "acceleration": ("rad/s²", "m/s²"),
        "torque": ("N·m", "N"),
        "error": ("rad", "m"),
    }
    revolute, prismatic = table[quantity]
    return [prismatic if p else revolute for p in _is_prismatic(plan)]


_SYMBOL = {
    "position": r"$q_{{{j}}}$",
    "velocity": r"$\dot q_{{{j}}}$",
    "acceleration": r"$\ddot q_{{{j}}}$",
    "torque": r"$\tau_{{{j}}}$",
    "error": r"$q_{{{j}}} - q_{{{j},\mathrm{{des}}}}$",
}
_QUANTITY_TITLE = {
    "position": "Joint displacement",
    "velocity": "Joint velocity",
    "acceleration": "Joint acceleration",
    "torque": "Joint torques",
}


def _mode_label(plan: Plan) -> str:
    mode = "optimised amplitude" if plan.mode == "optimised" else "fixed amplitude"
    return f"{plan.robot.name}, {mode}, d₀ = {1e3 * plan.clearance:.0f} mm"


def _time_grid(plan: Plan, rollout: RolloutLike | None) -> np.ndarray:
    end = plan.duration
    if rollout is not None:
        end = max(end, float(np.asarray(rollout.t)[-1]))
    return np.linspace(0.0, end, _SAMPLES)


def _inverse_dynamics(plan: Plan, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    robot = plan.robot
    return np.array([robot.inverse_dynamics(q[k], qd[k], qdd[k]) for k in range(len(q))])


def _closest_approach(plan: Plan) -> Approach | None:
    """The closest approach along the plan (:func:`cfpath.planning.approach.closest_approach_along`: for a scene where
    something moves, measured with every obstacle where it is at each time), or None without obstacles; computed once
    per plan (a function of the plan alone)."""
    key = id(plan)
    cached = _APPROACHES.get(key)
    if cached is not None and cached[0]() is plan:
        return cached[1]
    approach = closest_approach_along(plan)
    def forget(_: object) -> None:
        _APPROACHES.pop(key, None)

    try:
        ref = weakref.ref(plan, forget)
    except TypeError:  # not weak-referenceable: no cache
        return approach
    _APPROACHES[key] = (ref, approach)
    return approach


_APPROACHES: dict[int, tuple[weakref.ReferenceType, Approach | None]] = {}


def _closest_time(plan: Plan) -> float:
    """The time of the closest approach along the plan [s] (nan without one)."""
    approach = _closest_approach(plan)
    return math.nan if approach is None else approach.t


def _shade_windows(ax: Any, plan: Plan, closest_time: bool = True) -> None:
    for w in plan.windows:
        ax.axvspan(w.t_start, w.t_end, color=WINDOW_COLOR, alpha=0.15, linewidth=0)
    if closest_time and len(plan.scene):
        t = _closest_time(plan)
        if math.isfinite(t):
            ax.axvline(t, **CLOSEST_STYLE)


def _window_handles(plan: Plan) -> list[Any]:
    handles: list[Any] = []
    if plan.windows:
        handles.append(Patch(color=WINDOW_COLOR, alpha=0.3, label="avoidance window"))
    if len(plan.scene) and math.isfinite(_closest_time(plan)):
        label = "closest approach (moving)" if has_motion(plan) else "closest approach"
        handles.append(Line2D([], [], label=label, **CLOSEST_STYLE))
    return handles


def route_waypoints(plan: Plan) -> np.ndarray | None:
    """The global route's configurations ``(k, nq)`` [rad] of a plan with ``route == "global"``, else None."""
    wp = getattr(plan, "route_waypoints", None)
    if getattr(plan, "route", "local") != "global" or wp is None:
        return None
    wp = np.asarray(wp, dtype=float)
    return wp if wp.ndim == 2 and wp.shape[1] == plan.robot.nq and len(wp) else None


def route_times(plan: Plan) -> np.ndarray | None:
    """The times [s] at which the trajectory passes the global route's waypoints, or None (a local plan, or one whose
    trajectory is not timed through them). The trajectory through a route has its segment boundaries
    (``trajectory.times``) at the waypoints; that is checked, not assumed: every waypoint within 1e-9 rad of the
    trajectory's configuration at its time."""
    wp = route_waypoints(plan)
    times = np.asarray(getattr(plan.trajectory, "times", ()), dtype=float)
    if wp is None or times.shape != (len(wp),):
        return None
    q = np.atleast_2d(plan.trajectory(times)[0])
    return times if np.allclose(q, wp, rtol=0.0, atol=1e-9) else None


def _grid_shape(nq: int) -> tuple[int, int]:
    ncols = nq if nq <= 3 else (3 if nq <= 6 or nq == 9 else 4)
    return math.ceil(nq / ncols), ncols


def _joint_axes(nq: int) -> tuple[Figure, list[Any]]:
    """A new figure with one subplot per joint, sized for the grid."""
    nrows, ncols = _grid_shape(nq)
    fig = _new_figure(4.0 * ncols, 2.6 * nrows + 0.9)
    axes = fig.subplots(nrows, ncols, sharex=True, squeeze=False).ravel()
    for ax in axes[nq:]:
        ax.set_visible(False)
    for k, ax in enumerate(axes[:nq]):
        ax.grid(True, alpha=0.3)
        if k >= nq - ncols:
            ax.set_xlabel("time [s]")
            ax.tick_params(labelbottom=True)
    return fig, list(axes[:nq])


def _joint_label(plan: Plan, j: int, quantity: str) -> str:
    return f"{_SYMBOL[quantity].format(j=j + 1)} [{_units(plan, quantity)[j]}]"




# -- scales and limits -----------------------------------------------------------------------------------------------

#: Smallest y span a joint's axis shows, relative to the largest span of the same quantity over all joints and
#: absolute [SI unit of the quantity]: a joint that moves by 1e-7 rad of round-off is drawn flat, not as motion.
SCALE_FLOOR_RELATIVE = 1e-3
SCALE_FLOOR_ABSOLUTE = 1e-4
#: A limit is drawn as a line when the axis that shows it is at most this many times the data's span (torques: the
#: second number, as the paper's Fig. 7–8 show the effort limits).
LIMIT_ZOOM_OUT = 2.5
TORQUE_LIMIT_ZOOM_OUT = 4.0


def _span(values: Sequence[np.ndarray]) -> tuple[float, float]:
    finite = [v[np.isfinite(v)] for v in values]
    finite = [v for v in finite if v.size]
    if not finite:
        return 0.0, 0.0
    return float(min(v.min() for v in finite)), float(max(v.max() for v in finite))


def scale_floor(columns: Sequence[np.ndarray]) -> float:
    """The smallest span to show for the curves of one quantity (``columns``: every joint's values) [SI]."""
    spans = [hi - lo for lo, hi in (_span([c]) for c in columns)]
    return max(SCALE_FLOOR_RELATIVE * max(spans, default=0.0), SCALE_FLOOR_ABSOLUTE)


def scale_axis(
    ax: Any, values: Sequence[np.ndarray], floor: float, lower: float = -math.inf, upper: float = math.inf,
    zoom_out: float = LIMIT_ZOOM_OUT,
) -> list[str]:
    """Set the y range of ``ax`` to the curves ``values``, at least ``floor`` wide, with the limits where readable.

    A finite limit within reach (the axis then spans at most ``zoom_out`` times the data) is drawn as a
    red dashed line; one farther away is left out, so that it does not flatten the curves (callers state the limits
    in the subplot's title). Tick labels carry the values themselves (no offset such as "−1.57" above the axis).

    Returns:
        Which limits were drawn as lines (``"lower"``, ``"upper"``).
    """
    lo, hi = _span(values)
    if hi - lo < floor:
        mid = 0.5 * (lo + hi)
        lo, hi = mid - 0.5 * floor, mid + 0.5 * floor
    span = hi - lo
    drawn = []
    room = (zoom_out - 1.0) * span
    for name, limit in (("lower", lower), ("upper", upper)):
        if not math.isfinite(limit):
            continue
        if (name == "lower" and lo - room <= limit) or (name == "upper" and limit <= hi + room):
            ax.axhline(limit, **LIMIT_STYLE)
            lo, hi = min(lo, limit), max(hi, limit)
            drawn.append(name)
    margin = 0.06 * (hi - lo)
    ax.set_ylim(lo - margin, hi + margin)
    ax.ticklabel_format(axis="y", useOffset=False, style="plain")
    ax.yaxis.set_major_locator(MaxNLocator(nbins=5))
    return drawn


def limits_text(lower: float, upper: float, unit: str) -> str:
    """``"limits −2.62 … 2.62 rad"``, ``"limit ±3.14 rad/s"``, or ``""`` without finite limits."""
    if not (math.isfinite(lower) or math.isfinite(upper)):
        return ""
    if math.isfinite(lower) and math.isfinite(upper) and math.isclose(-lower, upper):
        return f"limit ±{upper:.3g} {unit}"
    return f"limits {lower:.3g} … {upper:.3g} {unit}".replace("-", "−")

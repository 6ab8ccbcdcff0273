"""Power per joint and cumulative energy (Fig. 10–11)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from .common import (
    _SAMPLES,
    NOMINAL_STYLE,
    RolloutLike,
    _check_rollout,
    _inverse_dynamics,
    _mode_label,
    _new_figure,
    _shade_windows,
    _time_grid,
)

if TYPE_CHECKING:
    from ..planning import Plan

__all__ = ["power_figure"]


def _cumulative(t: np.ndarray, power: np.ndarray, regenerative: bool) -> np.ndarray:
    """Cumulative trapezoidal integral of power over time, per column [J]."""
    p = power if regenerative else np.abs(power)
    steps = 0.5 * (p[1:] + p[:-1]) * np.diff(t)[:, None]
    return np.vstack([np.zeros((1, p.shape[1])), np.cumsum(steps, axis=0)])


def _power(plan: Plan, rollout: RolloutLike | None) -> tuple[np.ndarray, np.ndarray, str]:
    """Times, per-joint power [W] and a source label (rollout, or inverse dynamics along the plan)."""
    if rollout is not None:
        return np.asarray(rollout.t), np.asarray(rollout.tau) * np.asarray(rollout.qd), "simulated"
    t = _time_grid(plan, None)
    q, qd, qdd = plan.trajectory(t)
    return t, _inverse_dynamics(plan, q, qd, qdd) * qd, "inverse dynamics"


def _nominal_energy(plan: Plan, t_end: float, regenerative: bool) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, t_end, _SAMPLES)
    q, qd, qdd = plan.nominal(t)
    return t, _cumulative(t, _inverse_dynamics(plan, q, qd, qdd) * qd, regenerative).sum(axis=1)


def power_figure(plan: Plan, rollout: RolloutLike | None = None, *, regenerative: bool = False) -> Figure:
    """Power per joint and cumulative energy (Fig. 10–11).

    Top: ``P_j = τ_j q̇_j`` [W] of every joint and the total ``Σ_j |P_j|`` (``Σ_j P_j`` if regenerative). Bottom:
    cumulative energy per joint and in total [J], with the total the nominal trajectory would need (grey dashed).

    Args:
        plan: The plan.
        rollout: Optional simulated rollout (``tau`` and ``qd``); without one, the inverse dynamics of the plan.
        regenerative: Integrate signed power (net work) instead of ``|P|`` (energy consumed).

    Returns:
        The figure.
    """
    if rollout is not None:
        rollout = _check_rollout(rollout, plan.robot.nq)
    t, power, source = _power(plan, rollout)
    energy = _cumulative(t, power, regenerative)
    fig = _new_figure(11.0, 7.0)
    ax_p, ax_e = fig.subplots(2, 1, sharex=True)
    names = plan.robot.joint_names
    for j in range(plan.robot.nq):
        ax_p.plot(t, power[:, j], linewidth=1.2, label=names[j])
        ax_e.plot(t, energy[:, j], linewidth=1.2, label=f"{names[j]} ({energy[-1, j]:.3g} J)")
    if regenerative:
        ax_p.plot(t, power.sum(axis=1), color="black", linewidth=1.6, label=r"total $\sum_j P_j$")
    else:  # the rate of the energy consumed below
        ax_p.plot(t, np.abs(power).sum(axis=1), color="black", linewidth=1.6, label=r"total $\sum_j |P_j|$")
    ax_e.plot(t, energy.sum(axis=1), color="black", linewidth=2.0, label=f"total ({energy[-1].sum():#.3g} J)")
    t_nom, e_nom = _nominal_energy(plan, float(t[-1]), regenerative)
    ax_e.plot(t_nom, e_nom, label=f"nominal total ({e_nom[-1]:#.3g} J)", **NOMINAL_STYLE)
    for ax in (ax_p, ax_e):
        _shade_windows(ax, plan)
        ax.grid(True, alpha=0.3)
    ax_p.set_ylabel(r"power $P_j = \tau_j \dot q_j$ [W]")
    kind = r"net work $\int P_j\,dt$" if regenerative else r"energy consumed $\int |P_j|\,dt$"
    ax_e.set_ylabel(f"{kind} [J]")
    ax_e.set_xlabel("time [s]")
    # Beside the axes, not over the curves: the joints' colours are the same in both panels.
    ax_p.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax_e.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False, title="energy", title_fontsize=8)
    ax_p.set_title(f"power per joint ({source})", fontsize=10)
    fig.suptitle(f"Power consumed during obstacle avoidance — {_mode_label(plan)}")
    return fig



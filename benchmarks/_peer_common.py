"""What every peer adapter of ``_peers`` shares: the peers' availability, timed trajectories from samples
(:class:`SampledTrajectory`, :func:`quintic_timing`) and the result of one query (:class:`PeerResult`)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

import cfpath

#: Joint-space step between collision checks along an edge [rad], for both peers.
EDGE_STEP = 0.025
#: Time step of the TOPP-RA output [s] (roboplan's default).
TOPPRA_DT = 0.01


def availability() -> dict[str, str | None]:
    """For each peer, ``None`` if it can be imported, else why not."""
    out: dict[str, str | None] = {}
    try:
        import ompl  # noqa: F401
        from ompl import base, geometric, util  # noqa: F401

        out["ompl"] = None
    except Exception as exc:  # noqa: BLE001 - ImportError, or a broken binary wheel
        out["ompl"] = f"{type(exc).__name__}: {exc}"
    try:
        import roboplan.core
        import roboplan.rrt
        import roboplan.toppra  # noqa: F401

        out["roboplan"] = None
    except Exception as exc:  # noqa: BLE001 - any failure to import is reported
        out["roboplan"] = f"{type(exc).__name__}: {exc}"
    return out


# -- timed trajectories from samples ------------------------------------------------------------------------------


class SampledTrajectory(cfpath.Trajectory):
    """A timed trajectory given by samples ``(t, q, q̇, q̈)``, each channel interpolated linearly between samples.

    This is what a controller running at the sample rate receives: exactly the samples. Between samples the three
    channels are interpolated independently (positions and velocities are then consistent to O(h²); with TOPP-RA's
    1 kHz output that is below 1e-6 rad). Linear interpolation never leaves the range of the samples, so it cannot
    invent acceleration peaks — a quintic Hermite through TOPP-RA's samples overshoots its bang-bang acceleration
    switches by up to 50 %. Outside ``[0, duration]`` the end configuration is held at rest, as for
    :class:`cfpath.Trajectory`.

    It subclasses :class:`cfpath.Trajectory` so that it is a drop-in for code expecting one (:func:`cfpath.simulate`
    needs only the call, ``duration`` and ``nq``): the inherited ``waypoints``/``times`` are the samples, ``windows`` is empty, and the rigorous bounds
    (:meth:`acceleration_bound`, :meth:`velocity_bound`), which only hold for quintic segments, raise.

    Args:
        t: Sample times ``(n,)`` [s], starting at 0 and increasing (intervals shorter than 1 ns are dropped).
        q: Positions ``(n, nq)`` [rad].
        qd: Velocities ``(n, nq)`` [rad/s].
        qdd: Accelerations ``(n, nq)`` [rad/s²].
    """

    def __init__(self, t, q, qd, qdd) -> None:
        t = np.asarray(t, dtype=float) - float(np.asarray(t, dtype=float)[0])
        q, qd, qdd = (np.asarray(a, dtype=float) for a in (q, qd, qdd))
        keep = np.concatenate([[True], np.diff(t) > 1e-9])
        if not keep[-1]:  # keep the final sample (the goal) rather than the one just before it
            keep[np.flatnonzero(keep)[-1]] = False
            keep[-1] = True
        t, q, qd, qdd = t[keep], q[keep], qd[keep], qdd[keep]
        super().__init__(q, t)
        qd.setflags(write=False)
        qdd.setflags(write=False)
        object.__setattr__(self, "velocities", qd)
        object.__setattr__(self, "accelerations", qdd)

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities and accelerations at ``t`` [s]: ``(len(t), nq)`` arrays (``(nq,)`` for a scalar)."""
        t_arr = np.asarray(t, dtype=float)
        scalar = t_arr.ndim == 0
        tt = np.atleast_1d(t_arr)
        times = self.times
        k = np.clip(np.searchsorted(times, tt, side="right") - 1, 0, len(times) - 2)
        w = np.clip((tt - times[k]) / (times[k + 1] - times[k]), 0.0, 1.0)[:, None]
        inside = ((tt >= 0.0) & (tt <= self.duration))[:, None]
        out = []
        for y in (self.waypoints, self.velocities, self.accelerations):
            out.append((1.0 - w) * y[k] + w * y[k + 1])
        q, qd, qdd = out[0], np.where(inside, out[1], 0.0), np.where(inside, out[2], 0.0)
        if scalar:
            return q[0], qd[0], qdd[0]
        return q, qd, qdd

    def scaled(self, factor: float) -> SampledTrajectory:
        """The same path, ``factor`` times slower: ``t → factor t``, ``q̇ → q̇ / factor``, ``q̈ → q̈ / factor²``."""
        return SampledTrajectory(self.times * factor, self.waypoints, self.velocities / factor,
                                 self.accelerations / factor**2)

    def acceleration_bound(self) -> np.ndarray:  # (not rigorous for sampled trajectories)
        raise NotImplementedError("SampledTrajectory has no rigorous acceleration bound")

    def velocity_bound(self) -> np.ndarray:
        raise NotImplementedError("SampledTrajectory has no rigorous velocity bound")


def quintic_timing(waypoints: np.ndarray, vmax: np.ndarray, amax: np.ndarray) -> cfpath.Trajectory:
    """Rest-to-rest quintic segments through ``waypoints``, each as short as the velocity and acceleration limits allow.

    A quintic over Δq in time T peaks at ``1.875 |Δq| / T`` in velocity and ``5.774 |Δq| / T²`` in acceleration.
    """
    wp = np.asarray(waypoints, dtype=float)
    dq = np.abs(np.diff(wp, axis=0))
    T = np.maximum((1.875 * dq / vmax).max(axis=1), np.sqrt((10.0 / math.sqrt(3.0)) * dq / amax).max(axis=1))
    T = np.maximum(T, 1e-3)
    return cfpath.Trajectory(wp, np.concatenate([[0.0], np.cumsum(T)]))


# -- results ------------------------------------------------------------------------------------------------------


@dataclass
class PeerResult:
    """One peer query.

    Attributes:
        trajectory: The timed output, or ``None`` if planning failed.
        time: Wall time of the query [s] (see the module docstring for what it includes).
        phases: Wall time per phase [s] (``plan``, ``simplify``/``shortcut``, ``timing``).
        waypoints: Geometric path after simplification ``(m, nq)`` [rad], or ``None``.
        raw_waypoints: Number of waypoints before simplification.
        error: Why planning failed, or ``None``.
        resample: ``resample(dt)`` re-times the same geometric path with the same time parameterisation, sampled
            every ``dt`` [s] (the timing law does not depend on the output step; only the sampling does), or ``None``
            when the trajectory is analytic.
    """

    trajectory: cfpath.Trajectory | None
    time: float
    phases: dict[str, float] = field(default_factory=dict)
    waypoints: np.ndarray | None = None
    raw_waypoints: int = 0
    error: str | None = None
    resample: Callable[[float], cfpath.Trajectory] | None = None

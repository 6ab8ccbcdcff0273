"""The hold rule of a :class:`~cfpath.replan.Replanner`: whether the running reference is still certified against a
new prediction, from the certificate it was planned with and how far the new prediction moves the obstacles from
the certified one (no distance query)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.moving import centre_gaps, drift, shifted
from ..geometry.scene import Scene
from ..planning.certify import _DISTANCE_ACCURACY as DISTANCE_ACCURACY

__all__: list[str] = []


@dataclass(frozen=True)
class _Certified:
    """What the running piece of the reference is certified against: the prediction ``scene`` (whose clock starts
    at ``clock`` on the plan's clock [s]) and, per obstacle of it, a certified lower bound of the distance [m] over
    the rest of the piece; ``intervals``: if known, the certificate's times ``(n,)`` on the plan's clock [s] and
    each interval's certified bound per obstacle ``(n − 1, n_obstacles)`` [m] (:func:`_intervals`)."""

    scene: Scene
    clock: float
    bounds: np.ndarray
    intervals: tuple[np.ndarray, np.ndarray] | None = None

    def holds(self, predicted: Scene, t_k: float, t_end: float, clearance: float) -> bool:
        """Whether the piece is certified at least ``clearance`` [m] from ``predicted`` (clock starting at ``t_k``)
        from ``t_k`` to ``t_end`` [s]: every obstacle's bound less how far the new prediction puts any of its
        points from where the certified one did (:func:`~cfpath.geometry.moving.drift`), without a distance
        query."""
        old, new = self.scene.obstacles, predicted.obstacles
        if len(old) != len(new) or self.scene.allowed != predicted.allowed:
            return False
        lag, span = t_k - self.clock, max(t_end - t_k, 0.0)
        if all(bound - drift(shifted(a, lag), b, 0.0, span) >= clearance
               for a, b, bound in zip(old, new, self.bounds.tolist())):
            return True
        return self._holds_per_interval(predicted, t_k, t_end, clearance)

    def _holds_per_interval(self, predicted: Scene, t_k: float, t_end: float, clearance: float) -> bool:
        """:meth:`holds` interval by interval of the certificate: on each interval that meets ``[t_k, t_end]``, its
        certified bound less the largest centre gap between the two predictions there (at one of its ends:
        :func:`~cfpath.geometry.moving.centre_gaps`) must stay >= ``clearance``. Sound for the same reason as the
        whole-piece rule, and less strict where the predictions part slowly (a noisy velocity moves the obstacle
        little soon, much late, when it is far)."""
        if self.intervals is None or t_end <= t_k:
            return False
        t, lower = self.intervals
        if t_end > t[-1] or t_k < t[0]:
            return False
        first = max(int(np.searchsorted(t, t_k, side="right")) - 1, 0)
        last = min(max(int(np.searchsorted(t, t_end, side="left")), first + 1), len(t) - 1)
        ts, low = t[first:last + 1], lower[first:last]
        lag = t_k - self.clock
        for o, (a, b) in enumerate(zip(self.scene.obstacles, predicted.obstacles)):
            gaps = centre_gaps(shifted(a, lag), b, ts - t_k)  # (on the new prediction's clock)
            if gaps is None or np.any(low[:, o] - np.maximum(gaps[:-1], gaps[1:]) < clearance):
                return False
        return True


def _intervals(plan, clock: float) -> tuple[np.ndarray, np.ndarray] | None:
    """The certified bound of each interval of ``plan``'s certificate per obstacle (as
    :func:`cfpath.planning.certify.certificate_from` bounds them), with the certificate's times moved to the plan's
    clock (``plan`` starts at ``clock`` [s]); None if the plan did not keep its samples."""
    samples = getattr(plan, "certificate_samples", None)
    if samples is None or len(samples.t) < 2 or samples.t[0] != 0.0 or samples.t[-1] != plan.duration:
        return None  # (samples of another trajectory than the plan's, or none)
    d, h = samples.distances, np.diff(samples.t)
    lower = 0.5 * (d[:-1] + d[1:] - samples.rates * h[:, None])
    lower = np.minimum(np.minimum(lower, d[:-1]), d[1:]) - DISTANCE_ACCURACY
    return clock + samples.t, lower

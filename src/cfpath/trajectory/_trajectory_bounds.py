"""The rigorous bounds of a :class:`~cfpath.trajectory.Trajectory` (the configuration box it visits, bounds on
its velocity, acceleration and on the derivatives of its boundary-state terms), as a base class of it."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ._curves import (
    BUMP_MAX_VEL,
    HERMITE_ACCELERATION_MAX,
    HERMITE_VELOCITY_MAX,
    QUINTIC_MAX_ACC,
    QUINTIC_MAX_VEL,
    Window,
    quintic,
)

__all__: list[str] = []


class _Bounds:
    """The bounds of :class:`~cfpath.trajectory.Trajectory` (its base class: the segments and windows are its)."""

    if TYPE_CHECKING:
        waypoints: np.ndarray
        times: np.ndarray
        windows: tuple[Window, ...]
        _deltas: np.ndarray
        _inv_durations: np.ndarray
        _boundary: np.ndarray | None

        @property
        def duration(self) -> float: ...

        def _segments(self, tt: np.ndarray): ...

        def segment_index(self, t: np.ndarray) -> np.ndarray: ...

    def position_range(self, t_start: float = 0.0, t_end: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Rigorous bounds ``lower <= q(t) <= upper`` over ``[t_start, t_end]`` (default: the whole trajectory),
        per joint ``(nq,)`` [rad].

        Every rest-to-rest quintic segment is monotone between its end points, so the segments give the positions
        at the interval's ends and at the via times inside it; segments with boundary velocities or accelerations add
        a bound of their Hermite terms (:meth:`boundary_bound`); every window overlapping the interval adds its
        deviation range ``[0, 2] · a`` (both bumps lie in [0, 2]).
        """
        t_end = self.duration if t_end is None else float(t_end)
        times = self.times
        if t_start <= 0.0 and t_end >= times[-1]:
            q = self.waypoints
        else:
            inner = times[(times > t_start) & (times < t_end)]
            start, delta, _, tau = self._segments(np.concatenate(([float(t_start), t_end], inner)))
            q = start + quintic(tau)[0][:, None] * delta
        lower, upper = q.min(axis=0), q.max(axis=0)
        if self._boundary is not None:  # the boundary-state terms, bounded per segment the interval overlaps
            first, last = self.segment_index(np.array([t_start, t_end]))
            spread = self.boundary_bound(0)[first : last + 1].max(axis=0)
            lower, upper = lower - spread, upper + spread
        for w in self.windows:
            if w.t_start <= t_end and w.t_end >= t_start:
                deviation = 2.0 * w.amplitude
                lower = lower + np.minimum(deviation, 0.0)
                upper = upper + np.maximum(deviation, 0.0)
        return lower, upper

    def acceleration_bound(self) -> np.ndarray:
        """A rigorous bound on |q̈_j(t)| over the whole trajectory, per joint ``(nq,)`` [rad/s²].

        The maximum of every segment's quintic term plus every window's bump term (triangle inequality).
        Computed once per trajectory (read-only).
        """
        cached = self.__dict__.get("_acceleration_bound")
        if cached is not None:
            return cached
        seg = np.abs(self._deltas) * QUINTIC_MAX_ACC * self._inv_durations[:, None] ** 2
        if self._boundary is not None:
            seg = seg + self.boundary_bound(2)
        bound = seg.max(axis=0)
        for w in self.windows:
            bound = bound + w.acceleration_bound
        bound.setflags(write=False)
        object.__setattr__(self, "_acceleration_bound", bound)
        return bound

    def velocity_bound(self) -> np.ndarray:
        """A rigorous bound on |q̇_j(t)| over the whole trajectory, per joint ``(nq,)`` [rad/s]."""
        seg = np.abs(self._deltas) * QUINTIC_MAX_VEL * self._inv_durations[:, None]
        if self._boundary is not None:
            seg = seg + self.boundary_bound(1)
        bound = seg.max(axis=0)
        for w in self.windows:
            bound = bound + np.abs(w.amplitude) * BUMP_MAX_VEL[w.bump] / w.period
        return bound

    def boundary_bound(self, order: int) -> np.ndarray:
        """Per segment, a bound on the ``order``-th time derivative (0 … 4) of the boundary-state terms
        ``(m, nq)`` [rad/sⁿ]; zeros for rest-to-rest segments."""
        if self._boundary is None:
            return np.zeros_like(self._deltas)
        cache = self.__dict__.get("_boundary_bounds")
        if cache is None:  # (a pure function of the segments, computed once per order)
            cache = {}
            object.__setattr__(self, "_boundary_bounds", cache)
        bound = cache.get(order)
        if bound is None:
            c = np.abs(self._boundary)
            terms = c[:, [0, 2]].sum(axis=1) * HERMITE_VELOCITY_MAX[order] + \
                c[:, [1, 3]].sum(axis=1) * HERMITE_ACCELERATION_MAX[order]
            bound = terms * self._inv_durations[:, None] ** order
            bound.setflags(write=False)
            cache[order] = bound
        return bound

"""Stage 1 of planning: where the scanned nominal comes too close (encounters) and the window spans around them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Encounter", "find_encounters", "lower_bounds_at", "window_spans"]


@dataclass(frozen=True)
class Encounter:
    obstacles: frozenset[int]
    t_enter: float  # where the distance crosses the clearance (interpolated between samples)
    t_exit: float
    t_closest: float
    bracket: tuple[float, float] | None = None  # the samples around the too-close run (default: the crossings)

    @property
    def outer(self) -> tuple[float, float]:
        """The too-close stretch as the samples bound it (at least as long as the crossings say)."""
        return self.bracket if self.bracket is not None else (self.t_enter, self.t_exit)

def find_encounters(samples, clearance: float) -> list[Encounter]:
    """Time intervals where the sampled distance to some obstacle is below the clearance.

    The scan does not refine where the distance crosses the clearance, so each end is where the straight line
    between the two samples around it crosses (the windows built on the encounters then barely depend on the
    sampling).
    """
    t, d = samples.t, samples.distances
    n = len(t)

    def crossing(i: int, j: int, o: int) -> float:  # d[i, o] >= clearance > d[j, o]
        da, db = d[i, o], d[j, o]
        return float(t[i] + (t[j] - t[i]) * (da - clearance) / (da - db)) if da > db else float(t[i])

    out = []
    for o in (d < clearance).any(axis=0).nonzero()[0].tolist():  # (most columns never come close)
        below = d[:, o] < clearance
        idx = np.flatnonzero(below)
        runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
        for run in runs:
            first, last = int(run[0]), int(run[-1])
            k = int(run[np.argmin(d[run, o])])
            t_in = crossing(first - 1, first, o) if first > 0 else float(t[0])
            t_out = crossing(last + 1, last, o) if last + 1 < n else float(t[-1])
            bracket = (float(t[max(first - 1, 0)]), float(t[min(last + 1, n - 1)]))
            out.append(Encounter(frozenset([o]), t_in, t_out, float(t[k]), bracket))
    return out

def lower_bounds_at(samples, t: np.ndarray) -> np.ndarray:
    """Guaranteed lower bound of each obstacle's distance along the scanned trajectory at times ``t`` ``(n,)`` →
    ``(n, n_obstacles)`` [m]: from both ends of the scan interval holding each time, with its speed bound."""
    ts, d = samples.t, samples.distances
    k = np.minimum(np.maximum(np.searchsorted(ts, t, side="right"), 1), len(ts) - 1)  # t in [ts[k − 1], ts[k]]
    lipschitz = samples.rates[k - 1]  # each column's own speed bound (cfpath.planning.certify.DistanceSamples.rates)
    from_a = d[k - 1] - lipschitz * np.maximum(t - ts[k - 1], 0.0)[:, None]
    from_b = d[k] - lipschitz * np.maximum(ts[k] - t, 0.0)[:, None]
    bound = np.maximum(from_a, from_b)
    bound[(t < ts[0]) | (t > ts[-1])] = -np.inf  # the scan says nothing outside its span
    return bound

def window_spans(encounters: list[Encounter], duration: float, period: float | None, scale: float,
                 merge_shifted: bool = True):
    """Window spans ``(t_start, period, obstacles, t_closest)`` for the encounters.

    Encounters whose too-close intervals overlap are grouped and share one window. A window is centred on its
    group's too-close interval and ``scale`` times as long as the samples bracketing it (the crossings are only
    interpolated; a too short window cannot deviate within the velocity limits) — or ``period`` long, centred on
    the closest approach; where neighbouring windows would overlap they are cut half-way between the groups (never
    inside a group's too-close interval), and merged only if they still overlap.
    """
    groups: list[list] = []
    for enc in sorted(encounters, key=lambda e: e.t_enter):
        if groups and enc.t_enter <= groups[-1][1]:
            g = groups[-1]
            g[1] = max(g[1], enc.t_exit)
            g[2] = g[2] | enc.obstacles
            g[3].append(enc)
        else:
            groups.append([enc.t_enter, enc.t_exit, enc.obstacles, [enc]])

    spans = []
    for i, (t_in, t_out, obstacles, encs) in enumerate(groups):
        extent = max(e.outer[1] for e in encs) - min(e.outer[0] for e in encs)
        tc = min(encs, key=lambda e: e.t_closest).t_closest if len(encs) == 1 else 0.5 * (t_in + t_out)
        if period is not None:
            t0, t1 = tc - 0.5 * period, tc + 0.5 * period  # on the closest approach, or the group's middle
        else:
            mid, half = 0.5 * (t_in + t_out), 0.5 * max(extent, 1e-3 * duration) * scale
            t0, t1 = mid - half, mid + half
            if i > 0:
                t0 = max(t0, min(t_in, 0.5 * (groups[i - 1][1] + t_in)))
            if i + 1 < len(groups):
                t1 = min(t1, max(t_out, 0.5 * (t_out + groups[i + 1][0])))
        spans.append([t0, t1, obstacles, tc])
    merged: list[list] = []
    for span in spans:
        if merged and span[0] < merged[-1][1] - 1e-12:
            prev = merged[-1]
            t0, t1 = min(prev[0], span[0]), max(prev[1], span[1])
            merged[-1] = [t0, t1, prev[2] | span[2], 0.5 * (t0 + t1)]
        else:
            merged.append(span)
    out = []
    for t0, t1, obstacles, tc in merged:
        t0, t1 = max(t0, 0.0), min(t1, duration)
        if period is not None and t1 - t0 < period:  # keep the user's period, shifted inside the trajectory
            length = min(period, duration)
            t0 = min(max(tc - 0.5 * length, 0.0), duration - length)
            t1 = t0 + length
        out.append((t0, t1 - t0, obstacles, tc))
    if merge_shifted:
        # shifting a window inside [0, T] to keep the user's period can make it overlap its neighbour: windows are
        # optimised one at a time, so overlapping ones are merged (that window is then longer than the period)
        joined: list[tuple[float, float, frozenset[int], float]] = []
        for t0, length, obstacles, tc in out:
            if joined and t0 < joined[-1][0] + joined[-1][1] - 1e-12:
                p0, plen, pobs, _ = joined[-1]
                end = max(p0 + plen, t0 + length)
                joined[-1] = (p0, end - p0, pobs | obstacles, 0.5 * (p0 + end))
            else:
                joined.append((t0, length, obstacles, tc))
        out = joined
    return out

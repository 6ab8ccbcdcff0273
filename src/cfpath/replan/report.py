"""What a replanner did: one :class:`ReplanEvent` per period, gathered in a :class:`ReplanReport`
(``rollout.replan``)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["ReplanEvent", "ReplanReport"]


@dataclass(frozen=True)
class ReplanEvent:
    """One replanning period.

    Attributes:
        t: Time on the plan's clock [s].
        outcome: ``"replanned"``, ``"held"`` (no replan: the running reference's certificate still holds against the
            new prediction), ``"kept"`` (replan failed, the running reference still clears the prediction),
            ``"stopped"`` (replan failed and the reference does not clear it: safe stop) or ``"idle"`` (too close
            to the arrival time to replan: the reference is kept).
        wall_time: Wall time of the replan (planning and checks) [s].
        detail: The planning error's message for failures, else "".
        cpu_time: CPU time of this process during the replan [s] (``time.process_time``: unlike the wall time, it
            does not count time other processes held the CPU).

    (``"stopping"``: a replan failed while a safe stop runs; the stop goes on.)
    """

    t: float
    outcome: str
    wall_time: float
    detail: str = ""
    cpu_time: float = 0.0


@dataclass(frozen=True)
class ReplanReport:
    """What the replanner did (``rollout.replan``).

    Attributes:
        events: Every period's :class:`ReplanEvent`.
        trajectory: The spliced reference the rollout tracked.
        setup_time: Wall time of the set-up before the first period [s]: the distance models of the robot among
            the obstacles (:class:`~cfpath.replan.models.ReplanModels`), which every period's replan re-poses
            instead of building; not in any period's time.
        setup_cpu: CPU time of that set-up [s].
    """

    events: tuple[ReplanEvent, ...]
    trajectory: object = field(repr=False)
    setup_time: float = 0.0
    setup_cpu: float = 0.0

    @property
    def replans(self) -> int:
        """Successful replans."""
        return sum(e.outcome == "replanned" for e in self.events)

    @property
    def held(self) -> int:
        """Periods whose running reference was still certified against the new prediction (no replan needed)."""
        return sum(e.outcome == "held" for e in self.events)

    @property
    def failures(self) -> int:
        """Replans that failed (kept or stopped)."""
        return sum(e.outcome in ("kept", "stopped", "stopping") for e in self.events)

    @property
    def stops(self) -> int:
        """Safe stops."""
        return sum(e.outcome == "stopped" for e in self.events)

    @property
    def kept(self) -> int:
        """Failed replans whose running reference still held the clearance."""
        return sum(e.outcome == "kept" for e in self.events)

    def replan_time(self, percentile: float, *, cpu: bool = False, planned: bool = False) -> float:
        """A percentile of the wall times [s] of the periods that were not idle (held ones included: the time the
        period's check took; CPU times with ``cpu``; NaN if none ran). ``planned``: only the periods that ran a
        plan (replanned, kept or stopped: not held), whose time a held majority hides from the percentiles."""
        skip = ("idle", "held") if planned else ("idle",)
        times = [e.cpu_time if cpu else e.wall_time for e in self.events if e.outcome not in skip]
        return float(np.percentile(times, percentile)) if times else math.nan


"""The paper's comparison (Fig. 7–8, 10–11) as a function: several plans, one controller, metrics side by side.

:func:`compare` runs every plan (e.g. ``{"fixed": fixed_plan, "optimised": optimised_plan}`` of one scene) through the
same controller on the same plant with :func:`cfpath.simulate`, and tabulates energy, peak torque, peak power,
tracking error, executed and planned clearance, and base reaction. It does not depend on how the plans were made.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..control.law import Controller
from ..control.simulate import Rollout, simulate
from ..errors import InvalidArgument
from ..model import Robot

if TYPE_CHECKING:  # pragma: no cover
    from ..planning import Plan

__all__ = ["COLUMNS", "Column", "Comparison", "compare"]


class Column(NamedTuple):
    """One metric of the comparison table.

    Attributes:
        key: Key in :attr:`Comparison.table` rows.
        header: Human-readable name with its unit.
        fmt: Format spec for :meth:`Comparison.format`.
    """

    key: str
    header: str
    fmt: str


#: The columns of :attr:`Comparison.table`, in display order.
COLUMNS: tuple[Column, ...] = (
    Column("energy", "energy [J]", ".4g"),
    Column("peak_torque", "peak |τ| (any joint) [N·m]", ".4g"),
    Column("torque_ratio", "peak |τ| / effort limit", ".3f"),
    Column("peak_power", "peak Σ|P_j| [W]", ".4g"),
    Column("tracking_error_rms", "RMS joint error [rad]", ".3e"),
    Column("tracking_error_max", "max joint error [rad]", ".3e"),
    Column("tool_error_max", "max tool error [m]", ".3e"),
    Column("min_clearance", "executed min clearance [m]", ".4f"),
    Column("planned_min_clearance", "planned min clearance [m]", ".4f"),
    Column("base_force_peak", "peak base force [N]", ".4g"),
    Column("base_force_dynamic_peak", "peak base force - weight [N]", ".4g"),
    Column("base_moment_dynamic_peak", "peak base moment - weight [N·m]", ".4g"),
    Column("saturated", "saturated", ""),
    Column("duration", "duration [s]", ".3g"),
)


def _row(rollout: Rollout, plan) -> dict[str, float | bool | None]:
    m = rollout.metrics
    planned = getattr(plan, "min_clearance", None)
    return {
        "energy": m.energy,
        "peak_torque": float(m.peak_torque.max()),
        "torque_ratio": float(m.torque_ratio.max()),
        "peak_power": m.peak_total_power,
        "tracking_error_rms": m.tracking_error_rms,
        "tracking_error_max": m.tracking_error_max,
        "tool_error_max": m.tool_error_max,
        "min_clearance": m.min_clearance,
        "planned_min_clearance": None if planned is None else float(planned),
        "base_force_peak": m.base_force_peak,
        "base_force_dynamic_peak": m.base_force_dynamic_peak,
        "base_moment_dynamic_peak": m.base_moment_dynamic_peak,
        "saturated": m.saturated,
        "duration": rollout.duration,
    }


def _cell(value, fmt: str) -> str:
    if value is None:
        return "—"
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    return format(value, fmt)


@dataclass(frozen=True)
class Comparison:
    """Rollouts of several plans through one controller, with their metrics side by side.

    Attributes:
        rollouts: Label → :class:`~cfpath.Rollout` (full time series; ``.metrics`` has every number).
        table: Label → column key → value (see :data:`COLUMNS` for keys, units and meaning); ``None`` where a
            value does not exist (no scene, no planned clearance).
    """

    rollouts: Mapping[str, Rollout]
    table: Mapping[str, Mapping[str, float | bool | None]]

    @property
    def labels(self) -> tuple[str, ...]:
        """The plan labels, in the order given."""
        return tuple(self.rollouts)

    def ratio(self, key: str, label: str, reference: str) -> float:
        """``table[label][key] / table[reference][key]`` (e.g. ``ratio("energy", "optimised", "fixed")``).

        Raises:
            KeyError: Unknown label or column key (the message lists the valid ones).
            ValueError: The column has no numeric value for one of the two labels.
        """
        keys = [c.key for c in COLUMNS]
        for lab in (label, reference):
            if lab not in self.table:
                raise KeyError(f"no plan labelled {lab!r}; labels: {', '.join(self.labels)}")
        if key not in keys:
            raise KeyError(f"no column {key!r}; columns: {', '.join(keys)}")
        num, den = self.table[label][key], self.table[reference][key]
        if num is None or den is None or isinstance(num, bool) or isinstance(den, bool):
            raise InvalidArgument(f"column {key!r} has no numeric value for {label!r} and {reference!r}: {num!r}, {den!r}")
        return float(num) / float(den) if den != 0 else (math.nan if num == 0 else math.copysign(math.inf, num))

    def format(self, reference: str | None = None) -> str:
        """A text table: one row per metric, one column per plan, plus ``label / reference`` ratio columns.

        Args:
            reference: Label the ratios are taken against; default the first label (no ratios for one plan).
        """
        labels = self.labels
        if reference is None and len(labels) > 1:
            reference = labels[0]
        if reference is not None and reference not in self.table:
            raise KeyError(f"no plan labelled {reference!r}; labels: {', '.join(labels)}")
        others = [lab for lab in labels if lab != reference] if reference is not None else []
        ref = reference if reference is not None else ""
        header = ["metric", *labels, *(f"{lab}/{reference}" for lab in others)]
        rows = [header]
        for col in COLUMNS:
            cells = [col.header] + [_cell(self.table[lab][col.key], col.fmt) for lab in labels]
            for lab in others:
                try:
                    cells.append(format(self.ratio(col.key, lab, ref), ".3f"))
                except ValueError:
                    cells.append("—")
            rows.append(cells)
        widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
        lines = []
        for n, r in enumerate(rows):
            lines.append("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))))
            if n == 0:
                lines.append("  ".join("-" * w for w in widths))
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.format()


def compare(
    plans: Mapping[str, Plan],
    controller: Controller,
    plant: Robot | None = None,
    dt: float = 1e-3,
    **options,
) -> Comparison:
    """Run each plan through the same controller and plant, and tabulate their metrics side by side.

    Args:
        plans: Label → plan (e.g. ``{"fixed": ..., "optimised": ...}``), usually of one scene; each may also be a
            bare :class:`~cfpath.Trajectory` (then no clearance columns).
        controller: The controller (its robot is the model).
        plant: The simulated robot; default the controller's model.
        dt: Control and integration step [s].
        **options: Further keyword arguments of :func:`cfpath.simulate` (``integrator``, ``hold``, ``q_noise``…),
            identical for every plan.

    Returns:
        The :class:`Comparison`.

    Raises:
        ValueError: No plans, or an empty label.
    """
    if not isinstance(plans, Mapping) or not plans:
        raise InvalidArgument(f"plans must be a non-empty mapping label -> Plan, got {plans!r}")
    rollouts: dict[str, Rollout] = {}
    table: dict[str, Mapping[str, float | bool | None]] = {}
    for label, plan in plans.items():
        if not isinstance(label, str) or not label:
            raise InvalidArgument(f"plan labels must be non-empty strings, got {label!r}")
        rollout = simulate(plan, controller, plant, dt, **options)
        rollouts[label] = rollout
        table[label] = MappingProxyType(_row(rollout, plan))
    return Comparison(MappingProxyType(rollouts), MappingProxyType(table))

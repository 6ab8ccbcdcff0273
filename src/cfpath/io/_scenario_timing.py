"""The timing fields of a scenario file: ``duration`` (seconds, ``"min-time"`` or ``"min-energy"``),
``max_duration``, ``effort_margin``, ``stop`` and the ``[limits]`` table (see :mod:`cfpath.io.scenario`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ScenarioError
from ._scenario_fields import _number, _show, _table, _vector

__all__ = ["timing_fields"]

_LIMITS = {"acceleration", "jerk"}


def timing_fields(data: dict[str, Any]) -> tuple[float | str, float | None, float, bool, dict[str, Any]]:
    """``(duration, max_duration, effort_margin, stop, limits)`` of a parsed scenario table, validated.

    Raises:
        ScenarioError: The first invalid field, with its value and why.
    """
    duration: float | str
    if isinstance(data["duration"], str):
        duration = data["duration"]
        if duration not in ("min-time", "min-energy"):
            raise ScenarioError("duration", f'must be a number, got {_show(duration)} (or "min-time", "min-energy")')
    else:
        duration = _number(data["duration"], "duration", positive=True)
    max_duration = None if "max_duration" not in data else _number(data["max_duration"], "max_duration", positive=True)
    if not isinstance(duration, str) and ("max_duration" in data or "effort_margin" in data):
        key = "max_duration" if "max_duration" in data else "effort_margin"
        raise ScenarioError(key, 'applies to duration = "min-time" or "min-energy" only, not to a number of seconds')
    if duration == "min-energy" and max_duration is None:
        raise ScenarioError("max_duration", 'missing: duration = "min-energy" needs a deadline max_duration [s]')
    effort_margin = _number(data.get("effort_margin", 0.0), "effort_margin", nonnegative=True)
    if effort_margin >= 1.0:
        raise ScenarioError("effort_margin", f"must be in [0, 1), got {_show(data['effort_margin'])}")
    stop = data.get("stop", True)
    if not isinstance(stop, bool):
        raise ScenarioError("stop", f"must be true or false, got {_show(stop)}")
    limits_value = _table(data, "limits", _LIMITS)
    limits = {key: _vector(v, f"limits.{key}") if isinstance(v, list) else _number(v, f"limits.{key}", positive=True)
              for key, v in limits_value.items()}
    for key, v in limits.items():
        if np.any(np.asarray(v) <= 0.0):
            raise ScenarioError(f"limits.{key}", f"must be > 0, got {_show(limits_value[key])}")
    return duration, max_duration, effort_margin, stop, limits

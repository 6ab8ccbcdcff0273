"""The paper's study on the Table 1 arm, as scenarios: one sphere with a fixed amplitude and period (the paper's
first round, Fig. 2–5, 7, 10), the same sphere optimised (Fig. 6, 8, 9, 11), and three heterogeneous obstacles
(Fig. 12). ``examples/*.toml`` hold the same scenarios as files (a test keeps them equal)."""

from __future__ import annotations

import math
from typing import Any

from .scenario import Scenario, parse_scenario

__all__ = ["DEMO_SCENARIOS", "demo_scenarios"]

_COMMON: dict[str, Any] = {
    "robot": "arm6",
    "start": [0.0, 0.0, 1.5708, 0.0, 0.0, 0.0],
    "goal": [1.2, 0.4, 1.9, 0.0, 0.5, 0.0],
    "duration": 10.0,
    "clearance": 0.05,
    "controller": {"type": "ctc"},
}
_SPHERE = {"type": "sphere", "name": "sphere", "center": [0.35, 0.25, 0.40], "radius": 0.05}

#: Scenario tables of the demo, by label (the same content as ``examples/<label>.toml``).
DEMO_SCENARIOS: dict[str, dict[str, Any]] = {
    "paper_fixed": {
        **_COMMON,
        # the paper's literal a = A (θf − θi) with a per-joint A chosen by hand: raise shoulder and elbow
        "paper_A": [0.0, 0.4, 0.25, 0.0, 0.0, 0.0],
        "period": 6.0,
        "obstacles": [_SPHERE],
    },
    "paper_optimised": {**_COMMON, "obstacles": [_SPHERE]},
    "three_obstacles": {
        **_COMMON,
        "start": "home",
        "controller": {"type": "ctc", "omega": 20.0},
        "obstacles": [
            _SPHERE,
            {"type": "box", "name": "box", "center": [0.20, 0.40, 0.66], "size": [0.08, 0.08, 0.08], "rpy": [0.0, 0.0, 0.4]},
            {"type": "cylinder", "name": "cylinder", "center": [0.60, 0.12, 0.42], "radius": 0.03, "length": 0.12,
             "rpy": [math.pi / 2, 0.0, 0.0]},
        ],
    },
}


def demo_scenarios() -> dict[str, Scenario]:
    """The demo's scenarios, validated."""
    return {label: parse_scenario(table) for label, table in DEMO_SCENARIOS.items()}

"""Tracking control, the stage after the trajectory: control laws, the closed-loop rollout and what it measures.

* :mod:`cfpath.control.law` — :class:`Controller` and the laws :class:`ComputedTorque` and :class:`PDGravity`
  (re-exported here, so ``cfpath.control.ComputedTorque`` is the law's public path).
* :mod:`cfpath.control.simulate` — :func:`cfpath.simulate`: a controller tracking a plan on the nonlinear plant.
* :mod:`cfpath.control.integrate` — its fixed-step closed loop (RK4 or semi-implicit Euler).
* :mod:`cfpath.control.measure` — base wrench, executed clearance and metrics of a finished rollout.
* :mod:`cfpath.control.rollout` — the :class:`~cfpath.Rollout` and :class:`~cfpath.RolloutMetrics` results.

Module-level settings such as :data:`~cfpath.control.law.FEEDBACK_TABLE_BUDGET` are read from
:mod:`cfpath.control.law`: set them there, not on this package.
"""

from .law import (
    DEFAULT_NATURAL_FREQUENCY,
    FEEDBACK_TABLE_BUDGET,
    ComputedTorque,
    ControlLaw,
    Controller,
    PDGravity,
    critically_damped_gains,
)

__all__ = [
    "DEFAULT_NATURAL_FREQUENCY",
    "FEEDBACK_TABLE_BUDGET",
    "ComputedTorque",
    "ControlLaw",
    "Controller",
    "PDGravity",
    "critically_damped_gains",
]

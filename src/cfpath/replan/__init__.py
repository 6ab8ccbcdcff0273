"""Replanning while the arm moves (:class:`Replanner`, the overview in :mod:`cfpath.replan.replanner`).

Modules: :mod:`~cfpath.replan.replanner` (the replanning loop), :mod:`~cfpath.replan.sensing` (observed,
predicted obstacles), :mod:`~cfpath.replan.report` (what it did), :mod:`~cfpath.replan.hold` (holding a still
certified reference), :mod:`~cfpath.replan.models` (the distance models re-posed every period),
:mod:`~cfpath.replan.self_check` (the replan's self clearance, certified apart), :mod:`~cfpath.replan.strategy`
(widened windows, warm starts) and :mod:`~cfpath.replan.splice` (splicing a plan on, safe stops).
"""

from .replanner import Replanner
from .report import ReplanEvent, ReplanReport
from .sensing import Sensing, observe
from .splice import SafeStop
from .strategy import WidenedLayouts

__all__ = ["ReplanEvent", "ReplanReport", "Replanner", "SafeStop", "Sensing", "WidenedLayouts", "observe"]

"""Everything a run produces, written in one call: CSV tables, report.json, figures and the HTML replay.

>>> import cfpath
>>> robot = cfpath.load_robot("arm6")                                               # doctest: +SKIP
>>> plan = cfpath.plan(robot, scene, start, goal, duration=10.0, clearance=0.05)   # doctest: +SKIP
>>> rollout = cfpath.simulate(plan, cfpath.ComputedTorque(robot))                  # doctest: +SKIP
>>> cfpath.save(plan, rollout, "my-run")                                           # doctest: +SKIP

This is what ``cfpath plan`` writes (it calls :func:`save`), minus the command's output-folder safety (see
:mod:`cfpath.cli`): :func:`save` writes into ``out_dir`` as it is, creating it if needed and overwriting the files
it names.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .._validate import positive
from ..control.simulate import MAX_STEPS, Rollout
from ..errors import ArgumentTypeError, InvalidArgument
from .report import (
    geometry_columns,
    plan_report,
    rollout_report,
    rollout_table,
    trajectory_table,
    write_csv,
    write_json,
)

__all__ = ["DEFAULT_CSV_RATE", "save"]

#: Default sample rate of the CSV tables [Hz]: enough for a plot; pass ``csv_rate=None`` for every control step.
DEFAULT_CSV_RATE = 100.0


def save(
    plan,
    rollout: Rollout | None,
    out_dir: str | os.PathLike[str],
    *,
    figures: bool = True,
    html: bool = True,
    csv_rate: float | None = DEFAULT_CSV_RATE,
    title: str | None = None,
) -> dict[str, Path]:
    """Write a plan and its rollout to ``out_dir``.

    Files: ``trajectory.csv`` (the planned ``t, q_*, qd_*, qdd_*``), ``rollout.csv`` (``t, q, qd, qdd, tau, q_des,
    qd_des, power`` per joint; only with a rollout), ``report.json`` (:func:`cfpath.io.report.plan_report` and
    :func:`cfpath.io.report.rollout_report`), with ``figures`` the PNG set of :func:`cfpath.figures.save_figures`, and
    with ``html`` the self-contained 3-D replay ``scene.html`` (:func:`cfpath.viz.write_scene_html`).

    Args:
        plan: The :class:`~cfpath.Plan`.
        rollout: Its :class:`~cfpath.Rollout` (from :func:`cfpath.simulate`), or ``None`` for the plan alone.
        out_dir: Output folder, created if missing; files of the same names are overwritten.
        figures: Write the figures (~1 s each set).
        html: Write ``scene.html``.
        csv_rate: Rows per second of simulated time in the CSV tables [Hz] (default 100 Hz); ``None`` for every
            control step of the rollout (1 kHz at the default ``dt``). The rollout is decimated to the nearest
            whole number of steps, its last sample always kept; the trajectory is sampled at ``1 / csv_rate``.
        title: Title of the HTML page.

    Returns:
        What was written: name (``"trajectory.csv"``, ``"report.json"``, ``"scene.html"``, figure kinds...) → path.

    Raises:
        InvalidArgument: ``csv_rate`` not a number > 0, or above the rollout's control rate ``1 / dt``.
        ArgumentTypeError: ``rollout`` is not a Rollout.
    """
    if rollout is not None and not isinstance(rollout, Rollout):
        raise ArgumentTypeError(f"rollout must be a cfpath.Rollout or None, got {type(rollout).__name__}",
                                argument="rollout")
    if not hasattr(plan, "trajectory") or not hasattr(plan, "robot"):
        raise ArgumentTypeError(f"plan must be a cfpath.Plan, got {type(plan).__name__}", argument="plan")
    step = rollout.dt if rollout is not None else 1e-3
    if csv_rate is not None:
        csv_rate = positive(csv_rate, "csv_rate", "Hz")
        duration = plan.trajectory.duration
        if 1.0 / csv_rate > duration:
            raise InvalidArgument(f"csv_rate = {csv_rate:g} Hz gives less than one row over the {duration:g} s "
                                  "trajectory", argument="csv_rate")
        fastest = 1.0 / rollout.dt if rollout is not None else MAX_STEPS / duration
        if csv_rate > fastest * (1.0 + 1e-9):
            why = "the control rate" if rollout is not None else f"{MAX_STEPS} rows"
            raise InvalidArgument(f"csv_rate = {csv_rate:g} Hz is above {why} ({fastest:g} Hz)", argument="csv_rate")
        step = 1.0 / csv_rate
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    written["trajectory.csv"] = write_csv(out / "trajectory.csv", *trajectory_table(plan, step))
    report = {"plan": plan_report(plan)}
    if rollout is not None:
        header, rows = rollout_table(rollout)
        stride = max(1, round(step / rollout.dt)) if csv_rate is not None else 1
        keep = np.arange(0, len(rows), stride)
        if keep[-1] != len(rows) - 1:
            keep = np.append(keep, len(rows) - 1)
        # the executed tool position and distances, at the kept rows only (exact queries: not at every control step)
        extra_header, extra = geometry_columns(rollout.plant, plan.scene, rollout.q[keep], rollout.t[keep])
        written["rollout.csv"] = write_csv(out / "rollout.csv", header + extra_header,
                                           np.column_stack([rows[keep], extra]))
        report["rollout"] = rollout_report(rollout)
    written["report.json"] = write_json(out / "report.json", report)
    if figures:
        from ..figures import save_figures

        written.update(save_figures(plan, rollout, out))
    if html:
        from ..viz import write_scene_html

        kwargs: dict[str, Any] = {"title": title} if title else {}
        if rollout is not None:
            kwargs.update(q_path=rollout.q, times=rollout.t)
        written["scene.html"] = write_scene_html(plan, out / "scene.html", **kwargs)
    return written

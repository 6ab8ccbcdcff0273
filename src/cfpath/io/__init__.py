"""Files in and out, the last stage: scenario files, a run's output folder, reports and comparisons.

* :mod:`cfpath.io.scenario` — the TOML scenario format (:func:`cfpath.load_scenario`); its field readers are the
  private ``_scenario_fields``, ``_scenario_tables`` (obstacles, plant, controller, self collision) and
  ``_scenario_timing`` (duration and limits).
* :mod:`cfpath.io.pipeline` — scenario → plan → controller → rollout, as the CLI and the studies run it.
* :mod:`cfpath.io.report` — ``report.json`` and the CSV tables of a plan and its rollout.
* :mod:`cfpath.io.save` — :func:`cfpath.save`: the files of a run from Python.
* :mod:`cfpath.io.compare` — :func:`cfpath.compare`: several plans on the same controller and plant, tabulated.
* ``_output`` — the crash-safe, locked output folder of the CLI.

Nothing here is re-exported: the public names are those of :mod:`cfpath` (``cfpath.load_scenario``, ``cfpath.save``,
``cfpath.compare``…) and of the modules above.
"""

"""Studies: Monte-Carlo draws and parameter grids over a base scenario, run on Dask (see :mod:`cfpath.study.spec`).

``cfpath.sweep(study, client=None)`` plans and simulates every variant and returns a pandas DataFrame, one row per
variant; :func:`write_sweep` writes it as Parquet and CSV with ``summary.json`` and the summary figures. Dask, pandas
and pyarrow are imported only when a sweep runs (``pip install 'cfpath[sweep]'``).
"""

from __future__ import annotations

from .execute import connect, local_cluster, results_table, sweep, sweep_serial
from .output import SUCCESS_DEFINITION, summarize, write_sweep
from .spec import PARAMETERS, Distribution, Perturbation, Study, load_study, parse_study
from .variants import (
    RESULT_COLUMNS,
    STATUSES,
    TIMING_COLUMNS,
    run_variant,
    variant_parameters,
    variant_scenario,
)

__all__ = [
    "PARAMETERS",
    "RESULT_COLUMNS",
    "STATUSES",
    "SUCCESS_DEFINITION",
    "TIMING_COLUMNS",
    "Distribution",
    "Perturbation",
    "Study",
    "connect",
    "load_study",
    "local_cluster",
    "parse_study",
    "results_table",
    "run_variant",
    "summarize",
    "sweep",
    "sweep_serial",
    "variant_parameters",
    "variant_scenario",
    "write_sweep",
]

"""Running a study on Dask (``dask.distributed``): a local cluster or an existing scheduler, one task per variant.

Every task is independent: it receives the study and its variant's parameters (drawn up front from
``default_rng([seed, draw])``) and returns one row, so the table does not depend on the number of workers or on the
order in which tasks finish. Tasks are submitted with ``retries``: a task that raises (or whose worker dies) is run
again; if it still fails its row has ``status = "error"`` and the exception as ``message``. Planning failures,
divergences and inadmissible variants are rows with their own status, never retried.
"""

from __future__ import annotations

import contextlib
import importlib.util
import itertools
import logging
import os
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import CfpathError
from .spec import Study, load_study
from .variants import RESULT_COLUMNS, run_variant, variant_parameters

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd  # type: ignore[import-untyped]
    from distributed import Client

__all__ = ["connect", "local_cluster", "results_table", "sweep", "sweep_serial"]

Task = Callable[[Study, dict[str, Any]], dict[str, Any]]
_BOOLEAN = ("success", "saturated")
_WINDOW = 4000  # variants in flight at a time


def _require_dask() -> None:
    try:
        import distributed  # noqa: F401
        import pandas  # noqa: F401
        import pyarrow  # type: ignore[import-untyped]  # noqa: F401
    except ImportError as exc:
        raise CfpathError(f"sweeps need dask[distributed], pandas and pyarrow ({exc}); "
                          "install them with: pip install 'cfpath[sweep]'") from exc


def _as_study(study: Study | str | Path) -> Study:
    return study if isinstance(study, Study) else load_study(study)


@contextlib.contextmanager
def local_cluster(workers: int | None = None, *, dashboard: bool = True) -> Iterator[Client]:
    """A Client on a new LocalCluster on 127.0.0.1: ``workers`` processes of one thread each; closed on exit.

    Args:
        workers: Worker processes (default: the CPU count).
        dashboard: Serve Dask's dashboard on 127.0.0.1:8787 (or a free port) if bokeh is installed.
    """
    _require_dask()
    from distributed import Client, LocalCluster

    n = workers if workers is not None else (os.cpu_count() or 1)
    if n < 1:
        raise CfpathError(f"--workers {n}: need at least 1 worker")
    # the scheduler's HTTP server (the dashboard when bokeh is installed) on 127.0.0.1: 8787, else any free port
    served = dashboard and importlib.util.find_spec("bokeh") is not None
    address = "127.0.0.1:8787" if served else "127.0.0.1:0"
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=address, silence_logs=logging.ERROR)
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


@contextlib.contextmanager
def connect(address: str, timeout: float = 30.0) -> Iterator[Client]:
    """A Client on an existing scheduler (``tcp://host:8786``); the cluster itself is left running.

    Raises:
        CfpathError: The scheduler cannot be reached within ``timeout`` [s].
    """
    _require_dask()
    from distributed import Client

    try:
        client = Client(address, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        raise CfpathError(f"--scheduler {address}: cannot connect ({exc})") from exc
    with client:
        yield client


def results_table(rows: list[dict[str, Any]], study: Study) -> pd.DataFrame:
    """The rows as a DataFrame in index order: variant ids, parameters, then :data:`RESULT_COLUMNS`."""
    import pandas as pd

    rows = sorted(rows, key=lambda r: r["index"])
    results = list(RESULT_COLUMNS)
    parameters = [c for c in dict.fromkeys(k for r in rows for k in r) if c not in results]
    frame = pd.DataFrame(rows, columns=parameters + results)
    for column in _BOOLEAN:
        frame[column] = frame[column].astype("boolean")
    for column in ("status", "message"):
        frame[column] = frame[column].astype(str)
    frame.attrs["study"] = study.describe()
    return frame


def sweep_serial(study: Study | str | Path, *, on_result: Callable[[dict[str, Any]], None] | None = None,
                 task: Task = run_variant) -> pd.DataFrame:
    """The same table as :func:`sweep`, computed in this process, one variant after the other (no Dask).

    Args:
        study: A study file path or a :class:`Study`.
        on_result: Called with each row as it is computed.
        task: What computes one row from ``(study, params)`` (default :func:`run_variant`).
    """
    study = _as_study(study)
    rows = []
    for params in variant_parameters(study):
        rows.append(task(study, params))
        if on_result is not None:
            on_result(rows[-1])
    return results_table(rows, study)


def _error_row(params: dict[str, Any], exc: BaseException, retries: int) -> dict[str, Any]:
    row = {**params, **RESULT_COLUMNS}
    row.update(status="error", message=f"{type(exc).__name__}: {exc} (after {retries} retries)".replace("\n", " "))
    return row


def _run_on(client: Client, study: Study, variants: list[dict[str, Any]], retries: int,
            on_result: Callable[[dict[str, Any]], None] | None, task: Task) -> list[dict[str, Any]]:
    from distributed import as_completed

    token = uuid.uuid4().hex[:8]
    queue = iter(variants)
    by_key: dict[str, dict[str, Any]] = {}
    submitted: list[Any] = []
    finished = as_completed()

    def submit(n: int) -> None:
        """Submit the next ``n`` variants (at most _WINDOW are in flight: the scheduler holds no million tasks)."""
        chunk = list(itertools.islice(queue, n))
        if chunk:
            futures = client.map(task, [study] * len(chunk), chunk, retries=retries, pure=False,
                                 key=[f"cfpath-variant-{p['index']}-{token}" for p in chunk])
            by_key.update({str(f.key): p for f, p in zip(futures, chunk)})
            submitted.extend(futures)
            finished.update(futures)

    rows = []
    try:
        submit(_WINDOW)
        # Results are gathered here, a batch of finished tasks at a time, not by as_completed(with_results=True):
        # its background gathers can die on a Tornado stream assertion under load, and then never report.
        for batch in finished.batches():
            done = [f for f in batch if f.status == "finished"]
            results = dict(zip((f.key for f in done), client.gather(done))) if done else {}
            for future in batch:
                if future.key in results:
                    row = results[future.key]
                elif future.status in ("error", "cancelled"):  # the task raised on its last try (or was cancelled)
                    exc = future.exception() if future.status == "error" else RuntimeError(f"task {future.status}")
                    row = _error_row(by_key[future.key], exc, retries)
                else:  # finished, but its result was lost with its worker: the scheduler recomputes it
                    finished.add(future)
                    continue
                rows.append(row)
                if on_result is not None:
                    on_result(row)
                future.release()
            submit(sum(1 for f in batch if f.key in results or f.status in ("error", "cancelled")))
    finally:
        client.cancel([f for f in submitted if not f.done()])
    return rows


def sweep(study: Study | str | Path, client: Client | None = None, *, workers: int | None = None, retries: int = 2,
          on_result: Callable[[dict[str, Any]], None] | None = None) -> pd.DataFrame:
    """Plan and simulate every variant of a study on Dask; one row per variant.

    Args:
        study: A study file path or a :class:`Study` (see :mod:`cfpath.study.spec` for the file format).
        client: A ``distributed.Client`` (a LocalCluster's or a remote scheduler's); default: a LocalCluster of
            ``workers`` processes on 127.0.0.1, started and closed here.
        workers: Worker processes of the default LocalCluster (default: the CPU count); ignored with ``client``.
        retries: How many times a task that raised, or whose worker was lost, is run again.
        on_result: Called in this process with each row as it arrives (in completion order), e.g. for progress.

    Returns:
        A pandas DataFrame in variant order: ``index``, ``grid_point``, ``draw``, the varied parameters, then
        :data:`~cfpath.study.variants.RESULT_COLUMNS` (``status``, ``success``, clearances [m], ``energy_j`` [J],
        peak torque [N·m] and power [W], tracking errors [rad], saturation, timings [s]).
        ``frame.attrs["study"]`` describes the study.

    Raises:
        ScenarioError: An invalid study file (or a draw outside its parameter's range).
        CfpathError: dask.distributed, pandas or pyarrow are not installed.
    """
    study = _as_study(study)
    _require_dask()
    if retries < 0:
        raise ValueError(f"retries must be >= 0, got {retries}")
    variants = variant_parameters(study)
    return _sweep(study, variants, client, workers, retries, on_result, run_variant)


def _sweep(study: Study, variants: list[dict[str, Any]], client: Client | None, workers: int | None, retries: int,
           on_result: Callable[[dict[str, Any]], None] | None, task: Task) -> pd.DataFrame:
    if client is not None:
        rows = _run_on(client, study, variants, retries, on_result, task)
    else:
        with local_cluster(workers, dashboard=False) as own:
            rows = _run_on(own, study, variants, retries, on_result, task)
    return results_table(rows, study)

"""Throughput of studies on Dask (issue 19): variants per second with 1 and 2 worker processes against a plain loop.

Two workloads, both the paper's arm and optimised plan with payload 0–1 kg and link masses ±20 % drawn per variant:

* ``paper``: the scenario as it is (10 s at 1 kHz, RK4): ~0.5 s per variant, the cost of a real study;
* ``light``: the same shortened to 2 s at dt = 10 ms: ~20 ms per variant, where Dask's overhead shows.

Each is run as a plain loop in this process (``cfpath.study.sweep_serial``) and by ``cfpath.sweep`` on LocalClusters
of 1 and 2 processes (one thread each), interleaved over a few rounds (medians reported). The clusters are started
and warmed up (every worker has imported cfpath and run a variant) before the clock starts; their start-up time and
the round trip of an empty task are reported separately. The overhead per variant is ``workers × wall / variants``
minus the mean time spent inside a variant (its ``wall_time_s``, measured in the same run): scheduling,
serialisation, result transfer and idle workers at the end. Every Dask table is checked against the loop's
(identical numeric columns except timings).

On a host shared by several sessions, Linux's autogroup scheduler splits the CPU between sessions, not processes:
the workers of one sweep then share one session's slice, and the wall times show no speedup. ``cpu_ms`` (CPU time
inside a variant) stays meaningful there: equal in the loop and in a worker, it shows that Dask adds no work to a
variant; the empty-task round trip bounds what it adds around it.

Run: ``python -m benchmarks sweep [--paper N] [--light N] [--rounds R]`` (or ``python benchmarks/bench_sweep.py``).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import statistics
import sys
import time
from pathlib import Path

try:
    from ._common import table, write_results
except ImportError:  # run as a script
    from _common import table, write_results  # type: ignore[no-redef]

from cfpath.study import (
    TIMING_COLUMNS,
    Study,
    load_study,
    local_cluster,
    sweep,
    sweep_serial,
)

STUDY = Path(__file__).resolve().parents[1] / "examples" / "studies" / "paper_payload.toml"


def _noop(x: int) -> int:
    return x


def workloads(paper: int, light: int) -> dict[str, Study]:
    """The two studies (see the module docstring)."""
    study = load_study(STUDY)
    short = dataclasses.replace(study.scenario, duration=2.0, dt=0.01)
    return {"paper": dataclasses.replace(study, count=paper),
            "light": dataclasses.replace(study, scenario=short, count=light)}


def _same(a, b) -> bool:
    cols = [c for c in a.columns if c not in TIMING_COLUMNS]
    return bool(a[cols].equals(b[cols]))


def _row(name: str, mode: str, workers: int, runs: list[tuple[float, object]], loop: list[tuple[float, object]]) -> dict:
    """Medians over the rounds; per round, the overhead pairs the wall time with that run's own task times."""
    walls = [wall for wall, _ in runs]
    n = len(runs[0][1])
    wall = statistics.median(walls)
    task = statistics.median(float(f["wall_time_s"].mean()) for _, f in runs)
    cpu = statistics.median(float(f["cpu_time_s"].mean()) for _, f in runs)
    overhead = statistics.median(workers * w / n - float(f["wall_time_s"].mean()) for w, f in runs)
    return {"workload": name, "mode": mode, "workers": workers, "variants": n, "wall_s": wall,
            "variants_per_s": n / wall, "speedup": statistics.median(lw / w for (lw, _), w in zip(loop, walls)),
            "task_ms": 1e3 * task, "cpu_ms": 1e3 * cpu, "overhead_ms": 1e3 * overhead}


def measure(studies: dict[str, Study], worker_counts: tuple[int, ...], rounds: int) -> tuple[list[dict], list[dict]]:
    """Rows of the throughput table and of the cluster start-up / round-trip table.

    Every round runs every workload as a loop and on each cluster, interleaved, so that the host's changing load
    affects all alike; the wall times are medians over the rounds, speedups medians of per-round ratios.
    """
    clusters, info = {}, []
    runs: dict[tuple[str, int], list[tuple[float, object]]] = {}
    with contextlib.ExitStack() as stack:
        for workers in worker_counts:
            t0 = time.perf_counter()
            client = stack.enter_context(local_cluster(workers, dashboard=False))
            client.wait_for_workers(workers)
            startup = time.perf_counter() - t0
            sweep(dataclasses.replace(studies["light"], count=2 * workers), client)  # every worker warm
            t1 = time.perf_counter()
            client.gather(client.map(_noop, range(200), pure=False))
            info.append({"workers": workers, "startup_s": startup, "empty_task_ms": 1e3 * (time.perf_counter() - t1) / 200})
            clusters[workers] = client
        sweep_serial(dataclasses.replace(studies["light"], count=2))  # imports, robot loading: not timed
        for _ in range(rounds):
            for name, study in studies.items():
                t0 = time.perf_counter()
                frame = sweep_serial(study)
                runs.setdefault((name, 0), []).append((time.perf_counter() - t0, frame))
                for workers, client in clusters.items():
                    t0 = time.perf_counter()
                    frame = sweep(study, client)
                    runs.setdefault((name, workers), []).append((time.perf_counter() - t0, frame))
    rows = []
    for name in studies:
        loop = runs[name, 0]
        rows.append({**_row(name, "loop", 1, loop, loop), "identical": "-"})
        for workers in worker_counts:
            same = all(_same(f, lf) for (_, f), (_, lf) in zip(runs[name, workers], loop))
            rows.append({**_row(name, "dask", workers, runs[name, workers], loop), "identical": "yes" if same else "NO"})
    return rows, info


def main(argv: list[str] | None = None) -> dict:
    """Measure, print the tables, write ``results/bench_sweep.json``; return the payload."""
    parser = argparse.ArgumentParser(prog="bench_sweep", description=__doc__.splitlines()[0])
    parser.add_argument("--paper", type=int, default=10, help="variants of the paper workload (default 10)")
    parser.add_argument("--light", type=int, default=100, help="variants of the light workload (default 100)")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds; medians are reported (default 3)")
    args = parser.parse_args(argv)
    rows, clusters = measure(workloads(args.paper, args.light), (1, 2), args.rounds)
    columns = [("workload", ""), ("mode", ""), ("workers", "d"), ("variants", "d"), ("wall_s", ".2f"),
               ("variants_per_s", ".2f"), ("speedup", ".2f"), ("task_ms", ".1f"), ("cpu_ms", ".1f"),
               ("overhead_ms", ".1f"),
               ("identical", "")]
    print(f"Throughput: plain loop vs cfpath.sweep on a LocalCluster, median of {args.rounds} interleaved rounds")
    print("(task_ms / cpu_ms: wall / CPU time inside one variant; overhead_ms: workers × wall / variants − task_ms)")
    print(table(rows, columns))
    print()
    print("LocalCluster start-up and the round trip of an empty task")
    print(table(clusters, [("workers", "d"), ("startup_s", ".2f"), ("empty_task_ms", ".2f")]))
    payload = {"rows": rows, "clusters": clusters, "study": str(STUDY), "rounds": args.rounds}
    path = write_results("bench_sweep", payload)
    print(f"wrote {path}")
    return payload


if __name__ == "__main__":
    main(sys.argv[1:])

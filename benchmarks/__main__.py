"""Run the benchmarks: ``python -m benchmarks [NAME ...] [-- ARGS]``.

Every ``benchmarks/bench_<name>.py`` module is a benchmark; it exposes ``main(argv=None) -> dict``, prints its tables
and writes ``benchmarks/results/bench_<name>.json``. With no NAME all of them run, in the order
``dynamics, control, planner, peers, sweep, timing`` then any others alphabetically.

Examples::

    python -m benchmarks                    # everything
    python -m benchmarks planner peers      # two of them
    python -m benchmarks peers --runs 5     # options after the single NAME go to that benchmark
    python -m benchmarks --list
"""

from __future__ import annotations

import importlib
import sys
import time
import traceback
import warnings
from pathlib import Path

from cfpath.trajectory.limit_check import MotionLimitWarning

ORDER = ("dynamics", "control", "planner", "peers", "sweep", "timing")


def available() -> list[str]:
    """Names of the benchmark modules in this folder, in running order."""
    found = {p.stem[len("bench_"):] for p in Path(__file__).resolve().parent.glob("bench_*.py")}
    return [n for n in ORDER if n in found] + sorted(found - set(ORDER))


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv``, run the selected benchmarks, return the exit status (1 if any failed)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    # The benchmarks time plans on robots with only the generic acceleration/jerk defaults (UR5, Panda): one
    # MotionLimitWarning per plan would bury the tables under hundreds of lines; plan.limit_check keeps the numbers.
    warnings.filterwarnings("ignore", category=MotionLimitWarning)
    names_all = available()
    if argv and argv[0] in ("-h", "--help"):
        print(__doc__)
        print("benchmarks:", ", ".join(names_all))
        return 0
    if argv and argv[0] == "--list":
        print("\n".join(names_all))
        return 0
    selected: list[str] = []
    while argv and not argv[0].startswith("-"):
        name = argv.pop(0)
        if name not in names_all:
            print(f"unknown benchmark {name!r}; available: {', '.join(names_all)}", file=sys.stderr)
            return 2
        selected.append(name)
    if argv and argv[0] == "--":
        argv.pop(0)
    if argv and len(selected) != 1:
        print("options can only be passed to a single named benchmark, e.g. `python -m benchmarks peers --runs 5`",
              file=sys.stderr)
        return 2
    selected = selected or names_all

    failed = []
    for name in selected:
        print(f"\n=== bench_{name} ===", flush=True)
        t0 = time.perf_counter()
        try:
            module = importlib.import_module(f"benchmarks.bench_{name}")
        except ImportError as exc:
            print(f"bench_{name} skipped: cannot import it ({exc})")
            failed.append(name)
            continue
        try:
            module.main(argv)
        except SystemExit as exc:  # argparse errors
            if exc.code not in (0, None):
                failed.append(name)
        except Exception:  # noqa: BLE001 - one benchmark failing must not stop the others
            traceback.print_exc()
            failed.append(name)
        print(f"=== bench_{name}: {time.perf_counter() - t0:.1f} s ===", flush=True)
    if failed:
        print(f"\nfailed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

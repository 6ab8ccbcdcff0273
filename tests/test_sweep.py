"""Studies on Dask: complete tables identical to a serial run, redone tasks after a killed worker, one-line errors.

One 2-worker LocalCluster (processes) serves the module; the variants are short (2 s at dt = 10 ms, ~20 ms each).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import logging
import math
import os
from pathlib import Path

import distributed  # the 'sweep' extra, installed by pip install '.[test]'
import numpy as np
import pandas as pd
import pytest

import cfpath
from cfpath import cli
from cfpath.io.pipeline import run
from cfpath.study import (
    STATUSES,
    TIMING_COLUMNS,
    execute,
    load_study,
    run_variant,
    sweep_serial,
    variant_parameters,
    variant_scenario,
)
from cfpath.study.execute import _sweep
from cfpath.study.output import wilson_interval

SCENARIO = """
robot = "arm6"
start = [0.0, 0.0, 1.5708, 0.0, 0.0, 0.0]
goal = [1.2, 0.4, 1.9, 0.0, 0.5, 0.0]
duration = 2.0
clearance = 0.05
dt = 0.01
[[obstacles]]
type = "sphere"
name = "ball"
center = [0.35, 0.25, 0.40]
radius = 0.05
"""

STUDY = """
scenario = "short.toml"
count = 7
seed = 11
[vary.payload]
uniform = [0.0, 1.0]
[vary.mass_scale]
normal = { mean = 1.0, std = 0.1 }
clip = [0.8, 1.2]
[vary.start]
std = 0.01
[vary.obstacles]
std = 0.005
[grid]
clearance = [0.03, 0.05, 0.2]   # 0.2 m: the start is 0.17 m from the ball, so these fail to plan
"""


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("study")
    (folder / "short.toml").write_text(SCENARIO)
    (folder / "study.toml").write_text(STUDY)
    return folder


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR, death_timeout=60)
    c = distributed.Client(cluster, timeout=60)
    c.wait_for_workers(2, timeout=60)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def serial(files):
    return sweep_serial(files / "study.toml")


def _numeric(frame):
    return frame.drop(columns=list(TIMING_COLUMNS)).select_dtypes(include=[np.number, "boolean", bool])


def test_table_is_complete_and_equal_to_a_serial_run(client, files, serial, monkeypatch):
    monkeypatch.setattr(execute, "_WINDOW", 4)  # at most 4 tasks in flight: refilled as they finish
    frame = cfpath.sweep(str(files / "study.toml"), client=client)
    assert list(frame["index"]) == list(range(21))
    assert set(frame["status"]) <= set(STATUSES)
    assert (frame.loc[frame["clearance"] == 0.2, "status"] == "planning_failed").all()
    assert (frame.loc[frame["clearance"] == 0.2, "failed_constraint"] == "clearance").all()
    assert (frame.loc[frame["clearance"] < 0.2, "status"] == "ok").all()
    ok = frame[frame["status"] == "ok"]
    assert ok[["energy_j", "executed_clearance_m", "peak_torque_nm", "tracking_error_max_rad"]].notna().all().all()
    # success is exactly "executed clearance >= d0", recomputed here from the columns
    assert (ok["success"] == (ok["executed_clearance_m"] >= ok["clearance"])).all()
    numeric = _numeric(frame)
    assert {"payload", "mass_scale", "energy_j", "certified_clearance_m", "saturated"} <= set(numeric.columns)
    pd.testing.assert_frame_equal(numeric, _numeric(serial), check_exact=True)
    pd.testing.assert_frame_equal(frame[["status", "message", "failed_constraint"]],
                                  serial[["status", "message", "failed_constraint"]])


def test_draws_are_seeded_by_index_and_shared_by_grid_points(files):
    study = load_study(files / "study.toml")
    params = variant_parameters(study)
    fewer = variant_parameters(dataclasses.replace(study, count=3))
    for p in params:  # the same draw at every grid point (common random numbers)
        assert {k: v for k, v in p.items() if k not in ("index", "grid_point", "clearance")} == \
               {k: v for k, v in params[p["draw"]].items() if k not in ("index", "grid_point", "clearance")}
    assert [p["payload"] for p in fewer[:3]] == [p["payload"] for p in params[:3]]  # independent of the count
    payload = np.array([p["payload"] for p in params[:7]])
    assert np.all((payload >= 0.0) & (payload <= 1.0)) and np.ptp(payload) > 0.1
    assert all(0.8 <= p["mass_scale"] <= 1.2 for p in params)
    offsets = [np.linalg.norm([p[f"start_d_{j}"] for j in study.joint_names]) for p in params]
    assert np.allclose(offsets, [p["start_offset_rad"] for p in params])


def test_a_variant_row_is_the_pipeline_run_of_its_scenario(files, serial):
    """Independent path: apply the draw to the scenario by hand and run cfpath.io.pipeline.run on it."""
    study = load_study(files / "study.toml")
    p = variant_parameters(study)[8]  # grid point 1 (d0 = 0.05), draw 1
    base = study.scenario
    ball = base.obstacles[0]
    center = ball.center + np.array([p["obstacle_ball_dx"], p["obstacle_ball_dy"], p["obstacle_ball_dz"]])
    scenario = dataclasses.replace(
        base, clearance=0.05, plant={"payload": p["payload"], "mass_scale": p["mass_scale"]},
        start=base.start + np.array([p[f"start_d_{j}"] for j in study.joint_names]),
        obstacles=(dataclasses.replace(ball, center=center),))
    assert variant_scenario(study, p).plant == scenario.plant
    result = run(scenario)
    row = serial.iloc[8]
    assert row["energy_j"] == result.rollout.metrics.energy
    assert row["executed_clearance_m"] == result.rollout.metrics.min_clearance
    assert row["certified_clearance_m"] == result.plan.min_clearance
    assert row["peak_torque_nm"] == float(np.max(result.rollout.metrics.peak_torque))


def _flaky(study, params, *, markers: str):
    """Variant 3 kills its worker process the first time, 4 raises the first time, 5 always raises."""
    index = params["index"]
    marker = Path(markers) / f"{index}.first"
    if index in (3, 4) and not marker.exists():
        marker.write_text("seen")
        if index == 3:
            os._exit(1)
        raise RuntimeError("transient failure")
    if index == 5:
        raise RuntimeError("permanent failure")
    return run_variant(study, params)


def test_killed_worker_and_failed_tasks_are_redone(client, files, serial, tmp_path):
    study = load_study(files / "study.toml")
    task = functools.partial(_flaky, markers=str(tmp_path))
    frame = _sweep(study, variant_parameters(study), client, None, 1, None, task)
    assert (tmp_path / "3.first").exists() and (tmp_path / "4.first").exists()  # the first attempts did run
    assert list(frame["index"]) == list(range(21))
    assert frame.loc[5, "status"] == "error" and "permanent failure" in frame.loc[5, "message"]
    keep = frame["index"] != 5
    pd.testing.assert_frame_equal(_numeric(frame[keep]), _numeric(serial[keep]), check_exact=True)
    client.wait_for_workers(2, timeout=60)  # the nanny restarted the killed one


def test_cli_sweep_on_a_running_scheduler_writes_table_summary_and_figures(client, files, serial, tmp_path, capsys):
    out = tmp_path / "out"
    code = cli.main(["sweep", str(files / "study.toml"), "--scheduler", client.scheduler.address, "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "21/21" in captured.err and "dashboard" in captured.err  # progress bar and dashboard line
    table = pd.read_parquet(out / "variants.parquet")
    csv = pd.read_csv(out / "variants.csv")
    assert len(table) == len(csv) == 21
    assert np.array_equal(table["energy_j"].to_numpy(), serial["energy_j"].to_numpy(), equal_nan=True)
    assert np.allclose(csv["energy_j"], table["energy_j"], rtol=0, atol=0, equal_nan=True)
    summary = json.loads((out / "summary.json").read_text())
    held = int((csv["status"].eq("ok") & (csv["executed_clearance_m"] >= csv["d0_m"])).sum())
    assert summary["success"]["successes"] == held and summary["success"]["n"] == 21
    assert summary["status"] == {"ok": 14, "planning_failed": 7}
    assert summary["failed_constraints"] == {"clearance": 7}
    assert [g["value"] for g in summary["by_parameter"]["clearance"]] == [0.03, 0.05, 0.2]
    assert sum(g["n"] for g in summary["by_parameter"]["payload"]) == 21
    for name in ("sweep_clearance.png", "sweep_energy.png", "sweep_success_payload.png", "sweep_success_clearance.png"):
        assert (out / name).stat().st_size > 1000
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


def test_wilson_interval_matches_its_closed_forms():
    z = 1.959964
    assert wilson_interval(0, 10)[1] == pytest.approx(z * z / (10 + z * z))
    lo, hi = wilson_interval(3, 20)
    lo2, hi2 = wilson_interval(17, 20)
    assert (lo, hi) == pytest.approx((1 - hi2, 1 - lo2))
    assert all(math.isnan(x) for x in wilson_interval(0, 0))


BAD = [
    ("count = 5\n", "scenario", "missing"),
    ('scenario = "nope.toml"\n', "nope.toml", "cannot read"),
    ('scenario = "short.toml"\ncout = 5\n', "cout", "unknown field"),
    ('scenario = "short.toml"\nseed = 1\n[vary.payload]\nuniform = [1.0, 0.0]\n', "vary.payload.uniform", "low <= high"),
    ('scenario = "short.toml"\nseed = 1\n[vary.payload]\nuniform = [-0.5, 1.0]\n', "vary.payload.uniform[0]", "-0.5 kg"),
    ('scenario = "short.toml"\nseed = 1\n[vary.mass_scale]\nnormal = { mean = 1.0 }\n', "vary.mass_scale.normal.std",
     "missing"),
    ('scenario = "short.toml"\nseed = 1\n[vary.payload]\nuniform = [0, 1]\nnormal = { mean = 1.0, std = 0.1 }\n',
     "vary.payload", "exactly one"),
    ('scenario = "short.toml"\nseed = 1\n[vary.gravity]\nuniform = [0, 1]\n', "vary.gravity", "unknown field"),
    ('scenario = "short.toml"\nseed = 1\n[vary.start]\nstd = [0.01, 0.01]\n', "vary.start.std", "6 numbers"),
    ('scenario = "short.toml"\nseed = 1\n[vary.obstacles.wall]\nstd = 0.01\n', "vary.obstacles.wall", "no such obstacle"),
    ('scenario = "short.toml"\n[grid]\nduration = [0.05]\n', "grid.duration[0]", "dt = 0.01"),
    ('scenario = "short.toml"\n[grid]\nclearance = []\n', "grid.clearance", "non-empty"),
    ('scenario = "short.toml"\nseed = 1\n[vary.payload]\nuniform = [0, 1]\n[grid]\npayload = [0.5]\n', "vary.payload",
     "not both"),
    ('scenario = "short.toml"\ncount = 0\n', "count", "got 0"),
    ('scenario = "short.toml"\ncount = 2.5\n', "count", "got 2.5"),
    ('scenario = "short.toml"\ncount = 3\n[vary.payload]\nuniform = [0, 1]\n', "seed", "missing"),
    ('scenario = "short.toml"\ncount = 3\n', "count", "nothing is random"),
    ('scenario = "bad_scenario.toml"\n', "bad_scenario.toml: duration", "must be > 0"),
    ('scenario = "short.toml"\ncount = 50\nseed = 1\n[vary.mass_scale]\nnormal = { mean = 0.3, std = 1.0 }\n',
     "vary.mass_scale", "add clip"),
    ("scenario = [", "study.toml", "not valid TOML"),
]


@pytest.mark.parametrize(("text", "field", "why"), BAD, ids=[f"{b[1]}-{b[2]}" for b in BAD])
def test_bad_study_files_give_one_line_errors(files, tmp_path, capsys, text, field, why):
    (tmp_path / "short.toml").write_text(SCENARIO)
    (tmp_path / "bad_scenario.toml").write_text(SCENARIO.replace("duration = 2.0", "duration = -1.0"))
    path = tmp_path / "study.toml"
    path.write_text(text)
    assert cli.main(["sweep", str(path), "--workers", "1", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"cfpath: error: {path}") and field in err and why in err, err
    assert not (tmp_path / "out").exists()


def _study(folder: Path, text: str):
    (folder / "short.toml").write_text(SCENARIO)
    (folder / "study.toml").write_text('scenario = "short.toml"\n' + text)
    return load_study(folder / "study.toml")


def test_grid_and_noise_parameters_reach_the_scenario_and_the_simulation(tmp_path):
    study = _study(tmp_path, "count = 2\nseed = 3\n[vary.q_noise]\nuniform = [0.001, 0.002]\n"
                             "[grid]\nduration = [2.0, 3.0]\nomega = [15.0, 25.0]\n")
    params = variant_parameters(study)
    assert [(p["duration"], p["omega"]) for p in params[::2]] == [(2.0, 15.0), (2.0, 25.0), (3.0, 15.0), (3.0, 25.0)]
    scenario = variant_scenario(study, params[6])
    assert scenario.duration == 3.0 and scenario.controller["omega"] == 25.0
    assert params[0]["noise_seed"] == params[2]["noise_seed"] != params[1]["noise_seed"]
    first, again, other = run_variant(study, params[0]), run_variant(study, params[0]), run_variant(study, params[1])
    assert first["tracking_error_rms_rad"] == again["tracking_error_rms_rad"]  # seeded noise: reproducible
    assert first["tracking_error_rms_rad"] != other["tracking_error_rms_rad"]
    quiet = run_variant(study, {k: v for k, v in params[0].items() if k not in ("q_noise", "noise_seed")})
    assert quiet["tracking_error_rms_rad"] != first["tracking_error_rms_rad"]  # the noise did reach the rollout


def test_an_inadmissible_variant_is_a_row_not_a_crash(tmp_path):
    study = _study(tmp_path, "count = 4\nseed = 5\n[vary.start]\nuniform = [0, 0, 0, 0, 0, 20.0]\n")
    frame = sweep_serial(study)
    assert len(frame) == 4 and set(frame["status"]) <= {"ok", "invalid", "planning_failed"}
    invalid = frame[frame["status"] == "invalid"]
    assert len(invalid) > 0 and invalid["message"].str.contains("start").all()
    assert not invalid["success"].any()


def _running_clusters() -> set[int]:
    from distributed.deploy.spec import SpecCluster

    return {id(c) for c in list(SpecCluster._instances) if c.status.name == "running"}


def test_sweep_without_a_client_starts_and_closes_its_own_local_cluster(files, serial):
    study = dataclasses.replace(load_study(files / "study.toml"), count=2, grid={"clearance": (0.05,)})
    before = _running_clusters()
    frame = cfpath.sweep(study, workers=1)
    expected = serial[(serial["clearance"] == 0.05) & (serial["draw"] < 2)]
    assert np.array_equal(frame["energy_j"].to_numpy(), expected["energy_j"].to_numpy())
    assert _running_clusters() == before  # its own cluster is closed again

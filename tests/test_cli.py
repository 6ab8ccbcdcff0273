"""The command line end to end, through subprocesses, as a user runs it."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def cfpath(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "cfpath.cli", *args], cwd=cwd, capture_output=True, text=True, timeout=600
    )


@pytest.fixture(scope="module")
def demo(tmp_path_factory) -> tuple[subprocess.CompletedProcess, Path]:
    cwd = tmp_path_factory.mktemp("demo")
    return cfpath("demo", "--out", "out", cwd=cwd), cwd / "out"


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def test_demo_writes_everything_and_prints_the_comparison(demo):
    result, out = demo
    assert result.returncode == 0, result.stderr
    assert "paper_fixed" in result.stdout and "paper_optimised" in result.stdout and "three_obstacles" in result.stdout
    assert "optimised / fixed: energy" in result.stdout
    assert "cfpath:" in result.stderr  # progress on stderr
    for run in ("paper_fixed", "paper_optimised", "three_obstacles"):
        for name in ("trajectory.csv", "rollout.csv", "report.json", "scene.html", "path.png", "torque.png", "power.png",
                     "position.png", "velocity.png", "acceleration.png"):
            assert (out / run / name).is_file(), f"{run}/{name}"
    for kind in ("path", "torque", "power"):
        assert (out / f"compare_{kind}.png").is_file()
    report = json.loads((out / "report.json").read_text())
    assert report["optimised_over_fixed"]["energy"] < 1.0
    assert not list(out.parent.glob(".out.*")), "no temporary folder left behind"


def test_trajectory_csv_columns_and_rows(demo):
    _, out = demo
    header, rows = read_csv(out / "paper_optimised" / "trajectory.csv")
    joints = [f"joint_{j}" for j in range(1, 7)]
    assert header == ["t"] + [f"{p}_{n}" for p in ("q", "qd", "qdd") for n in joints]
    assert rows.shape == (10001, 1 + 18)  # one row per 1 ms control step over 10 s, both ends included
    np.testing.assert_allclose(np.diff(rows[:, 0]), 1e-3, atol=1e-9)
    # the velocity column is the derivative of the position column
    # (central differences; 1e-4 covers the acceleration jump of the cosine window at its edges)
    np.testing.assert_allclose(np.gradient(rows[:, 1], rows[:, 0])[1:-1], rows[1:-1, 7], atol=1e-4)


def test_report_keys(demo):
    _, out = demo
    report = json.loads((out / "paper_optimised" / "report.json").read_text())
    plan, rollout = report["plan"], report["rollout"]
    for key in ("mode", "planning_time_s", "min_clearance_certified_m", "windows", "clearance_m", "certificate_samples"):
        assert key in plan
    assert plan["min_clearance_certified_m"] >= plan["clearance_m"]
    for key in ("energy", "peak_torque", "tracking_error_rms", "min_clearance", "base_force_peak", "saturated"):
        assert key in rollout["metrics"]
    window = plan["windows"][0]
    assert set(window) >= {"obstacles", "t_start_s", "period_s", "amplitude_rad", "acceleration_jump_rad_s2"}


def test_figures_are_non_trivial_images(demo):
    _, out = demo
    for path in [out / "compare_torque.png", out / "three_obstacles" / "path.png", out / "paper_fixed" / "power.png"]:
        image = mpimg.imread(path)
        assert image.shape[0] > 300 and image.shape[1] > 300
        assert image[..., :3].std() > 0.05, f"{path.name} looks blank"


def test_plan_and_info(tmp_path):
    result = cfpath("plan", str(EXAMPLES / "ur5_payload.toml"), "--out", "ur5", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    header, rows = read_csv(tmp_path / "ur5" / "rollout.csv")
    assert header[0] == "t" and "tau_shoulder_pan_joint" in header and rows.shape[0] == 5001
    report = json.loads((tmp_path / "ur5" / "report.json").read_text())
    assert report["rollout"]["plant"] != report["rollout"]["model"]  # the payload is unknown to the controller
    info = cfpath("info", "panda", cwd=tmp_path)
    assert info.returncode == 0 and "panda_joint7" in info.stdout and "total moving mass" in info.stdout


BASE = (EXAMPLES / "paper_optimised.toml").read_text()


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda s: s.replace("duration = 10.0", ""), "duration: missing"),
        (lambda s: s.replace("duration = 10.0", 'duration = "long"'), "duration: must be a number"),
        (lambda s: s.replace("radius = 0.05", "radius = -0.05"), "obstacles[0].radius: must be > 0"),
        (lambda s: s.replace('robot = "arm6"', 'robot = "arm7"'), "robot: robot 'arm7' not found"),
        (lambda s: s.replace("center = [0.35, 0.25, 0.40]", "center = [0.58, 0.0, 0.32]"), "start is"),
        (lambda s: s.replace("radius = 0.05", "radius = nan"), "obstacles[0].radius: must be a finite number"),
        (lambda s: s + "\n[[obstacles]\n", "not valid TOML"),
    ],
)
def test_bad_files_give_one_line_and_exit_code_2(tmp_path, edit, message):
    path = tmp_path / "bad.toml"
    path.write_text(edit(BASE))
    result = cfpath("plan", str(path), "--out", "never", cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert lines[-1].startswith("cfpath: error:") and message in lines[-1], lines
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "never").exists() and not list(tmp_path.glob(".never.*"))


def test_an_existing_folder_cfpath_did_not_write_is_never_replaced(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text(BASE)
    (tmp_path / "precious").mkdir()
    (tmp_path / "precious" / "notes.txt").write_text("keep me")
    for out in ("precious", ".", str(tmp_path)):
        result = cfpath("plan", str(scenario), "--out", out, cwd=tmp_path)
        assert result.returncode == 2, result.stderr
        assert "refusing" in result.stderr or "not written by cfpath" in result.stderr, result.stderr
    assert (tmp_path / "precious" / "notes.txt").read_text() == "keep me" and scenario.is_file()
    # an earlier cfpath output is replaced
    assert cfpath("plan", str(scenario), "--out", "run", cwd=tmp_path).returncode == 0
    assert cfpath("plan", str(scenario), "--out", "run", cwd=tmp_path).returncode == 0
    assert (tmp_path / "run" / "report.json").is_file()


def test_more_bad_inputs_exit_2_without_traceback(tmp_path):
    (tmp_path / "junk.stl").write_text("not a mesh")
    cases = [
        BASE.replace("duration = 10.0", "via = [[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]\nduration = 10.0"),
        BASE + '\n[[obstacles]]\ntype = "mesh"\npath = "junk.stl"\n',
    ]
    for k, text in enumerate(cases):
        path = tmp_path / f"bad{k}.toml"
        path.write_text(text)
        result = cfpath("plan", str(path), "--out", f"o{k}", cwd=tmp_path)
        assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
        assert result.stderr.strip().splitlines()[-1].startswith("cfpath: error:")


def test_view_serves_on_localhost_and_stops(tmp_path):
    result = cfpath("view", str(EXAMPLES / "paper_optimised.toml"), "--seconds", "1", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "http://127.0.0.1:" in result.stdout

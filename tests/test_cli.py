"""The command line end to end: the demo through a subprocess, as a user runs it; the rest in-process (``cli.main``).

Output-folder safety (signals, concurrent runs, foreign files) is in ``test_output.py``; bad scenario files of every
kind in ``test_hardening.py``.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

import cfpath
from cfpath import cli
from cfpath.cli import commands as cli_commands  # the module whose functions read _save (patched below)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def cfpath_subprocess(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "cfpath.cli", *args], cwd=cwd, capture_output=True, text=True, timeout=600, check=False
    )


@pytest.fixture(scope="module")
def demo(tmp_path_factory) -> tuple[subprocess.CompletedProcess, Path]:
    cwd = tmp_path_factory.mktemp("demo")
    return cfpath_subprocess("demo", "--out", "out", cwd=cwd), cwd / "out"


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
    assert sorted(p.name for p in out.parent.iterdir()) == ["out"], "no temporary folder or lock left behind"


def test_trajectory_csv_columns_and_rows(demo):
    _, out = demo
    header, rows = read_csv(out / "paper_optimised" / "trajectory.csv")
    joints = [f"joint_{j}" for j in range(1, 7)]
    assert header == ["t"] + [f"{p}_{n}" for p in ("q", "qd", "qdd") for n in joints] + [
        "tool_x", "tool_y", "tool_z", "d_sphere"]
    assert rows.shape == (1001, 1 + 18 + 4)  # the default 100 Hz over 10 s, both ends included
    np.testing.assert_allclose(np.diff(rows[:, 0]), 1e-2, atol=1e-9)
    # the velocity column is the derivative of the position column (central differences at 10 ms: error
    # h² q⁽³⁾ / 6 ≈ 1e-5 rad/s, and ~1e-3 rad/s next to the acceleration jump of the cosine window at its edges)
    error = np.abs(np.gradient(rows[:, 1], rows[:, 0]) - rows[:, 7])[1:-1]
    assert np.median(error) < 1e-4 and error.max() < 2e-3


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


def run_cli(capsys, *args: str) -> tuple[int, list[str], str]:
    code = cli.main(list(args))
    captured = capsys.readouterr()
    return code, captured.err.strip().splitlines(), captured.out


def test_plan_writes_csv_at_the_chosen_rate_and_the_table_first(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    printed_before_writing = []
    real_save = cli_commands._save

    def save(*args, **kwargs):
        printed_before_writing.append(capsys.readouterr())
        return real_save(*args, **kwargs)

    monkeypatch.setattr(cli_commands, "_save", save)
    code, err, _ = run_cli(capsys, "plan", str(EXAMPLES / "ur5_payload.toml"), "--out", "ur5", "--no-figures",
                             "--csv-rate", "0")
    assert code == 0, err
    header, rows = read_csv(tmp_path / "ur5" / "rollout.csv")
    assert header[0] == "t" and "tau_shoulder_pan_joint" in header and rows.shape[0] == 5001  # every 1 ms step
    report = json.loads((tmp_path / "ur5" / "report.json").read_text())
    assert report["rollout"]["plant"] != report["rollout"]["model"]  # the payload is unknown to the controller
    assert (tmp_path / "ur5" / "scene.html").is_file() and not list((tmp_path / "ur5").glob("*.png"))
    before = printed_before_writing[0]
    assert "ur5_payload" in before.out and "energy [J]" in before.out
    assert "warning: ur5_payload: executed clearance" in before.err
    code, err, _ = run_cli(capsys, "plan", str(EXAMPLES / "ur5_payload.toml"), "--out", "ur5", "--quiet",
                             "--no-html", "--no-figures")
    assert code == 0 and all("warning" in line for line in err), err
    _, rows = read_csv(tmp_path / "ur5" / "rollout.csv")
    assert rows.shape[0] == 501 and not (tmp_path / "ur5" / "scene.html").exists()  # 100 Hz by default


def test_info_prints_the_tool_pose_as_position_rpy_and_quaternion(capsys):
    import pinocchio as pin

    code, _, out = run_cli(capsys, "info", "panda")
    assert code == 0 and "panda_joint7" in out and "total moving mass" in out
    line = next(s for s in out.splitlines() if s.startswith("tool pose at home"))
    numbers = [[float(x) for x in part.split("]")[0].split(",")] for part in line.split("[")[1:]]
    position, rpy, quat = (np.array(n) for n in numbers)
    robot = cfpath.load_robot("panda")
    pose = np.asarray(robot.tool_pose(robot.home))
    np.testing.assert_allclose(position, pose[:3, 3], atol=1e-4)
    np.testing.assert_allclose(pin.rpy.rpyToMatrix(*rpy), pose[:3, :3], atol=1e-3)
    np.testing.assert_allclose(pin.Quaternion(quat[3], *quat[:3]).toRotationMatrix(), pose[:3, :3], atol=1e-3)


def test_version(capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["--version"])
    assert exit_.value.code == 0 and capsys.readouterr().out.strip() == f"cfpath {cfpath.__version__}"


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
        (lambda s: s.replace("duration = 10.0", "via = [[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]\nduration = 10.0"),
         "via[0]"),
        (lambda s: s + '\n[[obstacles]]\ntype = "mesh"\npath = "junk.stl"\n', "cannot read"),
    ],
)
def test_bad_files_give_one_line_and_exit_code_2(tmp_path, monkeypatch, capsys, edit, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "junk.stl").write_text("not a mesh")
    path = tmp_path / "bad.toml"
    path.write_text(edit(BASE))
    code, err, _ = run_cli(capsys, "plan", str(path), "--out", "never", "--quiet")
    assert code == 2, err
    assert len(err) == 1 and err[0].startswith(f"cfpath: error: {path}") and message in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml", "junk.stl"]


def test_view_serves_on_localhost_and_stops(capsys):
    code, err, out = run_cli(capsys, "view", str(EXAMPLES / "paper_optimised.toml"), "--seconds", "1")
    assert code == 0, err
    assert "http://127.0.0.1:" in out and "Ctrl-C" not in out

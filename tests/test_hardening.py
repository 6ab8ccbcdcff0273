"""Bad input of every shape and size ends as one clean line (CLI, exit 2) or a typed error (API); bugs exit 1.

Everything here runs in-process (``cli.main([...])``): the subprocess checks of signals and concurrent runs are in
``test_output.py``.
"""

from __future__ import annotations

import struct
import warnings
from pathlib import Path

import numpy as np
import pytest

import cfpath
from cfpath import cli
from cfpath._validate import MAX_COORDINATE, MIN_STEP

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
BASE = (EXAMPLES / "paper_optimised.toml").read_text()
GOAL = "goal = [1.2, 0.4, 1.9, 0.0, 0.5, 0.0]"
CENTER = "center = [0.35, 0.25, 0.40]"
assert GOAL in BASE and CENTER in BASE and "duration = 10.0" in BASE


def run_cli(capsys, *args: str) -> tuple[int, list[str], str]:
    """Exit code, the stderr lines and stdout of ``cfpath args``."""
    code = cli.main(list(args))
    captured = capsys.readouterr()
    return code, captured.err.strip().splitlines(), captured.out


def binary_stl(path: Path, triangles) -> Path:
    with open(path, "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", len(triangles)))
        for tri in triangles:
            f.write(struct.pack("<3f", 0.0, 0.0, 0.0))
            f.writelines(struct.pack("<3f", *v) for v in tri)
            f.write(b"\0\0")
    return path


def _write(tmp_path: Path, name: str, content: str | bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return path


MESH = '\n[[obstacles]]\ntype = "mesh"\npath = "part.stl"\ncenter = [1.0, 1.0, 1.0]\n'

# (name, file content, what the single error line must contain)
BAD_FILES = [
    ("deep_toml", "x = " + "[" * 900 + "]" * 900 + "\n", "nested too deeply"),
    ("deep_value", BASE.replace("duration = 10.0", "duration = " + "[" * 300 + "]" * 300), "duration: must be a number"),
    ("utf16", BASE.encode("utf-16"), "not a UTF-8 text file (UTF-16"),
    ("binary", bytes(range(256)) * 8, "not a UTF-8 text file"),
    ("nul", BASE + "\0", "NUL"),
    ("huge_file", BASE + "#" * (1 << 20), "larger than 1048576 bytes"),
    ("huge_center", BASE.replace(CENTER, "center = [1e155, 0.25, 0.40]"), "obstacles[0].center: must be within ±1000 m"),
    ("far_center", BASE.replace(CENTER, "center = [1e9, 0.25, 0.40]"), "obstacles[0].center: must be within ±1000 m"),
    ("huge_radius", BASE.replace("radius = 0.05", "radius = 1e200"), "obstacles[0].radius: must be <= 1000 m"),
    ("tiny_dt", BASE.replace("duration = 10.0", "duration = 10.0\ndt = 5e-324"), "dt: must be >= 1e-06 s"),
    ("tiny_period", BASE.replace("duration = 10.0", "duration = 10.0\nperiod = 5e-324"), "period: must be >= 1e-06 s"),
    ("string_number", BASE.replace("duration = 10.0", 'duration = "10"'), "duration: must be a number, got '10'"),
    ("string_vector", BASE.replace(CENTER, 'center = ["0.35", 0.25, 0.40]'), "obstacles[0].center[0]: must be a number"),
    ("goal_empty", BASE.replace(GOAL, "goal = {}"), "goal.position: missing"),
    ("goal_no_rpy", BASE.replace(GOAL, "goal = {position = [0.3, 0.2, 0.5]}"), "goal.rpy: missing"),
    ("goal_list_of_tables", BASE.replace(GOAL, "goal = [{position = 1}]"), "goal[0]: must be a number"),
    ("obstacles_table", BASE.replace("[[obstacles]]", "[obstacles]"), "obstacles: must be an array of tables"),
    ("too_many_steps", BASE.replace("duration = 10.0", "duration = 1e6\ndt = 1e-5"), "dt: duration / dt"),
    ("huge_int", BASE.replace("duration = 10.0", "duration = 9223372036854775807"), "dt: duration / dt"),
    ("malformed_urdf", BASE.replace('robot = "arm6"', 'robot = "arm.urdf"'), "robot:"),
    ("degenerate_stl", BASE + MESH, "obstacles[1]: mesh.path"),
    ("nan_stl", BASE + MESH, "NaN or infinite"),
]


@pytest.mark.parametrize("name, content, message", BAD_FILES, ids=[c[0] for c in BAD_FILES])
def test_every_bad_scenario_file_is_one_line_naming_the_file_and_field(tmp_path, monkeypatch, capfd, name, content,
                                                                      message):
    monkeypatch.chdir(tmp_path)
    if name == "degenerate_stl":  # two triangles in the plane z = 0: no volume
        binary_stl(tmp_path / "part.stl", [((0, 0, 0), (1, 0, 0), (0, 1, 0)), ((1, 0, 0), (1, 1, 0), (0, 1, 0))])
    if name == "nan_stl":  # Coal's loader prints "eigen: too many iterations" to fd 2 on this one
        binary_stl(tmp_path / "part.stl", [((0, 0, 0), (1, 0, 0), (float("nan"), 1, 0)), ((1, 0, 0), (1, 1, 1), (0, 1, 0))])
    if name == "malformed_urdf":  # urdfdom prints its XML error to fd 2
        _write(tmp_path, "arm.urdf", "<robot name='x'><link name='a'/>")
    path = _write(tmp_path, "bad.toml", content)
    code = cli.main(["plan", str(path), "--out", "never"])
    err = capfd.readouterr().err.strip().splitlines()  # file-descriptor level: C++ prints count too
    assert code == 2, err
    assert len(err) == 1 and err[0].startswith(f"cfpath: error: {path}"), err
    assert message in err[0], err
    inputs = {"degenerate_stl": ["part.stl"], "nan_stl": ["part.stl"], "malformed_urdf": ["arm.urdf"]}.get(name, [])
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["bad.toml", *inputs])


def test_the_documented_bounds(tmp_path):
    """The bounds of the messages are the module constants, and values just inside them are accepted."""
    assert MAX_COORDINATE == 1e3 and MIN_STEP == 1e-6
    edge = BASE.replace(CENTER, "center = [1000.0, 0.25, 0.40]").replace("duration = 10.0", "duration = 10.0\ndt = 1e-6")
    scenario = cfpath.load_scenario(_write(tmp_path, "edge.toml", edge))
    assert scenario.dt == 1e-6 and scenario.obstacles[0].center[0] == 1000.0


def test_only_our_errors_exit_2_and_a_bug_exits_1_with_its_traceback(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    scenario = _write(tmp_path, "s.toml", BASE)
    import cfpath.io.pipeline

    def bug(*args, **kwargs):
        raise ValueError("operands could not be broadcast together")  # what a bug of ours looks like

    monkeypatch.setattr(cfpath.io.pipeline, "run", bug)
    code, err, _ = run_cli(capsys, "plan", str(scenario), "--out", "o", "--quiet")
    assert code == 1
    assert "Traceback" in err[0] and any("operands could not be broadcast" in line for line in err)
    assert "bug in cfpath" in err[-1] and "report" in err[-1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]  # nothing left by the failed run

    def planning_failure(*args, **kwargs):
        raise cfpath.PlanningError("goal pose unreachable", constraint="ik")

    monkeypatch.setattr(cfpath.io.pipeline, "run", planning_failure)
    code, err, _ = run_cli(capsys, "plan", str(scenario), "--out", "o", "--quiet")
    assert code == 2 and err == [f"cfpath: error: {scenario}: goal pose unreachable"]


def test_a_csv_rate_above_the_control_rate_is_refused_before_planning(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    import cfpath.io.pipeline

    monkeypatch.setattr(cfpath.io.pipeline, "run", lambda *a, **k: pytest.fail("planned with a refused --csv-rate"))
    code, err, _ = run_cli(capsys, "plan", str(EXAMPLES / "paper_optimised.toml"), "--out", "o", "--csv-rate", "5000")
    assert code == 2 and err == [("cfpath: error: --csv-rate 5000 Hz is above the control rate 1000 Hz (dt = 0.001 s); "
                                 "use 0 for every control step")]
    assert list(tmp_path.iterdir()) == []


def test_library_warnings_are_one_line_in_the_cli(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    text = BASE.split("[controller]")[0] + '[controller]\ntype = "pd"\nkp = 50.0\nkv = 0.0\n'  # no damping: warns
    scenario = _write(tmp_path, "s.toml", text)
    code = cli.main(["plan", str(scenario), "--out", "o", "--quiet", "--no-figures", "--no-html"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 0 and "cfpath: warning: PDGravity: kv = 0 on joint_1, joint_2" in err[0], err
    assert all(line.startswith("cfpath: warning:") for line in err), err


def test_library_bad_input_errors_are_typed_and_still_value_errors():
    for cls in (cfpath.InvalidArgument, cfpath.ScenarioError, cfpath.PlanningError, cfpath.RobotNotFound):
        assert issubclass(cls, cfpath.CfpathError) and issubclass(cls, ValueError)
    assert issubclass(cfpath.ArgumentTypeError, cfpath.CfpathError) and issubclass(cfpath.ArgumentTypeError, TypeError)


# -- the API ---------------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def arm6_plan(arm6):
    start = arm6.home
    goal = start + np.array([0.3, 0.2, -0.2, 0.0, 0.2, 0.0])
    return cfpath.plan(arm6, cfpath.Scene([]), start, goal, duration=2.0, clearance=0.0)


def test_simulate_refuses_a_step_longer_than_the_trajectory(arm6, arm6_plan):
    ctc = cfpath.ComputedTorque(arm6)
    for dt in (100.0, 2.0, 0.5):
        with pytest.raises(cfpath.InvalidArgument, match="dt = .* too long for 2 s") as err:
            cfpath.simulate(arm6_plan, ctc, dt=dt)
        assert err.value.argument == "dt"
    with pytest.raises(cfpath.InvalidArgument, match=r"dt = 5e-324 \[s\] is below the smallest accepted 1e-06"):
        cfpath.simulate(arm6_plan, ctc, dt=5e-324)
    slow = cfpath.ComputedTorque(arm6, kp=4.0)  # ω_n·dt = 0.4: stable at the coarsest step accepted (10 steps)
    assert len(cfpath.simulate(arm6_plan, slow, dt=0.2).t) == 11


def test_a_controller_of_another_robot_is_refused(arm6, ur5, arm6_plan):
    with pytest.raises(cfpath.InvalidArgument, match="built on robot 'ur5'.*plan is for robot 'arm6'"):
        cfpath.simulate(arm6_plan, cfpath.ComputedTorque(ur5))
    # the model of the same arm with its payload modelled is the same arm
    rollout = cfpath.simulate(arm6_plan, cfpath.ComputedTorque(arm6.with_payload(0.5)), dt=0.01)
    assert rollout.controller.robot.name.startswith("arm6")


@pytest.mark.parametrize("value", ["10", 10j, [400.0, "1", 1, 1, 1, 1], True, {"kp": 1}, None.__class__])
def test_strings_complex_and_containers_are_not_numbers(arm6, arm6_plan, value):
    with pytest.raises(cfpath.InvalidArgument, match="kp must be"):
        cfpath.ComputedTorque(arm6, kp=value)
    with pytest.raises((cfpath.InvalidArgument, cfpath.ArgumentTypeError)):
        cfpath.simulate(arm6_plan, cfpath.ComputedTorque(arm6), dt=value)
    with pytest.raises(cfpath.InvalidArgument):
        cfpath.Sphere([0.3, 0.2, 0.5], value)


def test_wrong_container_types_are_typed_errors(arm6, arm6_plan):
    ctc = cfpath.ComputedTorque(arm6)
    with pytest.raises(cfpath.ArgumentTypeError, match="scene must be a cfpath.Scene"):
        cfpath.simulate(arm6_plan, ctc, scene=[cfpath.Sphere([0.3, 0.2, 0.5], 0.05)])
    with pytest.raises(cfpath.ArgumentTypeError, match="controller must be"):
        cfpath.simulate(arm6_plan, "ctc")
    with pytest.raises(cfpath.ArgumentTypeError, match="seed must be an int"):
        cfpath.simulate(arm6_plan, ctc, q_noise=1e-3, seed="7")
    with pytest.raises(cfpath.ArgumentTypeError, match="robot must be a cfpath.Robot"):
        cfpath.ComputedTorque([arm6])


def test_zero_gains_warn(arm6):
    with pytest.warns(UserWarning, match="kp = 0 on joint_2: no position feedback"):
        cfpath.ComputedTorque(arm6, kp=[400.0, 0.0, 400.0, 400.0, 400.0, 400.0], kv=40.0)
    with pytest.warns(UserWarning, match="kv = 0 on joint_1, joint_2"):
        cfpath.PDGravity(arm6, kp=100.0, kv=0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cfpath.ComputedTorque(arm6)  # the defaults do not warn


def test_obstacle_constructors_refuse_strings_huge_values_and_far_centres():
    for kwargs, field in [
        ({"center": ["1", "2", "3"], "radius": 0.1}, "center"),
        ({"center": [2e3, 0.0, 0.0], "radius": 0.1}, "1000 m"),
        ({"center": [0.0, 0.0, 0.0], "radius": 5e3}, "radius"),
        ({"center": [0.0, 0.0, 0.0], "radius": "0.1"}, "radius"),
        ({"center": [0.0, 0.0, 1j], "radius": 0.1}, "center"),
    ]:
        with pytest.raises(cfpath.InvalidArgument, match=field):
            cfpath.Sphere(**kwargs)
    with pytest.raises(cfpath.InvalidArgument, match="box.size"):
        cfpath.Box([0.0, 0.0, 0.0], [1.0, 1.0, 1e4])


def test_plan_refuses_wrong_types_and_steps_below_a_microsecond(arm6):
    goal = [1.2, 0.4, 1.9, 0, 0.5, 0]
    with pytest.raises(cfpath.ArgumentTypeError, match="scene must be a cfpath.Scene"):
        cfpath.plan(arm6, [cfpath.Sphere([0.35, 0.25, 0.4], 0.05)], arm6.home, goal, 10.0, 0.05)
    with pytest.raises(cfpath.ArgumentTypeError, match="robot must be a cfpath.Robot"):
        cfpath.plan("arm6", cfpath.Scene(), arm6.home, goal, 10.0, 0.05)
    with pytest.raises(cfpath.InvalidArgument, match="period"):
        cfpath.plan(arm6, cfpath.Scene(), arm6.home, goal, 10.0, 0.05, amplitude=0.1, period=5e-324)
    with pytest.raises(cfpath.InvalidArgument, match="goal"):
        cfpath.plan(arm6, cfpath.Scene(), arm6.home, {}, 10.0, 0.05)
    with pytest.raises(cfpath.InvalidArgument, match="bump_kind"):  # a CfpathError: the CLI says it in one line
        cfpath.plan(arm6, cfpath.Scene(), arm6.home, goal, 10.0, 0.05, bump_kind="square")

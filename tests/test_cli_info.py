"""What a newcomer sees from ``cfpath info`` and from robot errors, in-process (``cli.main``)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import cfpath
from cfpath import cli
from cfpath.io.scenario import parse_scenario
from cfpath.model import robot_names

from .test_urdf_validation import ARM, BASE, INERTIAL, urdf

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run_cli(capsys, *args: str) -> tuple[int, list[str], str]:
    code = cli.main(list(args))
    captured = capsys.readouterr()
    return code, captured.err.strip().splitlines(), captured.out


def test_info_list_names_every_robot(capsys):
    code, err, out = run_cli(capsys, "info", "--list")
    assert code == 0 and err == []
    listed = [line.split()[0] for line in out.strip().splitlines()[:-1]]
    assert listed == list(robot_names()) and {"arm6", "ur5", "panda", "z1", "kinova", "tiago"} <= set(listed)
    assert "Universal Robots UR5, 6 joints" in out and "joints joints" not in out
    assert out.strip().splitlines()[-1].startswith("or a path to a URDF file")


def _rows(out: str) -> dict[str, list[str]]:
    lines = out.splitlines()
    header = next(k for k, line in enumerate(lines) if line.startswith("#  joint"))
    rows = {}
    for line in lines[header + 1:]:
        if not line[:1].isdigit():
            break
        cells = [c.strip() for c in line.split("  ") if c.strip()]
        rows[cells[1]] = cells
    return rows


def test_info_gives_units_limits_and_not_given(tmp_path, capsys):
    """A prismatic joint speaks m, m/s and N; a limit the URDF leaves out reads "not given", not inf."""
    path = urdf(tmp_path, kind="prismatic", lower="-0.2", effort="")
    with pytest.warns(UserWarning):
        robot = cfpath.load_robot(path)
    assert math.isinf(robot.effort_limit[0])
    code, err, out = run_cli(capsys, "info", path)
    assert code == 0
    assert len(err) == 1 and "warning" in err[0] and "j1" in err[0]  # the missing limit, in one line
    rows = _rows(out)
    assert rows["j1"] == ["1", "j1", "prismatic", "-0.2 m", "1 m", "0 m", "1 m/s", "not given", "1.000 kg"]
    assert rows["j2"] == ["2", "j2", "revolute", "-1 rad", "1 rad", "0 rad", "2 rad/s", "5 N·m", "0.500 kg"]
    assert "tool frame 'l2'" in out
    # base–l2 is the only pair that is neither adjacent nor fixed together, and it never touches
    assert "self-collision: 1 link pair checked (sampled" in out
    assert re.search(r"\binf\b", out) is None


def test_info_reach_and_a_goal_ready_to_paste(capsys):
    code, _, out = run_cli(capsys, "info", "ur5")
    assert code == 0
    rows = _rows(out)
    assert list(rows) == list(cfpath.load_robot("ur5").joint_names)
    assert rows["elbow_joint"][:6] == ["3", "elbow_joint", "revolute", "-3.1416 rad", "3.1416 rad", "1.5708 rad"]
    assert rows["elbow_joint"][6:8] == ["3.15 rad/s", "150 N·m"]  # ur5.urdf: velocity="3.15" effort="150.0"
    assert "self-collision: 16 link pairs checked (from the SRDF ur5.srdf" in out
    assert "reach: the tool frame gets at most 0.950 m from the origin of joint 'shoulder_pan_joint'" in out
    lines = out.splitlines()
    k = lines.index("  [goal]")
    toml = "\n".join(line.strip() for line in lines[k:k + 3])
    import tomllib

    goal = tomllib.loads(toml)["goal"]
    scenario = parse_scenario({"robot": "ur5", "start": "home", "goal": goal, "duration": 4.0, "clearance": 0.02})
    robot = cfpath.load_robot("ur5")
    np.testing.assert_allclose(scenario.goal, robot.tool_pose(robot.home), atol=1e-4)


NO_GEOMETRY = """<robot name="bare">
  <link name="base"/>
  <link name="l1">{inertial}</link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="1" effort="10"/></joint>
</robot>"""


@pytest.mark.parametrize("kind", ["none at all", "none on the moving links"])
def test_a_robot_without_collision_geometry_is_one_line_from_every_command(tmp_path, capsys, kind):
    path = tmp_path / "bare.urdf"
    if kind == "none at all":
        path.write_text(NO_GEOMETRY.format(inertial=INERTIAL.format(mass=1, ixx=0.01)))
        expected = "bare.urdf: no link has collision geometry (moving links: l1)"
    else:
        text = ARM.replace("{l2}", "").replace('<collision><origin xyz="{xyz}"/><geometry>{shape}</geometry></collision>',
                                               "")
        fields = {"base": BASE, "inertial": INERTIAL.format(mass=1, ixx=0.01), "visual": "", "kind": "revolute",
                  "inertial2": INERTIAL.format(mass=1, ixx=0.01), "lower": "-1", "velocity": "1",
                  "effort": 'effort="10"', "mimic": ""}
        path.write_text(text.format(**fields))
        expected = "bare.urdf: no moving link has collision geometry (moving links: l1, l2)"
    code, err, out = run_cli(capsys, "info", str(path))
    assert code == 2 and out == ""
    assert len(err) == 1 and err[0].startswith(f"cfpath: error: {expected}"), err
    scenario = tmp_path / "bare.toml"
    nq = 1 if kind == "none at all" else 2
    scenario.write_text(f'robot = "bare.urdf"\nstart = {[0.0] * nq}\ngoal = {[0.5] * nq}\nduration = 2.0\n'
                        "clearance = 0.01\n")
    code, err, _ = run_cli(capsys, "plan", str(scenario), "--out", str(tmp_path / "out"), "--quiet")
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith(f"cfpath: error: {scenario}: robot: {expected}")
    assert "visual_as_collision" in err[0] and not (tmp_path / "out").exists()


def test_joint_errors_name_the_joint_with_its_unit(tmp_path, capsys):
    text = (EXAMPLES / "paper_optimised.toml").read_text()
    start = next(line for line in text.splitlines() if line.startswith("start"))
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(start, "start = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]"))
    code, err, _ = run_cli(capsys, "plan", str(path), "--out", str(tmp_path / "out"), "--quiet")
    assert code == 2
    expected = (f"cfpath: error: {path}: start: joint 'joint_3' (3rd of 6) = 0 rad is outside the joint limits "
                "[1.0472, 2.70526] rad")
    assert err == [expected]


def test_robot_error_is_exported():
    assert cfpath.RobotError is cfpath.errors.RobotError and issubclass(cfpath.RobotError, ValueError)
    assert "RobotError" in cfpath.__all__ and "ToolGoal" in cfpath.__all__

"""cfpath.save: the files of a run from Python, CSV at the chosen rate, the same numbers as the rollout."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import cfpath


@pytest.fixture(scope="module")
def run(arm6):
    scene = cfpath.Scene([cfpath.Sphere([0.35, 0.25, 0.40], 0.05, name="ball")])
    plan = cfpath.plan(arm6, scene, arm6.home, [1.2, 0.4, 1.9, 0.0, 0.5, 0.0], duration=10.0, clearance=0.05)
    return plan, cfpath.simulate(plan, cfpath.ComputedTorque(arm6))


def rows(path):
    with open(path) as f:
        table = list(csv.reader(f))
    return table[0], np.array(table[1:], dtype=float)


def test_save_writes_the_csv_at_the_rate_asked_with_the_rollouts_numbers(run, tmp_path):
    plan, rollout = run
    written = cfpath.save(plan, rollout, tmp_path / "a" / "run", figures=False, html=False, csv_rate=20)
    out = tmp_path / "a" / "run"
    assert set(written) == {"trajectory.csv", "rollout.csv", "report.json"} and sorted(p.name for p in out.iterdir()) == [
        "report.json", "rollout.csv", "trajectory.csv"]
    header, table = rows(out / "rollout.csv")
    assert table.shape[0] == 201  # 10 s at 20 Hz, both ends
    np.testing.assert_allclose(table[:, 0], rollout.t[::50], atol=1e-12)
    j = header.index("tau_joint_2")
    np.testing.assert_allclose(table[:, j], rollout.tau[::50, 1], rtol=1e-10)
    _, traj = rows(out / "trajectory.csv")
    q, _, _ = plan.trajectory(traj[:, 0])
    np.testing.assert_allclose(traj[:, 1:7], q, atol=1e-10)
    report = json.loads((out / "report.json").read_text())
    assert report["rollout"]["metrics"]["energy"] == pytest.approx(rollout.metrics.energy)
    _, every = rows(cfpath.save(plan, rollout, tmp_path / "all", figures=False, html=False, csv_rate=None)["rollout.csv"])
    assert every.shape[0] == len(rollout.t)


def test_save_of_a_plan_alone_and_its_refusals(run, tmp_path):
    plan, rollout = run
    written = cfpath.save(plan, None, tmp_path, figures=False, html=True)
    assert set(written) == {"trajectory.csv", "report.json", "scene.html"}
    assert "rollout" not in json.loads((tmp_path / "report.json").read_text())
    with pytest.raises(cfpath.InvalidArgument, match="above the control rate"):
        cfpath.save(plan, rollout, tmp_path, figures=False, html=False, csv_rate=5000)
    with pytest.raises(cfpath.InvalidArgument, match="csv_rate must be a real number"):
        cfpath.save(plan, rollout, tmp_path, figures=False, html=False, csv_rate="100")
    with pytest.raises(cfpath.ArgumentTypeError, match="rollout must be a cfpath.Rollout"):
        cfpath.save(plan, rollout.metrics, tmp_path)


def test_csv_tables_carry_the_tool_position_and_each_obstacles_distance(arm6, run, tmp_path):
    """Checked independently: the tool position from the DH product of Table 1, the distance by plain Coal queries."""
    from cfpath.model.dh import dh_forward

    from .independent import dense_distances

    plan, rollout = run
    cfpath.save(plan, rollout, tmp_path / "run", figures=False, html=False, csv_rate=10)
    for name, q_of in (("trajectory.csv", lambda h, t: t[:, [h.index(f"q_{n}") for n in arm6.joint_names]]),
                       ("rollout.csv", lambda h, t: t[:, [h.index(f"q_{n}") for n in arm6.joint_names]])):
        header, table = rows(tmp_path / "run" / name)
        q = q_of(header, table)
        tool = table[:, [header.index(f"tool_{axis}") for axis in "xyz"]]
        for k in range(0, len(q), 17):
            np.testing.assert_allclose(tool[k], dh_forward(q[k])[:3, 3], atol=1e-9)
        np.testing.assert_allclose(table[:, header.index("d_ball")], dense_distances(arm6, plan.scene, q)[:, 0],
                                   atol=1e-6)

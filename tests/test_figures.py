"""Figures: every function returns a real, non-trivial figure; the standard sets are written as PNG files."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import matplotlib.image as mpimg
import numpy as np
import pytest
from matplotlib.figure import Figure

import cfpath
from cfpath import figures
from cfpath.figures.power import _cumulative

from .conftest import window_plan

ARM6_GOAL = np.array([1.2, 0.4, 1.9, 0.0, 0.5, 0.0])


class FakeRollout(NamedTuple):
    """Stands in for cfpath.Rollout: the attributes the figures read."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    q_des: np.ndarray
    qd_des: np.ndarray


def fake_rollout(robot: cfpath.Robot, trajectory: cfpath.Trajectory, dt: float = 0.01) -> FakeRollout:
    """The planned trajectory with a small smooth tracking error and the inverse-dynamics torques."""
    t, q, qd, qdd = trajectory.sample(dt)
    error = 1e-3 * np.sin(3.0 * t)[:, None] * np.linspace(1.0, 2.0, robot.nq)
    tau = np.array([robot.inverse_dynamics(*row) for row in zip(q + error, qd, qdd)])
    return FakeRollout(t, q + error, qd, qdd, tau, q, qd)


make_plan = window_plan


@pytest.fixture(scope="module")
def mesh_file() -> Path:
    share = cfpath.model.example_robot_data_share()
    return share / "example-robot-data" / "robots" / "ur_description" / "meshes" / "ur5" / "collision" / "wrist3.stl"


@pytest.fixture(scope="module")
def arm6_plan(arm6):
    """The brief's plan: one sphere, the Table 1 arm from home to the test goal, one avoidance window."""
    scene = cfpath.Scene([cfpath.Sphere([0.35, 0.1, 0.45], 0.05)])
    return make_plan(arm6, scene, ARM6_GOAL, np.array([0.0, -0.12, 0.1, 0.0, 0.0, 0.0]), "optimised")


@pytest.fixture(scope="module")
def arm6_fixed(arm6):
    scene = cfpath.Scene([cfpath.Sphere([0.35, 0.1, 0.45], 0.05)])
    return make_plan(arm6, scene, ARM6_GOAL, np.array([0.0, -0.3, 0.25, 0.0, 0.0, 0.0]), "fixed")


@pytest.fixture(scope="module")
def every_obstacle_plan(arm6, mesh_file):
    """Fig. 12: heterogeneous obstacles, every kind cfpath knows."""
    scene = cfpath.Scene(
        [
            cfpath.Sphere([0.35, 0.1, 0.45], 0.05, name="ball"),
            cfpath.Box([0.2, -0.25, 0.2], [0.1, 0.1, 0.2], rpy=[0.0, 0.0, 0.3]),
            cfpath.Cylinder([0.0, 0.35, 0.3], 0.04, 0.2),
            cfpath.Capsule([0.45, -0.1, 0.2], 0.03, 0.15, rpy=[1.0, 0.0, 0.0]),
            cfpath.Mesh(mesh_file, center=[-0.2, 0.2, 0.3]),
        ]
    )
    return make_plan(arm6, scene, ARM6_GOAL, np.array([0.0, -0.12, 0.1, 0.0, 0.0, 0.0]), "optimised")


@pytest.fixture(scope="module")
def ur5_plan(ur5):
    goal = ur5.home + np.array([1.2, 0.4, -0.5, 0.3, 0.5, 0.0])
    nominal = cfpath.Trajectory.quintic(ur5.home, goal, 5.0)
    mid = ur5.tool_position(nominal(2.5)[0])
    scene = cfpath.Scene([cfpath.Sphere(mid + np.array([0.0, 0.0, 0.15]), 0.05)])
    return make_plan(ur5, scene, goal, None, "fixed")


def assert_real_png(path: Path, min_side: int = 250) -> None:
    """A decodable PNG of reasonable size whose pixels are far from uniform."""
    assert path.is_file() and path.suffix == ".png"
    assert path.stat().st_size > 20_000, f"{path.name} is only {path.stat().st_size} bytes"
    image = mpimg.imread(path)
    assert image.ndim == 3 and min(image.shape[:2]) >= min_side, image.shape
    rgb = image[..., :3]
    assert rgb.std() > 0.05, f"{path.name} is nearly uniform"
    packed = (rgb.reshape(-1, 3) * 255).astype(np.uint32) @ np.array([1 << 16, 1 << 8, 1], dtype=np.uint32)
    colours = np.unique(packed).size
    assert colours > 100, f"{path.name} has only {colours} distinct colours"


def save(fig: Figure, tmp_path: Path, name: str) -> Path:
    assert isinstance(fig, Figure)
    path = tmp_path / f"{name}.png"
    fig.savefig(path, dpi=80)
    return path


def all_labels(fig: Figure) -> str:
    parts = []
    for ax in fig.axes:
        parts += [ax.get_xlabel(), ax.get_ylabel(), ax.get_title()]
        if hasattr(ax, "get_zlabel"):
            parts.append(ax.get_zlabel())
    parts += [t.get_text() for legend in fig.legends for t in legend.get_texts()]
    parts += [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
    return " | ".join(parts)


# -- single figures --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "quantity, unit", [("position", "[rad]"), ("velocity", "[rad/s]"), ("acceleration", "[rad/s²]")]
)
def test_joint_figure(arm6_plan, tmp_path, quantity, unit):
    rollout = fake_rollout(arm6_plan.robot, arm6_plan.trajectory)
    fig = figures.joint_figure(arm6_plan, quantity, rollout)
    labels = all_labels(fig)
    assert unit in labels and "time [s]" in labels
    assert "nominal" in labels and "collision-free" in labels and "simulated" in labels and "avoidance window" in labels
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == arm6_plan.robot.nq  # one subplot per joint
    assert_real_png(save(fig, tmp_path, quantity))


def test_joint_figure_without_rollout_and_bad_quantity(arm6_plan, tmp_path):
    assert_real_png(save(figures.joint_figure(arm6_plan, "velocity"), tmp_path, "velocity"))
    with pytest.raises(ValueError, match="quantity"):
        figures.joint_figure(arm6_plan, "jerk")  # type: ignore[arg-type]


def _dashed_levels(ax) -> set[float]:
    return {round(float(line.get_ydata()[0]), 9) for line in ax.get_lines()
            if line.get_linestyle() == "--" and len(set(np.asarray(line.get_ydata(), float))) == 1}


def _limit_within_reach(values: list[np.ndarray], limit: float, zoom_out: float, floor: float) -> bool:
    lo, hi = min(float(v.min()) for v in values), max(float(v.max()) for v in values)
    span = max(hi - lo, floor)
    return lo - (zoom_out - 1.0) * span <= limit <= hi + (zoom_out - 1.0) * span


def test_torque_figure_draws_effort_limits(arm6_plan, tmp_path):
    """Effort limits are stated in every title, and dashed at exactly ±limit where the curves come within reach."""
    rollout = fake_rollout(arm6_plan.robot, arm6_plan.trajectory)
    fig = figures.torque_figure(arm6_plan, rollout)
    assert "[N·m]" in all_labels(fig)
    limits = arm6_plan.robot.effort_limit
    lines_seen = 0
    for j, ax in enumerate(fig.axes[: arm6_plan.robot.nq]):
        assert f"±{limits[j]:.3g} N·m" in ax.get_title()
        peak = float(np.max(np.abs(rollout.tau[:, j])))
        assert f"{100 * peak / limits[j]:.2g}"[:2] in ax.get_title()
        for limit in (limits[j], -limits[j]):
            drawn = round(limit, 9) in _dashed_levels(ax)
            # the nominal curve and the scale floor only widen the span: within reach of the rollout means drawn
            if _limit_within_reach([rollout.tau[:, j]], limit, 4.0, 1e-4):
                assert drawn, (j, limit)
            lines_seen += drawn
    assert lines_seen >= 1 and "effort limit" in all_labels(fig)  # arm6 joint 2 uses a third of its limit
    assert_real_png(save(fig, tmp_path, "torque"))
    # Without a rollout: the inverse dynamics of the plan.
    assert_real_png(save(figures.torque_figure(arm6_plan), tmp_path, "torque_id"))


def test_power_figure(arm6_plan, tmp_path):
    rollout = fake_rollout(arm6_plan.robot, arm6_plan.trajectory)
    fig = figures.power_figure(arm6_plan, rollout)
    labels = all_labels(fig)
    assert "[W]" in labels and "[J]" in labels and "total" in labels
    assert_real_png(save(fig, tmp_path, "power"))
    assert_real_png(save(figures.power_figure(arm6_plan, regenerative=True), tmp_path, "power_net"))


def test_cumulative_energy_is_the_integral_of_power():
    t = np.linspace(0.0, 3.0, 301)
    power = np.column_stack([np.full_like(t, 2.0), -np.full_like(t, 1.0), np.sin(t)])
    consumed = _cumulative(t, power, regenerative=False)[-1]
    net = _cumulative(t, power, regenerative=True)[-1]
    np.testing.assert_allclose(consumed[:2], [6.0, 3.0])
    np.testing.assert_allclose(net[:2], [6.0, -3.0])
    np.testing.assert_allclose(net[2], 1.0 - np.cos(3.0), rtol=1e-4)


def test_tracking_figure(arm6_plan, tmp_path):
    rollout = fake_rollout(arm6_plan.robot, arm6_plan.trajectory)
    fig = figures.tracking_figure(arm6_plan, rollout)
    assert "[rad]" in all_labels(fig) and "[rad/s]" in all_labels(fig)
    assert_real_png(save(fig, tmp_path, "tracking"))


def test_path_figure_marks_closest_approach(arm6_plan, tmp_path):
    rollout = fake_rollout(arm6_plan.robot, arm6_plan.trajectory)
    fig = figures.path_figure(arm6_plan, rollout)
    labels = all_labels(fig)
    for text in ("x [m]", "y [m]", "z [m]", "nominal", "collision-free", "simulated", "closest approach", "obstacles"):
        assert text in labels, text
    assert_real_png(save(fig, tmp_path, "path"))


def test_path_figure_every_obstacle_kind(every_obstacle_plan, tmp_path):
    fig = figures.path_figure(every_obstacle_plan)
    ax = fig.axes[0]
    texts = {t.get_text().strip() for t in ax.texts}
    assert set(every_obstacle_plan.scene.names) <= texts
    assert_real_png(save(fig, tmp_path, "path_all"))


def test_path_figure_empty_scene(arm6, tmp_path):
    plan = make_plan(arm6, cfpath.Scene(), ARM6_GOAL, None, "fixed")
    assert_real_png(save(figures.path_figure(plan), tmp_path, "path_empty"))


def test_ur5_figures(ur5_plan, tmp_path):
    rollout = fake_rollout(ur5_plan.robot, ur5_plan.trajectory, dt=0.02)
    assert_real_png(save(figures.path_figure(ur5_plan, rollout), tmp_path, "ur5_path"))
    fig = figures.torque_figure(ur5_plan, rollout)
    assert all(name in all_labels(fig) for name in ur5_plan.robot.joint_names)
    assert_real_png(save(fig, tmp_path, "ur5_torque"))


# -- comparisons -----------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["path", "position", "velocity", "acceleration", "torque", "power", "energy"])
def test_compare_figure(arm6_plan, arm6_fixed, tmp_path, kind):
    runs = {
        "fixed": (arm6_fixed, fake_rollout(arm6_fixed.robot, arm6_fixed.trajectory, dt=0.02)),
        "optimised": (arm6_plan, None),
    }
    fig = figures.compare_figure(runs, kind)
    titles = " ".join(ax.get_title() for ax in fig.axes)
    assert "fixed" in titles and "optimised" in titles
    assert_real_png(save(fig, tmp_path, f"compare_{kind}"))


def test_compare_figure_shares_scales(arm6_plan, arm6_fixed):
    runs = {"fixed": (arm6_fixed, None), "optimised": (arm6_plan, None)}
    fig = figures.compare_figure(runs, "torque")
    nq = arm6_plan.robot.nq
    axes = np.array(fig.axes).reshape(nq, 2)
    for left, right in axes:
        assert left.get_ylim() == right.get_ylim()
    fig = figures.compare_figure(runs, "energy")
    assert fig.axes[0].get_ylim() == fig.axes[1].get_ylim()


def test_compare_figure_rejects_bad_input(arm6_plan):
    with pytest.raises(ValueError, match="kind"):
        figures.compare_figure({"a": (arm6_plan, None)}, "colour")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="at least one"):
        figures.compare_figure({}, "torque")


# -- saving and hygiene ----------------------------------------------------------------------------------------------


def test_save_figures_writes_the_standard_set(arm6_plan, tmp_path):
    rollout = fake_rollout(arm6_plan.robot, arm6_plan.trajectory)
    written = figures.save_figures(arm6_plan, rollout, tmp_path / "out", dpi=70, prefix="opt_")
    assert set(written) == {"path", "position", "velocity", "acceleration", "torque", "power", "clearance", "tracking"}
    for name, path in written.items():
        assert path == tmp_path / "out" / f"opt_{name}.png"
        assert_real_png(path)
    without = figures.save_figures(arm6_plan, None, tmp_path / "plan_only", dpi=60)
    assert set(without) == {"path", "position", "velocity", "acceleration", "torque", "power", "clearance"}


def test_save_comparison(arm6_plan, arm6_fixed, tmp_path):
    runs = {"fixed": (arm6_fixed, None), "optimised": (arm6_plan, None)}
    written = figures.save_comparison(runs, tmp_path, kinds=("path", "energy"), dpi=60)
    assert set(written) == {"path", "energy"}
    for path in written.values():
        assert path.name.startswith("compare_")
        assert_real_png(path)


def test_rollout_is_validated(arm6_plan):
    good = fake_rollout(arm6_plan.robot, arm6_plan.trajectory, dt=0.05)

    class Partial(NamedTuple):
        t: np.ndarray
        q: np.ndarray

    with pytest.raises(TypeError, match="tau"):
        figures.torque_figure(arm6_plan, Partial(good.t, good.q))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"rollout\.tau must have shape"):
        figures.power_figure(arm6_plan, good._replace(tau=good.tau[:, :3]))


def test_no_pyplot_no_output(arm6_plan, tmp_path, capsys):
    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    figures.save_figures(arm6_plan, None, tmp_path, dpi=50)
    assert plt.get_fignums() == before  # figures never go through pyplot (no windows, no leaks)
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""

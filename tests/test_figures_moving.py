"""Figures, CSV tables and the report with a moving obstacle: every distance at time t is to the obstacle where it
is at time t (checked against plain Coal with the sphere at c + v t), never to the obstacle at t = 0."""

from __future__ import annotations

import dataclasses

import coal
import numpy as np
import pinocchio as pin
import pytest

import cfpath
from cfpath import figures
from cfpath.cli.demo import MOVING_SCENARIO, frozen
from cfpath.figures.common import _closest_approach
from cfpath.figures.path import _path_data
from cfpath.figures.workspace import split_obstacles, workspace
from cfpath.io.report import trajectory_table
from cfpath.io.scenario import parse_scenario

CENTRE = np.array([0.3945, -0.2301, 0.5154])
VELOCITY = np.array([0.0, 0.2, 0.0])
RADIUS = 0.05


def sphere_scene(centre: np.ndarray, velocity: np.ndarray) -> cfpath.Scene:
    return cfpath.Scene([cfpath.Sphere(centre, RADIUS, name="ball", motion=cfpath.Linear(velocity=velocity))])


def coal_distance(robot: cfpath.Robot, q: np.ndarray, centre: np.ndarray) -> float:
    """Plain Coal: the smallest signed distance of every robot collision geometry to the sphere at ``centre``."""
    model, gmodel = robot.model, robot.collision_model
    data, gdata = model.createData(), pin.GeometryData(gmodel)
    pin.updateGeometryPlacements(model, data, gmodel, gdata, q)
    sphere, pose = coal.Sphere(RADIUS), coal.Transform3s(np.eye(3), centre)
    best = np.inf
    for k, go in enumerate(gmodel.geometryObjects):
        M = gdata.oMg[k]
        d = coal.distance(go.geometry, coal.Transform3s(M.rotation, M.translation), sphere, pose,
                          coal.DistanceRequest(), coal.DistanceResult())
        best = min(best, d)
    return best


@pytest.fixture(scope="module")
def crossing(arm6):
    """The moving demo's static plan (made against the sphere frozen at t = 0) given the true moving scene, with
    the sphere lifted 0.15 m so that it passes close to the arm without touching it."""
    scenario = parse_scenario(MOVING_SCENARIO)
    centre = CENTRE + np.array([0.0, 0.0, 0.15])
    truth = sphere_scene(centre, VELOCITY)
    p = cfpath.plan(arm6, frozen(truth), **scenario.plan_arguments(arm6))
    return dataclasses.replace(p, scene=truth), centre


def test_planned_clearance_is_to_the_sphere_where_it_is_at_each_time(crossing, arm6):
    plan, centre = crossing
    t = np.array([0.0, 1.0, 2.0, 2.5, 3.1, 4.0, 5.0])
    curve = figures.clearance.planned_clearance(plan, t)[:, 0]
    q = plan.trajectory(t)[0]
    moving = np.array([coal_distance(arm6, q[k], centre + VELOCITY * t[k]) for k in range(len(t))])
    frozen_0 = np.array([coal_distance(arm6, q[k], centre) for k in range(len(t))])
    np.testing.assert_allclose(curve, moving, atol=1e-9)
    assert np.max(np.abs(curve - frozen_0)) > 0.1  # the t = 0 pose would be far off
    nominal = figures.clearance.planned_clearance(plan, t, nominal=True)[:, 0]
    qn = plan.nominal(t)[0]
    np.testing.assert_allclose(nominal, [coal_distance(arm6, qn[k], centre + VELOCITY * t[k]) for k in range(len(t))],
                               atol=1e-9)


def test_closest_approach_matches_a_dense_brute_force_search(crossing, arm6):
    plan, centre = crossing
    approach = _closest_approach(plan)
    assert approach is not None and approach.along_motion
    t = np.linspace(0.0, plan.duration, 4001)
    q = plan.trajectory(t)[0]
    d = np.array([coal_distance(arm6, q[k], centre + VELOCITY * t[k]) for k in range(len(t))])
    k = int(np.argmin(d))
    assert 0.0 < d[k] < 0.15  # a near miss, and far from where the sphere is at t = 0
    assert approach.t == pytest.approx(t[k], abs=2.0 * (t[1] - t[0]))
    assert approach.distance.distance <= d[k] + 1e-9
    assert approach.distance.distance == pytest.approx(d[k], abs=1e-5)
    assert coal_distance(arm6, plan.trajectory(plan.min_clearance_time)[0], centre) > d[k] + 0.1
    # the witness point on the obstacle lies on the sphere where it is at that time
    assert np.linalg.norm(approach.distance.obstacle_point - (centre + VELOCITY * approach.t)) == \
        pytest.approx(RADIUS, abs=1e-6)


def test_trajectory_csv_distances_are_at_the_sample_times(crossing, arm6):
    plan, centre = crossing
    header, rows = trajectory_table(plan, 0.5)
    t, d = rows[:, header.index("t")], rows[:, header.index("d_ball")]
    q = rows[:, [header.index(f"q_{n}") for n in arm6.joint_names]]
    np.testing.assert_allclose(d, [coal_distance(arm6, q[k], centre + VELOCITY * t[k]) for k in range(len(t))],
                               atol=1e-9)


def test_path_figure_draws_the_moving_sphere_at_the_closest_approach(crossing):
    plan, _ = crossing
    data = _path_data(plan, None)
    approach = _closest_approach(plan)
    assert data.moving_at == pytest.approx(approach.t)
    (_, drawn, _), = data.obstacles
    np.testing.assert_allclose(drawn.placement().translation,
                               cfpath.geometry.moving.placement_at(plan.scene.obstacles[0], approach.t).translation)
    assert len(data.tracks) == 1 and data.tracks[0].shape[1] == 3
    labels = [h.get_label() for h in figures.path._legend_handles(data)]
    assert any("moving" in label for label in labels)
    fig = figures.path_figure(plan)
    assert f"t = {approach.t:.2f} s, obstacles moving" in fig.get_suptitle()


def test_clearance_figure_says_the_frozen_plan_certificate_does_not_hold(arm6):
    """The demo's own case: the sphere crosses the planned path; the plan was certified against it frozen at t = 0."""
    scenario = parse_scenario(MOVING_SCENARIO)
    truth = scenario.scene()
    p = cfpath.plan(arm6, frozen(truth), **scenario.plan_arguments(arm6))
    plan = dataclasses.replace(p, scene=truth)
    fig = figures.clearance_figure(plan)
    title = fig.axes[0].get_title()
    t = np.linspace(0.0, plan.duration, 600)
    q = plan.trajectory(t)[0]
    truth_min = min(coal_distance(arm6, q[k], CENTRE + VELOCITY * t[k]) for k in range(len(t)))
    assert truth_min < 0.0 < plan.min_clearance  # the sphere hits the arm; the t = 0 pose is far
    assert f"planned min {truth_min:.4g} m" in title
    assert "does not hold" in title


def test_an_obstacle_that_moves_into_the_workspace_is_drawn(arm6, crossing):
    plan, _ = crossing
    far_start = np.array([0.4, -30.0, 0.6])
    scene = sphere_scene(far_start, np.array([0.0, 6.0, 0.0]))  # reaches y = 0 at t = 5 s
    near, far = split_obstacles(dataclasses.replace(plan, scene=scene), workspace(arm6))
    assert [name for name, _ in near] == ["ball"] and not far
    still = cfpath.Scene([cfpath.Sphere(far_start, RADIUS, name="ball")])
    near, far = split_obstacles(dataclasses.replace(plan, scene=still), workspace(arm6))
    assert not near and [name for name, _ in far] == ["ball"]


def test_report_gives_the_closest_approach_along_the_motion(crossing, arm6):
    from cfpath.io.report import plan_report

    plan, centre = crossing
    moving = plan_report(plan)["along_motion"]
    t = moving["closest_approach_time_s"]
    assert moving["obstacles"] == ["ball"] and moving["closest_approach_obstacle"] == "ball"
    assert moving["closest_approach_m"] == pytest.approx(
        coal_distance(arm6, plan.trajectory(t)[0], centre + VELOCITY * t), abs=1e-9)
    assert moving["certificate_refuted"] == (moving["closest_approach_m"] < plan.min_clearance)
    still = dataclasses.replace(plan, scene=cfpath.Scene([cfpath.Sphere(centre, RADIUS, name="ball")]))
    assert plan_report(still)["along_motion"] is None


def test_report_of_a_moving_plan_does_not_import_the_plotting_stack():
    """report.json's closest approach along the motion comes from cfpath.planning.approach, not from the figures
    package: writing a report (``cfpath plan --no-figures``, sweep workers) must not pay matplotlib's import."""
    import subprocess
    import sys

    code = (
        "import sys, cfpath\n"
        "from cfpath.io.report import plan_report\n"
        "r = cfpath.load_robot('arm6')\n"
        "s = cfpath.Scene([cfpath.Sphere([0.3, 0.2, 0.9], 0.04, motion=cfpath.Linear(velocity=[0.02, 0.0, 0.0]))])\n"
        "p = cfpath.plan(r, s, r.home, [1.2, 0.4, 1.9, 0.0, 0.5, 0.0], 8.0, 0.02)\n"
        "assert plan_report(p)['along_motion'] is not None\n"
        "print('matplotlib' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", out.stderr

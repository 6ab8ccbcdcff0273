"""Issue 16 through plan(): acceleration and jerk limits, duration="min-time"/"min-energy", non-stop vias, retiming.

Checked against independent math: dense samples of the trajectory with finite-difference jerks, torques from plain
Pinocchio RNEA, energies integrated on dense samples of each scaled trajectory, distances from plain Coal
(tests/independent.py), and the closed-form peaks of the quintic (|P''| = 10/√3, |P'''| = 60).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pinocchio as pin
import pytest

import cfpath
from cfpath.io.scenario import parse_scenario
from cfpath.trajectory.timing import scaled

from .independent import dense_distances

GOAL = np.array([1.2, 0.4, 1.9, 0.0, 0.5, 0.0])
SPHERE = cfpath.Sphere([0.35, 0.25, 0.40], 0.05)


def dense(traj, n: int = 20001):
    """``t, q, qd, qdd, jerk`` on ``n`` samples; the jerk by central differences of the accelerations."""
    t = np.linspace(0.0, traj.duration, n)
    q, qd, qdd = traj(t)
    h = 1e-5 * traj.duration
    jerk = (traj(np.clip(t + h, 0, traj.duration))[2] - traj(np.clip(t - h, 0, traj.duration))[2]) / (2 * h)
    return t, q, qd, qdd, jerk


def torques(robot, q, qd, qdd) -> np.ndarray:
    model, data = robot.model, robot.model.createData()
    return np.array([pin.rnea(model, data, a, b, c) for a, b, c in zip(q, qd, qdd)])


def energy_of(robot, traj, n: int = 801) -> float:
    t = np.linspace(0.0, traj.duration, n)
    q, qd, qdd = traj(t)
    return float(np.trapezoid((np.abs(torques(robot, q, qd, qdd) * qd)).sum(axis=1), t))


# -- limits on the robot --------------------------------------------------------------------------------------------


def test_arm6_has_documented_motion_limits_and_others_the_defaults(arm6, ur5):
    from cfpath.model.dh import ARM6_ACCELERATION, ARM6_JERK

    np.testing.assert_array_equal(arm6.acceleration_limit, ARM6_ACCELERATION)
    np.testing.assert_array_equal(arm6.jerk_limit, ARM6_JERK)
    assert arm6.motion_limits_given == (True, True)
    assert arm6.with_payload(1.0).motion_limits_given == (True, True)  # derived robots keep them
    np.testing.assert_array_equal(ur5.acceleration_limit, 5.0)
    np.testing.assert_array_equal(ur5.jerk_limit, 50.0)
    assert ur5.motion_limits_given == (False, False)
    r = ur5.with_limits(acceleration={"elbow_joint": 2.0}, jerk=[30.0] * 6)
    assert r.motion_limits_given == (True, True)
    assert r.acceleration_limit[ur5.joint_names.index("elbow_joint")] == 2.0
    np.testing.assert_array_equal(r.jerk_limit, 30.0)
    with pytest.raises(ValueError, match="acceleration"):
        ur5.with_limits(acceleration=-1.0)
    # the derivation of cfpath.model.dh: half the effort left after gravity over the largest diagonal inertia, capped
    # at 50
    rng = np.random.default_rng(3)
    qs = rng.uniform(arm6.lower, arm6.upper, size=(2000, 6))
    d = np.array([np.diag(arm6.mass_matrix(q)) for q in qs]).max(axis=0)
    g = np.array([np.abs(arm6.gravity(q)) for q in qs]).max(axis=0)
    assert np.all(ARM6_ACCELERATION <= np.minimum(0.5 * (arm6.effort_limit - g) / d, 50.0) + 1e-9)


def test_acceleration_limit_is_checked_with_context(ur5):
    start, goal = ur5.home, ur5.home + np.array([0.6, 0, 0, 0, 0, 0])
    peak = 0.6 * 10.0 / math.sqrt(3.0) / 2.0**2  # the quintic's analytic peak acceleration in 2 s
    robot = ur5.with_limits(acceleration=0.5 * peak)
    with pytest.raises(cfpath.PlanningError, match="acceleration limit of joint 'shoulder_pan_joint' \\(1st of 6\\)") as info:
        cfpath.plan(robot, cfpath.Scene([]), start, goal, 2.0, 0.02)
    assert info.value.constraint == "acceleration_limit"
    assert 0.5 * peak - 1e-9 <= info.value.amount <= 0.5 * peak * 1.01
    assert ur5.joint_names[0] in str(info.value)
    cfpath.plan(ur5, cfpath.Scene([]), start, goal, 2.0, 0.02)  # within the generic default ...
    cfpath.plan(ur5.with_limits(acceleration=1.01 * peak), cfpath.Scene([]), start, goal, 2.0, 0.02)  # ... a given one


def test_jerk_limit_applies_to_c2_trajectories_only(arm6):
    start = arm6.home
    jerk_peak = 60.0 * 1.2 / 3.0**3  # joint 0 moves 1.2 rad in 3 s: |q'''| peaks at 60 Δ / T³
    robot = arm6.with_limits(jerk=0.5 * jerk_peak)
    with pytest.raises(cfpath.PlanningError) as info:
        cfpath.plan(robot, cfpath.Scene([]), start, GOAL, 3.0, 0.05)
    assert info.value.constraint == "jerk_limit" and info.value.amount >= 0.5 * jerk_peak - 1e-9
    # a cosine window (fixed mode) makes the jerk unbounded: no jerk limit, its jumps count as accelerations
    scene = cfpath.Scene([SPHERE])
    amp = np.array([0.0, 0.4, 0.25, 0.0, 0.0, 0.0]) * (GOAL - start)  # the demo's paper_fixed window
    p = cfpath.plan(arm6.with_limits(jerk=1e-3), scene, start, GOAL, 10.0, 0.0, amplitude=amp, period=6.0)
    assert p.windows and p.windows[0].bump == "cosine"
    jump = p.windows[0].acceleration_jump.max()
    with pytest.raises(cfpath.PlanningError, match="cosine windows' edges") as info:
        cfpath.plan(arm6.with_limits(acceleration=0.9 * jump), scene, start, GOAL, 10.0, 0.0, amplitude=amp,
                    period=6.0)
    assert info.value.constraint == "acceleration_limit"


def test_generic_default_limits_are_enforced_like_given_ones(ur5, monkeypatch):
    """UR5 has only the generic defaults (5 rad/s², 50 rad/s³): they are enforced like given limits, so a plan above
    them is refused with the same context as a velocity limit (which joint, by how much, the limit), computed from
    the quintic's analytic peaks (10/√3 Δ/T² and 60 Δ/T³). With ``ENFORCE_DEFAULTS`` off they are reported instead:
    one MotionLimitWarning per robot and limit kind (not one per plan of a loop), the numbers as its attributes;
    given limits (with_limits, a scenario's [limits]) are enforced either way."""
    import cfpath.trajectory.limit_check as limit_check
    from cfpath.trajectory.limit_check import MotionLimitWarning, motion_limit_check

    start, goal = ur5.home, ur5.home + np.array([1.2, 0.0, 0.0, 0.0, 0.0, 0.0])
    acc, jerk = 1.2 * 10.0 / math.sqrt(3.0), 1.2 * 60.0  # in 1 s
    with pytest.raises(cfpath.PlanningError, match=r"acceleration limit of joint 'shoulder_pan_joint' \(1st of 6\) "
                       r"by up to 1\.928 rad/s² \(limit 5 rad/s², peak up to 6\.928 rad/s²\)") as info:
        cfpath.plan(ur5, cfpath.Scene([]), start, goal, 1.0, 0.02)
    assert info.value.constraint == "acceleration_limit" and info.value.amount == pytest.approx(acc - 5.0, rel=1e-6)
    with pytest.raises(cfpath.PlanningError, match="jerk limit") as info:  # a given acceleration limit it keeps,
        cfpath.plan(ur5.with_limits(acceleration=7.0), cfpath.Scene([]), start, goal, 1.0, 0.02)  # the default jerk
    assert info.value.constraint == "jerk_limit" and info.value.amount == pytest.approx(jerk - 50.0, rel=1e-6)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # within the defaults: no warning, no error
        p = cfpath.plan(ur5, cfpath.Scene([]), start, goal, 2.0, 0.02)  # 1.73 rad/s², 9 rad/s³
    assert p.limit_check.enforced == (True, True) and not p.limit_check.exceeded()

    monkeypatch.setattr(limit_check, "ENFORCE_DEFAULTS", False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")  # Python's default action: once per call site and message
        plans = [cfpath.plan(ur5, cfpath.Scene([]), start, goal, T, 0.02) for T in (1.0, 0.95)]  # one call site
    assert [w.category for w in caught] == [MotionLimitWarning, MotionLimitWarning]  # not four
    first = {w.message.kind: w.message for w in caught}  # type: ignore[union-attr]
    assert first["acceleration"].peak == pytest.approx(acc, rel=1e-6) and first["acceleration"].limit == 5.0
    assert first["jerk"].peak == pytest.approx(jerk, rel=1e-6) and first["jerk"].joint == "shoulder_pan_joint"
    assert all("robot.with_limits" in str(w.message) and "ur5" in str(w.message) for w in caught)
    check = motion_limit_check(ur5, plans[0].trajectory)
    assert check.enforced == (False, False)
    assert acc <= check.acceleration_peak[0] <= acc * (1 + 1e-9) and np.all(check.acceleration_peak[1:] == 0.0)
    assert check.jerk_peak is not None and jerk <= check.jerk_peak[0] <= jerk * (1 + 1e-9)
    _, _, _, qdd, q3 = dense(plans[0].trajectory)
    assert np.all(np.abs(qdd).max(axis=0) <= check.acceleration_peak + 1e-9)
    assert np.all(np.abs(q3).max(axis=0) <= check.jerk_peak * (1 + 1e-4))
    assert [(k, j) for k, j, _, _ in check.exceeded()] == [("acceleration", 0), ("jerk", 0)]
    report = check.as_dict(ur5.joint_names)
    assert report["acceleration"]["exceeded"] == ["shoulder_pan_joint"] and not report["jerk"]["enforced"]
    # given limits are enforced: robot.with_limits, and a scenario's [limits] (the other one, a default, warns)
    for robot, given, default in ((ur5.with_limits(acceleration=5.0), "acceleration", "jerk"),
                                  (parse_scenario({"robot": "ur5", "start": list(start), "goal": list(goal),
                                                   "duration": 1.0, "clearance": 0.02, "limits": {"jerk": 50.0}}
                                                  ).load_robot(), "jerk", "acceleration")):
        with pytest.raises(cfpath.PlanningError) as info, pytest.warns(MotionLimitWarning, match=default) as caught:
            cfpath.plan(robot, cfpath.Scene([]), start, goal, 1.0, 0.02)
        assert info.value.constraint == f"{given}_limit"
        assert not any(f"{given} " in str(w.message) for w in caught)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # given limits that hold, or a plan below the defaults: no warning
        cfpath.plan(ur5.with_limits(acceleration=7.0, jerk=73.0), cfpath.Scene([]), start, goal, 1.0, 0.02)
        cfpath.plan(ur5, cfpath.Scene([]), start, goal, 2.0, 0.02)
    monkeypatch.undo()
    # a cosine window: the jerk is unbounded, not reported; its acceleration jumps count as accelerations
    arm = cfpath.load_robot("arm6")
    amp = np.array([0.0, 0.4, 0.25, 0.0, 0.0, 0.0]) * (GOAL - arm.home)
    fixed = cfpath.plan(arm, cfpath.Scene([SPHERE]), arm.home, GOAL, 10.0, 0.0, amplitude=amp, period=6.0)
    check = motion_limit_check(arm, fixed.trajectory)
    assert check.jerk_peak is None and check.enforced == (True, True)
    assert np.all(check.acceleration_peak >= fixed.windows[0].acceleration_jump / 2.0)


# -- min-time ---------------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def fast(arm6):
    robot = arm6.with_limits(acceleration=3.0, jerk=40.0)
    return robot, cfpath.plan(robot, cfpath.Scene([SPHERE]), arm6.home, GOAL, "min-time", 0.05, bump_kind="smooth",
                              effort_margin=0.1)


def test_min_time_keeps_every_limit_at_dense_samples(fast):
    robot, p = fast
    assert p.limiting is not None and p.limiting[0] in ("velocity", "acceleration", "jerk", "effort")
    assert p.limiting[1] in robot.joint_names
    assert p.duration < 0.5 * p.reference_duration
    _, q, qd, qdd, jerk = dense(p.trajectory)
    assert np.all(np.abs(qd) <= robot.velocity_limit * (1 + 1e-9))
    assert np.all(np.abs(qdd) <= robot.acceleration_limit * (1 + 1e-9))
    assert np.all(np.abs(jerk) <= robot.jerk_limit * (1 + 1e-4))
    tau = torques(robot, q[::10], qd[::10], qdd[::10])
    assert np.all(np.abs(tau) <= 0.9 * robot.effort_limit * (1 + 1e-3))
    assert np.all(q <= robot.upper + 1e-9) and np.all(q >= robot.lower - 1e-9)


@pytest.mark.parametrize(("limits", "margin", "expected", "bump"), [
    ({"acceleration": 3.0, "jerk": 40.0}, 0.1, "acceleration", "smooth"),
    ({"jerk": 5.0}, 0.0, "jerk", "smooth"),
    ({}, 0.0, "velocity", "smooth"),
    ({"acceleration": 100.0, "jerk": 1e4, "velocity": 20.0}, 0.5, "effort", "smooth"),
    ({"acceleration": 100.0, "jerk": 1e4, "velocity": 20.0}, 0.5, "effort", "cosine"),  # torque jumps at the edges
])
def test_min_time_is_tight(arm6, limits, margin, expected, bump):
    """Whichever limit binds, the same path 3 % faster exceeds it at the reported joint."""
    robot = arm6.with_limits(**limits)
    p = cfpath.plan(robot, cfpath.Scene([SPHERE]), arm6.home, GOAL, "min-time", 0.05, bump_kind=bump,
                    effort_margin=margin)
    limit, joint = p.limiting
    assert limit == expected
    j = robot.joint_names.index(joint)
    for factor, faster in ((1.0, False), (0.97, True)):
        _, q, qd, qdd, jerk = dense(scaled(p.trajectory, factor * p.duration))
        if limit == "effort":
            peak = np.abs(torques(robot, q[::5], qd[::5], qdd[::5])[:, j]).max()
            # torques are sampled (refined near their peaks), not bounded between samples: 1e-5 relative
            bound = (1.0 - margin) * robot.effort_limit[j] * (1.0 + (1e-5 if not faster else 0.0))
        else:
            values = {"velocity": qd, "acceleration": qdd, "jerk": jerk}[limit]
            peak, bound = np.abs(values[:, j]).max(), getattr(robot, f"{limit}_limit")[j]
        assert (peak > bound) == faster, (factor, peak, bound)


def test_min_time_is_recertified(fast):
    robot, p = fast
    assert p.min_clearance >= p.clearance
    assert p.certificate is not None
    t = np.linspace(0.0, p.duration, 1501)
    d = dense_distances(robot, p.scene, p.trajectory(t)[0])
    assert p.min_clearance <= d.min() + 1e-9
    # the same configurations as a plan at the reference duration
    ref = cfpath.plan(robot, p.scene, p.start, p.goal, p.reference_duration, 0.05, bump_kind="smooth")
    s = np.linspace(0.0, 1.0, 301)
    np.testing.assert_allclose(p.trajectory(s * p.duration)[0], ref.trajectory(s * ref.duration)[0], atol=1e-12)


def test_min_time_certificate_carries_over_exactly_for_still_obstacles(fast):
    """Still obstacles: the reference plan's certificate is kept (same configurations); a fresh certificate of the
    scaled trajectory proves the same clearance within the certificate tolerance, and never more than the dense
    minimum."""
    robot, p = fast
    ref = cfpath.plan(robot, p.scene, p.start, p.goal, p.reference_duration, 0.05, bump_kind="smooth")
    c = p.duration / ref.duration
    assert p.min_clearance == ref.min_clearance
    assert p.min_clearance_time == pytest.approx(ref.min_clearance_time * c, rel=1e-12)
    assert p.obstacle_clearance == ref.obstacle_clearance
    checker = p.scene.checker(robot)
    checker.reset()
    fresh = cfpath.certify(checker, p.trajectory, tolerance=2.5e-4)
    assert abs(fresh.lower_bound - p.min_clearance) <= 2.5e-4 + 1e-3  # both within their tolerances of the minimum
    d = dense_distances(robot, p.scene, p.trajectory(np.linspace(0.0, p.duration, 1501))[0])
    assert max(fresh.lower_bound, p.min_clearance) <= d.min() + 1e-9


def drifting_ball(arm6):
    """A ball that sits on the nominal path early and drifts away at 4 cm/s, its velocity, the scene, and the plan
    around it at the reference duration of the min-time plan among still obstacles (which clears it)."""
    nominal = cfpath.Trajectory.quintic(arm6.home, GOAL, 1.0)
    mid = arm6.tool_position(nominal(0.5)[0])
    v = np.array([0.0, 0.0, 0.04])
    scene = cfpath.Scene([cfpath.Sphere(mid, 0.05, name="ball", motion=cfpath.Linear(velocity=v))])
    free = cfpath.plan(arm6, cfpath.Scene([SPHERE]), arm6.home, GOAL, "min-time", 0.02)
    ref = cfpath.plan(arm6, scene, arm6.home, GOAL, free.reference_duration, 0.02)
    assert ref.min_clearance >= 0.02
    return mid, v, scene, ref


def test_min_time_with_moving_obstacles_is_certified_anew(arm6):
    """A ball that sits on the path early and drifts away: at the reference duration the arm reaches it long after
    it left, in the shortest duration it would hit it; the scaled trajectory is certified at its own times."""
    mid, v, scene, _ = drifting_ball(arm6)
    with pytest.raises(cfpath.PlanningError, match="re-certified") as info:
        cfpath.plan(arm6, scene, arm6.home, GOAL, "min-time", 0.02)
    assert info.value.constraint == "clearance"
    # far enough to stay clear at any timing: certified anew at the scaled trajectory's times, below the dense minimum
    far = cfpath.Scene([cfpath.Sphere(mid + [0.0, 0.0, 0.25], 0.05, name="ball", motion=cfpath.Linear(velocity=v))])
    p = cfpath.plan(arm6, far, arm6.home, GOAL, "min-time", 0.02)
    t = np.linspace(0.0, p.duration, 1501)
    from .test_moving import dense_moving

    d = dense_moving(arm6, far, p.trajectory, t)
    assert 0.02 <= p.min_clearance <= d.min() + 1e-9
    assert p.min_clearance_time <= p.duration


def test_retimed_refuses_moving_obstacles(arm6):
    """The same drifting ball: the plan at the reference duration clears it; its path re-timed by TOPP-RA (faster)
    reaches the ball while it is still there (checked densely, independently), so Plan.retimed() refuses."""
    from cfpath.trajectory.retime import retime
    from cfpath.trajectory.timing import JointLimits

    from .test_moving import dense_moving

    _, _, scene, ref = drifting_ball(arm6)
    limits = JointLimits(arm6.velocity_limit, arm6.acceleration_limit, arm6.jerk_limit, arm6.effort_limit)
    fast_ref = retime(arm6, ref.trajectory, limits)
    assert fast_ref.duration < ref.duration
    assert dense_moving(arm6, scene, fast_ref, np.linspace(0.0, fast_ref.duration, 4001)).min() < 0.02
    with pytest.raises(cfpath.InvalidArgument, match=r"moving obstacles \(ball\)"):
        ref.retimed()


def test_min_time_longer_than_a_deadline_is_refused(fast):
    robot, p = fast
    with pytest.raises(cfpath.PlanningError, match="max_duration"):
        cfpath.plan(robot, p.scene, p.start, p.goal, "min-time", 0.05, bump_kind="smooth", effort_margin=0.1,
                    max_duration=0.9 * p.duration)
    with pytest.raises(ValueError, match="max_duration"):
        cfpath.plan(robot, p.scene, p.start, p.goal, "min-energy", 0.05)
    with pytest.raises(ValueError, match="min-time"):
        cfpath.plan(robot, p.scene, p.start, p.goal, "fastest", 0.05)
    with pytest.raises(ValueError, match="max_duration"):
        cfpath.plan(robot, p.scene, p.start, p.goal, 5.0, 0.05, max_duration=6.0)


# -- min-energy --------------------------------------------------------------------------------------------------------


def test_min_energy_is_the_argmin_over_a_fine_grid(ur5):
    """A UR5 move whose energy has an interior minimum in T (near 1.4 s, above the shortest duration once the
    limits are raised): plan's T against 120 independently integrated T."""
    robot = ur5.with_limits(velocity=10.0, acceleration=100.0, jerk=1e4)
    rng = np.random.default_rng(1)
    lo, hi = np.maximum(ur5.lower, -3), np.minimum(ur5.upper, 3)
    for _ in range(4):
        rng.uniform(0.2, 0.8, 6), rng.uniform(0.2, 0.8, 6)
    a, b = lo + (hi - lo) * rng.uniform(0.2, 0.8, 6), lo + (hi - lo) * rng.uniform(0.2, 0.8, 6)
    p = cfpath.plan(robot, cfpath.Scene([]), a, b, "min-energy", 0.0, max_duration=6.0)
    t_min = cfpath.plan(robot, cfpath.Scene([]), a, b, "min-time", 0.0).duration
    curve = p.energy_curve
    assert curve is not None and curve.chosen == p.duration
    assert curve.durations[0] == pytest.approx(t_min) and curve.durations[-1] == pytest.approx(6.0)
    grid = np.linspace(t_min, 6.0, 120)
    E = np.array([energy_of(robot, scaled(p.trajectory, T)) for T in grid])
    i = int(np.argmin(E))
    assert 0 < i < len(grid) - 1, "the test needs an interior minimum"
    assert abs(p.duration - grid[i]) <= grid[1] - grid[0]
    assert energy_of(robot, p.trajectory) <= E[i] + 1e-3 * E[i]
    assert p.limiting == ("energy", None)


# -- non-stop vias, retiming, scenarios ------------------------------------------------------------------------------


def test_nonstop_vias_through_plan_are_c2_and_pass_the_vias(arm6):
    via = np.array([[0.6, 0.5, 1.9, 0.0, 0.3, 0.0]])
    p = cfpath.plan(arm6, cfpath.Scene([SPHERE]), arm6.home, GOAL, 10.0, 0.05, via=via, stop=False,
                    bump_kind="smooth")
    assert not p.trajectory.stops
    t_via = p.trajectory.times[1]
    np.testing.assert_allclose(p.nominal(t_via)[0], via[0], atol=1e-12)
    if not any(w.t_start <= t_via <= w.t_end for w in p.windows):
        np.testing.assert_allclose(p.trajectory(t_via)[0], via[0], atol=1e-12)
    assert np.abs(p.nominal(t_via)[1]).max() > 0.01  # it keeps moving through the via
    t = np.linspace(0.001, 9.999, 4001)
    h = 1e-6
    _, qd, qdd = p.trajectory(t)
    np.testing.assert_allclose(qd, (p.trajectory(t + h)[0] - p.trajectory(t - h)[0]) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(qdd, (p.trajectory(t + h)[1] - p.trajectory(t - h)[1]) / (2 * h), atol=1e-5)
    assert np.abs(np.diff(qdd, axis=0)).max() < 1e-2  # no acceleration jumps anywhere (C²)
    assert p.min_clearance >= 0.05
    stopped = cfpath.plan(arm6, cfpath.Scene([SPHERE]), arm6.home, GOAL, 10.0, 0.05, via=via)
    assert stopped.trajectory.stops  # the default is unchanged


def test_retimed_keeps_the_path_and_its_clearance(arm6):
    p = cfpath.plan(arm6, cfpath.Scene([SPHERE]), arm6.home, GOAL, 10.0, 0.05)
    r = p.retimed()
    assert r.duration < p.duration
    t = np.linspace(0.0, r.duration, 801)
    theta = r.trajectory.times_on_path(t)
    assert np.all(np.diff(theta) >= -1e-12)
    np.testing.assert_allclose(r.trajectory(t)[0], p.trajectory(theta)[0], atol=1e-6)
    d = dense_distances(arm6, p.scene, r.trajectory(t)[0])
    assert d.min() >= p.min_clearance - 1e-6
    rollout = cfpath.simulate(r, cfpath.ComputedTorque(arm6), dt=2e-3)
    assert rollout.metrics.min_clearance is not None


def test_scenario_duration_modes_and_limits():
    base = {"robot": "arm6", "start": "home", "goal": list(GOAL), "clearance": 0.05,
            "obstacles": [{"type": "sphere", "center": [0.35, 0.25, 0.40], "radius": 0.05}]}
    sc = parse_scenario({**base, "duration": "min-energy", "max_duration": 8.0, "limits": {"acceleration": 4.0}})
    robot = sc.load_robot()
    np.testing.assert_array_equal(robot.acceleration_limit, 4.0)
    args = sc.plan_arguments(robot)
    assert args["duration"] == "min-energy" and args["max_duration"] == 8.0
    for bad, field in (({"duration": "min-energy"}, "max_duration"), ({"duration": "soon"}, "duration"),
                       ({"duration": 5.0, "limits": {"snap": 1.0}}, "limits"),
                       ({"duration": 5.0, "limits": {"jerk": -1.0}}, "limits.jerk"),
                       ({"duration": "min-time", "period": 2.0}, "period"),
                       ({"duration": 5.0, "stop": "no"}, "stop"),
                       ({"duration": 5.0, "max_duration": 6.0}, "max_duration")):
        with pytest.raises(cfpath.ScenarioError) as info:
            parse_scenario({**base, **bad})
        assert info.value.field.startswith(field)


def test_cli_plan_reports_what_set_the_duration(tmp_path, monkeypatch, capsys):
    import json

    from cfpath import cli

    monkeypatch.chdir(tmp_path)
    (tmp_path / "fast.toml").write_text(
        'robot = "arm6"\nstart = "home"\ngoal = [1.2, 0.4, 1.9, 0.0, 0.5, 0.0]\nduration = "min-energy"\n'
        'max_duration = 4.0\nclearance = 0.05\n\n[limits]\nacceleration = 3.0\n\n'
        '[[obstacles]]\ntype = "sphere"\ncenter = [0.35, 0.25, 0.40]\nradius = 0.05\n')
    code = cli.main(["plan", "fast.toml", "--out", "out", "--no-html", "--csv-rate", "0"])
    out = capsys.readouterr().out
    assert code == 0
    report = json.loads((tmp_path / "out" / "report.json").read_text())["plan"]
    assert report["duration_s"] <= 4.0 and report["duration_set_by"]["limit"] in ("energy", "deadline")
    assert len(report["energy_curve"]["energy_J"]) == len(report["energy_curve"]["duration_s"]) > 10
    assert "T set by" in out and "acceleration jumps are checked against the acceleration limit" in out
    assert (tmp_path / "out" / "energy_vs_duration.png").stat().st_size > 10_000


def test_min_time_honours_t0_and_refuses_a_moving_start_state(arm6):
    """duration="min-time" with t0: the ball is far at t = 0 and on the path at t0 + T/2. The plan from t0 must see
    it there (before the fix t0 was ignored and the plan of t0 = 0 came back, which hits the ball)."""
    from .test_moving import dense_moving

    nominal = cfpath.Trajectory.quintic(arm6.home, GOAL, 1.0)
    mid = arm6.tool_position(nominal(0.5)[0])
    v = np.array([0.0, 0.0, -0.04])
    lift = 0.25
    scene = cfpath.Scene([cfpath.Sphere(mid + [0.0, 0.0, lift], 0.05, name="ball", motion=cfpath.Linear(velocity=v))])
    early = cfpath.plan(arm6, scene, arm6.home, GOAL, "min-time", 0.02)
    t0 = lift / 0.04 - 0.5 * early.duration  # the ball is at mid when the early plan is half-way
    shifted = scene.shifted(t0)
    t = np.linspace(0.0, early.duration, 1501)
    assert dense_moving(arm6, shifted, early.trajectory, t).min() < 0.02  # the t0 = 0 plan would hit it
    try:
        late = cfpath.plan(arm6, scene, arm6.home, GOAL, "min-time", 0.02, t0=t0)
    except cfpath.PlanningError:
        pass  # refusing is honest too
    else:
        t = np.linspace(0.0, late.duration, 1501)
        assert 0.02 <= late.min_clearance <= dense_moving(arm6, shifted, late.trajectory, t).min() + 1e-9
    with pytest.raises(cfpath.InvalidArgument, match="start_state"):
        zero = np.zeros(arm6.nq)
        cfpath.plan(arm6, scene, None, GOAL, "min-time", 0.02, start_state=(arm6.home, zero, zero))


def test_plan_limit_check_bounds_the_finite_difference_acceleration(ur5):
    """plan.limit_check: the reported acceleration peak is an upper bound of the trajectory's acceleration (central
    differences of positions on a dense grid) and not vacuous; the UR5's generic defaults are enforced."""
    goal = np.array([1.0, -1.2, 1.4, -1.5, -1.2, 0.6])
    p = cfpath.plan(ur5, cfpath.Scene([]), ur5.home, goal, 3.0, 0.02)
    check = p.limit_check
    t = np.linspace(0.0, p.duration, 30001)
    q = np.array([p.trajectory(ti)[0] for ti in t[::10]])
    h = t[10] - t[0]
    qdd = (q[2:] - 2 * q[1:-1] + q[:-2]) / h**2
    fd = np.abs(qdd).max(axis=0)
    assert np.all(check.acceleration_peak >= fd - 1e-6)
    assert np.all(check.acceleration_peak <= 1.05 * fd + 1e-6)
    assert check.enforced == (True, True)
    from cfpath.io.report import plan_report

    limits = plan_report(p)["motion_limits"]
    assert limits["acceleration"]["enforced"] is True
    assert limits["acceleration"]["peak"][ur5.joint_names[0]] == pytest.approx(check.acceleration_peak[0])

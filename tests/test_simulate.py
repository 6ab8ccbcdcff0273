"""Closed-loop simulation against independent physics: closed-form error dynamics, energy conservation and the
work–energy theorem, momentum balance for the base reaction, static weight, saturation bookkeeping."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import cfpath
from cfpath.control import ComputedTorque, Controller, PDGravity
from cfpath.control import law as control_law
from cfpath.control.simulate import Rollout, SimulationDiverged, simulate
from cfpath.io.compare import COLUMNS, Comparison, compare

MOVE = np.array([1.0, 0.5, -0.5, 1.0, 0.8, 1.0])  # [rad], inside arm6's limits from home


@pytest.fixture(scope="module")
def move(arm6) -> cfpath.Trajectory:
    return cfpath.Trajectory.quintic(arm6.home, arm6.home + MOVE, 2.0)


@pytest.fixture(scope="module")
def scene() -> cfpath.Scene:
    return cfpath.Scene(
        [cfpath.Sphere([0.25, 0.25, 0.45], 0.05, name="ball"), cfpath.Box([0.0, -0.4, 0.2], [0.1, 0.1, 0.1])]
    )


def make_plan(robot, trajectory, scene, mode="fixed"):
    return cfpath.Plan(
        robot=robot,
        scene=scene,
        trajectory=trajectory,
        nominal=trajectory.nominal(),
        clearance=0.05,
        mode=mode,
        min_clearance=0.01,
        min_clearance_time=0.0,
    )


def zero_gravity(robot: cfpath.Robot) -> cfpath.Robot:
    return robot.with_gravity((0.0, 0.0, 0.0))


class ZeroTorque(Controller):
    def _torque(self, q, qd, q_des, qd_des, qdd_des):
        return np.zeros(self.robot.nq)


# -- tracking ----------------------------------------------------------------------------------------------------


def test_exact_model_tracks_a_full_plan_to_1e6_rad(arm6, move, scene):
    rollout = simulate(make_plan(arm6, move, scene), ComputedTorque(arm6), hold="continuous")
    assert rollout.metrics.tracking_error_max < 1e-6
    assert rollout.metrics.tool_error_max < 1e-6
    assert rollout.t[-1] == pytest.approx(move.duration)


def test_zero_order_hold_error_is_first_order_in_dt(arm6, move):
    """Holding τ over a step while D, C, G move costs an O(dt) error: it halves when dt halves."""
    ctc = ComputedTorque(arm6)
    coarse = simulate(move, ctc, dt=1e-3).metrics.tracking_error_max
    fine = simulate(move, ctc, dt=5e-4).metrics.tracking_error_max
    assert coarse < 1e-3
    assert 1.8 < coarse / fine < 2.2


def test_initial_offset_decays_as_the_critically_damped_closed_form(arm6, move):
    """Exact model: ë + 2ω ė + ω² e = 0, so e(t) = e0 (1 + ωt) e^(−ωt) for ė(0) = 0, on every joint."""
    omega = 15.0
    offset = np.array([0.02, -0.01, 0.015, 0.03, -0.02, 0.01])
    rollout = simulate(move, ComputedTorque.from_natural_frequency(arm6, omega), q0_offset=offset, hold="continuous")
    t = rollout.t[:, None]
    expected = -offset * (1.0 + omega * t) * np.exp(-omega * t)
    np.testing.assert_allclose(rollout.tracking_error, expected, atol=1e-8)


@pytest.mark.parametrize(
    "mismatch",
    [
        pytest.param(lambda r: (r.with_payload(0.5), r.with_payload(0.6)), id="payload-20%-heavier"),
        pytest.param(lambda r: (r, r.with_mass_scale(1.2)), id="links-20%-heavier"),
    ],
)
def test_mismatch_ctc_stays_bounded_and_beats_pd_gravity(arm6, move, mismatch):
    """'Same gains' = the same nominal poles (ω_n = 20 rad/s, ζ = 1): PD's gains are scaled by the model inertia."""
    model, plant = mismatch(arm6)
    ctc = simulate(move, ComputedTorque.from_natural_frequency(model, 20.0), plant, duration=3.0)
    pd = simulate(move, PDGravity.from_natural_frequency(model, 20.0), plant, duration=3.0)
    assert np.isfinite(ctc.q).all()
    assert ctc.metrics.tracking_error_max < 0.05
    assert not ctc.metrics.saturated
    assert ctc.metrics.tracking_error_rms < pd.metrics.tracking_error_rms


def test_pd_with_literally_the_ctc_numbers_is_unstable_here(arm6, move):
    """K_v = 40 N·m·s/rad on joint 6 (D66 ≈ 4e-4 kg·m²) gives K_v·dt/D66 ≈ 100 > 2: explicit control diverges."""
    assert 40.0 * 1e-3 / arm6.mass_matrix(arm6.home)[5, 5] > 2.0
    with pytest.raises(SimulationDiverged) as info:
        simulate(move, PDGravity(arm6, 400.0, 40.0), saturate=False, duration=1.0)
    assert 0.0 < info.value.time <= 1.0


def test_euler_integrator_tracks_too(arm6, move):
    rollout = simulate(move, ComputedTorque(arm6), integrator="euler")
    assert rollout.metrics.tracking_error_max < 1e-3
    assert rollout.integrator == "euler"


# -- physics of the integrator -----------------------------------------------------------------------------------


def test_rk4_conserves_kinetic_energy_with_zero_torque_and_no_gravity(arm6):
    free = zero_gravity(arm6)
    rest = cfpath.Trajectory.quintic(arm6.home, arm6.home, 1.0)
    qd0 = np.array([1.0, -0.8, 0.6, 2.0, -1.5, 2.5])
    rollout = simulate(rest, ZeroTorque(free), qd0_offset=qd0, saturate=False)
    data = free.model.createData()
    kinetic = np.array([pin.computeKineticEnergy(free.model, data, q, v) for q, v in zip(rollout.q, rollout.qd)])
    assert np.ptp(rollout.q, axis=0).max() > 0.5, "the arm really moved"
    assert np.abs(kinetic / kinetic[0] - 1.0).max() < 1e-6
    assert rollout.metrics.energy == 0.0


def test_work_of_the_held_torques_equals_the_mechanical_energy_change(arm6, move):
    """Work–energy theorem: Σ_k τ_k·Δθ_k (exact work of a held torque) = Δ(kinetic + potential energy)."""
    rollout = simulate(move, ComputedTorque(arm6), duration=2.5)
    data = arm6.model.createData()

    def mechanical(k):
        q, v = rollout.q[k], rollout.qd[k]
        return pin.computeKineticEnergy(arm6.model, data, q, v) + pin.computePotentialEnergy(arm6.model, data, q)

    work = np.sum(rollout.tau[:-1] * np.diff(rollout.q, axis=0))
    change = mechanical(-1) - mechanical(0)
    assert abs(change) > 1.0, "the move changes the potential energy"
    assert work == pytest.approx(change, rel=1e-6)
    # the reported energy counts every joint's work as positive: at least |net work|, and ≈ ∫ Σ|τ θ̇| dt
    assert rollout.metrics.energy >= abs(work)
    total_power = np.abs(rollout.power).sum(axis=1)
    trapezoid = np.sum(0.5 * (total_power[1:] + total_power[:-1]) * np.diff(rollout.t))
    assert rollout.metrics.energy == pytest.approx(trapezoid, rel=5e-3)
    np.testing.assert_allclose(rollout.power, rollout.tau * rollout.qd)
    assert rollout.metrics.energy == pytest.approx(rollout.metrics.energy_per_joint.sum())


# -- base reaction -----------------------------------------------------------------------------------------------


def test_static_arm_pushes_on_its_base_with_its_weight(arm6):
    hold = cfpath.Trajectory.quintic(arm6.home, arm6.home, 0.2)
    rollout = simulate(hold, ComputedTorque(arm6))
    weight = 9.81 * sum(arm6.model.inertias[j].mass for j in range(1, arm6.model.njoints))
    assert np.abs(rollout.qd).max() < 1e-12
    np.testing.assert_allclose(rollout.base_wrench[:, :3], np.tile([0.0, 0.0, -weight], (len(rollout.t), 1)), atol=1e-9)
    com = pin.centerOfMass(arm6.model, arm6.model.createData(), arm6.home)
    np.testing.assert_allclose(rollout.base_wrench[0, 3:], np.cross(com, [0.0, 0.0, -weight]), atol=1e-9)
    assert rollout.metrics.base_force_peak == pytest.approx(weight)
    assert rollout.metrics.base_force_dynamic_peak < 1e-9


def test_base_reaction_balances_the_arm_momentum(arm6, move):
    """Newton–Euler on the whole arm: F_base = M (g − c̈), N_base = c × M g − dL_O/dt (arm on base)."""
    rollout = simulate(move, ComputedTorque(arm6))
    model, data = arm6.model, arm6.model.createData()
    mass = sum(model.inertias[j].mass for j in range(1, model.njoints))
    g = np.array([0.0, 0.0, -9.81])
    for k in range(0, len(rollout.t), 97):
        q, v, a = rollout.q[k], rollout.qd[k], rollout.qdd[k]
        pin.centerOfMass(model, data, q, v, a)
        c, cdd = data.com[0].copy(), data.acom[0].copy()
        dh = pin.computeCentroidalMomentumTimeVariation(model, data, q, v, a)  # about the CoM
        dL_origin = dh.angular + np.cross(c, mass * cdd)
        np.testing.assert_allclose(rollout.base_wrench[k, :3], mass * (g - cdd), atol=1e-9)
        np.testing.assert_allclose(rollout.base_wrench[k, 3:], np.cross(c, mass * g) - dL_origin, atol=1e-9)
        np.testing.assert_allclose(rollout.base_wrench_dynamic[k, :3], -mass * cdd, atol=1e-9)
    assert rollout.metrics.base_force_dynamic_peak > 0.05


def test_recorded_accelerations_reproduce_the_applied_torques(arm6, move):
    rollout = simulate(move, ComputedTorque(arm6), arm6.with_payload(0.3))
    plant = rollout.plant
    for k in range(0, len(rollout.t), 211):
        tau = plant.inverse_dynamics(rollout.q[k], rollout.qd[k], rollout.qdd[k])
        np.testing.assert_allclose(tau, rollout.tau[k], atol=1e-9)


# -- saturation ----------------------------------------------------------------------------------------------------


def test_saturation_clamps_at_the_effort_limits_and_is_flagged(arm6):
    fast = cfpath.Trajectory.quintic(arm6.home, arm6.home + MOVE, 0.25)
    rollout = simulate(fast, ComputedTorque(arm6), duration=0.5)
    limit = arm6.effort_limit
    m = rollout.metrics
    assert m.saturated and m.saturation_time is not None
    assert np.all(np.abs(rollout.tau) <= limit)
    mask = rollout.saturation
    assert mask.any()
    assert np.array_equal(np.abs(rollout.tau[mask]), np.broadcast_to(limit, mask.shape)[mask])
    assert np.all(np.abs(rollout.tau_command[mask]) > np.broadcast_to(limit, mask.shape)[mask])
    assert np.all(np.sign(rollout.tau_command[mask]) == np.sign(rollout.tau[mask]))
    np.testing.assert_array_equal(m.saturation_steps, mask.sum(axis=0))
    assert m.torque_ratio.max() == 1.0
    assert m.peak_torque_command.max() > m.peak_torque.max()
    assert m.saturation_time == rollout.t[np.flatnonzero(mask.any(axis=1))[0]]


def test_no_saturation_when_within_limits(arm6, move):
    m = simulate(move, ComputedTorque(arm6)).metrics
    assert not m.saturated and m.saturation_time is None
    assert m.saturation_steps.sum() == 0
    assert m.torque_ratio.max() < 1.0


# -- what the law is handed ----------------------------------------------------------------------------------------


class Recorder(Controller):
    """Zero torque; its bound law records what the simulator hands it: (k, x, q and qd are views of x, q, qd)."""

    def __init__(self, robot: cfpath.Robot) -> None:
        super().__init__(robot)
        self.calls: list = []

    def _torque(self, q, qd, q_des, qd_des, qdd_des):
        return np.zeros(self.robot.nq)

    def bind(self, q_des, qd_des, qdd_des):
        calls, nq = self.calls, self.robot.nq

        def law(k, x, q, qd):
            views = np.shares_memory(q, x) and np.shares_memory(qd, x)
            calls.append((k, x.copy(), views, q.copy(), qd.copy()))
            return np.zeros(nq)

        return law


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"integrator": "euler"},
        {"hold": "continuous"},
        {"q_noise": 1e-3, "qd_noise": 1e-2, "seed": 3},
        {"hold": "continuous", "q_noise": 1e-3, "qd_noise": 1e-2, "seed": 3},
    ],
    ids=["zoh", "euler", "continuous", "zoh noisy", "continuous noisy"],
)
def test_the_law_gets_the_homogeneous_measured_state(arm6, move, kwargs):
    recorder = Recorder(arm6)
    rollout = simulate(move, recorder, duration=0.05, **kwargs)
    nq, n = arm6.nq, len(rollout.t)
    continuous, noisy = kwargs.get("hold") == "continuous", "seed" in kwargs
    calls = recorder.calls[1:]  # the first is the shape probe
    assert len(calls) == (n + 3 * (n - 1) if continuous else n)
    for _k, x, views, q, qd in recorder.calls:
        assert x.shape == (2 * nq + 1,) and x[-1] == 1.0  # exactly: noise never touches the homogeneous entry
        assert views
        np.testing.assert_array_equal(q, x[:nq])
        np.testing.assert_array_equal(qd, x[nq : 2 * nq])
    at_samples = calls[::4] if continuous else calls
    assert [c[0] for c in at_samples] == [(2 if continuous else 1) * i for i in range(n)]
    measured = np.array([c[1][: 2 * nq] for c in at_samples])
    plant_state = np.hstack([rollout.q, rollout.qd])
    if noisy:
        noise = measured - plant_state
        assert 2e-4 < np.abs(noise[:, :nq]).max() < 1e-2 and 2e-3 < np.abs(noise[:, nq:]).max() < 1e-1
    else:
        np.testing.assert_array_equal(measured, plant_state)
    if continuous:  # stages at t_k + dt/2 (twice) and t_k + dt use the reference indices 2k + 1, 2k + 1, 2k + 2
        assert [c[0] for c in calls[1:4]] == [1, 1, 2]


@pytest.mark.parametrize("hold", ["zoh", "continuous"])
def test_rollout_is_the_same_with_the_feedback_table_or_the_stacked_gains(arm6, move, hold, monkeypatch):
    for controller in (ComputedTorque(arm6), PDGravity.from_natural_frequency(arm6, 10.0)):
        table = simulate(move, controller, arm6.with_payload(0.3), hold=hold, duration=0.5)
        monkeypatch.setattr(control_law, "FEEDBACK_TABLE_BUDGET", 0)
        stacked = simulate(move, controller, arm6.with_payload(0.3), hold=hold, duration=0.5)
        monkeypatch.undo()
        np.testing.assert_allclose(table.tau_command, stacked.tau_command, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(table.q, stacked.q, rtol=0.0, atol=1e-12)


# -- noise, clearance, records -------------------------------------------------------------------------------------


def test_noise_needs_a_seed_and_is_reproducible(arm6, move):
    ctc = ComputedTorque(arm6)
    with pytest.raises(ValueError, match="seed"):
        simulate(move, ctc, q_noise=1e-4)
    a = simulate(move, ctc, q_noise=1e-4, qd_noise=1e-3, seed=7)
    b = simulate(move, ctc, q_noise=1e-4, qd_noise=1e-3, seed=7)
    c = simulate(move, ctc, q_noise=1e-4, qd_noise=1e-3, seed=8)
    np.testing.assert_array_equal(a.q, b.q)
    assert not np.array_equal(a.q, c.q)
    np.testing.assert_array_equal(a.q[0], move.start)  # noise corrupts the measurement, not the plant
    assert 1e-6 < a.metrics.tracking_error_max < 1e-2


def test_executed_clearance_is_the_scene_distance_along_the_simulated_path(arm6, move, scene):
    plan = make_plan(arm6, move, scene)
    rollout = simulate(plan, ComputedTorque(arm6), arm6.with_payload(0.3))
    step = np.diff(rollout.clearance_t)
    np.testing.assert_allclose(step[:-1], 0.01, atol=1e-12)
    assert rollout.clearance_t[-1] == rollout.t[-1]
    assert rollout.obstacle_names == scene.names
    for i in range(0, len(rollout.clearance_t), 17):
        k = round(rollout.clearance_t[i] / rollout.dt)
        np.testing.assert_allclose(rollout.clearance[i], scene.distances(arm6, rollout.q[k]), atol=1e-12)
    i, o = np.unravel_index(np.argmin(rollout.clearance), rollout.clearance.shape)
    assert rollout.metrics.min_clearance == rollout.clearance[i, o]
    assert rollout.metrics.min_clearance_time == rollout.clearance_t[i]
    assert rollout.metrics.min_clearance_obstacle == scene.names[o]


def test_bare_trajectory_has_no_clearance_unless_a_scene_is_given(arm6, move, scene):
    ctc = ComputedTorque(arm6)
    bare = simulate(move, ctc)
    assert bare.metrics.min_clearance is None and bare.clearance.shape == (0, 0)
    with_scene = simulate(move, ctc, scene=scene, clearance_dt=0.1)
    assert with_scene.clearance.shape == (21, 2)
    assert math.isfinite(with_scene.metrics.min_clearance)
    assert simulate(move, ctc, scene=cfpath.Scene()).metrics.min_clearance == math.inf


def test_rollout_records_are_time_major_and_read_only(arm6, move):
    rollout = simulate(move, ComputedTorque(arm6), duration=2.5, dt=2e-3)
    n = 1251
    assert isinstance(rollout, Rollout)
    np.testing.assert_allclose(rollout.t, np.arange(n) * 2e-3)
    for name in ("q", "qd", "qdd", "tau", "tau_command", "q_des", "qd_des", "qdd_des"):
        arr = getattr(rollout, name)
        assert arr.shape == (n, 6), name
        assert not arr.flags.writeable, name
    assert rollout.base_wrench.shape == (n, 6) and rollout.tool_position.shape == (n, 3)
    np.testing.assert_allclose(rollout.q_des[-1], move.goal)  # held at rest past the end
    assert rollout.metrics.final_error < 1e-4
    with pytest.raises(ValueError):
        rollout.q[0, 0] = 1.0


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"dt": 0.0}, ValueError, "dt must be a finite number > 0"),
        ({"duration": -1.0}, ValueError, "duration must be a finite number > 0"),
        ({"q0_offset": [0.1, 0.2]}, ValueError, r"q0_offset must be a scalar or have shape \(6,\)"),
        ({"q_noise": -1.0}, ValueError, r"q_noise\[0\] = -1.0"),
        ({"integrator": "rk45"}, ValueError, "integrator must be"),
        ({"hold": "continuous", "integrator": "euler"}, ValueError, "needs the multi-stage integrator"),
        ({"scene": "ball"}, TypeError, "scene must be a cfpath.Scene"),
    ],
)
def test_bad_arguments_are_named(arm6, move, kwargs, error, match):
    with pytest.raises(error, match=match):
        simulate(move, ComputedTorque(arm6), **kwargs)


def test_plant_must_match_the_model(arm6, ur5, move):
    with pytest.raises(ValueError, match="does not match the controller's model"):
        simulate(move, ComputedTorque(arm6), ur5)
    with pytest.raises(TypeError, match="cfpath.Plan, a cfpath.Trajectory or an object with its interface"):
        simulate("plan", ComputedTorque(arm6))


# -- the paper's comparison ----------------------------------------------------------------------------------------


def test_compare_runs_every_plan_through_the_same_controller(arm6, move, scene):
    big = cfpath.Window(0.5, 1.0, np.array([0.0, -0.2, 0.3, 0.0, 0.0, 0.0]))
    small = big.with_amplitude(big.amplitude / 4)
    plans = {
        "fixed": make_plan(arm6, move.with_windows([big]), scene),
        "optimised": make_plan(arm6, move.with_windows([small]), scene, mode="optimised"),
    }
    ctc = ComputedTorque(arm6)
    result = compare(plans, ctc, dt=2e-3)
    assert isinstance(result, Comparison)
    assert result.labels == ("fixed", "optimised")
    for label, plan in plans.items():
        alone = simulate(plan, ctc, dt=2e-3)
        np.testing.assert_array_equal(result.rollouts[label].tau, alone.tau)
        assert result.table[label]["energy"] == alone.metrics.energy
        assert result.table[label]["min_clearance"] == alone.metrics.min_clearance
        assert result.table[label]["planned_min_clearance"] == plan.min_clearance
        assert set(result.table[label]) == {c.key for c in COLUMNS}
    # a smaller deviation from the same nominal move costs less: the paper's Fig. 10 vs 11
    assert result.ratio("energy", "optimised", "fixed") < 1.0
    text = result.format()
    assert "fixed" in text and "optimised/fixed" in text and "energy [J]" in text
    with pytest.raises(KeyError, match="labels: fixed, optimised"):
        result.ratio("energy", "other", "fixed")
    with pytest.raises(ValueError, match="non-empty mapping"):
        compare({}, ctc)


def test_exact_model_tracks_a_real_optimised_plan_to_1e_6(arm6):
    sphere = cfpath.Sphere([0.35, 0.25, 0.40], 0.05)
    plan = cfpath.plan(arm6, cfpath.Scene([sphere]), arm6.home, [1.2, 0.4, 1.9, 0.0, 0.5, 0.0], 10.0, 0.05)
    assert plan.windows, "the plan has an avoidance window (acceleration jumps at its edges)"
    rollout = simulate(plan, ComputedTorque(arm6), hold="continuous")
    assert rollout.metrics.tracking_error_max < 1e-6
    assert rollout.metrics.min_clearance >= 0.05 - 1e-6


def test_rollout_and_metrics_read_short_and_their_summary_tables_the_numbers(arm6, move, scene):
    rollout = simulate(make_plan(arm6, move, scene), ComputedTorque(arm6), plant=arm6.with_payload(0.3))
    m = rollout.metrics
    for text in (repr(rollout), repr(m)):
        assert len(text) < 300 and "\n" not in text and "array" not in text, text
    assert f"{m.energy:.4g} J" in repr(m)
    table = rollout.summary()
    lines = table.splitlines()
    assert "arm6+0.3kg" in lines[0] and "model 'arm6'" in lines[0]
    assert f"{m.energy:.4g} J" in table and f"{m.min_clearance:.4g} m" in table
    rows = {line.split()[0]: line.split()[1:] for line in lines if line.split() and line.split()[0] in arm6.joint_names}
    assert list(rows) == list(arm6.joint_names)  # one row per joint, in order
    for j, name in enumerate(arm6.joint_names):
        rms, peak, energy = float(rows[name][0]), float(rows[name][2]), float(rows[name][4])
        np.testing.assert_allclose([rms, peak, energy], [m.joint_error_rms[j], m.peak_torque[j], m.energy_per_joint[j]],
                                   rtol=5e-3, atol=1e-12)
    assert "joint 1" in m.summary()  # without names: numbered from 1

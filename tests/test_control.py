"""Controllers against independent math: the explicit D, C, G form, gain algebra, and the fast bound laws."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from cfpath.control import (
    DEFAULT_NATURAL_FREQUENCY,
    ComputedTorque,
    Controller,
    PDGravity,
    critically_damped_gains,
)
from cfpath.control import law as control_law

from .conftest import random_configurations


def random_states(robot, n, seed):
    rng = np.random.default_rng(seed)
    q = random_configurations(robot, n, seed)
    q_des = q + rng.normal(0.0, 0.1, q.shape)
    return q, rng.normal(0.0, 1.0, q.shape), q_des, rng.normal(0.0, 1.0, q.shape), rng.normal(0.0, 3.0, q.shape)


def test_computed_torque_equals_explicit_d_c_g_form(any_robot):
    robot = any_robot
    kp = np.linspace(50.0, 400.0, robot.nq)
    kv = np.linspace(5.0, 40.0, robot.nq)
    ctc = ComputedTorque(robot, kp, kv)
    for q, qd, q_des, qd_des, qdd_des in zip(*random_states(robot, 30, seed=2)):
        D = pin.crba(robot.model, robot.model.createData(), q)
        D = np.triu(D) + np.triu(D, 1).T  # symmetric whether or not crba filled the lower half
        C = pin.computeCoriolisMatrix(robot.model, robot.model.createData(), q, qd)
        G = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q)
        e, ed = q_des - q, qd_des - qd
        expected = D @ (qdd_des + kv * ed + kp * e) + C @ qd + G
        np.testing.assert_allclose(ctc.torque(q, qd, q_des, qd_des, qdd_des), expected, rtol=1e-9, atol=1e-9)


def test_computed_torque_on_reference_at_rest_is_gravity(arm6):
    ctc = ComputedTorque(arm6)
    q = arm6.home
    zero = np.zeros(arm6.nq)
    np.testing.assert_allclose(ctc.torque(q, zero, q, zero, zero), arm6.gravity(q), atol=1e-12)


def test_pd_gravity_equals_its_formula(arm6):
    kp = np.array([30.0, 60.0, 20.0, 2.0, 2.0, 1.0])
    kv = 0.1 * kp
    pd = PDGravity(arm6, kp, kv)
    for q, qd, q_des, qd_des, qdd_des in zip(*random_states(arm6, 20, seed=3)):
        expected = kp * (q_des - q) + kv * (qd_des - qd) + arm6.gravity(q)
        np.testing.assert_allclose(pd.torque(q, qd, q_des, qd_des, qdd_des), expected, rtol=1e-12, atol=1e-12)


CONTROLLERS = {
    "computed torque": lambda r: ComputedTorque(r, np.linspace(50.0, 400.0, r.nq), np.linspace(5.0, 40.0, r.nq)),
    "pd gravity": lambda r: PDGravity(r, np.linspace(5.0, 60.0, r.nq), np.linspace(0.5, 6.0, r.nq)),
}


def explicit_torque(controller, q, qd, q_des, qd_des, qdd_des):
    """The control law from crba, the Coriolis matrix and the gravity vector (never RNEA)."""
    model = controller.robot.model
    G = pin.computeGeneralizedGravity(model, model.createData(), q)
    e, ed = q_des - q, qd_des - qd
    if isinstance(controller, PDGravity):
        return controller.kp * e + controller.kv * ed + G
    D = pin.crba(model, model.createData(), q)
    D = np.triu(D) + np.triu(D, 1).T
    C = pin.computeCoriolisMatrix(model, model.createData(), q, qd)
    return D @ (qdd_des + controller.kv * ed + controller.kp * e) + C @ qd + G


def homogeneous(q, qd):
    """The measured state the simulator hands a bound law: x = [q; qd; 1], and its q, qd views."""
    nq = len(q)
    x = np.concatenate([q, qd, [1.0]])
    return x, x[:nq], x[nq : 2 * nq]


def uses_table(controller, q_des, qd_des, qdd_des) -> bool:
    return controller._feedback(q_des, qd_des, qdd_des)[0] is not None


@pytest.mark.parametrize("table", [True, False], ids=["table", "stacked gains"])
@pytest.mark.parametrize("make", CONTROLLERS.values(), ids=CONTROLLERS.keys())
def test_bound_law_equals_checked_torque_and_the_explicit_form(any_robot, make, table, monkeypatch):
    if not table:
        monkeypatch.setattr(control_law, "FEEDBACK_TABLE_BUDGET", 0)
    controller = make(any_robot)
    q, qd, q_des, qd_des, qdd_des = random_states(any_robot, 25, seed=4)
    assert uses_table(controller, q_des, qd_des, qdd_des) == table
    law = controller.bind(q_des, qd_des, qdd_des)
    for k in np.random.default_rng(5).permutation(len(q)):  # any sample, in any order
        tau = law(int(k), *homogeneous(q[k], qd[k]))
        checked = controller.torque(q[k], qd[k], q_des[k], qd_des[k], qdd_des[k])
        np.testing.assert_allclose(tau, checked, rtol=1e-12, atol=1e-10)
        expected = explicit_torque(controller, q[k], qd[k], q_des[k], qd_des[k], qdd_des[k])
        np.testing.assert_allclose(tau, expected, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("make", CONTROLLERS.values(), ids=CONTROLLERS.keys())
def test_table_and_stacked_gain_laws_agree_at_the_budget_edge(panda, make, monkeypatch):
    controller = make(panda)
    q, qd, *ref = random_states(panda, 40, seed=6)
    nq = panda.nq
    table_bytes = len(q) * (8 * nq * (2 * nq + 1) + 200)  # the documented size of the table
    monkeypatch.setattr(control_law, "FEEDBACK_TABLE_BUDGET", table_bytes)
    assert uses_table(controller, *ref)
    fast = controller.bind(*ref)
    monkeypatch.setattr(control_law, "FEEDBACK_TABLE_BUDGET", table_bytes - 1)
    assert not uses_table(controller, *ref)
    slow = controller.bind(*ref)
    for k in range(len(q)):
        x = homogeneous(q[k], qd[k])
        np.testing.assert_allclose(fast(k, *x), slow(k, *x), rtol=1e-13, atol=1e-12)


def test_default_budget_holds_a_10_s_continuous_hold_reference_on_7_joints(panda):
    n = 2 * 10_000 + 1  # 10 s at 1 kHz, reference at every half step
    ref = np.zeros((3, n, panda.nq))
    assert uses_table(ComputedTorque(panda), *ref)
    assert not uses_table(ComputedTorque(panda), *np.zeros((3, 4 * n, panda.nq)))


def test_default_gains_are_critically_damped_from_one_natural_frequency(arm6):
    ctc = ComputedTorque(arm6)
    w = DEFAULT_NATURAL_FREQUENCY
    np.testing.assert_allclose(ctc.kp, w**2)
    np.testing.assert_allclose(ctc.kv, 2 * w)
    np.testing.assert_allclose(ctc.natural_frequency, w)
    np.testing.assert_allclose(ctc.damping_ratio, 1.0)
    # the characteristic polynomial s² + kv s + kp has a double root at -ω_n
    roots = np.roots([1.0, ctc.kv[0], ctc.kp[0]])
    np.testing.assert_allclose(roots, [-w, -w], rtol=1e-6)


def test_one_gain_given_completes_critical_damping(arm6):
    only_kp = ComputedTorque(arm6, kp=[100, 100, 100, 25, 25, 25])
    np.testing.assert_allclose(only_kp.kv, [20, 20, 20, 10, 10, 10])
    only_kv = ComputedTorque(arm6, kv=30.0)
    np.testing.assert_allclose(only_kv.kp, 225.0)
    kp, kv = critically_damped_gains(10.0, 6, damping=0.5)
    np.testing.assert_allclose(kp, 100.0)
    np.testing.assert_allclose(kv, 10.0)
    np.testing.assert_allclose(ComputedTorque.from_natural_frequency(arm6, 5.0, 2.0).kv, 20.0)


def test_pd_gains_matched_to_inertia(arm6):
    pd = PDGravity.from_natural_frequency(arm6, 10.0)
    inertia = np.diag(arm6.mass_matrix(arm6.home))
    np.testing.assert_allclose(pd.kp, inertia * 100.0)
    np.testing.assert_allclose(pd.kv, inertia * 20.0)


def test_controller_uses_its_model_not_the_plant(arm6):
    heavy = arm6.with_payload(1.0)
    q, zero = arm6.home, np.zeros(arm6.nq)
    ctc = ComputedTorque(heavy)
    np.testing.assert_allclose(ctc.torque(q, zero, q, zero, zero), heavy.gravity(q), atol=1e-12)
    assert not np.allclose(heavy.gravity(q), arm6.gravity(q))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"kp": -1.0}, r"kp of joint joint_1 = -1.0"),
        ({"kp": [1.0, 2.0]}, r"kp must be a scalar or have shape \(6,\)"),
        ({"kp": 1.0, "kv": [1, 1, 1, 1, 1, float("nan")]}, r"kv of joint joint_6 = nan"),
        ({"kv": "fast"}, "kv must be a number"),
    ],
)
def test_bad_gains_are_named(arm6, kwargs, match):
    with pytest.raises(ValueError, match=match):
        ComputedTorque(arm6, **kwargs)


def test_bad_state_is_named(arm6):
    ctc = ComputedTorque(arm6)
    q, zero = arm6.home, np.zeros(6)
    with pytest.raises(ValueError, match=r"qd_des must have shape \(6,\)"):
        ctc.torque(q, zero, q, zero[:3], zero)
    with pytest.raises(ValueError, match=r"q of joint joint_3 is nan"):
        ctc.torque(np.where(np.arange(6) == 2, np.nan, q), zero, q, zero, zero)
    with pytest.raises(TypeError, match="cfpath.Robot"):
        ComputedTorque("arm6")


def test_custom_controller_through_the_base_class(arm6):
    class Hold(Controller):
        def _torque(self, q, qd, q_des, qd_des, qdd_des):
            return np.full(self.robot.nq, 0.5)

    law = Hold(arm6).bind(np.zeros((3, 6)), np.zeros((3, 6)), np.zeros((3, 6)))
    np.testing.assert_array_equal(law(2, *homogeneous(np.zeros(6), np.zeros(6))), 0.5)

"""Joint-space tracking controllers: computed torque (paper Eq. 15–16) and the PD + gravity baseline.

A controller maps the measured state ``(θ, θ̇)`` and the desired state ``(θ_d, θ̇_d, θ̈_d)`` to joint torques
``τ`` [N·m]. Its :attr:`Controller.robot` is its *model* of the arm; the plant it drives in :func:`cfpath.simulate`
may differ (payload, mass scale), which is how model mismatch is studied.

**Computed torque** (:class:`ComputedTorque`). With the errors ``e = θ_d − θ`` and ``ė = θ̇_d − θ̇``,

    τ = D(θ) (θ̈_d + K_v ė + K_p e) + C(θ, θ̇) θ̇ + G(θ).

The paper's Eq. 15–16 print ``θ̈ + K_v θ̇ + K_p θ̃``; the feedback must act on the *errors* (with the measured rates
instead, the law would fight any motion), so cfpath implements the standard form above. It is evaluated with one RNEA
call, ``rnea(θ, θ̇, θ̈_d + K_v ė + K_p e)``, which equals the D, C, G form exactly. On an exact model the closed loop
is the linear, decoupled error dynamics ``ë + K_v ė + K_p e = 0``; ``K_p`` [1/s²] and ``K_v`` [1/s] are therefore
gains *per unit inertia*.

**Default gains** are critically damped from one natural frequency ω_n = :data:`DEFAULT_NATURAL_FREQUENCY`
(20 rad/s): ``K_p = ω_n²`` (400 s⁻²) and ``K_v = 2 ω_n`` (40 s⁻¹), i.e. ``ë + 2ω_n ė + ω_n² e = 0`` with a double
pole at −ω_n (an error decays as ``e₀ (1 + ω_n t) e^{−ω_n t}``, no overshoot). 20 rad/s (≈ 3.2 Hz) is "small gains"
in the paper's sense and 50× below a 1 kHz control rate (ω_n·dt = 0.02), so the zero-order hold barely matters for
stability. Give only ``kp`` and ``kv`` defaults to ``2√kp`` (critical damping); give only ``kv`` and ``kp`` defaults to
``kv²/4``.

**PD + gravity** (:class:`PDGravity`), the classical baseline the paper argues against: ``τ = K_p e + K_v ė + G(θ)``.
Its gains are stiffnesses [N·m/rad] and dampings [N·m·s/rad], not per unit inertia, so "the same gains" as a
computed-torque controller means :meth:`PDGravity.from_natural_frequency`: ``K_p = diag D(θ₀) ω_n²`` and
``K_v = 2ζ diag D(θ₀) ω_n``, the same nominal poles at θ₀ if the joints were decoupled.

Gains may be scalars or per-joint vectors ``(nq,)`` (diagonal gain matrices); they must be finite and >= 0.

**Model mismatch.** Against an unmodelled load the computed-torque feedback is a stiffness ``D(θ) K_p`` [N·m/rad],
small on light distal joints: on arm6's wrist (D₅₅ ≈ 0.009 kg·m²) the default gains give ≈ 3.6 N·m/rad, so an
unmodelled 0.5 kg payload makes the wrist sag by ~0.2 rad (there is no integral action). Raise ω_n, model the
payload (``robot.with_payload``), or compare with :class:`PDGravity` to see how much worse the baseline is.

**Bound laws** (:meth:`Controller.bind`). The simulator binds a controller to the sampled reference once and then
calls ``law(k, x, q, qd)`` at every control step with the *homogeneous* measured state ``x = [θ; θ̇; 1]``
``(2 nq + 1,)`` (see :data:`ControlLaw`). Both controllers here precompute, per reference sample ``k``, the
``nq × (2 nq + 1)`` matrix ``M_k = [−K_p  −K_v  f_k]`` with the feedforward ``f_k = θ̈_d,k + K_p θ_d,k + K_v θ̇_d,k``
(computed torque) or ``f_k = K_p θ_d,k + K_v θ̇_d,k`` (PD + gravity), so that feedback plus feedforward is one
matrix-vector product ``M_k x``: computed torque is ``rnea(θ, θ̇, M_k x)``, PD + gravity ``M_k x + G(θ)``. The table
costs ``8 nq (2 nq + 1)`` bytes per sample (624 B for 6 joints, 840 B for 7) plus about 200 B of Python objects.
Above :data:`FEEDBACK_TABLE_BUDGET` (64 MiB; 10 s at 1 kHz on 7 joints with ``hold="continuous"`` needs 21 MB) the
law falls back to ``f_k − [K_p K_v 0] x``: the same torques, two more numpy operations per call.

Each controller owns a private ``pinocchio.Data``, so one controller must not be used from several threads at once.
"""

from __future__ import annotations

import warnings
from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from .._validate import per_joint, positive, real_array
from ..errors import ArgumentTypeError, InvalidArgument
from ..model import Robot

__all__ = [
    "DEFAULT_NATURAL_FREQUENCY",
    "FEEDBACK_TABLE_BUDGET",
    "ComputedTorque",
    "ControlLaw",
    "Controller",
    "PDGravity",
    "critically_damped_gains",
]

#: Natural frequency ω_n [rad/s] of the default computed-torque gains (K_p = ω_n², K_v = 2ω_n).
DEFAULT_NATURAL_FREQUENCY = 20.0

#: Largest per-reference feedback table [bytes] a bound law of :class:`ComputedTorque` or :class:`PDGravity` builds:
#: ``n_ref · (8 nq (2 nq + 1) + 200)`` (the matrices ``M_k`` and the Python objects that index them). Above it the law
#: uses the stacked gains instead (same torques, ~0.4 µs more per call).
FEEDBACK_TABLE_BUDGET = 64 * 2**20

#: Python objects per reference sample of the feedback table [bytes]: a view of ``M_k`` and its bound ``dot``.
_TABLE_OVERHEAD_PER_SAMPLE = 200

#: A controller bound to a sampled reference: ``law(k, x, q, qd) -> tau`` [N·m] with ``k`` the reference sample index,
#: ``x`` the homogeneous measured state ``[q; qd; 1]`` ``(2 nq + 1,)`` ([rad], [rad/s], then the constant 1) and
#: ``q``, ``qd`` its first two parts (views of ``x``). The constant entry lets a law apply feedback and feedforward
#: as one matrix-vector product; a law may ignore ``x`` and use ``q``, ``qd`` alone. Unchecked and allocation-light:
#: the simulator's inner loop calls it at every control step.
ControlLaw = Callable[[int, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def _gain(value, nq: int, what: str, unit: str, names=None) -> np.ndarray:
    """A gain as a read-only ``(nq,)`` vector, finite and >= 0; scalars are broadcast."""
    return per_joint(value, nq, what, unit, nonnegative=True, names=names)


def critically_damped_gains(omega_n, nq: int, damping: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Computed-torque gains ``K_p = ω_n²``, ``K_v = 2 ζ ω_n`` for the error dynamics ``ë + K_v ė + K_p e = 0``.

    Args:
        omega_n: Natural frequency ω_n [rad/s], > 0: a scalar or one per joint ``(nq,)``.
        nq: Number of joints.
        damping: Damping ratio ζ (1 = critically damped), >= 0.

    Returns:
        ``(kp, kv)``, each ``(nq,)``: [1/s²] and [1/s].
    """
    omega = _gain(omega_n, nq, "omega_n", "rad/s")
    if np.any(omega <= 0.0):
        raise InvalidArgument(f"omega_n must be > 0 rad/s for every joint, got {omega.tolist()}")
    damping = positive(damping, "damping ratio", allow_zero=True)
    return _gain(omega**2, nq, "kp", "1/s²"), _gain(2.0 * damping * omega, nq, "kv", "1/s")


class Controller(ABC):
    """Base class of joint-torque controllers.

    Subclasses implement :meth:`_torque` (unchecked) and may override :meth:`bind` with a faster law.

    Args:
        robot: The controller's model of the arm.

    Attributes:
        robot: The model (the simulated plant may differ).
    """

    def __init__(self, robot: Robot) -> None:
        if not isinstance(robot, Robot):
            raise ArgumentTypeError(f"robot must be a cfpath.Robot, got {type(robot).__name__}")
        self.robot = robot
        self._model = robot.model
        self._data = robot.model.createData()
        self._nq = robot.nq
        self._shape = (robot.nq,)

    @property
    def name(self) -> str:
        """A short label: the class name."""
        return type(self).__name__

    def __repr__(self) -> str:
        return f"{self.name}({self.robot.name!r})"

    def _vec(self, x, what: str, unit: str) -> np.ndarray:
        if x.__class__ is np.ndarray and x.shape == self._shape and x.dtype == np.float64:
            return x
        arr = real_array(x, what, unit)
        if arr.shape != self._shape:
            raise InvalidArgument(
                f"{what} must have shape ({self._nq},) [{unit}] for robot {self.robot.name!r}, got {arr.shape}"
            )
        return arr

    _INPUTS = (("q", "rad"), ("qd", "rad/s"), ("q_des", "rad"), ("qd_des", "rad/s"), ("qdd_des", "rad/s²"))

    def torque(self, q, qd, q_des, qd_des, qdd_des) -> np.ndarray:
        """Joint torques for one measured and one desired state.

        Args:
            q: Measured joint positions θ ``(nq,)`` [rad].
            qd: Measured joint velocities θ̇ ``(nq,)`` [rad/s].
            q_des: Desired positions θ_d ``(nq,)`` [rad].
            qd_des: Desired velocities θ̇_d ``(nq,)`` [rad/s].
            qdd_des: Desired accelerations θ̈_d ``(nq,)`` [rad/s²].

        Returns:
            τ ``(nq,)`` [N·m] (not saturated: the simulator clamps at the plant's effort limits).

        Raises:
            ValueError: A vector of the wrong shape or with a non-finite entry (named).
        """
        args = [self._vec(x, what, unit) for x, (what, unit) in zip((q, qd, q_des, qd_des, qdd_des), self._INPUTS)]
        tau = self._torque(*args)
        if not np.isfinite(tau).all():  # non-finite inputs propagate to τ: only then look for the culprit
            for arr, (what, unit) in zip(args, self._INPUTS):
                bad = np.flatnonzero(~np.isfinite(arr))
                if bad.size:
                    j = int(bad[0])
                    raise InvalidArgument(f"{what} of joint {self.robot.joint_names[j]} is {arr[j]} [{unit}], "
                                          "not a finite number", argument=what)
        return tau

    @abstractmethod
    def _torque(self, q, qd, q_des, qd_des, qdd_des) -> np.ndarray:
        """:meth:`torque` without input checks."""

    def bind(self, q_des: np.ndarray, qd_des: np.ndarray, qdd_des: np.ndarray) -> ControlLaw:
        """Bind the controller to a sampled reference, for the simulator's inner loop.

        Args:
            q_des: Desired positions ``(n, nq)`` [rad].
            qd_des: Desired velocities ``(n, nq)`` [rad/s].
            qdd_des: Desired accelerations ``(n, nq)`` [rad/s²].

        Returns:
            ``law(k, x, q, qd) -> tau``: the torque ``(nq,)`` [N·m] for reference sample ``k`` and the homogeneous
            measured state ``x = [q; qd; 1]`` (see :data:`ControlLaw`; this default law uses only ``q`` and ``qd``).
            No input checks.
        """
        torque = self._torque

        def law(k: int, x: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
            return torque(q, qd, q_des[k], qd_des[k], qdd_des[k])

        return law


class _LinearFeedback(Controller):
    """A controller whose feedback is ``K_p e + K_v ė`` with diagonal gains (shared plumbing)."""

    def __init__(self, robot: Robot, kp, kv, kp_unit: str, kv_unit: str) -> None:
        super().__init__(robot)
        self._kp = _gain(kp, self._nq, "kp", kp_unit, robot.joint_names)
        self._kv = _gain(kv, self._nq, "kv", kv_unit, robot.joint_names)
        # [K_p K_v 0] acting on the homogeneous state [q; qd; 1]: the bound law's feedback when the table is too big.
        self._k_stacked = np.hstack([np.diag(self._kp), np.diag(self._kv), np.zeros((self._nq, 1))])
        for gain, what, role in ((self._kp, "kp", "position"), (self._kv, "kv", "velocity")):
            zero = [robot.joint_names[j] for j in np.flatnonzero(gain == 0.0)]
            if zero:
                warnings.warn(f"{type(self).__name__}: {what} = 0 on {', '.join(zero)}: no {role} feedback there "
                              "(the joint drifts under any model error)", stacklevel=3)

    @property
    def kp(self) -> np.ndarray:
        """Proportional gains ``(nq,)``."""
        return self._kp

    @property
    def kv(self) -> np.ndarray:
        """Derivative gains ``(nq,)``."""
        return self._kv

    def _feedback(
        self, q_des, qd_des, base
    ) -> tuple[list[Callable[[np.ndarray], np.ndarray]] | None, np.ndarray | None]:
        """The bound law's feedback plus feedforward ``f_k − K_p q − K_v qd``, ``f = base + K_p θ_d + K_v θ̇_d``.

        Args:
            q_des: Desired positions ``(n, nq)`` [rad].
            qd_des: Desired velocities ``(n, nq)`` [rad/s].
            base: The rest of the feedforward ``(n, nq)`` (θ̈_d [rad/s²] for computed torque, zeros for PD).

        Returns:
            ``(dots, ff)``. Within :data:`FEEDBACK_TABLE_BUDGET`: ``dots[k](x) = M_k x`` with
            ``M_k = [−K_p −K_v f_k]`` stored as one ``(n, nq, 2 nq + 1)`` array, and ``ff`` is ``None``. Above it:
            ``dots`` is ``None`` and ``ff`` the ``(n, nq)`` feedforward ``f``, for ``ff[k] − [K_p K_v 0] x``.
        """
        q_des, qd_des, base = (np.asarray(a, dtype=float) for a in (q_des, qd_des, base))
        for what, arr in (("q_des", q_des), ("qd_des", qd_des), ("reference", base)):
            if arr.ndim != 2 or arr.shape[1] != self._nq:
                raise InvalidArgument(f"{what} must be shaped (n, {self._nq}), got {arr.shape}")
        ff = base + self._kp * q_des + self._kv * qd_des
        n, nq = ff.shape
        if n * (8 * nq * (2 * nq + 1) + _TABLE_OVERHEAD_PER_SAMPLE) > FEEDBACK_TABLE_BUDGET:
            return None, np.ascontiguousarray(ff)
        table = np.empty((n, nq, 2 * nq + 1))
        table[:, :, :-1] = -self._k_stacked[:, :-1]
        table[:, :, -1] = ff
        return [m.dot for m in table], None


class ComputedTorque(_LinearFeedback):
    """Computed-torque control (paper Eq. 15–16, feedback on the errors): τ = D (θ̈_d + K_v ė + K_p e) + C θ̇ + G.

    Evaluated as one RNEA call on ``(θ, θ̇, θ̈_d + K_v ė + K_p e)`` with the model's dynamics.

    Args:
        robot: The controller's model of the arm.
        kp: Proportional gains K_p [1/s²], scalar or ``(nq,)``. Default ``DEFAULT_NATURAL_FREQUENCY²`` (or ``kv²/4``
            when only ``kv`` is given).
        kv: Derivative gains K_v [1/s], scalar or ``(nq,)``. Default ``2√kp`` (critically damped).

    Raises:
        ValueError: A gain of the wrong shape, negative or not finite (the message names it).
    """

    def __init__(self, robot: Robot, kp=None, kv=None) -> None:
        nq = robot.nq if isinstance(robot, Robot) else 0
        names = robot.joint_names if isinstance(robot, Robot) else None
        if kp is None and kv is None:
            kp, kv = critically_damped_gains(DEFAULT_NATURAL_FREQUENCY, nq)
        elif kv is None:
            kp = _gain(kp, nq, "kp", "1/s²", names)
            kv = 2.0 * np.sqrt(kp)
        elif kp is None:
            kv = _gain(kv, nq, "kv", "1/s", names)
            kp = kv**2 / 4.0
        super().__init__(robot, kp, kv, "1/s²", "1/s")

    @classmethod
    def from_natural_frequency(cls, robot: Robot, omega_n, damping: float = 1.0) -> ComputedTorque:
        """Gains ``K_p = ω_n²``, ``K_v = 2ζω_n``: the error of every joint obeys ``ë + 2ζω_n ė + ω_n² e = 0``.

        Args:
            robot: The controller's model.
            omega_n: Natural frequency [rad/s], scalar or ``(nq,)``.
            damping: Damping ratio ζ (1 = critically damped).
        """
        kp, kv = critically_damped_gains(omega_n, robot.nq, damping)
        return cls(robot, kp, kv)

    @property
    def natural_frequency(self) -> np.ndarray:
        """ω_n = √K_p per joint ``(nq,)`` [rad/s] of the nominal error dynamics."""
        return np.sqrt(self._kp)

    @property
    def damping_ratio(self) -> np.ndarray:
        """ζ = K_v / (2√K_p) per joint ``(nq,)`` (``inf`` where K_p = 0)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self._kp > 0.0, self._kv / (2.0 * np.sqrt(self._kp)), np.inf)

    def _torque(self, q, qd, q_des, qd_des, qdd_des) -> np.ndarray:
        a = qdd_des + self._kv * (qd_des - qd) + self._kp * (q_des - q)
        return pin.rnea(self._model, self._data, q, qd, a)

    def bind(self, q_des, qd_des, qdd_des) -> ControlLaw:
        """Fast law: ``rnea(q, qd, M_k x)`` with ``M_k = [−K_p −K_v f_k]``, ``f = θ̈_d + K_p θ_d + K_v θ̇_d``.

        ``x = [q; qd; 1]`` is the homogeneous measured state (:data:`ControlLaw`). Above
        :data:`FEEDBACK_TABLE_BUDGET` the law is ``rnea(q, qd, f_k − [K_p K_v 0] x)`` (same torques).
        """
        dots, ff = self._feedback(q_des, qd_des, qdd_des)
        model, data, rnea = self._model, self._data, pin.rnea
        if dots is not None:

            def law(k: int, x: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
                return rnea(model, data, q, qd, dots[k](x))

            return law
        assert ff is not None  # _feedback returns the table or the feedforward
        dot = self._k_stacked.dot

        def stacked_law(k: int, x: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
            return rnea(model, data, q, qd, ff[k] - dot(x))

        return stacked_law


class PDGravity(_LinearFeedback):
    """PD control with gravity compensation, τ = K_p e + K_v ė + G(θ) (the classical baseline).

    Args:
        robot: The controller's model of the arm (used for G only).
        kp: Stiffnesses K_p [N·m/rad], scalar or ``(nq,)``.
        kv: Dampings K_v [N·m·s/rad], scalar or ``(nq,)``.

    Raises:
        ValueError: A gain of the wrong shape, negative or not finite (the message names it).
    """

    def __init__(self, robot: Robot, kp, kv) -> None:
        super().__init__(robot, kp, kv, "N·m/rad", "N·m·s/rad")

    @classmethod
    def from_natural_frequency(cls, robot: Robot, omega_n, damping: float = 1.0, q=None) -> PDGravity:
        """Inertia-matched gains ``K_p = diag D(θ₀) ω_n²``, ``K_v = 2ζ diag D(θ₀) ω_n``.

        The PD counterpart of :meth:`ComputedTorque.from_natural_frequency`: the same nominal poles at ``θ₀`` if
        the joints were decoupled and the inertia constant (neither holds, which is the paper's point).

        Args:
            robot: The controller's model.
            omega_n: Natural frequency [rad/s], scalar or ``(nq,)``.
            damping: Damping ratio ζ.
            q: Configuration θ₀ [rad] whose inertia scales the gains; default ``robot.home``.
        """
        kp, kv = critically_damped_gains(omega_n, robot.nq, damping)
        q0 = robot.home if q is None else robot.check_configuration(q, "q", within_limits=False)
        inertia = np.diag(robot.mass_matrix(q0)).copy()
        return cls(robot, inertia * kp, inertia * kv)

    def _torque(self, q, qd, q_des, qd_des, qdd_des) -> np.ndarray:
        g = pin.computeGeneralizedGravity(self._model, self._data, q)
        return self._kp * (q_des - q) + self._kv * (qd_des - qd) + g

    def bind(self, q_des, qd_des, qdd_des) -> ControlLaw:
        """Fast law: ``M_k x + G(q)`` with ``M_k = [−K_p −K_v f_k]``, ``f = K_p θ_d + K_v θ̇_d``.

        ``x = [q; qd; 1]`` is the homogeneous measured state (:data:`ControlLaw`). Above
        :data:`FEEDBACK_TABLE_BUDGET` the law is ``f_k − [K_p K_v 0] x + G(q)`` (same torques).
        """
        dots, ff = self._feedback(q_des, qd_des, np.zeros_like(np.asarray(q_des, dtype=float)))
        model, data, gravity = self._model, self._data, pin.computeGeneralizedGravity
        if dots is not None:

            def law(k: int, x: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
                return dots[k](x) + gravity(model, data, q)

            return law
        assert ff is not None  # _feedback returns the table or the feedforward
        dot = self._k_stacked.dot

        def stacked_law(k: int, x: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
            return ff[k] - dot(x) + gravity(model, data, q)

        return stacked_law

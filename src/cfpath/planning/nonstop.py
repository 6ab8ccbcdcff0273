"""The trajectory that keeps moving through via points (``stop=False``) within the joint position limits.

:meth:`cfpath.Trajectory.through` with ``stop=False`` takes each via's velocity and acceleration from the C² cubic
spline through the waypoints. The spline overshoots a joint's value where that joint turns (a local extremum of its
via values) or slows between two long moves, and near a joint limit it can leave the limit: issue 18's global
routes reach far (``bench_global`` Panda clutter-30 seed 12: ``panda_joint2``'s vias at 1.35 and 1.08 rad, the
spline peaks at 2.02 rad against the limit 1.76). :func:`nonstop_through` keeps the spline's via states on every
joint that stays within its limits (bitwise the same trajectory where none leaves them) and blends the others
towards **shape-preserving** via states, as far as their limits need:

* shape-preserving via states (:func:`shape_preserving_states`): per joint, the via velocity is the harmonic mean of
  the slopes of the two segments meeting there if they have the same sign, else 0 (Fritsch–Butland), and the via
  acceleration is 0. A quintic segment with zero end accelerations and end velocities of the segment's direction,
  at most twice its mean slope (the harmonic mean of two slopes is at most twice the smaller), is monotone: every
  joint then stays between the values of the two waypoints of each segment, hence within its limits;
* blending: the joint's via states ``λ · spline + (1 − λ) · shape-preserving``; its position at every time is affine
  in λ, so its largest excess over the limits is convex in λ and ≤ 0 at λ = 0: the largest λ ∈ [0, 1] whose exact
  excess (:func:`cfpath.planning.limits.polynomial_excess`) is ≤ 0 is found by bisection.

The via states scale as the spline's with the duration (slopes ∝ 1/T, accelerations 0), so λ does not depend on
the duration: the trajectory at duration T is the one at 1 s slowed uniformly, as
:func:`cfpath.planning.global_route.route_duration` assumes.
"""

from __future__ import annotations

import numpy as np

from ..model import Robot
from ..trajectory import Trajectory
from .limits import polynomial_excess

__all__ = ["nonstop_through", "shape_preserving_states"]

#: bisection steps of a joint's blend (λ to within 2⁻³⁰)
BLEND_STEPS = 30


def shape_preserving_states(waypoints: np.ndarray, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Via velocities and accelerations that keep every joint monotone on every segment (module docstring):
    ``(k, nq)`` [rad/s] and ``(k, nq)`` [rad/s²] for the ``k`` waypoints at ``times`` ``(k,)`` [s], zero at
    start and goal."""
    wp = np.asarray(waypoints, dtype=float)
    slopes = np.diff(wp, axis=0) / np.diff(np.asarray(times, dtype=float))[:, None]
    a, b = slopes[:-1], slopes[1:]
    same = a * b > 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = np.where(same, 2.0 * a * b / np.where(same, a + b, 1.0), 0.0)
    velocities = np.zeros_like(wp)
    velocities[1:-1] = mean
    return velocities, np.zeros_like(wp)


def nonstop_through(robot: Robot, waypoints, duration: float) -> Trajectory:
    """:meth:`cfpath.Trajectory.through` with ``stop=False``, each joint whose spline leaves its position limits
    blended towards shape-preserving via states just enough to stay within them (see the module docstring).

    Args:
        robot: The robot (its position limits).
        waypoints: Start, vias and goal ``(k, nq)`` [rad], each within the limits.
        duration: Total duration [s].

    Returns:
        The trajectory (``Trajectory.through(waypoints, duration, stop=False)`` itself where no joint leaves its
        limits).
    """
    spline = Trajectory.through(waypoints, duration, stop=False)
    if len(spline.times) <= 2:
        return spline
    pos, _ = polynomial_excess(robot, spline)
    over = np.flatnonzero(pos > 0.0)
    if not over.size:
        return spline
    wp, times = spline.waypoints, spline.times
    v_shape, a_shape = shape_preserving_states(wp, times)
    blend = np.ones(robot.nq)

    def blended(lam: np.ndarray) -> Trajectory:
        return Trajectory(wp, times, (), lam * spline.velocities + (1.0 - lam) * v_shape,
                          lam * spline.accelerations + (1.0 - lam) * a_shape)

    for j in over.tolist():  # each joint's curve depends on its own via states only
        low, high = 0.0, 1.0
        for _ in range(BLEND_STEPS):
            mid = 0.5 * (low + high)
            trial = blend.copy()
            trial[j] = mid
            if polynomial_excess(robot, blended(trial))[0][j] > 0.0:
                high = mid
            else:
                low = mid
        blend[j] = low
    return blended(blend)

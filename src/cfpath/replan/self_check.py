"""A replan's self-collision clearance, certified apart from its planning (:class:`SelfCheck`).

:func:`cfpath.plan` keeps the self-collision pairs as extra columns of every stage (scan, windows, certificate): a
replan of bench_moving spends about a quarter of its time on them, though they bind in few replans (the arm's
links stay centimetres apart while it avoids an obstacle). A :class:`~cfpath.replan.Replanner` therefore plans
against the obstacles alone (``self_clearance=None``) and then certifies the self clearance of the trajectory it
got over its whole continuous duration (the samples and bound of :func:`cfpath.certify` on the robot's self pairs
alone, with the configuration-independent reach: the same kind of certificate, the same clearance); only if that certificate falls short, or the obstacles-only plan fails, does it
plan again with the self pairs as :func:`cfpath.plan` does by default. Every trajectory it returns is then
certified clear of the obstacles and of self-collision, as before: where the self columns would not have bound,
the obstacles-only plan is the plan with them up to the order of Coal's warm-started queries (see
:mod:`cfpath.planning.self_collision`), where they would have, the fallback is that very plan.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..geometry.distance import DistanceModel
from ..geometry.scene import Scene
from ..model import Robot
from ..model.collision import DEFAULT_SELF_CLEARANCE
from ..planning.certify import certificate_from, sample_distances

__all__ = ["SelfCheck"]

#: [m] how far above the self clearance a certificate need not be refined (it only has to prove the clearance)
_LOOSE_GAP = 1.0


class _Blocked:
    """A self-pairs-only :class:`~cfpath.geometry.distance.DistanceModel` whose ``fill`` queries every needed row
    once for all its columns (``fill_block``: one Coal query per configuration over every pair, instead of one per
    column and configuration), writing the needed entries only; every other attribute is the model's."""

    def __init__(self, model: DistanceModel) -> None:
        self._model = model

    def __getattr__(self, name: str):
        return getattr(self._model, name)

    def fill(self, qs: np.ndarray, out: np.ndarray, need: np.ndarray | None = None, t: np.ndarray | None = None) -> None:
        """See :meth:`~cfpath.geometry.distance.DistanceModel.fill` (``t`` is not needed: the pairs do not move
        with time)."""
        if need is None:
            self._model.fill_block(qs, out)
            return
        rows = need.any(axis=1).nonzero()[0]
        if not rows.size:
            return
        block = np.empty((len(rows), out.shape[1]))
        self._model.fill_block(qs[rows], block)
        out[rows] = np.where(need[rows], block, out[rows])


class SelfCheck:
    """The self-collision certificate of a robot's trajectories, with a distance model of its self pairs built
    once (a replanner's set-up).

    Args:
        robot: The robot.
        clearance: The self clearance to certify [m] (the planner's default).

    Attributes:
        model: The robot's self pairs alone (one column per link pair), or None if it has none.
    """

    def __init__(self, robot: Robot, clearance: float = DEFAULT_SELF_CLEARANCE) -> None:
        self.robot, self.clearance = robot, float(clearance)
        self.model: DistanceModel | None = None
        self._checker: DistanceModel | _Blocked | None = None
        if robot.self_collision_pairs:
            self.model = Scene([]).distance_model(robot, self_collision=True)
            blocked = set(getattr(self.model, "block_columns", ())) == set(range(self.model.n_obstacles))
            self._checker = _Blocked(self.model) if blocked else self.model

    def certified(self, plan):
        """``plan`` (made with ``self_clearance=None``) with its self clearance certified over its whole
        trajectory (``self_clearance``, ``min_self_clearance`` and ``self_pair_clearance``, the sampled minimum per
        pair, set as :func:`cfpath.plan` sets them), or None if the certificate stays below the clearance (plan it
        with the self pairs instead).

        The model is reset first: the certificate is a function of the trajectory."""
        if self.model is None:
            return dataclasses.replace(plan, self_clearance=self.clearance)
        self.model.reset()
        # (the configuration-independent reach: the box reach of cfpath.planning.certify costs more here than it saves,
        # ~0.2 ms of ~1.1 ms on bench_moving's first replans)
        cert = certificate_from(sample_distances(self._checker, plan.trajectory,  # type: ignore[arg-type]
                                                 sufficient=self.clearance, max_gap=_LOOSE_GAP))
        if cert.lower_bound < self.clearance:
            return None
        pairs = dict(zip(self.model.names, cert.obstacle_sampled_min.tolist()))
        return dataclasses.replace(plan, self_clearance=self.clearance, min_self_clearance=float(cert.lower_bound),
                                   self_pair_clearance=pairs)

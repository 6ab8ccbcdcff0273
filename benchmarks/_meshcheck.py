"""An independent dense clearance checker on the robot's *mesh* geometry, shared by every planner in a benchmark.

Nothing here uses a planner's own collision checking (not cfpath's ``Scene.checker`` nor its certificate, not the
peers' validity checkers): link poses come from Pinocchio, distances from direct ``coal.distance`` calls between each
robot collision geometry of ``load_robot(name, convex_hulls=False)`` (the URDF's meshes, or its primitives for
``arm6``) and each obstacle, as in ``tests/independent.py``.

Density. Let ``R_j`` bound the distance from joint j's axis to any point of any geometry that joint j moves (from
the kinematic chain and each geometry's extent, configuration-independent). Between two times, no robot point moves
more than ``M = Σ_j R_j ∫|q̇_j| dt``, and the robot–obstacle distance, being 1-Lipschitz in that motion, changes by at
most ``M``. The checker builds a time grid on which every step is at most ``dt`` (1 ms) long *and* moves no robot
point more than ``step`` (0.5 mm), then finds the exact minimum of the distance over that whole grid — without
evaluating every grid point: starting from samples every 10 ms, it evaluates grid points between two samples ``a``,
``b`` only while the Lipschitz bound ``(d_a + d_b − M_ab) / 2`` does not already prove them farther than the best
sample found so far. The continuous minimum is then within ``step / 2`` of the reported grid minimum.

Mesh (BVH) distances are unsigned in Coal: a penetrating configuration may report 0, a small positive or an unreliable
negative number. Any distance ``<= 0`` is reported as 0 and counted as a collision.
"""

from __future__ import annotations

import heapq
import itertools
from dataclasses import dataclass
from typing import Protocol

import coal
import numpy as np
import pinocchio as pin

import cfpath


class TimedTrajectory(Protocol):
    """What the checker needs from a trajectory: ``q, qd, qdd = traj(t)`` and ``duration``."""

    @property
    def duration(self) -> float: ...

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


@dataclass(frozen=True)
class MeshCheck:
    """Result of one dense check.

    Attributes:
        min_distance: Minimum robot–obstacle distance over the dense grid [m] (0 if any contact).
        lower_bound: ``min_distance − step/2``: a bound on the minimum over the continuous motion [m] (0 on contact).
        t_min: Time of the minimum [s].
        collision: Whether any grid sample is in contact (distance <= 0).
        grid_points: Number of points in the dense grid.
        evaluated: Number of grid points whose distance was actually computed.
    """

    min_distance: float
    lower_bound: float
    t_min: float
    collision: bool
    grid_points: int
    evaluated: int


def _geometry_radius(geometry: coal.CollisionGeometry) -> float:
    geometry.computeLocalAABB()
    return float(np.linalg.norm(geometry.aabb_center) + geometry.aabb_radius)


class MeshChecker:
    """Dense robot–obstacle distance checks on the mesh collision model.

    Args:
        robot_name: A name or URDF path for :func:`cfpath.load_robot`; loaded with ``convex_hulls=False``.
        scene: The obstacles (their Coal shapes and placements are used directly).
        dt: Largest time step of the dense grid [s].
        step: Largest motion of any robot point between two grid points [m].
        coarse_dt: Spacing of the samples that are always evaluated [s].
    """

    def __init__(self, robot_name: str, scene: cfpath.Scene, *, dt: float = 1e-3, step: float = 5e-4,
                 coarse_dt: float = 1e-2) -> None:
        self.robot = cfpath.load_robot(robot_name, convex_hulls=False)
        self.model = self.robot.model
        self.data = self.model.createData()
        self.gmodel = self.robot.collision_model
        self.gdata = self.gmodel.createData()
        self.geometries = [go.geometry for go in self.gmodel.geometryObjects]
        self.obstacles = []
        for ob in scene.obstacles:
            M = ob.placement()
            self.obstacles.append((ob.shape(), coal.Transform3s(M.rotation, M.translation)))
        self.dt, self.step, self.coarse_dt = float(dt), float(step), float(coarse_dt)
        self.reach = self._reach()
        self._request = coal.DistanceRequest()

    def _reach(self) -> np.ndarray:
        """``R_j`` per joint [m] (see the module docstring)."""
        model = self.model
        reach = np.zeros(model.nv)
        for go in self.gmodel.geometryObjects:
            chain = float(np.linalg.norm(go.placement.translation)) + _geometry_radius(go.geometry)
            joint = go.parentJoint
            while joint > 0:
                reach[model.joints[joint].idx_v] = max(reach[model.joints[joint].idx_v], chain)
                chain += float(np.linalg.norm(model.jointPlacements[joint].translation))
                joint = model.parents[joint]
        return reach

    def distance(self, q: np.ndarray) -> float:
        """Minimum distance between any robot geometry and any obstacle at ``q`` [m] (raw Coal value)."""
        pin.updateGeometryPlacements(self.model, self.data, self.gmodel, self.gdata, np.asarray(q, dtype=float))
        best = np.inf
        request = self._request
        for g, geometry in enumerate(self.geometries):
            M = self.gdata.oMg[g]
            tf = coal.Transform3s(M.rotation, M.translation)
            for shape, otf in self.obstacles:
                d = coal.distance(geometry, tf, shape, otf, request, coal.DistanceResult())
                if d < best:
                    best = d
        return float(best)

    def grid(self, trajectory: TimedTrajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The dense grid: times ``(n,)``, configurations ``(n, nq)`` and the cumulative motion bound ``(n,)`` [m]."""
        duration = float(trajectory.duration)
        n = max(2, int(np.ceil(duration / self.dt)) + 1)
        t = np.linspace(0.0, duration, n)
        q, qd, _ = trajectory(t)
        h = np.diff(t)
        # per step: Σ_j R_j max(|Δq_j|, h max(|q̇_j(a)|, |q̇_j(b)|)) bounds the motion of every robot point
        dq = np.maximum(np.abs(np.diff(q, axis=0)), h[:, None] * np.maximum(np.abs(qd[:-1]), np.abs(qd[1:])))
        motion = dq @ self.reach
        split = np.ceil(motion / self.step).astype(int)
        if split.max() > 1:  # subdivide the steps that move more than `step`
            pieces = [np.linspace(t[k], t[k + 1], s + 1)[:-1] for k, s in enumerate(split)]
            t = np.concatenate([*pieces, t[-1:]])
            q, qd, _ = trajectory(t)
            h = np.diff(t)
            dq = np.maximum(np.abs(np.diff(q, axis=0)), h[:, None] * np.maximum(np.abs(qd[:-1]), np.abs(qd[1:])))
            motion = dq @ self.reach
        return t, q, np.concatenate([[0.0], np.cumsum(motion)])

    def check(self, trajectory: TimedTrajectory) -> MeshCheck:
        """Exact minimum distance over the dense grid of ``trajectory`` (Lipschitz-pruned evaluation)."""
        t, q, M = self.grid(trajectory)
        n = len(t)
        d = np.full(n, np.nan)
        stride = max(1, round(self.coarse_dt / max(t[1] - t[0], 1e-12)))
        seeds = sorted(set(range(0, n, stride)) | {n - 1})
        for k in seeds:
            d[k] = self.distance(q[k])
        best = float(np.nanmin(d))
        heap: list[tuple[float, int, int]] = []

        def push(a: int, b: int) -> None:
            if b - a > 1:
                heapq.heappush(heap, (0.5 * (d[a] + d[b] - (M[b] - M[a])), a, b))

        for a, b in itertools.pairwise(seeds):
            push(a, b)
        while heap:
            lb, a, b = heapq.heappop(heap)
            if lb >= best:
                break  # every remaining interval is provably no closer than the best sample
            m = (a + b) // 2
            d[m] = self.distance(q[m])
            best = min(best, float(d[m]))
            push(a, m)
            push(m, b)
        evaluated = int(np.count_nonzero(~np.isnan(d)))
        k = int(np.nanargmin(d))
        collision = bool(d[k] <= 0.0)
        dmin = 0.0 if collision else float(d[k])
        return MeshCheck(dmin, 0.0 if collision else max(dmin - 0.5 * self.step, 0.0), float(t[k]), collision, n,
                         evaluated)

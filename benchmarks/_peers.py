"""Adapters for the peer planners of ``bench_peers`` (the roboplan adapter in ``_roboplan_peer``, the shared result
types in ``_peer_common``): OMPL (RRT-Connect + simplification) and roboplan (RRT-Connect +
shortcutting + TOPP-RA), both from PyPI (``pip install -e .[bench]``).

Each adapter plans one query and returns a :class:`PeerResult` whose ``trajectory`` is timed, so that every planner
of the comparison ends with the same kind of output as ``cfpath.plan``.

* **OMPL** plans with a Python validity checker on the *same* validity model cfpath plans on
  (:class:`benchmarks._validity.ValidityChecker`: ``robot.collision_model``, convex hulls; the robot–obstacle pairs
  of the scene's distance model, i.e. without the contacts cfpath's cell rule and ``allowed`` leave out, padded by
  the clearance; the self-collision pairs padded by ``self_clearance``, 5 mm as ``cfpath.plan``'s default), each
  padding as Coal's ``security_margin`` (a pair collides iff its distance is below the margin — exact padding for
  any shape), one ``pin.computeCollisions`` per state. ``same_model=False`` restores the obstacle-only checker
  (every robot geometry × every obstacle). Motions
  are checked every 0.025 rad (OMPL's resolution is a fraction of the space's extent, converted here). After
  ``simplifySolution()`` (OMPL's ``simplifyMax``) the geometric path is timed with **roboplan's TOPP-RA** (Hermite
  mode, the same parameteriser and limits as the roboplan row) when roboplan is installed, otherwise with a
  rest-to-rest quintic per segment whose duration meets the velocity and acceleration limits (:func:`quintic_timing`).
* **roboplan** loads the robot's URDF itself (its mesh collision model) and checks only robot–obstacle pairs (all
  robot–robot pairs disabled: unlike cfpath and the OMPL checker, it does not check self-collision). roboplan 0.7 has no padding setting, so obstacles
  are inflated by the clearance: exact for spheres; boxes (+2 d0 per edge) and cylinders (+d0 radius, +2 d0 length)
  then contain the true padded set, so the padding is slightly conservative at their edges and corners.

Timing (``PeerResult.time``) covers one query: building the planner object (OMPL needs a fresh ``SimpleSetup`` per
seed), planning, simplifying/shortcutting and time-parameterising. Models and scenes are built once per task,
outside the timing, as cfpath's per-scene distance checker is.
"""

from __future__ import annotations

import time

import numpy as np

import cfpath

try:
    from ._peer_common import EDGE_STEP, TOPPRA_DT, PeerResult, SampledTrajectory, availability, quintic_timing
    from ._roboplan_peer import RoboplanPlanner, ToppraTimer, roboplan_scene
    from ._validity import DEFAULT_SELF_CLEARANCE, ValidityChecker
except ImportError:  # run as a script
    from _peer_common import EDGE_STEP, TOPPRA_DT, PeerResult, SampledTrajectory, availability, quintic_timing  # type: ignore[no-redef]
    from _roboplan_peer import RoboplanPlanner, ToppraTimer, roboplan_scene  # type: ignore[no-redef]
    from _validity import DEFAULT_SELF_CLEARANCE, ValidityChecker  # type: ignore[no-redef]

#: the names the benchmarks use from this module (the shared parts and the roboplan peer live in their own modules)
__all__ = ["EDGE_STEP", "TOPPRA_DT", "OmplPlanner", "PeerResult", "RoboplanPlanner", "SampledTrajectory",
           "ToppraTimer", "availability", "quintic_timing", "roboplan_scene"]


# -- OMPL --------------------------------------------------------------------------------------------------------


class OmplPlanner:
    """OMPL RRT-Connect + ``simplifySolution()`` on cfpath's Pinocchio/Coal model, then TOPP-RA (or quintics).

    Args:
        robot: The robot (its ``collision_model`` is used, as cfpath does).
        scene: The obstacles (and their ``allowed`` contacts).
        clearance: Padding of the robot–obstacle pairs, as Coal's ``security_margin`` [m] (cfpath's d0).
        amax: Acceleration limits for the time parameterisation [rad/s²].
        timer: A :class:`ToppraTimer`, or ``None`` for the quintic fallback.
        timeout: Planning time limit per query [s].
        self_clearance: Padding of the self-collision pairs [m]: pass the ``self_clearance`` the cfpath run it is
            compared with plans with (``cfpath.plan``'s default 5 mm; ``None``: no self-collision pairs).
        same_model: ``True`` (default): cfpath's validity model, the pairs its scene plans against (cell rule and
            ``allowed`` contacts applied) plus the self-collision pairs; ``False``: the old obstacle-only checker
            (every robot geometry × every obstacle). See :class:`ValidityChecker`.
        broadphase: AABB culling before the narrow phase (default; ``False``: every pair's GJK), the same answers.
    """

    name = "OMPL RRT-Connect"

    def __init__(self, robot: cfpath.Robot, scene: cfpath.Scene, clearance: float, amax, timer: ToppraTimer | None,
                 timeout: float = 5.0, *, self_clearance: float | None = DEFAULT_SELF_CLEARANCE,
                 same_model: bool = True, broadphase: bool = True) -> None:
        from ompl import util as ou

        ou.setLogLevel(ou.LOG_WARN)
        self.robot, self.timer, self.timeout = robot, timer, timeout
        self.amax = np.broadcast_to(np.asarray(amax, dtype=float), (robot.nq,))
        #: The state validity (cfpath's constraints: see :mod:`benchmarks._validity`).
        self.validity = ValidityChecker(robot, scene, clearance, self_clearance, same_model=same_model,
                                        broadphase=broadphase)

    @property
    def checks(self) -> int:
        """Number of validity checks so far."""
        return self.validity.checks

    def is_valid(self, q: np.ndarray) -> bool:
        """Whether ``q`` meets cfpath's constraints (:meth:`ValidityChecker.is_valid`)."""
        return self.validity.is_valid(q)

    def _setup(self, start: np.ndarray, goal: np.ndarray):
        from ompl import base as ob
        from ompl import geometric as og

        n = self.robot.nq
        space = ob.RealVectorStateSpace(n)
        bounds = ob.RealVectorBounds(n)
        for i in range(n):
            bounds.setLow(i, float(self.robot.lower[i]))
            bounds.setHigh(i, float(self.robot.upper[i]))
        space.setBounds(bounds)
        space.setup()
        ss = og.SimpleSetup(space)
        buf = np.empty(n)
        is_valid = self.validity.is_valid

        def validity(state) -> bool:
            for i in range(n):
                buf[i] = state[i]
            return is_valid(buf)

        ss.setStateValidityChecker(validity)
        ss.getSpaceInformation().setStateValidityCheckingResolution(EDGE_STEP / space.getMaximumExtent())
        s, g = space.allocState(), space.allocState()
        for i in range(n):
            s[i], g[i] = float(start[i]), float(goal[i])
        ss.setStartAndGoalStates(s, g)
        ss.setPlanner(og.RRTConnect(ss.getSpaceInformation()))
        ss.setup()
        return ss

    @staticmethod
    def seed(seed: int) -> None:
        """Seed OMPL's global generator (static; > 0). OMPL logs a harmless error once RNGs exist: silenced."""
        from ompl import util as ou

        ou.setLogLevel(ou.LOG_NONE)
        ou.RNG.setSeed(int(seed))
        ou.setLogLevel(ou.LOG_WARN)

    def plan(self, start: np.ndarray, goal: np.ndarray, seed: int) -> PeerResult:
        """One seeded query (a fresh SimpleSetup after reseeding, so the run is reproducible)."""
        self.seed(seed)
        n = self.robot.nq
        t0 = time.perf_counter()
        ss = self._setup(start, goal)
        ss.solve(self.timeout)
        t1 = time.perf_counter()
        if not ss.haveExactSolutionPath():
            return PeerResult(None, t1 - t0, {"plan": t1 - t0}, error="no exact solution within the time limit")
        raw = ss.getSolutionPath().getStateCount()
        ss.simplifySolution()
        t2 = time.perf_counter()
        wp = np.array([[s[i] for i in range(n)] for s in ss.getSolutionPath().getStates()])
        resample = None
        if self.timer is not None:
            timer = self.timer
            path = timer.path(wp)
            traj: cfpath.Trajectory = timer(path)
            resample = lambda dt: timer(path, dt)  # noqa: E731
        else:
            traj = quintic_timing(wp, self.robot.velocity_limit, self.amax)
        t3 = time.perf_counter()
        return PeerResult(traj, t3 - t0, {"plan": t1 - t0, "simplify": t2 - t1, "timing": t3 - t2}, wp, raw,
                          resample=resample)

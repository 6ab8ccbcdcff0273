"""Adapters for the peer planners of ``bench_peers``: OMPL (RRT-Connect + simplification) and roboplan (RRT-Connect +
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

import itertools
import math
import os
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

import cfpath
from cfpath.robot import example_robot_data_share

try:
    from ._validity import DEFAULT_SELF_CLEARANCE, ValidityChecker
except ImportError:  # run as a script
    from _validity import DEFAULT_SELF_CLEARANCE, ValidityChecker  # type: ignore[no-redef]

#: Joint-space step between collision checks along an edge [rad], for both peers.
EDGE_STEP = 0.025
#: Time step of the TOPP-RA output [s] (roboplan's default).
TOPPRA_DT = 0.01


def availability() -> dict[str, str | None]:
    """For each peer, ``None`` if it can be imported, else why not."""
    out: dict[str, str | None] = {}
    try:
        import ompl  # noqa: F401
        from ompl import base, geometric, util  # noqa: F401

        out["ompl"] = None
    except Exception as exc:  # noqa: BLE001 - ImportError, or a broken binary wheel
        out["ompl"] = f"{type(exc).__name__}: {exc}"
    try:
        import roboplan.core
        import roboplan.rrt
        import roboplan.toppra  # noqa: F401

        out["roboplan"] = None
    except Exception as exc:  # noqa: BLE001 - any failure to import is reported
        out["roboplan"] = f"{type(exc).__name__}: {exc}"
    return out


# -- timed trajectories from samples ------------------------------------------------------------------------------


class SampledTrajectory(cfpath.Trajectory):
    """A timed trajectory given by samples ``(t, q, q̇, q̈)``, each channel interpolated linearly between samples.

    This is what a controller running at the sample rate receives: exactly the samples. Between samples the three
    channels are interpolated independently (positions and velocities are then consistent to O(h²); with TOPP-RA's
    1 kHz output that is below 1e-6 rad). Linear interpolation never leaves the range of the samples, so it cannot
    invent acceleration peaks — a quintic Hermite through TOPP-RA's samples overshoots its bang-bang acceleration
    switches by up to 50 %. Outside ``[0, duration]`` the end configuration is held at rest, as for
    :class:`cfpath.Trajectory`.

    It subclasses :class:`cfpath.Trajectory` so that it is a drop-in for code expecting one (:func:`cfpath.simulate`
    needs only the call, ``duration`` and ``nq``): the inherited ``waypoints``/``times`` are the samples, ``windows`` is empty, and the rigorous bounds
    (:meth:`acceleration_bound`, :meth:`velocity_bound`), which only hold for quintic segments, raise.

    Args:
        t: Sample times ``(n,)`` [s], starting at 0 and increasing (intervals shorter than 1 ns are dropped).
        q: Positions ``(n, nq)`` [rad].
        qd: Velocities ``(n, nq)`` [rad/s].
        qdd: Accelerations ``(n, nq)`` [rad/s²].
    """

    def __init__(self, t, q, qd, qdd) -> None:
        t = np.asarray(t, dtype=float) - float(np.asarray(t, dtype=float)[0])
        q, qd, qdd = (np.asarray(a, dtype=float) for a in (q, qd, qdd))
        keep = np.concatenate([[True], np.diff(t) > 1e-9])
        if not keep[-1]:  # keep the final sample (the goal) rather than the one just before it
            keep[np.flatnonzero(keep)[-1]] = False
            keep[-1] = True
        t, q, qd, qdd = t[keep], q[keep], qd[keep], qdd[keep]
        super().__init__(q, t)
        qd.setflags(write=False)
        qdd.setflags(write=False)
        object.__setattr__(self, "velocities", qd)
        object.__setattr__(self, "accelerations", qdd)

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities and accelerations at ``t`` [s]: ``(len(t), nq)`` arrays (``(nq,)`` for a scalar)."""
        t_arr = np.asarray(t, dtype=float)
        scalar = t_arr.ndim == 0
        tt = np.atleast_1d(t_arr)
        times = self.times
        k = np.clip(np.searchsorted(times, tt, side="right") - 1, 0, len(times) - 2)
        w = np.clip((tt - times[k]) / (times[k + 1] - times[k]), 0.0, 1.0)[:, None]
        inside = ((tt >= 0.0) & (tt <= self.duration))[:, None]
        out = []
        for y in (self.waypoints, self.velocities, self.accelerations):
            out.append((1.0 - w) * y[k] + w * y[k + 1])
        q, qd, qdd = out[0], np.where(inside, out[1], 0.0), np.where(inside, out[2], 0.0)
        if scalar:
            return q[0], qd[0], qdd[0]
        return q, qd, qdd

    def scaled(self, factor: float) -> SampledTrajectory:
        """The same path, ``factor`` times slower: ``t → factor t``, ``q̇ → q̇ / factor``, ``q̈ → q̈ / factor²``."""
        return SampledTrajectory(self.times * factor, self.waypoints, self.velocities / factor,
                                 self.accelerations / factor**2)

    def acceleration_bound(self) -> np.ndarray:  # (not rigorous for sampled trajectories)
        raise NotImplementedError("SampledTrajectory has no rigorous acceleration bound")

    def velocity_bound(self) -> np.ndarray:
        raise NotImplementedError("SampledTrajectory has no rigorous velocity bound")


def quintic_timing(waypoints: np.ndarray, vmax: np.ndarray, amax: np.ndarray) -> cfpath.Trajectory:
    """Rest-to-rest quintic segments through ``waypoints``, each as short as the velocity and acceleration limits allow.

    A quintic over Δq in time T peaks at ``1.875 |Δq| / T`` in velocity and ``5.774 |Δq| / T²`` in acceleration.
    """
    wp = np.asarray(waypoints, dtype=float)
    dq = np.abs(np.diff(wp, axis=0))
    T = np.maximum((1.875 * dq / vmax).max(axis=1), np.sqrt((10.0 / math.sqrt(3.0)) * dq / amax).max(axis=1))
    T = np.maximum(T, 1e-3)
    return cfpath.Trajectory(wp, np.concatenate([[0.0], np.cumsum(T)]))


# -- results ------------------------------------------------------------------------------------------------------


@dataclass
class PeerResult:
    """One peer query.

    Attributes:
        trajectory: The timed output, or ``None`` if planning failed.
        time: Wall time of the query [s] (see the module docstring for what it includes).
        phases: Wall time per phase [s] (``plan``, ``simplify``/``shortcut``, ``timing``).
        waypoints: Geometric path after simplification ``(m, nq)`` [rad], or ``None``.
        raw_waypoints: Number of waypoints before simplification.
        error: Why planning failed, or ``None``.
        resample: ``resample(dt)`` re-times the same geometric path with the same time parameterisation, sampled
            every ``dt`` [s] (the timing law does not depend on the output step; only the sampling does), or ``None``
            when the trajectory is analytic.
    """

    trajectory: cfpath.Trajectory | None
    time: float
    phases: dict[str, float] = field(default_factory=dict)
    waypoints: np.ndarray | None = None
    raw_waypoints: int = 0
    error: str | None = None
    resample: Callable[[float], cfpath.Trajectory] | None = None


# -- roboplan scene (also the TOPP-RA of the OMPL row) ------------------------------------------------------------


def _body_links(robot: cfpath.Robot) -> list[str]:
    return [f.name for f in robot.model.frames if f.type == pin.FrameType.BODY]


def _package_dirs(robot: cfpath.Robot) -> list[str]:
    dirs = [str(robot.urdf_path.parent)] if robot.urdf_path is not None else []
    try:
        dirs.insert(0, str(example_robot_data_share()))
    except cfpath.RobotNotFound:
        pass
    return dirs


def roboplan_scene(robot: cfpath.Robot, scene: cfpath.Scene | None, padding: float, amax: np.ndarray):
    """A roboplan Scene of ``robot`` with the obstacles inflated by ``padding`` and the velocity/acceleration limits.

    Robot–robot and obstacle–obstacle collision pairs are all disabled (robot–obstacle checks only). Velocity limits are the URDF's;
    acceleration limits (absent from the URDFs) are ``amax``, set through the only route roboplan 0.7 offers, a YAML
    file.
    """
    import roboplan.core as rc

    if robot.urdf_path is None:
        raise ValueError(f"robot {robot.name!r} has no URDF file for roboplan")
    rscene = rc.Scene(robot.name, rc.loadUrdfSceneDescription(str(robot.urdf_path), _package_dirs(robot)))
    names = list(rscene.getJointNames())
    if tuple(names) != robot.joint_names:
        raise ValueError(f"roboplan's joints {names} differ from cfpath's {list(robot.joint_names)}")
    rscene.setCollisions(list(itertools.combinations(_body_links(robot), 2)), False)
    colour = np.array([1.0, 0.0, 0.0, 0.5])
    for name, ob in zip(scene.names if scene is not None else (), scene.obstacles if scene is not None else ()):
        T = np.asfortranarray(ob.placement().homogeneous)
        if isinstance(ob, cfpath.Sphere):
            rscene.addSphereGeometry(name, "universe", rc.Sphere(ob.radius + padding), T, colour)
        elif isinstance(ob, cfpath.Box):
            sx, sy, sz = (np.asarray(ob.size) + 2.0 * padding).tolist()
            rscene.addBoxGeometry(name, "universe", rc.Box(sx, sy, sz), T, colour)
        elif isinstance(ob, cfpath.Cylinder):
            rscene.addCylinderGeometry(name, "universe", rc.Cylinder(ob.radius + padding, ob.length + 2.0 * padding),
                                       T, colour)
        else:
            raise NotImplementedError(f"roboplan adapter: {ob.kind} obstacles are not supported")
    if scene is not None and len(scene) > 1:  # roboplan also checks obstacle–obstacle pairs: overlapping ones would
        rscene.setCollisions(list(itertools.combinations(scene.names, 2)), False)  # make every state "in collision"
    amax = np.broadcast_to(np.asarray(amax, dtype=float), (len(names),))
    vmax = robot.velocity_limit
    yaml = "joint_limits:\n" + "".join(
        f"  {j}:\n    max_velocity: [{float(v)!r}]\n    max_acceleration: [{float(a)!r}]\n"
        for j, v, a in zip(names, vmax, amax)
    )
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
        f.write(yaml)
    try:
        rscene.importJointLimitsFromConfig(rc.loadJointLimitsConfig(f.name))
    finally:
        os.unlink(f.name)
    return rscene


class ToppraTimer:
    """roboplan's TOPP-RA (Hermite spline through the waypoints, so the timed path is exactly the geometric one)."""

    def __init__(self, rscene) -> None:
        import roboplan.core as rc
        import roboplan.toppra as rtop

        self._rc, self._rtop = rc, rtop
        self.names = list(rscene.getJointNames())
        self.parameterizer = rtop.PathParameterizerTOPPRA(rscene, "")
        self.options = rtop.TOPPRAOptions(dt=TOPPRA_DT, mode=rtop.SplineFittingMode.Hermite)

    def path(self, waypoints: np.ndarray):
        path = self._rc.JointPath()
        path.joint_names = self.names
        path.positions = [np.ascontiguousarray(w, dtype=float) for w in waypoints]
        return path

    def __call__(self, path, dt: float | None = None) -> SampledTrajectory:
        """Time-parameterise ``path`` (a roboplan JointPath); samples every ``dt`` [s] (default :data:`TOPPRA_DT`)."""
        options = self.options
        if dt is not None:
            options = self._rtop.TOPPRAOptions(dt=dt, mode=options.mode)
        traj = self.parameterizer.generate(path, options)
        return SampledTrajectory(traj.times, traj.positions, traj.velocities, traj.accelerations)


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


# -- roboplan ----------------------------------------------------------------------------------------------------


class RoboplanPlanner:
    """roboplan RRT-Connect + PathShortcutter + TOPP-RA (Hermite) on its own Pinocchio/Coal scene.

    Args:
        rscene: The roboplan scene from :func:`roboplan_scene` (inflated obstacles, limits).
        timer: The TOPP-RA timer on the same scene.
        timeout: Planning time limit per query [s].
    """

    name = "roboplan RRT-Connect"

    def __init__(self, rscene, timer: ToppraTimer, timeout: float = 5.0) -> None:
        import roboplan.core as rc
        import roboplan.rrt as rrrt

        self._rc, self._rrrt = rc, rrrt
        self.rscene, self.timer = rscene, timer
        self.names = list(rscene.getJointNames())
        self.options = rrrt.RRTOptions(
            group_name="", max_nodes=10000, max_connection_distance=3.0, collision_check_step_size=EDGE_STEP,
            collision_check_use_bisection=True, max_planning_time=timeout, rrt_connect=True,
        )

    def plan(self, start: np.ndarray, goal: np.ndarray, seed: int) -> PeerResult:
        """One seeded query (planner and shortcutter seeded; failures raise in roboplan and are caught here)."""
        rc = self._rc
        t0 = time.perf_counter()
        planner = self._rrrt.RRT(self.rscene, self.options)
        planner.setRngSeed(int(seed))
        try:
            path = planner.plan(rc.JointConfiguration(self.names, np.asarray(start, dtype=float)),
                                rc.JointConfiguration(self.names, np.asarray(goal, dtype=float)))
        except RuntimeError as exc:
            t1 = time.perf_counter()
            return PeerResult(None, t1 - t0, {"plan": t1 - t0}, error=str(exc))
        t1 = time.perf_counter()
        raw = len(path.positions)
        shortcutter = rc.PathShortcutter(self.rscene, rc.PathShortcuttingOptions(
            group_name="", max_step_size=EDGE_STEP, max_iters=100, seed=int(seed)))
        path = shortcutter.shortcut(path)
        t2 = time.perf_counter()
        traj = self.timer(path)
        t3 = time.perf_counter()
        timer = self.timer
        return PeerResult(traj, t3 - t0, {"plan": t1 - t0, "shortcut": t2 - t1, "timing": t3 - t2},
                          np.array(path.positions), raw, resample=lambda dt: timer(path, dt))

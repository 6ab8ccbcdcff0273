"""The roboplan peer of ``_peers``: its scene (obstacles inflated by the padding, the limits), its TOPP-RA (also
the OMPL row's timing) and its RRT-Connect + shortcutting planner."""

from __future__ import annotations

import itertools
import os
import tempfile
import time

import numpy as np
import pinocchio as pin

import cfpath
from cfpath.model import example_robot_data_share

try:
    from ._peer_common import EDGE_STEP, TOPPRA_DT, PeerResult, SampledTrajectory
except ImportError:  # run as a script
    from _peer_common import EDGE_STEP, TOPPRA_DT, PeerResult, SampledTrajectory  # type: ignore[no-redef]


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

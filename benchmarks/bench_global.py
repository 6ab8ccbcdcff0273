"""The global route fallback (issue 18) against the local method alone and OMPL alone, on hard seeded scenes.

Scenes (per robot, ``--seeds`` seeded scenes of each kind, the robot's query from ``QUERIES``):

* ``clutter-10/30/60``: that many spheres (r 2–4 cm) centred within ±8 cm of the robot's joint origins and tool at
  random points of the straight joint-space query (its swept volume); spheres closer than 5 cm to the start or goal
  configuration are redrawn.
* ``wall``: a vertical wall (four 3 cm boxes) in the half-plane at the azimuth halfway between the start and goal tool
  positions, from just beyond the upper arm (the origin of joint 3 at start and goal + 5 cm, at least 12 cm from the
  base axis) to 0.8 m further out, around a random window 0.3–0.45 m wide centred within the tool's reach; a wall is
  kept only if OMPL RRT-Connect alone (seed 7919 + the scene's, 3 s) passes it (until issue 18's second round the
  wall started at 12 cm for every robot, with the window anywhere: no arm6 wall was passable, by any planner).
* ``shelf``: a box open towards the robot (five 2 cm plates, inside 0.25–0.35 × 0.3–0.4 × 0.25–0.35 m) around the goal
  tool position: the tool must reach in through the open side.

Per scene, back to back (so machine load hits them alike):

* ``local``: ``cfpath.plan`` (the local deformation; fails with PlanningError on many of these scenes);
* ``global``: ``cfpath.global_route.find_route`` (RRT-Connect on cfpath's distance model, clearance + 1 cm padding,
  deterministic shortcut) then ``plan_through`` (resting at the vias, its default; certified), duration
  max(D, 1.05 × the route's velocity-limited duration);
* ``local+fallback``: ``cfpath.plan(..., fallback="ompl", seed=seed)``, what a user gets: the local method's layouts
  once (no rescue pass), then the global route where they fail (``route`` says which, time end to end);
* ``OMPL``: RRT-Connect + ``simplifySolution()`` + TOPP-RA (roboplan) on the same Coal model with the clearance as
  Coal's security margin (``_peers.OmplPlanner``, the peer of ``bench_peers``);
* ``roboplan``: its RRT-Connect + shortcutter + TOPP-RA, obstacles inflated by the clearance (not on the Panda,
  whose finger joints roboplan sees and cfpath locks).

Metrics: solved counts, plan time (certificate included for cfpath), path length [rad], energy [J] (ComputedTorque
tracking at 1 kHz on the exact model, ``cfpath.simulate``) and peak jerk [rad/s³] of ``global`` and of OMPL and
roboplan slowed uniformly to the same duration, how many ``global`` trajectories keep moving through their vias
(``nonstop``), the certified clearance of every cfpath output, and how many OMPL outputs keep the robot's
self-collision pairs 5 mm apart (``ompl_self``, sampled), the quasi-static gravity work of the route and of OMPL's
simplified path (``W``, ``route_checks.gravity_work``), and the route alone over OMPL per scene (``x_glob``).

Run: ``python -m benchmarks global [--seeds N] [--robots arm6 ur5 panda] [--kinds clutter-10 wall ...]
[--candidates K] [--checker merged|columns]`` (K seeded routes compared by ``find_route``, the least gravity work
kept; default 1; ``find_route``'s checker in the ``global`` row, default its own, ``merged``).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
import pinocchio as pin

try:
    from . import _peers, _tasks
    from ._common import table, write_results
    from .bench_peers import _slowed, _try_simulation, kinematics, tracking
except ImportError:  # run as a script
    import _peers  # type: ignore[no-redef]
    import _tasks  # type: ignore[no-redef]
    from _common import table, write_results  # type: ignore[no-redef]
    from bench_peers import _slowed, _try_simulation, kinematics, tracking  # type: ignore[no-redef]

import cfpath
from cfpath.planning import global_route as gr
from cfpath.planning import route_checks

CLEARANCE = _tasks.CLEARANCE
#: The self clearance cfpath keeps (its default) [m]; the peers' outputs are re-checked against it.
SELF_CLEARANCE = 0.005
#: Time limit of both RRT-Connect searches (OMPL alone: its default 5 s) [s].
ROUTE_TIME_LIMIT = 5.0
#: A wall is kept only if OMPL alone (another seed than the benchmark's, this time limit [s]) passes it; at most
#: this many walls are tried per scene.
WALL_CHECK_SEED, WALL_CHECK_TIME, WALL_CHECKS = 7919, 3.0, 8
KINDS = ("clutter-10", "clutter-30", "clutter-60", "wall", "shelf")
#: Per robot: start, goal [rad] and the duration D cfpath plans for [s].
QUERIES = {
    "arm6": (np.array([0.0, 0.0, 1.5708, 0.0, 0.0, 0.0]), _tasks.ARM6_GOAL, 10.0),
    "ur5": (_tasks.UR5_START, _tasks.UR5_GOAL, 5.0),
    "panda": (np.array([-0.7, -0.685, 0.0, -2.056, 0.0, 1.371, 0.785]),
              np.array([0.9, -0.585, 0.0, -1.956, 0.0, 1.271, 0.785]), 5.0),
}


def _points(robot: cfpath.Robot, q: np.ndarray) -> np.ndarray:
    """Joint origins (moving joints) and the tool position at ``q`` [m]."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    pts = [np.array(data.oMi[j].translation) for j in range(2, robot.model.njoints)]
    return np.array([*pts, robot.tool_position(q)])


def _clear(robot: cfpath.Robot, obstacles: list, start: np.ndarray, goal: np.ndarray, margin: float = 0.05) -> bool:
    scene = cfpath.Scene(obstacles)
    return min(scene.distance(robot, start), scene.distance(robot, goal)) >= margin


def clutter(robot, start, goal, n: int, rng) -> list:
    out: list = []
    while len(out) < n:
        q = start + rng.uniform() * (goal - start)
        pts = _points(robot, q)
        sphere = cfpath.Sphere(pts[rng.integers(len(pts))] + rng.uniform(-0.08, 0.08, 3), rng.uniform(0.02, 0.04))
        if _clear(robot, [sphere], start, goal):
            out.append(sphere)
    return out


def _azimuth(p: np.ndarray) -> float:
    return math.atan2(float(p[1]), float(p[0]))


def _solvable(robot, obstacles: list, start: np.ndarray, goal: np.ndarray, seed: int) -> bool:
    """OMPL RRT-Connect alone (the peer, its own seed sequence: not the benchmark's seed) solves the query."""
    scene = cfpath.Scene(obstacles)
    planner = _peers.OmplPlanner(robot, scene, CLEARANCE, _tasks.PEER_ACCELERATION, None, timeout=WALL_CHECK_TIME)
    return planner.plan(start, goal, WALL_CHECK_SEED + seed).trajectory is not None


def wall(robot, start, goal, rng, seed: int = 0) -> list:
    ps, pg = robot.tool_position(start), robot.tool_position(goal)
    a, b = _azimuth(ps), _azimuth(pg)
    phi = a + 0.5 * math.remainder(b - a, 2 * math.pi)
    u = np.array([math.cos(phi), math.sin(phi), 0.0])
    z_lo, z_hi = min(ps[2], pg[2]) - 0.35, max(ps[2], pg[2]) + 0.35
    # the wall starts beyond the upper arm (the origin of joint 3 at start and goal, + 5 cm): the forearm and the
    # tool reach through the window, whose centre lies within the tool's reach (radially up to 10 cm beyond the
    # farther tool position, in height within 10 cm of the tool heights)
    elbow = max(float(np.hypot(*_points(robot, q)[1, :2])) for q in (start, goal))
    reach = max(float(np.hypot(*p[:2])) for p in (ps, pg)) + 0.10
    zt_lo, zt_hi = min(ps[2], pg[2]) - 0.10, max(ps[2], pg[2]) + 0.10

    def box(r_a, r_b, z_a, z_b):
        c = u * (0.5 * (r_a + r_b))
        c[2] = 0.5 * (z_a + z_b)
        return cfpath.Box(c, [r_b - r_a, 0.03, z_b - z_a], rpy=[0.0, 0.0, phi])

    checks = 0
    for r0 in np.arange(max(0.12, elbow + 0.05), 0.40, 0.02):
        r1 = r0 + 0.8
        for _ in range(20):
            w, h = rng.uniform(0.3, 0.45, 2)
            r_min, z_min, z_max = r0 + 0.05 + w / 2, z_lo + 0.05 + h / 2, z_hi - 0.05 - h / 2
            rc = rng.uniform(r_min, max(r_min, min(r1 - 0.05 - w / 2, reach - w / 2)))
            zc = rng.uniform(max(z_min, min(zt_lo, z_max)), min(z_max, max(zt_hi, z_min)))
            ra, rb, za, zb = rc - w / 2, rc + w / 2, zc - h / 2, zc + h / 2
            obs = [box(r0, r1, z_lo, za), box(r0, r1, zb, z_hi), box(r0, ra, za, zb), box(rb, r1, za, zb)]
            if not _clear(robot, obs, start, goal):
                continue
            checks += 1
            if _solvable(robot, obs, start, goal, seed):
                return obs
            if checks >= WALL_CHECKS:
                raise RuntimeError(f"OMPL alone solves none of {checks} walls that clear the start and goal")
    raise RuntimeError("no wall clears the start and goal")


def shelf(robot, start, goal, rng) -> list:
    pts = _points(robot, goal)
    pg = pts[-1]
    u = pg - pts[-3]  # the approach: from the wrist towards the tool; the shelf opens towards -u
    u /= np.linalg.norm(u)
    v = np.cross(u, [0.0, 0.0, 1.0]) if abs(u[2]) < 0.9 else np.cross(u, [1.0, 0.0, 0.0])
    v /= np.linalg.norm(v)
    w = np.cross(u, v)
    rpy = pin.rpy.matrixToRpy(np.column_stack([u, v, w]))
    t = 0.02
    for _ in range(50):
        depth, width, height = rng.uniform(0.25, 0.35), rng.uniform(0.3, 0.4), rng.uniform(0.25, 0.35)
        c = pg + u * (depth * rng.uniform(0.0, 0.2)) + v * rng.uniform(-0.04, 0.04) + w * rng.uniform(-0.04, 0.04)

        def plate(centre, size):
            return cfpath.Box(centre, size, rpy=rpy)

        obs = [
            plate(c + u * (depth / 2 + t / 2), [t, width + 2 * t, height + 2 * t]),  # back
            plate(c + w * (height / 2 + t / 2), [depth, width + 2 * t, t]),  # "top" and "bottom"
            plate(c - w * (height / 2 + t / 2), [depth, width + 2 * t, t]),
            plate(c + v * (width / 2 + t / 2), [depth, t, height]),  # sides
            plate(c - v * (width / 2 + t / 2), [depth, t, height]),
        ]
        if _clear(robot, obs, start, goal, margin=0.035):
            return obs
    raise RuntimeError("no shelf clears the start and goal")


def make_scene(robot_name: str, robot, kind: str, seed: int) -> list:
    start, goal, _ = QUERIES[robot_name]
    rng = np.random.default_rng([list(QUERIES).index(robot_name), KINDS.index(kind), seed])
    if kind.startswith("clutter-"):
        return clutter(robot, start, goal, int(kind.split("-")[1]), rng)
    return wall(robot, start, goal, rng, seed) if kind == "wall" else shelf(robot, start, goal, rng)


def _metrics(traj, robot, goal, sim, duration: float | None = None) -> dict:
    if duration is not None and duration > traj.duration * (1 + 1e-9):
        traj = _slowed(traj, duration / traj.duration)
    out = kinematics(traj, robot, goal)
    out.update(tracking(traj, robot, sim))
    return {k: out[k] for k in ("duration", "path_length", "peak_jerk", "energy", "peak_velocity_ratio") if k in out}


def _self_min(robot, traj, samples: int = 401) -> float:
    """The smallest distance between the robot's self-collision pairs along ``traj`` (sampled) [m]: the peers plan
    against the obstacles only, cfpath keeps the pairs 5 mm apart."""
    q = traj(np.linspace(0.0, traj.duration, samples))[0]
    return float(min(np.min(robot.self_distances(x)) for x in q)) if robot.self_collision_pairs else math.inf


def run_scene(robot_name: str, robot, kind: str, seed: int, sim, timer, candidates: int = 1,
              checker: str = "merged") -> dict:
    start, goal, D = QUERIES[robot_name]
    try:
        obstacles = make_scene(robot_name, robot, kind, seed)
    except RuntimeError as exc:  # no scene of this kind clears the start and goal for this seed
        return {"robot": robot_name, "kind": kind, "seed": seed, "skipped": str(exc)}
    scene = cfpath.Scene(obstacles)
    scene.checker(robot)  # the distance model is built once per scene, outside the timing (as for the peers)
    rec: dict = {"robot": robot_name, "kind": kind, "seed": seed, "obstacles": len(obstacles)}
    t0 = time.perf_counter()
    try:
        local = cfpath.plan(robot, scene, start, goal, D, CLEARANCE)
        rec["local"] = {"ok": True, "time": time.perf_counter() - t0, "certified": local.min_clearance}
    except cfpath.PlanningError as exc:
        local = None
        rec["local"] = {"ok": False, "time": time.perf_counter() - t0, "error": str(exc)[:200]}
    t0 = time.perf_counter()
    glob = None
    try:
        route = gr.find_route(robot, scene, start, goal, CLEARANCE, seed=seed, time_limit=ROUTE_TIME_LIMIT,
                              candidates=candidates, checker=checker)
        t1 = time.perf_counter()
        T = max(D, 1.05 * gr.route_duration(robot, route.waypoints))
        glob = gr.plan_through(robot, scene, route.waypoints, T, CLEARANCE)
        t2 = time.perf_counter()
        rec["global"] = {"ok": True, "time": t2 - t0, "route_time": t1 - t0, "through_time": t2 - t1,
                         "vias": len(route.waypoints) - 2, "raw_waypoints": len(route.raw_waypoints),
                         "route_length": route.length, "raw_length": route.raw_length, "duration": T,
                         "windows": len(glob.windows), "certified": glob.min_clearance,
                         "iterations": route.iterations, "evaluations": route.evaluations,
                         "search_time": route.search_time, "shortcut_time": route.shortcut_time,
                         "gravity_work": route.gravity_work, "chosen_seed": route.chosen_seed,
                         "checker": route.checker,
                         "waypoints": np.asarray(route.waypoints).tolist()}
    except cfpath.PlanningError as exc:
        rec["global"] = {"ok": False, "time": time.perf_counter() - t0, "error": str(exc)[:200]}
    # what a user gets: the local method with the fallback (one pass of local layouts, then the global route)
    t0 = time.perf_counter()
    try:
        fb = cfpath.plan(robot, scene, start, goal, D, CLEARANCE, fallback="ompl", seed=seed)
        rec["fallback"] = {"ok": True, "time": time.perf_counter() - t0, "route": fb.route,
                           "certified": fb.min_clearance, "stops": bool(fb.trajectory.stops)}
    except cfpath.PlanningError as exc:
        rec["fallback"] = {"ok": False, "time": time.perf_counter() - t0, "error": str(exc)[:200]}
    ompl = _peers.OmplPlanner(robot, scene, CLEARANCE, _tasks.PEER_ACCELERATION, timer)
    res = ompl.plan(start, goal, seed + 1)
    rec["ompl"] = {"ok": res.trajectory is not None, "time": res.time, "phases": res.phases,
                   "waypoints": None if res.waypoints is None else len(res.waypoints), "error": res.error}
    if res.waypoints is not None:  # the quasi-static work of OMPL's simplified path, as the route's [J]
        rec["ompl"]["gravity_work"] = route_checks.gravity_work(robot, np.asarray(res.waypoints))
    ompl_traj = res.resample(1e-3) if res.resample is not None and res.trajectory is not None else res.trajectory
    rp_traj = None
    if timer is not None:  # roboplan RRT-Connect + shortcut + TOPP-RA, its scene built outside the timing
        rscene = _peers.roboplan_scene(robot, scene, CLEARANCE, _tasks.PEER_ACCELERATION)
        rp = _peers.RoboplanPlanner(rscene, _peers.ToppraTimer(rscene)).plan(start, goal, seed + 1)
        rec["roboplan"] = {"ok": rp.trajectory is not None, "time": rp.time, "error": rp.error}
        rp_traj = rp.resample(1e-3) if rp.resample is not None and rp.trajectory is not None else rp.trajectory
        if rp_traj is not None:
            rec["roboplan"]["self_min"] = _self_min(robot, rp_traj)
    if glob is not None:
        rec["global"]["metrics"] = _metrics(glob.trajectory, robot, goal, sim)
        rec["global"]["stops"] = bool(glob.trajectory.stops)
        if rp_traj is not None:
            rec["roboplan"]["metrics_at_global"] = _metrics(rp_traj, robot, goal, sim, glob.duration)
    if local is not None:
        rec["local"]["metrics"] = _metrics(local.trajectory, robot, goal, sim)
    if ompl_traj is not None:
        rec["ompl"]["own_duration"] = float(ompl_traj.duration)
        rec["ompl"]["self_min"] = _self_min(robot, ompl_traj)
        if glob is not None:
            rec["ompl"]["metrics_at_global"] = _metrics(ompl_traj, robot, goal, sim, glob.duration)
        if local is not None:
            rec["ompl"]["metrics_at_local"] = _metrics(ompl_traj, robot, goal, sim, local.duration)
    return rec


def _med(values) -> float:
    values = [v for v in values if v is not None and np.isfinite(v)]
    return float(np.median(values)) if values else float("nan")


def summarise(records: list[dict]) -> list[dict]:
    rows = []
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in records:
        if "skipped" in r:
            continue
        groups.setdefault((r["robot"], r["kind"]), []).append(r)
    for (robot, kind), recs in groups.items():
        n = len(recs)
        both = [r for r in recs if r["global"]["ok"] and "metrics_at_global" in r["ompl"]]
        fb_times = [r["fallback"]["time"] for r in recs if r["fallback"]["ok"]]
        om_times = [r["ompl"]["time"] for r in recs if r["ompl"]["ok"]]
        cert = [r[k]["certified"] >= CLEARANCE for r in recs for k in ("local", "global", "fallback") if r[k]["ok"]]
        with_rp = [r for r in recs if r["global"]["ok"] and "metrics_at_global" in r.get("roboplan", {})]
        rows.append({
            "robot": robot, "scenes": kind, "n": n,
            "local": f"{sum(r['local']['ok'] for r in recs)}/{n}",
            "local+fb": f"{sum(r['fallback']['ok'] for r in recs)}/{n}",
            "global": f"{sum(r['global']['ok'] for r in recs)}/{n}",
            "ompl": f"{sum(r['ompl']['ok'] for r in recs)}/{n}",
            "t_fb_ms": 1e3 * _med(fb_times), "t_glob_ms": 1e3 * _med([r["global"]["time"] for r in recs if r["global"]["ok"]]),
            "t_ompl_ms": 1e3 * _med(om_times),
            "x_ompl": _med(fb_times) / _med(om_times) if om_times else float("nan"),
            # the route alone (search, shortcut, certified trajectory) over OMPL + simplify + timing, per scene
            "x_glob": _med([r["global"]["time"] / r["ompl"]["time"] for r in recs if r["global"]["ok"] and r["ompl"]["ok"]]),
            "W_glob": _med([r["global"].get("gravity_work") for r in both]),
            "W_ompl": _med([r["ompl"].get("gravity_work") for r in both]),
            "vias": _med([r["global"]["vias"] for r in recs if r["global"]["ok"]]),
            "len_glob": _med([r["global"]["metrics"]["path_length"] for r in both]),
            "len_ompl": _med([r["ompl"]["metrics_at_global"]["path_length"] for r in both]),
            "E_glob": _med([r["global"]["metrics"].get("energy") for r in both]),
            "E_ompl": _med([r["ompl"]["metrics_at_global"].get("energy") for r in both]),
            "jerk_glob": _med([r["global"]["metrics"]["peak_jerk"] for r in both]),
            "jerk_ompl": _med([r["ompl"]["metrics_at_global"]["peak_jerk"] for r in both]),
            "rp": f"{sum(r.get('roboplan', {}).get('ok', False) for r in recs)}/{n}" if with_rp else "-",
            "E_rp": _med([r["roboplan"]["metrics_at_global"].get("energy") for r in with_rp]),
            "jerk_rp": _med([r["roboplan"]["metrics_at_global"]["peak_jerk"] for r in with_rp]),
            "nonstop": f"{sum(not r['global'].get('stops', True) for r in recs if r['global']['ok'])}/"
                       f"{sum(r['global']['ok'] for r in recs)}",
            "certified": f"{sum(cert)}/{len(cert)}",
            "ompl_self": f"{sum(r['ompl'].get('self_min', -1.0) >= SELF_CLEARANCE for r in recs if r['ompl']['ok'])}/"
                         f"{sum(r['ompl']['ok'] for r in recs)}",
        })
    return rows


COLUMNS = [("robot", "s"), ("scenes", "s"), ("local", "s"), ("local+fb", "s"), ("global", "s"), ("ompl", "s"),
           ("t_fb_ms", ".0f"), ("t_glob_ms", ".0f"), ("t_ompl_ms", ".0f"), ("x_ompl", ".2f"), ("x_glob", ".2f"), ("vias", ".0f"),
           ("len_glob", ".2f"), ("len_ompl", ".2f"), ("E_glob", ".2f"), ("E_ompl", ".2f"), ("W_glob", ".1f"), ("W_ompl", ".1f"), ("jerk_glob", ".1f"),
           ("jerk_ompl", ".1f"), ("rp", "s"), ("E_rp", ".2f"), ("jerk_rp", ".1f"), ("nonstop", "s"),
           ("certified", "s"), ("ompl_self", "s")]


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m benchmarks global", description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=20, help="scenes per robot and kind (default 20)")
    parser.add_argument("--seed0", type=int, default=0)
    parser.add_argument("--robots", nargs="+", default=list(QUERIES), choices=list(QUERIES))
    parser.add_argument("--kinds", nargs="+", default=list(KINDS), choices=list(KINDS))
    parser.add_argument("--candidates", type=int, default=1,
                        help="routes compared by find_route in the global row (default 1, find_route's default)")
    parser.add_argument("--checker", choices=("merged", "columns"), default="merged",
                        help="find_route's checker in the global row (default merged, its default)")
    args = parser.parse_args(argv)
    sim, why = _try_simulation()
    if sim is None:
        print(f"no tracking simulation ({why}): energy omitted")
    available = _peers.availability()
    if available.get("ompl") is not None:
        raise SystemExit(f"OMPL is not importable: {available['ompl']}")
    records = []
    ompl_timing: dict[str, str] = {}
    t_begin = time.perf_counter()
    for robot_name in args.robots:
        robot = cfpath.load_robot(robot_name)
        timer = None
        if available.get("roboplan") is None:
            try:
                timer = _peers.ToppraTimer(_peers.roboplan_scene(robot, None, 0.0, _tasks.PEER_ACCELERATION))
            except ValueError as exc:  # the Panda's fingers: roboplan sees joints cfpath locks
                print(f"{robot_name}: OMPL timed by rest-to-rest quintics, not TOPP-RA ({exc})")
        ompl_timing[robot_name] = "roboplan TOPP-RA (Hermite)" if timer is not None else "rest-to-rest quintics"
        for kind in args.kinds:
            for seed in range(args.seed0, args.seed0 + args.seeds):
                rec = run_scene(robot_name, robot, kind, seed, sim, timer, args.candidates, args.checker)
                records.append(rec)
                if "skipped" in rec:
                    print(f"{robot_name:6s} {kind:10s} seed {seed:2d}: skipped ({rec['skipped']})", flush=True)
                    continue
                print(f"{robot_name:6s} {kind:10s} seed {seed:2d}: local {rec['local']['ok']!s:5s} "
                      f"{rec['local']['time']:6.2f} s  global {rec['global']['ok']!s:5s} {rec['global']['time']:6.2f} s"
                      f"  ompl {rec['ompl']['ok']!s:5s} {rec['ompl']['time']:6.2f} s", flush=True)
    rows = summarise(records)
    print()
    print(table(rows, COLUMNS))
    payload = {"clearance": CLEARANCE, "padding": gr.DEFAULT_PADDING, "seeds": args.seeds,
               "candidates": args.candidates, "checker": args.checker, "robots": args.robots,
               "queries": {k: {"start": v[0].tolist(), "goal": v[1].tolist(), "duration": v[2]}
                           for k, v in QUERIES.items()},
               "ompl_timing": ompl_timing,
               "wall_time": time.perf_counter() - t_begin, "summary": rows, "records": records}
    path = write_results("bench_global", payload)
    print(f"\nwrote {path}")
    return payload


if __name__ == "__main__":
    main()

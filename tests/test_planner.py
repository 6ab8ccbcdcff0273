"""The planner against independent dense Coal re-checks, hand-computed bumps and every PlanningError case."""

from __future__ import annotations

import math

import numpy as np
import pytest

import cfpath

from .independent import dense_distances

ARM6_GOAL = np.array([1.2, 0.4, 1.9, 0.0, 0.5, 0.0])
SPHERE = cfpath.Sphere([0.35, 0.25, 0.40], 0.05, name="ball")
THREE = [
    SPHERE,
    cfpath.Box([0.20, 0.40, 0.66], [0.08, 0.08, 0.08], rpy=[0, 0, 0.4], name="crate"),
    cfpath.Cylinder([0.60, 0.12, 0.42], 0.03, 0.12, rpy=[math.pi / 2, 0, 0], name="post"),
]
D0 = 0.05


def dense_check(plan, n: int = 4001) -> np.ndarray:
    t = np.linspace(0.0, plan.duration, n)
    q = plan.trajectory(t)[0]
    return dense_distances(plan.robot, plan.scene, q)


def assert_reaches_clearance(plan, d0: float, served: list[str]) -> None:
    d = dense_check(plan)
    per_obstacle = d.min(axis=0)
    assert per_obstacle.min() >= d0 - 1e-9, "no closer than d0"
    assert plan.min_clearance >= d0 and plan.min_clearance <= per_obstacle.min() + 1e-9, "certificate is a lower bound"
    for name in served:
        o = plan.scene.names.index(name)
        assert per_obstacle[o] <= d0 + 1e-3, f"{name}: {per_obstacle[o]:.5f} m is more than 1 mm above d0"
    served_by_windows = {n for w in plan.windows for n in w.obstacles}
    assert set(served) <= served_by_windows


def test_nominal_already_clear_gets_no_window(arm6):
    scene = cfpath.Scene([cfpath.Sphere([-0.5, -0.5, 0.2], 0.05)])
    plan = cfpath.plan(arm6, scene, arm6.home, ARM6_GOAL, 10.0, D0)
    assert plan.windows == () and plan.min_clearance > D0
    t = np.linspace(0, 10, 11)
    np.testing.assert_allclose(plan.trajectory(t)[0], plan.nominal(t)[0])


def test_one_sphere_optimised_reaches_d0_within_1mm(arm6):
    scene = cfpath.Scene([SPHERE])
    assert dense_check(cfpath.plan(arm6, cfpath.Scene([]), arm6.home, ARM6_GOAL, 10.0, D0)).shape[1] == 0
    nominal_min = dense_distances(arm6, scene, cfpath.Trajectory.quintic(arm6.home, ARM6_GOAL, 10.0)(np.linspace(0, 10, 401))[0]).min()
    assert nominal_min < 0, "the nominal path goes through the sphere"
    plan = cfpath.plan(arm6, scene, arm6.home, ARM6_GOAL, 10.0, D0)
    assert plan.mode == "optimised" and len(plan.windows) == 1
    assert_reaches_clearance(plan, D0, ["ball"])
    np.testing.assert_allclose(plan.trajectory(10.0)[0], ARM6_GOAL, atol=1e-12)


def test_three_heterogeneous_obstacles_each_at_d0(arm6):
    plan = cfpath.plan(arm6, cfpath.Scene(THREE), arm6.home, ARM6_GOAL, 10.0, D0)
    assert_reaches_clearance(plan, D0, ["ball", "crate", "post"])


def test_joints_without_displacement_deviate_too(arm6):
    start = arm6.home
    goal = start.copy()
    goal[0] = 1.2  # only the base joint moves
    q_mid = cfpath.Trajectory.quintic(start, goal, 6.0)(3.0)[0]
    tool = arm6.tool_position(q_mid)
    scene = cfpath.Scene([cfpath.Sphere(tool + [0.0, 0.0, 0.09], 0.05)])
    plan = cfpath.plan(arm6, scene, start, goal, 6.0, 0.03)
    assert np.abs(plan.windows[0].amplitude[1:]).max() > 1e-3, "joints whose start equals goal must be able to deviate"
    assert_reaches_clearance(plan, 0.03, ["sphere0"])


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_same_on_ur5_and_panda(name, request):
    robot = request.getfixturevalue(name)
    start = robot.home.copy()
    goal = robot.home.copy()
    start[0] -= 1.0
    goal[0] += 1.0
    goal[1] += 0.2
    q_mid = cfpath.Trajectory.quintic(start, goal, 5.0)(2.5)[0]
    scene = cfpath.Scene([cfpath.Sphere(robot.tool_position(q_mid) + [0.0, 0.0, 0.05], 0.06)])
    plan = cfpath.plan(robot, scene, start, goal, 5.0, 0.02)
    assert_reaches_clearance(plan, 0.02, ["sphere0"])


def test_window_minimum_at_the_window_edge(panda):
    """The benchmark's Panda query: its window is clipped at t = 0, and an iterate clears the sphere everywhere but
    at the window's first samples, where the bump is ~0 and the gradient says nothing about the interior dip. The
    optimiser must interpolate back towards the band rather than follow that gradient across the workspace: it
    reaches the band within 6 evaluations, and every iterate (also those of the optimality check that follows:
    :data:`~cfpath.planning.solver.SHRINK`) stays small."""
    from cfpath.planning import Strategy
    from cfpath.planning.solver import optimise_window

    start = panda.home.copy()
    goal = start.copy()
    goal[0] += 1.2
    goal[3] += 0.5
    scene = cfpath.Scene([cfpath.Sphere(panda.tool_position(0.5 * (start + goal)), 0.05)])
    calls = []

    def counting_solver(problem, served, *args, **kwargs):
        minima = problem.minima

        def counted(a, threshold, *more):
            mins, candidates = minima(a, threshold, *more)
            calls.append((float(np.linalg.norm(a)), float(mins[0])))
            return mins, candidates

        problem.minima = counted  # this problem only, for this solve
        try:
            return optimise_window(problem, served, *args, **kwargs)
        finally:
            del problem.minima

    plan = cfpath.plan(panda, scene, start, goal, 5.0, 0.02, strategy=Strategy(solver=counting_solver))
    assert plan.windows[0].t_start == 0.0
    assert_reaches_clearance(plan, 0.02, ["sphere0"])
    first = next(k for k, (_, m) in enumerate(calls) if m >= 0.02)  # (the band is [0.02, 0.0209] m)
    assert first < 6 and max(n for n, _ in calls) < 0.2, f"amplitude norms and minima of the iterates: {calls}"
    assert np.linalg.norm(plan.windows[0].amplitude) <= calls[first][0] + 1e-12


def assert_at_clearance(plan, d0: float) -> None:
    """Dense independent re-check: no closer than d0 anywhere, within 1 mm of it somewhere (the binding obstacle)."""
    d = dense_check(plan)
    assert d.min() >= d0 - 1e-9
    assert d.min() <= d0 + 1e-3
    assert plan.min_clearance >= d0


def test_a_stalled_optimisation_keeps_the_previous_steps_constraints(arm6):
    """A random query on which the SQP alternated for its 30 iterations between a = 0 and |a| = 0.1: from a = 0 two
    robot geometries were near, from |a| = 0.1 only one, and its linearisation said a = 0 would do. Once a step
    makes no progress, the next keeps the previous step's constraints and the geometries near before."""
    start = np.array([-1.6235033680829747, 0.37210791461153836, 2.079059433321375, 0.5048622065525104,
                      -0.11264019559047855, -1.0993121647687032])
    goal = np.array([2.339808391168978, -0.5680344963926318, 2.4830941220978486, 1.0970573047909653,
                     -0.8322587980627602, 2.7883694920431212])
    scene = cfpath.Scene([cfpath.Sphere([-0.09638654400859376, 0.2527280786230603, 0.11642898674760833],
                                        0.050550575391750105)])
    d0 = 0.009756558987678347
    plan = cfpath.plan(arm6, scene, start, goal, 8.626481437427085, d0)
    assert len(plan.windows) == 1
    assert_at_clearance(plan, d0)


def test_a_wandering_optimisation_scales_its_best_iterate_into_the_band(panda):
    """A random two-sphere query on which the SQP wandered for its 30 iterations without landing in the band: it used
    to return its smallest feasible iterate, 51 mm above d0. The window minimum is continuous in the amplitude and
    below d0 without deviation, so the segment below that iterate holds one in the band."""
    start = np.array([-2.0421951649355483, 0.5145938750524148, -2.2461766427769874, -1.7239176086175734,
                      2.3578699121350093, 1.8982459894809929, -2.290945746517418])
    goal = np.array([1.7778747233318164, 0.8991581019429435, -2.3493708713900925, -2.0238487665516502,
                     1.9548908764077826, 1.873768865030554, -1.3535787245699376])
    scene = cfpath.Scene([cfpath.Sphere([-0.5560356522760821, -0.0990738094660634, 0.804737953116825], 0.03630447650565884),
                          cfpath.Sphere([-0.48252948560389003, -0.13833180611342816, 0.9255726841828862], 0.051995730061444624)])
    d0 = 0.03199807653783342
    plan = cfpath.plan(panda, scene, start, goal, 4.902771654662542, d0)
    assert len(plan.windows) == 1
    assert_at_clearance(plan, d0)


def test_windows_cut_between_neighbouring_encounters_are_merged_when_they_fail(arm6):
    """Three spheres met in turn: the windows cut half-way between the encounters cannot lift the path near the cuts
    (the bump is ~0 there), at any length; one window over all three can."""
    start = np.array([1.1866153663649777, 0.6555090042116015, 1.7177582635746806, 2.4125189242981167,
                      -1.2057132143267557, 1.6943433779618324])
    goal = np.array([-1.7343081306649681, -0.9033004132246547, 2.5127868310039494, -0.8027671437514852,
                     -0.7100233981218971, -1.2498690401660326])
    scene = cfpath.Scene([
        cfpath.Sphere([0.14378312469645277, -0.12647005586437438, 0.38860533845360107], 0.07152443828151184),
        cfpath.Sphere([0.24375997839325883, 0.09142216349617001, 0.4375780814982114], 0.011607736601181709),
        cfpath.Sphere([0.11328945157424374, -0.20178583191396288, 0.2639532086313217], 0.061744068357234894),
    ])
    d0 = 0.020821716612638364
    nominal = cfpath.Trajectory.quintic(start, goal, 9.877550332701059)
    from cfpath.planning.certify import sample_distances
    from cfpath.planning.encounters import find_encounters

    scan = sample_distances(scene.checker(arm6), nominal, level=d0, initial_samples=65)
    assert len({o for e in find_encounters(scan, d0) for o in e.obstacles}) == 3, "three separate encounters"
    plan = cfpath.plan(arm6, scene, start, goal, 9.877550332701059, d0)
    assert len(plan.windows) == 1 and set(plan.windows[0].obstacles) == {"sphere0", "sphere1", "sphere2"}
    assert_at_clearance(plan, d0)


def test_a_window_the_sqp_cannot_solve_is_rescued_by_sampling(arm6):
    """A random two-sphere query, 10.8 cm deep in sphere0 without deviation, on which the SQP alternates between two
    linearisations at every window layout. Amplitude vectors sampled in the limit box (the last pass over the
    layouts) find one that clears both spheres, and the segment below it one at d0. (Without the rescue the layout
    that comes closest may be one whose deviation clears sphere0 but brings link_2 onto the base: the error then
    names that pair.)"""
    from cfpath.planning import Strategy

    start = np.array([-0.336065532910081, -0.8162784318218252, 1.7356167544646923, 0.38689553759752915,
                      1.3194248871950893, -1.4366875846675604])
    goal = np.array([-1.7667238961589449, -0.29374307931301225, 1.5676608540469856, -1.1169249186432415,
                     0.8558157597206171, 1.534162244747293])
    scene = cfpath.Scene([
        cfpath.Sphere([0.2746415631738297, -0.26281949085383377, 0.09647471472325583], 0.07935692427954587),
        cfpath.Sphere([0.0007946721386902639, -0.3745149217919825, 0.2771093626442653], 0.020213887065026005),
    ])
    d0, duration = 0.015798484476783795, 3.640658249133376
    plan = cfpath.plan(arm6, scene, start, goal, duration, d0)
    assert_at_clearance(plan, d0)
    with pytest.raises(cfpath.PlanningError, match="sphere0|'base_link' and 'link_2'"):
        cfpath.plan(arm6, scene, start, goal, duration, d0, strategy=Strategy(rescue=None))
    with pytest.raises(cfpath.PlanningError, match="sphere0"):
        cfpath.plan(arm6, scene, start, goal, duration, d0, strategy=Strategy(rescue=None), self_clearance=None)


def test_the_first_pass_optimises_every_window_afresh(arm6):
    """Forty spheres in the arm's swept volume: the window [3.09, 6.43] s recurs in three layouts that each fail at
    their first window. Coal's queries keep warm-start guesses, so reusing the first SQP result there instead of
    optimising it again changed the merged layout's amplitude and the plan failed its certificate; optimised afresh
    (as before the rescue pass existed), the plan is found and certified."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from benchmarks._tasks import ARM6_GOAL as GOAL
    from benchmarks.bench_planner import CLUTTER_BOX, random_obstacles

    scene = cfpath.Scene(random_obstacles(arm6, 40, 27, CLUTTER_BOX))
    plan = cfpath.plan(arm6, scene, arm6.home, GOAL, 10.0, 0.02)
    assert_at_clearance(plan, 0.02)


def _lazy_on_the_first_window():
    """A stand-in window solver that returns no deviation for the first window it is asked about (and the real SQP
    for every other), and the list that records that first window's ``(t_s, period)``."""
    from cfpath.planning.solver import optimise_window as optimise

    first: list = []

    def lazy_on_the_first_window(problem, served, *args, **kwargs):
        if not first:
            first.append((problem.t_s, problem.period))
        if (problem.t_s, problem.period) == first[0]:
            return np.zeros(problem.robot.nq), served
        return optimise(problem, served, *args, **kwargs)

    return lazy_on_the_first_window, first


def test_a_layout_whose_certificate_fails_gives_way_to_the_next(arm6):
    """A stand-in SQP that returns no deviation for the first layout's window: its certificate stays below the
    clearance through every re-optimisation, so that layout fails like one whose SQP fails, and the next (the
    whole trajectory) is planned and certified."""
    from cfpath.planning import Strategy

    lazy_on_the_first_window, first = _lazy_on_the_first_window()

    plan = cfpath.plan(arm6, cfpath.Scene([SPHERE]), arm6.home, ARM6_GOAL, 10.0, D0,
                       strategy=Strategy(solver=lazy_on_the_first_window))
    assert len(plan.windows) == 1 and plan.windows[0].period > first[0][1]
    assert_reaches_clearance(plan, D0, ["ball"])


def test_a_re_optimisation_that_changes_nothing_ends_the_layout(arm6):
    """A stand-in SQP that returns no deviation for the first layout's window: the first re-optimisation gives the
    same amplitudes (the same trajectory, whose certificate fell short), so the layout fails at once instead of
    certifying the same trajectory three more times; the next layout is planned and certified."""
    from cfpath.planning import Strategy

    lazy_on_the_first_window, _ = _lazy_on_the_first_window()
    events: list = []

    plan = cfpath.plan(arm6, cfpath.Scene([SPHERE]), arm6.home, ARM6_GOAL, 10.0, D0,
                       strategy=Strategy(solver=lazy_on_the_first_window, observe=events.append))
    first_layout = events[events.index("layout 0") + 1:events.index("layout 1")]
    assert first_layout == ["re-optimise"]
    assert_reaches_clearance(plan, D0, ["ball"])


def test_every_window_a_rescue_pass_reaches_is_rescued(arm6):
    """Three obstacles, three windows per layout, with an SQP that always fails: the first pass stops each layout at
    its first window, so the later windows are first optimised in the rescue pass; they are rescued there too."""
    from cfpath.planning import Strategy

    calls = []

    def failing(problem, served, clearance, low, high, names, **kwargs):
        calls.append(("optimise", problem.t_s))
        raise cfpath.PlanningError("stand-in", constraint="clearance", obstacle=names[0], amount=1e-3)

    def rescuing(problem, served, low, high, **kwargs):
        calls.append(("rescue", problem.t_s))
        return np.zeros(problem.robot.nq)  # accepted as an amplitude; the certificate rejects the plan later

    with pytest.raises(cfpath.PlanningError):
        cfpath.plan(arm6, cfpath.Scene(THREE), arm6.home, ARM6_GOAL, 10.0, D0,
                    strategy=Strategy(solver=failing, rescue=rescuing))
    first_rescue = calls.index(next(c for c in calls if c[0] == "rescue"))
    later = calls[first_rescue:]
    optimised = [k for k, (kind, _) in enumerate(later) if kind == "optimise"]
    assert optimised, "some window is first optimised in the rescue pass"
    for k in optimised:
        assert later[k + 1] == ("rescue", later[k][1]), "a failed SQP in the rescue pass is rescued at once"


def test_the_rescue_samples_the_box_and_lands_in_the_band():
    """A stand-in problem whose window minimum only clears the obstacle where joint 1 deviates by more than 0.5 rad
    in the negative direction (no gradient points there): the rescue finds it, deterministically, within the box."""
    from types import SimpleNamespace

    from cfpath.planning.fallbacks import rescue_window

    seen = []
    lb, ub = np.array([-1.0, -2.0, -1.0]), np.array([1.0, 0.3, 1.0])

    class Problem:
        robot = SimpleNamespace(nq=3)
        box = (lb, ub)

        def amplitude_box(self):
            return self.box

        def minima(self, a, threshold):
            seen.append((float(np.linalg.norm(a)), -0.01 + 0.1 * max(-a[1] - 0.5, 0.0)))
            return np.array([seen[-1][1]]), []

    low, high = 0.0204, 0.0209
    results = [rescue_window(Problem(), {0}, low, high) for _ in range(2)]
    np.testing.assert_array_equal(results[0], results[1])
    # the samples come smallest first, up to the first that clears (then the band search)
    first_clear = next(k for k, (_, m) in enumerate(seen) if m >= low)
    norms = [n for n, _ in seen[: first_clear + 1]]
    assert first_clear > 0 and norms == sorted(norms)
    a = results[0]
    assert np.all(a >= lb) and np.all(a <= ub)
    assert low <= -0.01 + 0.1 * max(-a[1] - 0.5, 0.0) <= high
    never = type("Never", (Problem,), {"minima": lambda self, a, threshold: (np.array([-0.01]), [])})
    assert rescue_window(never(), {0}, low, high) is None
    # a nominal at its velocity limit somewhere in the window leaves an empty box for that joint: nothing to sample
    empty = type("Empty", (Problem,), {"box": (np.array([-1.0, 0.1, -1.0]), np.array([1.0, -0.1, 1.0]))})
    assert rescue_window(empty(), {0}, low, high) is None


def test_a_rescued_amplitude_is_shrunk_to_the_minimum_norm_one():
    """A stand-in window whose minimum is linear in a, m(a) = -0.01 + w·a: from an amplitude in the band that
    deviates a joint that does not matter, the minimum-norm steps reach the analytic minimum-norm amplitude
    w (target + 0.01) / |w|²."""
    from types import SimpleNamespace

    from cfpath.planning.fallbacks import shrink

    w = np.array([0.3, 0.4, 0.0])

    def m(a):
        return -0.01 + float(w @ a)

    class Problem:
        robot = SimpleNamespace(nq=3)
        checker = SimpleNamespace(near_pairs=lambda q_c, o, band: [(0, m(q_c), w)])

        def minima(self, a, threshold):
            return np.array([m(a)]), [(0, m(a), np.array(a, dtype=float), 1.0, True, None)]

    low, high = 0.0204, 0.0209
    start = np.array([0.0, 0.0766, 0.5])
    assert low <= m(start) <= high
    lb, ub = np.full(3, -2.0), np.full(3, 2.0)
    a = shrink(Problem(), {0}, start, lb, ub, low, high)
    np.testing.assert_allclose(a, w * (0.5 * (low + high) + 0.01) / (w @ w), atol=1e-9)
    assert low <= m(a) <= high


def test_shrinking_halves_a_step_that_lands_short():
    """A stand-in window whose minimum drops, unseen by its linearisation at the start, as joint 2 leaves 0.5 rad:
    m(a) = -0.01 + 0.4 w·a - 0.05 (a_2 - 0.5)². The minimum-norm step (a_2 -> 0) lands short of the band, so it is
    halved until it clears; the amplitude gets smaller and stays in the band."""
    from types import SimpleNamespace

    from cfpath.planning.fallbacks import shrink

    w = np.array([0.3, 0.4, 0.0])
    evaluated = []

    def m(a):
        return -0.01 + 0.4 * float(w @ a) - 0.05 * (a[2] - 0.5) ** 2

    def gradient(a):
        return 0.4 * w + np.array([0.0, 0.0, -0.1 * (a[2] - 0.5)])

    class Problem:
        robot = SimpleNamespace(nq=3)
        checker = SimpleNamespace(near_pairs=lambda q_c, o, band: [(0, m(q_c), gradient(q_c))])

        def minima(self, a, threshold):
            evaluated.append(m(a))
            return np.array([m(a)]), [(0, m(a), np.array(a, dtype=float), 1.0, True, None)]

    low, high = 0.0204, 0.0209
    start = np.array([0.0, (0.5 * (low + high) + 0.01) / 0.16, 0.5])
    assert low <= m(start) <= high
    a = shrink(Problem(), {0}, start, np.full(3, -2.0), np.full(3, 2.0), low, high)
    assert low <= m(a) <= high
    assert np.linalg.norm(a) < np.linalg.norm(start) - 0.05
    assert any(value < low for value in evaluated), "some step landed short and was halved"


@pytest.mark.parametrize("name", ["arm6", "ur5", "panda"])
def test_every_amplitude_in_the_box_passes_the_limit_check(name, request):
    """The optimiser's amplitude box keeps the between-samples allowance of the final limit check: amplitudes at
    its corners pass that check, and a dense independent sampling stays within the position and velocity limits."""
    from cfpath.planning.limits import window_limit_excess
    from cfpath.planning.window import GRID, WindowProblem

    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(41)
    lower, upper = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    checked = 0
    for _ in range(12):
        start, goal = rng.uniform(lower, upper, size=(2, robot.nq))
        T = float(rng.uniform(2.0, 8.0))
        nominal = cfpath.Trajectory.quintic(start, goal, T)
        if np.any(nominal.velocity_bound() > robot.velocity_limit):
            continue
        t_s = float(rng.uniform(0.0, 0.6 * T))
        period = float(rng.uniform(0.3, T - t_s))
        kind = str(rng.choice(["cosine", "smooth"]))
        problem = WindowProblem(robot, cfpath.Scene([]), nominal, t_s, period, kind, GRID)
        lb, ub = problem.amplitude_box()
        assert np.all(lb <= 0.0) and np.all(ub >= 0.0)
        for _ in range(4):
            a = np.where(rng.random(robot.nq) < 0.5, lb, ub)  # a corner of the box
            traj = nominal.with_windows([cfpath.Window(t_s, period, a, kind)])
            pos, vel = window_limit_excess(robot, traj, [(problem, set())])
            assert pos.max() <= 1e-12 and vel.max() <= 1e-12
            q, qd, _ = traj(np.linspace(0.0, T, 20001))
            assert np.all(q <= robot.upper + 1e-12) and np.all(q >= robot.lower - 1e-12)
            assert np.all(np.abs(qd) <= robot.velocity_limit + 1e-12)
            checked += 1
    assert checked >= 20


def test_refining_a_window_grid_near_a_dip(arm6):
    """The certificate's re-optimisation samples the window finer around the dip it found: the dip's time and the
    midpoints to its neighbouring grid samples join the grid (times outside the window are ignored)."""
    from cfpath.planning.window import GRID, WindowProblem

    nominal = cfpath.Trajectory.quintic(arm6.home, ARM6_GOAL, 10.0)
    problem = WindowProblem(arm6, cfpath.Scene([SPHERE]), nominal, 2.0, 4.0, "cosine", GRID)
    before = problem.t.copy()
    problem.refine_near(3.3)
    left, right = before[before < 3.3].max(), before[before > 3.3].min()
    np.testing.assert_allclose(np.setdiff1d(problem.t, before), sorted([0.5 * (left + 3.3), 3.3, 0.5 * (3.3 + right)]))
    assert np.all(np.diff(problem.t) > 0) and problem.q_nom.shape == (len(problem.t), arm6.nq)
    problem.refine_near(7.5)
    assert len(problem.t) == len(before) + 3
    grid = problem.t.copy()
    problem.refine_near([2.55, 5.51, 9.0])  # several dips at once; 9.0 s is outside the window
    assert len(problem.t) == len(grid) + 6 and {2.55, 5.51} <= set(problem.t.tolist())


def test_local_minima_of_the_sampled_distance():
    from cfpath.planning.certify import DistanceSamples, local_minima

    t = np.linspace(0.0, 1.0, 11)
    d = np.array([[5, 3, 4, 2, 2.5, 6, 1, 7, 0.5, 0.8, 0.9], [9] * 11], dtype=float).T
    exact = np.ones(d.shape, dtype=bool)
    exact[6, 0] = False  # a lower bound, not a distance
    samples = DistanceSamples(t, d, np.zeros(10), exact)
    np.testing.assert_allclose(local_minima(samples, 3.5), [0.8, 0.3, 0.1])
    np.testing.assert_allclose(local_minima(samples, 3.5, most=1), [0.8])


def test_dips_the_certificate_finds_are_refined_all_at_once(panda):
    """A random three-sphere query whose 9.4 s window has a 33-sample grid: each certificate found the distance
    below d0 between grid samples somewhere else (t = 5.2, 3.5, 5.2, 5.1 s) and the planner gave up after three
    re-optimisations. Every low local minimum of the certificate's samples now joins the grid at once."""
    start = np.array([-0.5393753410910791, 0.9801920824330426, -1.9568286535054875, -2.8699071098139606,
                      0.8499575758317337, 2.78937833849763, -0.7282530853113822])
    goal = np.array([2.333196965811007, -1.2543279757872432, -1.8845989859596397, -2.4370498460253596,
                     1.0301076259341957, 2.1387077309978277, -0.3228676787887155])
    scene = cfpath.Scene([cfpath.Sphere([0.11099278471100307, -0.08272383308522241, 0.6648332731652884], 0.014777785054308788),
                          cfpath.Sphere([0.13769560446106047, -0.3771110198661562, 0.10429198273753917], 0.07752863512043744),
                          cfpath.Sphere([0.2162121592140177, -0.19758308826748044, 0.05084018359942358], 0.025363387693699536)])
    d0 = 0.011675377798655302
    plan = cfpath.plan(panda, scene, start, goal, 9.699881822523835, d0)
    assert_at_clearance(plan, d0)


def test_fixed_mode_reproduces_the_hand_computed_bump(arm6):
    A = np.array([0.0, 0.0, 0.0, 0.0, 0.5, 0.0])  # per-joint A of the literal form A (θ_f − θ_i)
    start, goal = arm6.home, ARM6_GOAL
    amplitude = cfpath.paper_amplitude(A, start, goal)
    # an obstacle the fixed bump clears: a small sphere beside the nominal's mid-course tool position
    q_mid = cfpath.Trajectory.quintic(start, goal, 10.0)(5.0)[0]
    tool = arm6.tool_position(q_mid)
    scene = cfpath.Scene([cfpath.Sphere(tool + [0.0, 0.0, -0.12], 0.02)])
    d_nom = dense_distances(arm6, scene, cfpath.Trajectory.quintic(start, goal, 10.0)(np.linspace(0, 10, 201))[0]).min()
    d0 = d_nom + 0.01  # the nominal comes closer than d0 → detected
    plan = cfpath.plan(arm6, scene, start, goal, 10.0, d0, amplitude=amplitude, period=4.0)
    assert plan.mode == "fixed" and len(plan.windows) == 1
    w = plan.windows[0]
    assert w.period == pytest.approx(4.0)
    np.testing.assert_allclose(w.amplitude, A * (goal - start))
    t = np.linspace(0.0, 10.0, 501)
    tau = t / 10.0
    P = 6 * tau**5 - 15 * tau**4 + 10 * tau**3
    tw = t - w.t_start
    Pp = np.where(((tw >= 0) & (tw <= 4.0))[:, None], A[None, :] * (1 - np.cos(2 * np.pi * tw / 4.0))[:, None], 0.0)
    expected = start + (goal - start) * (P[:, None] + Pp)  # Eq. 11 with P'(t) = A (1 − cos 2πt/T')
    np.testing.assert_allclose(plan.trajectory(t)[0], expected, atol=1e-12)
    assert dense_check(plan).min() >= d0


def test_literal_scalar_amplitude_cannot_go_around(arm6):
    with pytest.raises(cfpath.PlanningError) as err:
        cfpath.plan(arm6, cfpath.Scene([SPHERE]), arm6.home, ARM6_GOAL, 10.0, D0, amplitude=0.3, period=4.0)
    assert err.value.constraint == "clearance" and err.value.obstacle == "ball" and err.value.amount > 0


def test_goal_as_tool_pose_is_solved_by_ik(arm6):
    target = arm6.tool_pose(ARM6_GOAL).copy()
    plan = cfpath.plan(arm6, cfpath.Scene([SPHERE]), arm6.home, target, 10.0, D0)
    np.testing.assert_allclose(arm6.tool_pose(plan.goal), target, atol=1e-4)


def test_via_points(arm6):
    via = 0.5 * (arm6.home + ARM6_GOAL) + np.array([0.0, 0.2, 0.0, 0.0, 0.0, 0.0])
    plan = cfpath.plan(arm6, cfpath.Scene([]), arm6.home, ARM6_GOAL, 10.0, D0, via=[via])
    traj = plan.trajectory
    np.testing.assert_allclose(traj(traj.times[1])[0], via, atol=1e-12)
    np.testing.assert_allclose(traj(traj.times[1])[1], 0.0, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs, constraint, obstacle",
    [
        (dict(start=[0.0, 0.0, 1.5708, 0.0, 0.0, 0.0], scene=[cfpath.Sphere([0.58, 0.0, 0.32], 0.05, name="onstart")]), "clearance", "onstart"),
        (dict(goal=[0.0, 0.0, 1.5708, 0.0, 0.0, 0.0], start=[1.2, 0.4, 1.9, 0, 0.5, 0], scene=[cfpath.Sphere([0.58, 0.0, 0.32], 0.05, name="ongoal")]), "clearance", "ongoal"),
        (dict(duration=0.5), "velocity_limit", None),
        (dict(goal=np.array([[1, 0, 0, 3.0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])), "ik", None),
        (dict(scene=[cfpath.Box([0.45, 0.25, 0.45], [0.04, 1.6, 1.6], name="wall")], clearance=0.03), "clearance", "wall"),
    ],
)
def test_planning_errors_say_which_constraint_and_obstacle(arm6, kwargs, constraint, obstacle):
    args = dict(start=arm6.home, goal=ARM6_GOAL, duration=10.0, clearance=D0, scene=[SPHERE])
    args.update(kwargs)
    scene = cfpath.Scene(args.pop("scene"))
    with pytest.raises(cfpath.PlanningError) as err:
        cfpath.plan(arm6, scene, args["start"], args["goal"], args["duration"], args["clearance"])
    assert isinstance(err.value, ValueError)
    assert err.value.constraint == constraint
    assert err.value.obstacle == obstacle
    if constraint != "ik":
        assert err.value.amount > 0


def test_a_warm_start_far_above_the_band_is_scaled_into_it():
    """A re-optimisation's warm start can clear every served obstacle by far: no grid sample is near enough to be
    linearised (found when the scan's bounds were loosened: ``d.min()`` of an empty array). The SQP stops and the
    band search scales the amplitude down instead. A stand-in problem whose window minimum is -0.01 + 0.5 |a|_1."""
    from types import SimpleNamespace

    from cfpath.planning.solver import optimise_window

    class Problem:
        robot = SimpleNamespace(nq=3)
        b = np.linspace(0.0, 2.0, 33)
        t_s, period = 0.0, 1.0

        def amplitude_box(self):
            return np.full(3, -10.0), np.full(3, 10.0)

        def minima(self, a, threshold):
            m = -0.01 + 0.5 * float(np.abs(a).sum())
            # candidates only near the band; the linearisation (never reached here) would need a checker
            return np.array([m]), ([(0, m, np.zeros(3), 1.0, True, None)] if m < threshold else [])

    low, high = 0.0204, 0.0209
    a, served = optimise_window(Problem(), {0}, 0.02, low, high, ("ball",), start=np.ones(3))
    assert low <= -0.01 + 0.5 * np.abs(a).sum() <= high
    assert served == {0}


def test_each_window_layout_is_tried_once(arm6):
    """d0 = 0.17 m past a sphere the start is 0.172 m from: every layout fails. With a window twenty times the
    encounter, the first layout's window clips to [0, T], so the whole-trajectory layout is not tried again; the
    last pass (rescue by sampling) runs once for it, and reuses the window's problem."""
    from cfpath.planning import Strategy
    from cfpath.planning.fallbacks import rescue_window as rescue
    from cfpath.planning.solver import optimise_window as optimise

    optimised, rescued = [], []

    def recording_optimise(problem, *args, **kwargs):
        optimised.append((problem.t_s, problem.period))
        return optimise(problem, *args, **kwargs)

    def recording_rescue(problem, *args, **kwargs):
        rescued.append((problem.t_s, problem.period))
        return rescue(problem, *args, **kwargs)

    with pytest.raises(cfpath.PlanningError, match="ball") as err:
        cfpath.plan(arm6, cfpath.Scene([SPHERE]), arm6.home, ARM6_GOAL, 10.0, 0.17, window_scale=20.0,
                    strategy=Strategy(solver=recording_optimise, rescue=recording_rescue))
    assert err.value.constraint == "clearance"
    assert optimised == [(0.0, 10.0)]
    assert rescued == [(0.0, 10.0)]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(start=[0.0, 0.0, np.nan, 0.0, 0.0, 0.0]), "start"),
        (dict(goal=[0.0, 0.0]), "goal"),
        (dict(duration=-1.0), "duration"),
        (dict(clearance=-0.01), "clearance"),
        (dict(start=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), r"start: joint 'joint_3' \(3rd of 6\) = 0 rad is outside"),
    ],
)
def test_bad_arguments(arm6, kwargs, match):
    args = dict(start=arm6.home, goal=ARM6_GOAL, duration=10.0, clearance=D0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        cfpath.plan(arm6, cfpath.Scene([SPHERE]), args["start"], args["goal"], args["duration"], args["clearance"])


def random_windowed_trajectories(robot, seed: int, n: int = 5):
    """``n`` seeded 3 s quintics between random configurations, each with one random cosine window."""
    rng = np.random.default_rng(seed)
    lower = np.maximum(robot.lower, -np.pi)
    upper = np.minimum(robot.upper, np.pi)
    for _ in range(n):
        a, b = rng.uniform(lower, upper, size=(2, robot.nq))
        window = cfpath.Window(0.5, 2.0, rng.normal(scale=0.2, size=robot.nq))
        yield cfpath.Trajectory.quintic(a, b, 3.0).with_windows([window])


def test_certificate_bounds_the_dense_minimum_on_random_trajectories(arm6):
    scene = cfpath.Scene(THREE)
    checker = scene.checker(arm6)
    for traj in random_windowed_trajectories(arm6, 21):
        cert = cfpath.certify(checker, traj, tolerance=2e-4)
        dense = dense_distances(arm6, scene, traj(np.linspace(0, 3.0, 6001))[0])
        assert cert.lower_bound <= dense.min() + 1e-9
        assert cert.lower_bound >= dense.min() - 2e-4 - 3e-6  # tolerance + the 2 µm GJK allowance
        assert np.all(cert.obstacle_lower_bound <= dense.min(axis=0) + 1e-9)


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_certificate_with_the_box_reach_bounds_the_dense_minimum(name, request):
    """Moves of the first joints with small deviations, past a sphere by the tool: the certificate uses the reach
    over the configurations visited (much tighter than the configuration-independent one) and stays a lower bound
    of a dense independent re-check, within its tolerance."""
    from cfpath.planning.certify import _box_reach

    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(31)
    for _ in range(4):
        start = robot.home + rng.uniform(-0.3, 0.3, robot.nq)
        goal = start.copy()
        goal[: 2] += rng.uniform(-1.0, 1.0, 2)
        traj = cfpath.Trajectory.quintic(start, goal, 3.0).with_windows(
            [cfpath.Window(0.5, 2.0, rng.normal(scale=0.05, size=robot.nq))]
        )
        q_mid = traj(1.5)[0]
        scene = cfpath.Scene([cfpath.Sphere(robot.tool_position(q_mid) + rng.normal(scale=0.05, size=3), 0.05)])
        checker = scene.checker(robot)
        assert _box_reach(checker, traj, 0.0, 3.0) is not None, "the box reach is used on these moves"
        cert = cfpath.certify(checker, traj, tolerance=2e-4)
        dense = dense_distances(robot, scene, traj(np.linspace(0, 3.0, 6001))[0])
        assert cert.lower_bound <= dense.min() + 1e-9
        assert cert.lower_bound >= dense.min() - 2e-4 - 3e-6


def test_a_sufficient_level_loosens_the_certificate_only_down_to_it(arm6):
    """``sufficient``: a bound need only reach min(sampled − tolerance, sufficient), never looser than max_gap."""
    scene = cfpath.Scene(THREE)
    checker = scene.checker(arm6)
    tol, gap = 2e-4, 3e-3
    for traj in random_windowed_trajectories(arm6, 5):
        dense = dense_distances(arm6, scene, traj(np.linspace(0, 3.0, 6001))[0]).min()
        tight = cfpath.certify(checker, traj, tolerance=tol)
        for sufficient in (dense - 1e-3, dense - 5e-3, dense + 1e-3):
            cert = cfpath.certify(checker, traj, tolerance=tol, sufficient=sufficient, max_gap=gap)
            assert cert.lower_bound <= dense + 1e-9
            expected = max(dense - gap, min(dense - tol, sufficient))  # what the bound must reach, dense ≈ sampled
            assert cert.lower_bound >= expected - 3e-6
        assert cfpath.certify(checker, traj, tolerance=tol, sufficient=dense - 1e-3, max_gap=gap).samples < tight.samples


def test_fixed_amplitude_beyond_the_joint_limits_is_refused(arm6):
    q_mid = cfpath.Trajectory.quintic(arm6.home, ARM6_GOAL, 10.0)(5.0)[0]
    scene = cfpath.Scene([cfpath.Sphere(arm6.tool_position(q_mid) + [0.0, 0.0, -0.12], 0.02)])
    amplitude = np.array([0.0, 0.0, 0.0, 0.0, 1.5, 0.0])  # joint 5 would peak at 0.5 + 3 rad > π/2
    with pytest.raises(cfpath.PlanningError) as err:
        cfpath.plan(arm6, scene, arm6.home, ARM6_GOAL, 10.0, 0.13, amplitude=amplitude, period=4.0)
    assert err.value.constraint == "joint_limit" and err.value.amount > 1.0


def test_smooth_bump_plans_are_rest_to_rest_and_certified(arm6):
    plan = cfpath.plan(arm6, cfpath.Scene([SPHERE]), arm6.home, ARM6_GOAL, 10.0, D0, bump_kind="smooth")
    assert plan.windows and all(w.bump == "smooth" for w in plan.windows)
    for t in (0.0, 10.0):
        _, qd, qdd = plan.trajectory(t)
        np.testing.assert_allclose(qd, 0.0, atol=1e-12)
        np.testing.assert_allclose(qdd, 0.0, atol=1e-12)
    assert_reaches_clearance(plan, D0, ["ball"])


def test_period_longer_than_the_duration_is_an_error(arm6):
    with pytest.raises(ValueError, match="longer than the duration"):
        cfpath.plan(arm6, cfpath.Scene([SPHERE]), arm6.home, ARM6_GOAL, 10.0, D0, period=20.0)


def test_windows_shifted_to_keep_the_users_period_do_not_break_the_certificate(arm6):
    """A window at the start, shifted inside [0, T] to keep its period, overlapped its neighbour: the certificate
    was seeded with samples that had seen only one of the two deviations (found by an audit)."""
    start, goal, via = arm6.home.copy(), arm6.home.copy(), arm6.home.copy()
    start[0], goal[0] = -2.5, 2.5
    nominal = cfpath.Trajectory.through(np.array([start, via, goal]), 10.0)
    obstacles = []
    for name, tc in (("a", 2.0), ("b", 8.5)):  # below the tool, 2 cm into it
        q = nominal(tc)[0]
        probe = cfpath.Sphere(arm6.tool_position(q) - [0, 0, 0.2], 0.05)
        gap = cfpath.Scene([probe]).distances(arm6, q)[0]
        obstacles.append(cfpath.Sphere(probe.center + [0, 0, gap + 0.02], 0.05, name=name))
    probe = cfpath.Sphere(arm6.tool_position(via) + [0, 0, 0.2], 0.03)
    gap = cfpath.Scene([probe]).distances(arm6, via)[0]
    obstacles.append(cfpath.Sphere(probe.center + [0, 0, 0.06 - gap], 0.03, name="c"))
    plan = cfpath.plan(arm6, cfpath.Scene(obstacles), start, goal, 10.0, 0.03, period=6.0, via=[via])
    dense = dense_check(plan, 8001).min()
    assert plan.min_clearance <= dense + 1e-9 and dense >= 0.03 - 1e-9


def test_minimum_norm_step_matches_a_general_qp_solver():
    """The SQP step min ‖a‖² s.t. G a >= r, lb <= a <= ub (fast KKT path and dual NNLS) against SLSQP."""
    from scipy.optimize import minimize

    from cfpath.planning.qp import min_norm

    rng = np.random.default_rng(3)
    for trial in range(60):
        m = int(rng.integers(1, 4))
        G = rng.normal(size=(m, 6))
        r = rng.normal(scale=0.5, size=m) + 0.3
        half = rng.uniform(0.05, 2.0, size=6) if trial % 2 else np.full(6, np.inf)  # odd trials: a binding box
        lb, ub = -half, half
        a = min_norm(G, r, lb, ub)
        finite = np.isfinite(half)
        ref = minimize(lambda x: x @ x, np.zeros(6), jac=lambda x: 2 * x, method="SLSQP",
                       bounds=[(lo if f else None, hi if f else None) for lo, hi, f in zip(lb, ub, finite)],
                       constraints=[{"type": "ineq", "fun": lambda x, G=G, r=r: G @ x - r,
                                     "jac": lambda x, G=G: G}],
                       options={"ftol": 1e-12, "maxiter": 500})
        if not ref.success or np.any(G @ ref.x < r - 1e-7):
            continue  # infeasible: the planner checks feasibility itself
        assert np.all(G @ a >= r - 1e-7) and np.all(a >= lb - 1e-9) and np.all(a <= ub + 1e-9)
        np.testing.assert_allclose(a @ a, ref.x @ ref.x, rtol=1e-6, atol=1e-9)


def test_window_limit_check_bounds_the_dense_excess(arm6):
    """The limit check inside optimised windows (from the windows' own grids) bounds the densely sampled excess."""
    from cfpath.planning.limits import window_limit_excess
    from cfpath.planning.window import WindowProblem

    plan = cfpath.plan(arm6, cfpath.Scene(THREE), arm6.home, ARM6_GOAL, 10.0, D0)
    problems = [(WindowProblem(arm6, plan.scene, plan.nominal, w.t_start, w.period, w.bump, 17), set())
                for w in plan.windows]
    pos, vel = window_limit_excess(arm6, plan.trajectory, problems)
    t = np.concatenate([np.linspace(w.t_start, w.t_end, 20001) for w in plan.windows])
    q, qd, _ = plan.trajectory(t)
    dense_pos = np.maximum(q.max(axis=0) - arm6.upper, arm6.lower - q.min(axis=0))
    dense_vel = np.abs(qd).max(axis=0) - arm6.velocity_limit
    assert np.all(pos >= dense_pos - 1e-12) and np.all(vel >= dense_vel - 1e-12)
    assert np.all(vel <= dense_vel + 0.05 * arm6.velocity_limit)  # and not uselessly loose


def test_a_loose_seeded_bound_does_not_loosen_the_certificate(arm6):
    """A seed entry that is only a (valid, loose) lower bound must be computed when it would set the certificate
    (found by an audit: it became the certificate, 10 mm below the documented tightness)."""
    traj = cfpath.Trajectory.quintic(arm6.home, ARM6_GOAL, 10.0)
    scene = cfpath.Scene([cfpath.Sphere([0.35, 0.25, 0.55], 0.05)])
    checker = scene.checker(arm6)
    t = np.linspace(0.0, 10.0, 401)
    d = np.array([checker.distances(q) for q in traj(t)[0]])
    exact = np.ones_like(d, dtype=bool)
    k = int(np.argmax(d[:, 0]))
    d[k, 0] = d.min() - 0.01  # a valid lower bound where the sphere is farthest
    exact[k, 0] = False
    cert = cfpath.certify(checker, traj, tolerance=2.5e-4, seed=(t, d, exact))
    dense = dense_distances(arm6, scene, traj(np.linspace(0.0, 10.0, 20001))[0]).min()
    assert dense - 2.5e-4 - 3e-6 <= cert.lower_bound <= dense + 1e-9


def test_a_users_period_is_centred_on_the_whole_group_of_encounters():
    """Overlapping encounters share a window; with a user period it was centred on the first one's closest approach
    and could leave the second one's too-close stretch outside (found by an audit)."""
    from cfpath.planning.encounters import Encounter, window_spans

    first = Encounter(frozenset([0]), 2.0, 3.0, 2.2)
    second = Encounter(frozenset([1]), 2.8, 4.6, 4.4)
    ((t0, length, obstacles, _),) = window_spans([first, second], 10.0, 3.0, 2.0)
    assert obstacles == {0, 1} and length == pytest.approx(3.0)
    assert t0 <= 2.0 and t0 + length >= 4.6  # the whole too-close stretch [2.0, 4.6] lies in the window


def test_plan_reads_short_and_its_summary_lists_windows_and_obstacles(arm6):
    scene = cfpath.Scene([cfpath.Sphere([0.35, 0.25, 0.40], 0.05, name="ball")])
    plan = cfpath.plan(arm6, scene, arm6.home, [1.2, 0.4, 1.9, 0, 0.5, 0], 10.0, 0.05)
    text = repr(plan)
    assert len(text) < 200 and "optimised" in text and f"{plan.min_clearance:.4g}" in text
    table = plan.summary().splitlines()
    assert any(f"{plan.windows[0].t_start:.3f}" in line and "ball" in line for line in table)
    assert any(line.startswith("ball") and f"{plan.obstacle_clearance['ball']:.5g}" in line for line in table)

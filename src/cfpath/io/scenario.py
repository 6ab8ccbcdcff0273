"""Scenario files (TOML): robot, start, goal, duration, clearance, obstacles, controller and plant.

Schema (SI units; ``#`` marks optional fields and their defaults)::

    robot = "arm6"               # bundled name, example-robot-data name, or URDF path (relative to the file)
    # tool_frame = "tool"        # default: the robot's own
    start = [0.0, 0.0, 1.5708, 0.0, 0.0, 0.0]   # rad, or "home"
    goal  = [1.2, 0.4, 1.9, 0.0, 0.5, 0.0]      # rad; or a tool pose:  [goal]  position = [x, y, z]  rpy = [r, p, y]
    #                                           # (m and rad, base frame; rpy is required: no silent orientation),
    #                                           # or a tool position:  [goal]  position = [x, y, z]  orientation = "free"
    #                                           # (position-only IK from the start: the least joint motion)
    # via = [[...], ...]         # rad, via configurations (rest-to-rest segments)
    # stop = true                # false: one C² trajectory that keeps moving through the vias
    duration = 10.0              # s; or "min-time" (shortest within the limits) or "min-energy" (needs max_duration)
    # max_duration = 6.0         # s, the deadline of "min-energy" (an upper bound for "min-time")
    # effort_margin = 0.0        # fraction of the effort limits "min-time"/"min-energy" keep free, in [0, 1)
    clearance = 0.05             # m, the paper's d0
    # self_clearance = 0.005     # m, kept between self-collision pairs; false: no self-collision planning
    # allowed = [["base_link", "table"]]  # [link, obstacle] contacts not planned against
    # bump = "cosine"            # "cosine" (Eq. 12) or "smooth" (C²)
    # amplitude = [0, 0.16, 0.08, 0, 0, 0]  # fixed mode: amplitude vector a [rad], or a scalar A = the paper's
    #                                       # literal a = A (θf − θi)
    # paper_A = [0, 0.4, 0.25, 0, 0, 0]     # fixed mode, alternative: per-joint A of the literal a = A ⊙ (θf − θi)
    # period = 4.0               # s, window period T'
    # dt = 0.001                 # s, control and integration step (>= 1 µs, <= duration / 10)
    # fallback = "ompl"          # where the local method cannot clear: a global route (OMPL RRT-Connect), certified
    # seed = 0                   # seed of that route's search (same file, same plan)

    [limits]                     # optional, per joint: one number or a list (rad or m based units); without it
    #                            # the generic 5 rad/s², 50 rad/s³ (every plan keeps them too)
    # acceleration = 5.0         # rad/s²: checked by every plan (arm6 has documented ones)
    # jerk = 50.0                # rad/s³: checked on C² trajectories (smooth bump, no cosine window)

    [[obstacles]]
    type = "sphere"              # sphere | box | cylinder | capsule | mesh
    center = [0.35, 0.25, 0.40]  # m
    radius = 0.05                # m
    # name = "ball"
    # box: size = [x, y, z]; cylinder/capsule: radius, length; box/cylinder/capsule/mesh: rpy = [r, p, y] rad
    # mesh: path = "part.stl" (relative to the file), scale = 1.0
    # [obstacles.motion]         # optional, any kind (cfpath.geometry.moving); the fields above are its pose at t = 0
    # velocity = [0, 0.2, 0]     # m/s; angular_velocity = [0, 0, 0.5] rad/s about the centre
    # times = [0, 2]; positions = [[...], [...]]   # or waypoints: s, m (the centre; held outside)

    [controller]                 # optional
    type = "ctc"                 # ctc (computed torque, Eq. 16) | pd (PD + gravity)
    # omega = 20.0               # rad/s natural frequency of the default critically damped gains
    # kp = 400.0                 # scalar or per joint: ctc 1/s² (per unit inertia), pd N·m/rad
    # kv = 40.0                  # scalar or per joint: ctc 1/s, pd N·m·s/rad
    #                            # pd without kp and kv: inertia-matched gains from omega (default 20 rad/s)

    [plant]                      # optional model mismatch of the simulated arm
    # payload = 0.5              # kg at the tool
    # payload_com = [0, 0, 0]    # m, in the tool frame
    # mass_scale = 1.0           # every link's mass and inertia × this

A ``[goal]`` table is solved by inverse kinematics from the start (:mod:`cfpath.model.ik`); an unreachable one is a
:class:`~cfpath.errors.PlanningError` that gives the goal's distance from the arm's base, the arm's reach and how
close the tool gets.

Every field is validated; a bad value raises :class:`~cfpath.errors.ScenarioError` naming the field, the value and
why. Unknown fields are errors too (a typo must not be silently ignored). Physical ranges: positions and lengths
within ±:data:`~cfpath._validate.MAX_COORDINATE` (1 km), ``dt`` and ``period`` at least
:data:`~cfpath._validate.MIN_STEP` (1 µs), at most :data:`~cfpath.control.simulate.MAX_STEPS` steps. A file must
be UTF-8 TOML of at most :data:`MAX_FILE_BYTES`, nested at most a few hundred levels.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._stderr import captured_stderr
from .._validate import MIN_STEP
from ..control.simulate import MAX_STEPS
from ..errors import CfpathError, ScenarioError
from ..geometry import Obstacle
from ..geometry.scene import Scene
from ..model import Robot, load_robot
from ..model.collision import DEFAULT_SELF_CLEARANCE
from ..model.ik import ToolGoal, goal_configuration
from ..trajectory import paper_amplitude
from ._scenario_fields import _check_keys, _goal, _number, _resolve, _show, _unprefixed, _vector
from ._scenario_tables import controller_table, obstacles_table, plant_table, self_collision_fields
from ._scenario_timing import timing_fields

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["MAX_FILE_BYTES", "Scenario", "load_scenario", "parse_scenario"]

#: Largest scenario file accepted [bytes] (a scenario is a few hundred bytes; a mesh goes in its own file).
MAX_FILE_BYTES = 1 << 20

_TOP = {"robot", "tool_frame", "start", "goal", "via", "duration", "clearance", "bump", "amplitude", "paper_A", "period",
        "dt", "fallback", "seed", "stop", "max_duration", "effort_margin", "limits", "self_clearance", "allowed",
        "obstacles", "controller", "plant"}



@dataclass(frozen=True)
class Scenario:
    """A validated scenario. Build the objects with :meth:`load_robot`, :meth:`scene`, :meth:`plan_arguments`.

    Attributes:
        source: The file it came from (``None`` for a parsed string).
        robot: Robot spec (name or absolute URDF path).
        tool_frame: Tool frame override, or ``None``.
        start: Start configuration [rad], or ``None`` for the robot's home.
        goal: Goal configuration [rad], a 4×4 tool pose, or a position-only :class:`~cfpath.model.ik.ToolGoal`
            (``orientation = "free"``).
        via: Via configurations ``(m, nq)`` [rad] (``m`` may be 0).
        duration: Total duration [s], or ``"min-time"`` / ``"min-energy"``.
        clearance: Minimum distance d0 [m].
        bump: ``"cosine"`` or ``"smooth"``.
        amplitude: Fixed-mode amplitude (scalar A or vector [rad]) or ``None`` (optimised mode).
        paper_A: Fixed-mode per-joint A of the literal form ``a = A ⊙ (θf − θi)``, or ``None``.
        period: Window period T' [s] or ``None``.
        dt: Control and integration step [s].
        fallback: ``"ompl"`` for the global route where the local method fails (see :func:`cfpath.plan`), or ``None``.
        seed: Seed of the global route's search.
        obstacles: The obstacles.
        controller: ``{"type": "ctc"|"pd", "omega": ..., "kp": ..., "kv": ...}`` (gains may be absent).
        plant: ``{"payload": kg, "payload_com": (3,), "mass_scale": factor}``.
        stop: Rest at every via (default) or keep moving through them.
        max_duration: Deadline of ``"min-energy"`` [s], or ``None``.
        effort_margin: Fraction of the effort limits kept free by ``"min-time"``/``"min-energy"``.
        limits: ``{"acceleration": ..., "jerk": ...}`` overrides (a number or ``(nq,)``), possibly empty.
        self_clearance: Distance kept between self-collision pairs [m], or ``None`` (not planned).
        allowed: ``(link, obstacle)`` contacts not planned against (:class:`~cfpath.Scene`'s ``allowed``).
    """

    source: Path | None
    robot: str
    tool_frame: str | None
    start: np.ndarray | None
    goal: np.ndarray | ToolGoal
    via: np.ndarray
    duration: float | str
    clearance: float
    bump: str = "cosine"
    amplitude: float | np.ndarray | None = None
    paper_A: np.ndarray | None = None
    period: float | None = None
    dt: float = 1e-3
    fallback: str | None = None
    seed: int = 0
    obstacles: tuple[Obstacle, ...] = ()
    controller: dict[str, Any] = field(default_factory=lambda: {"type": "ctc"})
    plant: dict[str, Any] = field(default_factory=dict)
    stop: bool = True
    max_duration: float | None = None
    effort_margin: float = 0.0
    limits: dict[str, Any] = field(default_factory=dict)
    self_clearance: float | None = DEFAULT_SELF_CLEARANCE
    allowed: tuple[tuple[str, str], ...] = ()

    def load_robot(self) -> Robot:
        """The scenario's robot, with its nq checked against start, goal, via and amplitude."""
        try:
            with captured_stderr():  # urdfdom prints its parse errors to fd 2; the RobotError says it in one line
                robot = load_robot(self.robot, self.tool_frame)
        except CfpathError as exc:
            raise ScenarioError("robot", str(exc)) from exc
        if self.limits:
            try:
                robot = robot.with_limits(**self.limits)
            except ValueError as exc:
                raise ScenarioError("limits", str(exc)) from exc
        joint_goal = self.goal if isinstance(self.goal, np.ndarray) and self.goal.ndim == 1 else None
        for name, value in (("start", self.start), ("goal", joint_goal)):
            if value is not None and value.shape != (robot.nq,):
                raise ScenarioError(name, f"has {value.size} values but robot {robot.name!r} has {robot.nq} joints")
            if value is not None:
                try:
                    robot.check_configuration(value, name)
                except ValueError as exc:
                    raise ScenarioError(name, _unprefixed(exc, name)) from exc
        if self.via.size and self.via.shape[1] != robot.nq:
            raise ScenarioError("via", f"rows have {self.via.shape[1]} values but robot {robot.name!r} has {robot.nq} joints")
        for k, row in enumerate(self.via):
            try:
                robot.check_configuration(row, f"via[{k}]")
            except ValueError as exc:
                raise ScenarioError(f"via[{k}]", _unprefixed(exc, f"via[{k}]")) from exc
        if isinstance(self.amplitude, np.ndarray) and self.amplitude.shape != (robot.nq,):
            raise ScenarioError("amplitude", f"has {self.amplitude.size} values but robot {robot.name!r} has {robot.nq} joints")
        if self.paper_A is not None and self.paper_A.ndim == 1 and self.paper_A.shape != (robot.nq,):
            raise ScenarioError("paper_A", f"has {self.paper_A.size} values but robot {robot.name!r} has {robot.nq} joints")
        if self.paper_A is not None and (joint_goal is None or self.via.size):
            raise ScenarioError("paper_A", "needs a joint-space goal and no via points (it scales θf − θi)")
        for key in ("kp", "kv"):
            gain = self.controller.get(key)
            if isinstance(gain, np.ndarray) and gain.shape != (robot.nq,):
                raise ScenarioError(f"controller.{key}", f"has {gain.size} values but the robot has {robot.nq} joints")
        return robot

    def scene(self) -> Scene:
        """The obstacles as a Scene."""
        try:
            return Scene(self.obstacles, allowed=self.allowed)
        except ValueError as exc:
            raise ScenarioError("allowed", str(exc)) from exc

    def plan_arguments(self, robot: Robot) -> dict[str, Any]:
        """Keyword arguments for :func:`cfpath.plan` (robot and scene excluded).

        A position-only goal (``orientation = "free"``) is solved here, by :func:`cfpath.model.ik.goal_configuration`
        from the start with IK seed 0, and passed as a configuration; a 4×4 pose goal is passed as it is.

        Raises:
            PlanningError: ``constraint="ik"``: the position-only goal is out of reach (see
                :func:`cfpath.model.ik.solve_ik`).
        """
        start = robot.home if self.start is None else self.start
        goal = goal_configuration(robot, self.goal, start) if isinstance(self.goal, ToolGoal) else self.goal
        amplitude = self.amplitude
        if self.paper_A is not None:
            amplitude = paper_amplitude(self.paper_A, start, goal)
        return {
            "start": start,
            "goal": goal,
            "duration": self.duration,
            "clearance": self.clearance,
            "via": self.via if self.via.size else None,
            "amplitude": amplitude,
            "period": self.period,
            "bump_kind": self.bump,
            "fallback": self.fallback,
            "seed": self.seed,
            "stop": self.stop,
            "max_duration": self.max_duration,
            "effort_margin": self.effort_margin,
            "self_clearance": self.self_clearance,
        }

    def plant_robot(self, robot: Robot) -> Robot:
        """The simulated plant: the robot with the scenario's payload and mass scale (the robot itself if none)."""
        plant = robot
        if self.plant.get("mass_scale", 1.0) != 1.0:
            plant = plant.with_mass_scale(self.plant["mass_scale"])
        if self.plant.get("payload", 0.0) > 0.0:
            plant = plant.with_payload(self.plant["payload"], self.plant.get("payload_com", (0.0, 0.0, 0.0)))
        return plant



def parse_scenario(data: dict[str, Any], base: Path = Path("."), source: Path | None = None) -> Scenario:
    """Validate a scenario given as a parsed TOML table; relative paths resolve against ``base``.

    Raises:
        ScenarioError: The first invalid field, with its value and why.
    """
    _check_keys(data, _TOP, "")
    for key in ("robot", "goal", "duration", "clearance"):
        if key not in data:
            raise ScenarioError(key, "missing (required: robot, start, goal, duration, clearance)")
    if "start" not in data:
        raise ScenarioError("start", 'missing (a list of joint angles [rad], or "home")')
    robot = data["robot"]
    if not isinstance(robot, str) or not robot:
        raise ScenarioError("robot", f"must be a robot name or URDF path string, got {_show(robot)}")
    if robot.lower().endswith(".urdf"):
        robot = str(_resolve(robot, "robot", base))
    tool_frame = data.get("tool_frame")
    if tool_frame is not None and (not isinstance(tool_frame, str) or not tool_frame):
        raise ScenarioError("tool_frame", f"must be a frame name string, got {_show(tool_frame)}")
    start = None if data["start"] == "home" else _vector(data["start"], "start")
    goal = _goal(data["goal"])
    via_value = data.get("via", [])
    if not isinstance(via_value, list):
        raise ScenarioError("via", f"must be a list of configurations, got {_show(via_value)}")
    via_rows = [_vector(v, f"via[{k}]") for k, v in enumerate(via_value)]
    if via_rows and len({len(v) for v in via_rows}) != 1:
        raise ScenarioError("via", "all via configurations must have the same number of joints")
    via = np.array(via_rows) if via_rows else np.zeros((0, 0))
    duration, max_duration, effort_margin, stop, limits = timing_fields(data)
    horizon = duration if isinstance(duration, float) else max_duration
    clearance = _number(data["clearance"], "clearance", nonnegative=True)
    bump = data.get("bump", "cosine")
    if bump not in ("cosine", "smooth"):
        raise ScenarioError("bump", f'must be "cosine" or "smooth", got {_show(bump)}')
    amplitude = data.get("amplitude")
    if amplitude is not None:
        amplitude = _vector(amplitude, "amplitude") if isinstance(amplitude, list) else _number(amplitude, "amplitude")
    paper_A = data.get("paper_A")
    if paper_A is not None:
        if amplitude is not None:
            raise ScenarioError("paper_A", "give either amplitude or paper_A, not both")
        paper_A = _vector(paper_A, "paper_A") if isinstance(paper_A, list) else np.array(_number(paper_A, "paper_A"))
    period = data.get("period")
    if period is not None:
        period = _number(period, "period", positive=True, bound=(MIN_STEP, math.inf, "s"))
        if isinstance(duration, str):
            raise ScenarioError("period", f"is in seconds of a given duration: with duration = {duration!r} leave it "
                                          "to the planner")
        if period > duration:
            raise ScenarioError("period", f"{period} s is longer than the duration {duration} s")
    dt = _number(data.get("dt", 1e-3), "dt", positive=True, bound=(MIN_STEP, math.inf, "s"))
    if isinstance(duration, float) and dt > 0.1 * duration:
        raise ScenarioError("dt", f"{dt} s is too coarse for a {duration} s trajectory (at most duration / 10)")
    if horizon is not None and horizon / dt > MAX_STEPS:
        raise ScenarioError("dt", f"duration / dt = {horizon:g} s / {dt:g} s is more than the {MAX_STEPS} steps a "
                                  "rollout may take (cfpath.control.simulate.MAX_STEPS)")
    fallback = data.get("fallback")
    if fallback is not None and fallback != "ompl":
        raise ScenarioError("fallback", f'must be "ompl" (a global route where the local method fails), got {_show(fallback)}')
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32:
        raise ScenarioError("seed", f"must be an integer in [0, 2**32), got {_show(seed)}")
    obstacles = obstacles_table(data, base)
    controller = controller_table(data)
    plant = plant_table(data)
    self_clearance, allowed = self_collision_fields(data)

    return Scenario(
        source=source, robot=robot, tool_frame=tool_frame, start=start, goal=goal, via=via, duration=duration,
        clearance=clearance, bump=bump, amplitude=amplitude, paper_A=paper_A, period=period, dt=dt, fallback=fallback,
        seed=seed, obstacles=obstacles, controller=controller, plant=plant, stop=stop, max_duration=max_duration,
        effort_margin=effort_margin, limits=limits, self_clearance=self_clearance, allowed=allowed,
    )


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file.

    Raises:
        ScenarioError: Unreadable file, TOML syntax error, or an invalid field.
    """
    path = Path(path)
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(str(path), f"cannot read the scenario file: {exc.strerror or exc}") from exc
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError(str(path), f"larger than {MAX_FILE_BYTES} bytes: not a scenario file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        kind = "UTF-16 text" if raw[:2] in (b"\xff\xfe", b"\xfe\xff") else "binary or not UTF-8"
        raise ScenarioError(str(path), f"not a UTF-8 text file ({kind}: byte {exc.start} is {raw[exc.start]:#04x}); "
                                       "save it as UTF-8 TOML") from None
    if "\x00" in text:
        raise ScenarioError(str(path), "contains NUL bytes: a binary file, not a TOML scenario")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(path), f"not valid TOML: {' '.join(str(exc).split())}") from exc
    except RecursionError:
        raise ScenarioError(str(path), "not a usable TOML file: arrays or tables nested too deeply") from None
    try:
        return parse_scenario(data, base=path.resolve().parent, source=path)
    except RecursionError:
        raise ScenarioError(str(path), "values nested too deeply to be a scenario") from None

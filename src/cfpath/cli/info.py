"""The text of ``cfpath info``: a robot's joints with their units and limits, self-collision, reach and tool pose."""

from __future__ import annotations

import math

import numpy as np

from ..model import Robot, robot_summaries

__all__ = ["robot_list", "robot_text"]


def robot_list() -> str:
    """Every robot name ``load_robot`` accepts, with its one-line description."""
    summaries = robot_summaries()
    width = max(map(len, summaries))
    lines = [f"{name:<{width}}  {text}" for name, text in summaries.items()]
    lines.append("or a path to a URDF file (cfpath info path/to/robot.urdf)")
    return "\n".join(lines)


def _quantity(value: float, unit: str, digits: int = 4) -> str:
    if not math.isfinite(value):
        return "not given"
    return f"{round(value, 12) + 0.0:.{digits}g} {unit}"


def _table(rows: list[list[str]], right: set[int]) -> list[str]:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return ["  ".join(c.rjust(w) if i in right else c.ljust(w) for i, (c, w) in enumerate(zip(r, widths))).rstrip()
            for r in rows]


def _vector(v) -> str:
    return "[" + ", ".join(f"{round(float(x), 4) + 0.0:.4f}" for x in v) + "]"  # + 0.0: no "-0.0000"


def robot_text(robot: Robot) -> str:
    """What ``cfpath info ROBOT`` prints: joints (1-based number, name, type, units, position limits, home,
    velocity and effort limits, moved mass; a limit the URDF does not give reads "not given", a continuous joint's
    position limits "none"), self-collision pairs,
    reach, and the tool pose at home as position, rpy, quaternion and a ready-to-paste scenario ``[goal]``."""
    import pinocchio as pin

    from ..model.ik import reach

    source = f"URDF {robot.urdf_path}" + (f", SRDF {robot.srdf_path}" if robot.srdf_path is not None else "")
    lines = [f"robot {robot.name}: {robot.nq} joints, tool frame {robot.tool_frame!r}, {source}"]
    rows = [["#", "joint", "type", "lower", "upper", "home", "velocity limit", "effort limit", "moved mass"]]
    for j, name in enumerate(robot.joint_names):
        unit, kind = robot.unit(j), robot.joint_type(j)
        bounds = ["none", "none"] if kind == "continuous" else [_quantity(robot.lower[j], unit, 5),
                                                                 _quantity(robot.upper[j], unit, 5)]
        rows.append([
            str(j + 1), name, kind, *bounds, _quantity(robot.home[j], unit, 5),
            _quantity(robot.velocity_limit[j], robot.unit(j, 1)), _quantity(robot.effort_limit[j], robot.unit(j, -1)),
            f"{robot.link_masses[j]:.3f} kg",
        ])
    lines += _table(rows, right={0, 3, 4, 5, 6, 7, 8})
    lines.append(f"total moving mass {robot.total_mass:.3f} kg")
    self_collision = robot.self_collision
    how = (f"from the SRDF {robot.srdf_path.name}" if robot.srdf_path is not None else
           "sampled: links not adjacent and not always in contact")
    skipped = len(self_collision.skipped_at_home)
    extra = f"; {skipped} more in contact at home, not checked" if skipped else ""
    n = len(self_collision.pairs)
    lines.append(f"self-collision: {n} link pair{'' if n == 1 else 's'} checked ({how}{extra})")
    r = reach(robot)
    if r.joint:
        lines.append(f"reach: the tool frame gets at most {r.radius:.3f} m from the origin of joint {r.joint!r} at "
                     f"{_vector(r.center)} m (link lengths add up to {r.chain_bound:.3f} m)")
    pose = np.asarray(robot.tool_pose(robot.home), dtype=float)
    rpy = pin.rpy.matrixToRpy(pose[:3, :3])
    quat = pin.Quaternion(pose[:3, :3]).coeffs()  # x, y, z, w
    lines.append(f"tool pose at home (base frame): position {_vector(pose[:3, 3])} m, rpy {_vector(rpy)} rad, "
                 f"quaternion xyzw {_vector(quat)}")
    lines.append('as a scenario goal (TOML; or orientation = "free" instead of rpy for a position-only goal):')
    lines += ["  [goal]", f"  position = {_vector(pose[:3, 3])}", f"  rpy = {_vector(rpy)}"]
    return "\n".join(lines)

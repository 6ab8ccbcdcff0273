"""The 6-DoF arm of Seddaoui & Saaj, Table 1, as standard Denavit–Hartenberg data and a URDF generator.

Standard DH: ``A_i = Rz(θ_i) · Tz(d_i) · Tx(a_i) · Rx(α_i)``. Table 1 gives ``a`` and ``d`` in mm and ``α`` in degrees;
everything here is SI (m, rad, kg).

URDF layout produced by :func:`arm6_urdf`:

* ``base_link`` is DH frame 0.
* ``link_i`` is DH frame ``i-1`` rotated by ``θ_i`` about its z axis; joint ``joint_i`` (revolute about z) sits at the
  origin of ``link_i`` and its origin in ``link_{i-1}`` is ``Tz(d_{i-1}) Tx(a_{i-1}) Rx(α_{i-1})``.
* ``tool`` (fixed to ``link_6`` by ``Tz(d_6) Tx(a_6) Rx(α_6)``) is DH frame 6, so the tool pose is ``A_1 A_2 … A_6``.
* Joint angles are the DH ``θ_i`` with no offsets.

Assumptions (the paper gives no masses, inertias or actuator limits):

* d_6 = 72 mm + a 100 mm gripper, i.e. the tool frame is at d_6 = 172 mm.
* Each non-zero ``d`` or ``a`` offset is an aluminium tube (density 2700 kg/m³) of the outer radius and wall below.
* The motor of joint ``i+1`` rides on link ``i`` at its distal end (the origin of DH frame ``i``), modelled as a solid
  steel-and-copper cylinder of the given mass, radius and length, coaxial with joint ``i+1``.
* The gripper is a 0.4 kg solid cylinder (radius 30 mm) filling the 100 mm beyond the wrist flange.
* Inertia tensors are the exact tensors of those solids, combined with the parallel-axis theorem, so they are positive
  definite and satisfy the triangle inequality by construction.
* Effort limits [20, 35, 12, 3, 3, 2] N·m: about 2.5× the largest static gravity torque of each joint over its range
  (13.2 N·m for joint 2, 4.9 N·m for joint 3, 0.7 N·m for joints 4–5), leaving room for a ~1 kg payload and
  acceleration; joint 1 (no gravity load) and joint 6 sized for inertia alone. Velocity limits
  are typical of small harmonic-drive arms (2 rad/s for the three proximal joints, 3 rad/s for the wrist).
* Acceleration limits :data:`ARM6_ACCELERATION` [17, 18, 26, 50, 50, 50] rad/s²: half the effort left after the
  largest static gravity torque over the joint range, over the largest diagonal entry of the mass matrix over the
  range, ``0.5 (τ_max − max|G_j|) / max D_jj`` (20000 uniform samples of the range: max D_jj = 0.569, 0.577, 0.135,
  0.0096, 0.0091, 0.00038 kg·m²; max|G_j| = 0, 13.2, 4.9, 0.69, 0.69, 0 N·m; ratios 17.6, 18.9, 26.1, 120, 127,
  2609 rad/s²), rounded down to two digits and capped at 50 rad/s² (the light wrist joints would otherwise be allowed
  hundreds). The other half of the effort is left for the Coriolis terms and the tracking controller.
* Jerk limits :data:`ARM6_JERK` [170, 180, 260, 500, 500, 500] rad/s³: ten times the acceleration limit per second
  (the full acceleration is reached in no less than 0.1 s, a typical bandwidth of a harmonic-drive joint's current
  loop and of its structure). Both are checked on every arm6 plan; the paper's study (10 s, peaks below 2 rad/s²)
  is far inside them.
* Collision geometry: cylinders 5 mm wider than each tube and spheres enclosing each motor (Coal primitives: exact and
  fast distances). Visual geometry is the same shapes, coloured.

Regenerate the committed file with ``python -m cfpath.model.dh``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "ARM6_ACCELERATION",
    "ARM6_DH",
    "ARM6_HOME",
    "ARM6_JERK",
    "ARM6_URDF_PATH",
    "DHRow",
    "arm6_urdf",
    "dh_forward",
    "dh_transform",
    "write_arm6_urdf",
]

def _arm6_urdf_path() -> Path:
    """Where the bundled arm6 URDF is: ``robots/urdf/`` at the top of the repository (a source checkout, editable
    install), shipped in wheels as the ``cfpath.robots`` data package (pyproject maps it to that folder)."""
    here = Path(__file__).resolve().parents[1]  # the cfpath package (this module is cfpath/model/dh.py)
    candidates = [here / "robots" / "urdf" / "arm6.urdf", here.parents[1] / "robots" / "urdf" / "arm6.urdf"]
    try:
        from importlib.resources import files

        candidates.insert(0, Path(str(files("cfpath.robots") / "urdf" / "arm6.urdf")))
    except (ModuleNotFoundError, TypeError):  # not installed as a package: a source tree on sys.path
        pass
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    return candidates[-1]  # the source-checkout location (write_arm6_urdf writes there)


#: The bundled Table 1 URDF (``robots/urdf/arm6.urdf``).
ARM6_URDF_PATH = _arm6_urdf_path()

GRIPPER_LENGTH = 0.100  # [m]
ALUMINIUM_DENSITY = 2700.0  # [kg/m^3]


@dataclass(frozen=True)
class DHRow:
    """One standard-DH row with its joint range and the assumed link build.

    Attributes:
        d: Offset along the previous z axis [m].
        a: Length along the new x axis [m].
        alpha: Twist about the new x axis [rad].
        lower: Lower joint limit [rad].
        upper: Upper joint limit [rad].
        tube_radius: Outer radius of the link's aluminium tube [m].
        tube_wall: Wall thickness of the tube [m].
        motor_mass: Mass of the motor of the next joint carried at the distal end [kg].
        motor_radius: Radius of that motor [m].
        motor_length: Length of that motor along the next joint axis [m].
        effort: Effort limit of this joint [N·m].
        velocity: Velocity limit of this joint [rad/s].
    """

    d: float
    a: float
    alpha: float
    lower: float
    upper: float
    tube_radius: float
    tube_wall: float
    motor_mass: float
    motor_radius: float
    motor_length: float
    effort: float
    velocity: float


def _deg(x: float) -> float:
    return math.radians(x)


# Table 1 of the paper (a, d in mm → m; α and ranges in degrees → rad) with the assumed build.
ARM6_DH: tuple[DHRow, ...] = (
    DHRow(0.160, 0.000, _deg(90), _deg(-150), _deg(150), 0.045, 0.004, 1.00, 0.045, 0.090, 20.0, 2.0),
    DHRow(0.000, 0.250, _deg(0), _deg(-60), _deg(60), 0.040, 0.004, 0.80, 0.040, 0.080, 35.0, 2.0),
    DHRow(0.000, 0.160, _deg(90), _deg(60), _deg(155), 0.035, 0.003, 0.50, 0.035, 0.070, 12.0, 2.0),
    DHRow(0.160, 0.000, _deg(-90), _deg(-160), _deg(160), 0.035, 0.003, 0.40, 0.030, 0.060, 3.0, 3.0),
    DHRow(0.000, 0.000, _deg(90), _deg(-90), _deg(90), 0.030, 0.003, 0.30, 0.030, 0.060, 3.0, 3.0),
    DHRow(0.072 + GRIPPER_LENGTH, 0.000, _deg(0), _deg(-200), _deg(200), 0.030, 0.003, 0.0, 0.0, 0.0, 2.0, 3.0),
)

#: Home configuration [rad]: upper arm horizontal, forearm at 90° (inside joint 3's 60°…155° range).
ARM6_HOME = np.array([0.0, 0.0, math.pi / 2, 0.0, 0.0, 0.0])

#: Acceleration limits of arm6 [rad/s²] (derivation in the module docstring).
ARM6_ACCELERATION = np.array([17.0, 18.0, 26.0, 50.0, 50.0, 50.0])
#: Jerk limits of arm6 [rad/s³]: ten times the acceleration limits per second.
ARM6_JERK = 10.0 * ARM6_ACCELERATION

_COLLISION_MARGIN = 0.005  # [m] added to tube radii for the enclosing collision cylinders
_GRIPPER_MASS = 0.4  # [kg]
_GRIPPER_RADIUS = 0.030  # [m]
_BASE_RADIUS = 0.060  # [m]
_BASE_HEIGHT = 0.060  # [m]


def dh_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Standard DH matrix ``Rz(θ) Tz(d) Tx(a) Rx(α)``.

    Args:
        theta: Joint angle [rad].
        d: Offset along z [m].
        a: Length along x [m].
        alpha: Twist about x [rad].

    Returns:
        The 4×4 homogeneous transform.
    """
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def dh_forward(q: np.ndarray, rows: tuple[DHRow, ...] = ARM6_DH) -> np.ndarray:
    """Tool pose ``A_1 … A_n`` of a DH chain.

    Args:
        q: Joint angles, shape ``(n,)`` [rad].
        rows: The DH table.

    Returns:
        The 4×4 tool pose in frame 0.
    """
    T = np.eye(4)
    for theta, row in zip(np.asarray(q, dtype=float), rows, strict=True):
        T = T @ dh_transform(theta, row.d, row.a, row.alpha)
    return T


# ---------------------------------------------------------------------------------------------------------------
# Mass model: solids with exact inertia tensors, combined with the parallel-axis theorem.


@dataclass(frozen=True)
class _Solid:
    mass: float  # [kg]
    com: np.ndarray  # (3,) in the link frame [m]
    inertia: np.ndarray  # (3, 3) about the com, link axes [kg m^2]


def _cylinder_inertia(mass: float, r_out: float, r_in: float, length: float, axis: np.ndarray) -> np.ndarray:
    """Inertia about the centre of a (hollow) cylinder whose axis is the unit vector ``axis``."""
    i_axial = 0.5 * mass * (r_out**2 + r_in**2)
    i_trans = mass * (3.0 * (r_out**2 + r_in**2) + length**2) / 12.0
    u = axis / np.linalg.norm(axis)
    return i_trans * np.eye(3) + (i_axial - i_trans) * np.outer(u, u)


def _tube(start: np.ndarray, end: np.ndarray, r_out: float, wall: float) -> _Solid:
    length = float(np.linalg.norm(end - start))
    r_in = r_out - wall
    mass = ALUMINIUM_DENSITY * math.pi * (r_out**2 - r_in**2) * length
    return _Solid(mass, 0.5 * (start + end), _cylinder_inertia(mass, r_out, r_in, length, end - start))


def _combine(solids: list[_Solid]) -> _Solid:
    mass = sum(s.mass for s in solids)
    com = np.sum([s.mass * s.com for s in solids], axis=0) / mass
    inertia = np.zeros((3, 3))
    for s in solids:
        r = s.com - com
        inertia += s.inertia + s.mass * (float(r @ r) * np.eye(3) - np.outer(r, r))
    return _Solid(mass, com, inertia)


def _link_segments(row: DHRow) -> list[tuple[np.ndarray, np.ndarray]]:
    """The straight pieces of a link in its URDF frame: along z by d, then along x by a."""
    p0, p1, p2 = np.zeros(3), np.array([0.0, 0.0, row.d]), np.array([row.a, 0.0, row.d])
    return [(s, e) for s, e in ((p0, p1), (p1, p2)) if np.linalg.norm(e - s) > 0.0]


def _next_axis(row: DHRow) -> np.ndarray:
    """Direction of the next joint's axis (z of DH frame i) in link i's URDF frame."""
    return np.array([0.0, -math.sin(row.alpha), math.cos(row.alpha)])


def _link_solids(index: int, row: DHRow) -> list[_Solid]:
    solids = [_tube(s, e, row.tube_radius, row.tube_wall) for s, e in _link_segments(row)]
    distal = np.array([row.a, 0.0, row.d])
    if row.motor_mass > 0.0:
        axis = _next_axis(row)
        inertia = _cylinder_inertia(row.motor_mass, row.motor_radius, 0.0, row.motor_length, axis)
        solids.append(_Solid(row.motor_mass, distal, inertia))
    if index == len(ARM6_DH) - 1:
        length = GRIPPER_LENGTH
        centre = np.array([0.0, 0.0, row.d - 0.5 * length])
        axis = np.array([0.0, 0.0, 1.0])
        solids.append(_Solid(_GRIPPER_MASS, centre, _cylinder_inertia(_GRIPPER_MASS, _GRIPPER_RADIUS, 0.0, length, axis)))
    return solids


# ---------------------------------------------------------------------------------------------------------------
# URDF assembly with yourdfpy's object model.


def _origin(xyz: np.ndarray, rot: np.ndarray | None = None) -> np.ndarray:
    T = np.eye(4)
    if rot is not None:
        T[:3, :3] = rot
    T[:3, 3] = xyz
    return T


def _rot_from_z(axis: np.ndarray) -> np.ndarray:
    """A rotation whose z column is ``axis`` (for placing cylinders, whose URDF axis is z)."""
    z = axis / np.linalg.norm(axis)
    x = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = x - (x @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _clean(T: np.ndarray) -> np.ndarray:
    """Round away floating-point dust so the written file is stable (e.g. cos(90°) = 6e-17 → 0)."""
    T = np.round(T, 12)
    T[T == 0.0] = 0.0
    return T


def arm6_urdf():
    """Build the Table 1 arm as a ``yourdfpy.URDF`` object (no file is written).

    Returns:
        A ``yourdfpy.URDF`` with links ``base_link``, ``link_1`` … ``link_6``, ``tool`` and joints ``joint_1`` …
        ``joint_6`` (revolute) and ``tool_joint`` (fixed).
    """
    try:
        import yourdfpy as y
    except ModuleNotFoundError:
        raise ModuleNotFoundError(
            "regenerating the arm6 URDF needs yourdfpy: pip install 'cfpath[dh]' (planning uses the bundled file)"
        ) from None

    grey = y.Material(name="grey", color=y.Color(rgba=np.array([0.6, 0.62, 0.66, 1.0])))
    orange = y.Material(name="orange", color=y.Color(rgba=np.array([0.95, 0.5, 0.1, 1.0])))

    def shapes(name: str, items: list[tuple[np.ndarray, object]], material) -> tuple[list, list]:
        visuals, collisions = [], []
        for k, (origin, geometry) in enumerate(items):
            visuals.append(y.Visual(name=f"{name}_{k}", origin=_clean(origin), geometry=geometry, material=material))
            collisions.append(y.Collision(name=f"{name}_{k}", origin=_clean(origin), geometry=geometry))
        return visuals, collisions

    links, joints = [], []
    base_geom = [
        (_origin(np.array([0.0, 0.0, -0.5 * _BASE_HEIGHT])),
         y.Geometry(cylinder=y.Cylinder(radius=_BASE_RADIUS, length=_BASE_HEIGHT))),
    ]
    bv, bc = shapes("base_link", base_geom, grey)
    links.append(y.Link(name="base_link", visuals=bv, collisions=bc))

    parent = "base_link"
    parent_origin = np.eye(4)
    for i, row in enumerate(ARM6_DH):
        name = f"link_{i + 1}"
        body = _combine(_link_solids(i, row))
        inertial = y.Inertial(origin=_clean(_origin(body.com)), mass=round(body.mass, 12), inertia=np.round(body.inertia, 15))
        geom = []
        for s, e in _link_segments(row):
            length = float(np.linalg.norm(e - s))
            geom.append((_origin(0.5 * (s + e), _rot_from_z(e - s)),
                         y.Geometry(cylinder=y.Cylinder(radius=round(row.tube_radius + _COLLISION_MARGIN, 12), length=round(length, 12)))))
        if row.motor_mass > 0.0:
            r = math.hypot(row.motor_radius, 0.5 * row.motor_length)
            geom.append((_origin(np.array([row.a, 0.0, row.d])), y.Geometry(sphere=y.Sphere(radius=round(r, 12)))))
        lv, lc = shapes(name, geom, orange if i % 2 == 0 else grey)
        links.append(y.Link(name=name, inertial=inertial, visuals=lv, collisions=lc))
        joints.append(
            y.Joint(
                name=f"joint_{i + 1}", type="revolute", parent=parent, child=name, origin=_clean(parent_origin),
                axis=np.array([0.0, 0.0, 1.0]),
                limit=y.Limit(effort=row.effort, velocity=row.velocity, lower=round(row.lower, 12), upper=round(row.upper, 12)),
            )
        )
        parent = name
        parent_origin = _clean(dh_transform(0.0, row.d, row.a, row.alpha))

    links.append(y.Link(name="tool"))
    joints.append(y.Joint(name="tool_joint", type="fixed", parent=parent, child="tool", origin=parent_origin))
    robot = y.Robot(name="arm6", links=links, joints=joints, materials=[grey, orange])
    return y.URDF(robot=robot, build_scene_graph=False, load_meshes=False)


_HEADER = (
    "<!-- Generated by `python -m cfpath.model.dh` from Table 1 of Seddaoui & Saaj (standard DH).\n"
    "     Do not edit by hand.\n"
    "     Tool frame 'tool' = DH frame 6 at d6 = 72 mm + 100 mm gripper = 172 mm.\n"
    "     Masses, inertias, effort and velocity limits are assumptions documented in cfpath/model/dh.py. -->\n"
)


def arm6_urdf_string() -> str:
    """The URDF text of the Table 1 arm, exactly as committed in ``robots/urdf/arm6.urdf``."""
    from lxml import etree

    tree = arm6_urdf().write_xml()
    body = etree.tostring(tree, pretty_print=True, encoding="unicode")
    return '<?xml version="1.0"?>\n' + _HEADER + body


def write_arm6_urdf(path: Path = ARM6_URDF_PATH) -> Path:
    """Write the generated URDF to ``path`` and return it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(arm6_urdf_string())
    return path


if __name__ == "__main__":  # pragma: no cover - regeneration entry point
    write_arm6_urdf()

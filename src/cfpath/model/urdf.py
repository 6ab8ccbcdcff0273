"""URDF reading for cfpath: parse and validate with lxml, build with Pinocchio, lock joints.

What is checked before Pinocchio sees the file (each failure is a :class:`~cfpath.errors.RobotError` naming the link or
joint and what is wrong):

* every number of an ``origin``, ``inertial``, ``limit``, ``axis``, ``mimic`` and geometry element is finite;
* every geometry element has its required attributes (a ``cylinder`` without ``length`` is dropped by urdfdom with
  only an "Error:" line on stderr; here it is an error);
* after Pinocchio's load, every ``<collision>`` (and ``<visual>``) element of the file is in the geometry model; a
  missing one is reported with what urdfdom printed (its stderr never reaches the user).

Locking joints, mimic and continuous joints: :mod:`cfpath.model.lock`.
"""

from __future__ import annotations

import copy
import math
import os
import sys
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pinocchio as pin

from ..errors import RobotError, RobotNotFound
from .chart import unbounded_joints
from .limits import ordinal

__all__ = ["UrdfDescription", "UrdfJoint", "build_models", "captured_stderr", "parse_urdf"]

_NUMBERS = {  # element tag -> {attribute: how many numbers}
    "origin": {"xyz": 3, "rpy": 3},
    "mass": {"value": 1},
    "inertia": dict.fromkeys(("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), 1),
    "limit": {"lower": 1, "upper": 1, "effort": 1, "velocity": 1},
    "axis": {"xyz": 3},
    "mimic": {"multiplier": 1, "offset": 1},
    "box": {"size": 3},
    "cylinder": {"radius": 1, "length": 1},
    "capsule": {"radius": 1, "length": 1},
    "sphere": {"radius": 1},
    "mesh": {"scale": 3},
}
_SHAPES = ("box", "cylinder", "sphere", "mesh")  # what urdfdom parses (it drops a <capsule> or <cone>)
_REQUIRED = {"box": ("size",), "cylinder": ("radius", "length"), "capsule": ("radius", "length"), "sphere": ("radius",),
             "mesh": ("filename",)}


@dataclass(frozen=True)
class UrdfJoint:
    """One ``<joint>`` of the file.

    Attributes:
        name: Joint name.
        type: URDF type (``revolute``, ``continuous``, ``prismatic``, ``fixed``, ...).
        parent: Parent link.
        child: Child link.
        lower: Lower position limit [rad or m], ``None`` if absent.
        upper: Upper position limit [rad or m], ``None`` if absent.
        velocity: Velocity limit [rad/s or m/s], ``None`` if absent.
        effort: Effort limit [N·m or N], ``None`` if absent.
        mimic: ``(master joint, multiplier, offset)`` if the joint mimics another.
    """

    name: str
    type: str
    parent: str
    child: str
    lower: float | None = None
    upper: float | None = None
    velocity: float | None = None
    effort: float | None = None
    mimic: tuple[str, float, float] | None = None

    @property
    def unit(self) -> str:
        """Position unit: ``"m"`` for a prismatic joint, ``"rad"`` otherwise."""
        return "m" if self.type == "prismatic" else "rad"


@dataclass(frozen=True)
class UrdfDescription:
    """What cfpath needs from the file besides Pinocchio's models.

    Attributes:
        path: The file.
        xml: Its text, rewritten where needed: continuous joints as revolute joints (the angle chart), ``<collision>``
            elements copied from ``<visual>`` ones (``visual_as_collision``), missing velocity/effort set to 0.
        joints: Joints by name, in file order.
        links: Link names, in file order.
        collisions: Number of ``<collision>`` elements per link.
        visuals: Number of ``<visual>`` elements per link.
    """

    path: Path
    xml: str
    joints: Mapping[str, UrdfJoint]
    links: tuple[str, ...]
    collisions: Mapping[str, int]
    visuals: Mapping[str, int]

    @property
    def adjacent_links(self) -> frozenset[frozenset[str]]:
        """Pairs of links connected by a joint of the file (any type)."""
        return frozenset(frozenset((j.parent, j.child)) for j in self.joints.values())


def _where(element) -> str:
    """``link 'x' 2nd <collision> (line 12)`` / ``joint 'j' (line 30)``: where an element sits in the file."""
    node, parts = element, []
    while node is not None and node.tag not in ("link", "joint"):
        node = node.getparent()
    if node is None:
        return f"line {element.sourceline}"
    for tag in ("collision", "visual", "inertial"):
        for k, child in enumerate(node.findall(tag)):
            if element is child or any(element is d for d in child.iter()):
                parts.append(f"{ordinal(k + 1)} <{tag}>" if tag != "inertial" else "<inertial>")
    line = f" (line {element.sourceline})" if element.sourceline else ""
    return f"{node.tag} {node.get('name')!r}" + (f" {parts[0]}" if parts else "") + line


def _owner(element) -> str | None:
    node = element
    while node is not None and node.tag not in ("link", "joint"):
        node = node.getparent()
    return None if node is None else node.get("name")


def _check_numbers(root, path: Path) -> None:
    for element in root.iter("geometry"):
        shapes = [c.tag for c in element if isinstance(c.tag, str)]
        if len(shapes) != 1 or shapes[0] not in _SHAPES:
            held = ", ".join(f"<{t}>" for t in shapes) or "nothing"
            raise RobotError(f"{path.name}: {_where(element)}: <geometry> holds {held}; urdfdom reads exactly one of "
                             f"{', '.join(f'<{t}>' for t in _SHAPES)} (it would drop this element)", link=_owner(element))
    for element in root.iter():
        if not isinstance(element.tag, str):
            continue
        spec = _NUMBERS.get(element.tag)
        for attribute in _REQUIRED.get(element.tag, ()) if element.getparent() is not None and element.getparent().tag == "geometry" else ():
            if element.get(attribute) is None:
                raise RobotError(f"{path.name}: {_where(element)}: <{element.tag}> has no {attribute!r} attribute",
                                 link=_owner(element))
        if spec is None:
            continue
        for attribute, count in spec.items():
            text = element.get(attribute)
            if text is None:
                continue
            try:
                values = [float(s) for s in text.split()]
            except ValueError:
                values = []
            if len(values) != count or not all(math.isfinite(v) for v in values):
                raise RobotError(
                    f"{path.name}: {_where(element)}: <{element.tag} {attribute}={text!r}> must be {count} finite "
                    f"number{'s' if count > 1 else ''}", link=_owner(element)
                )


def _number(element, attribute: str) -> float | None:
    if element is None or element.get(attribute) is None:
        return None
    return float(element.get(attribute))


def parse_urdf(path: Path, spec: str, available: Sequence[str], continuous_range: tuple[float, float] | None = None,
               visual_as_collision: Sequence[str] = ()) -> UrdfDescription:
    """Read and validate a URDF file.

    Args:
        path: The file.
        spec: What the user asked for (for messages).
        available: Robot names (for the RobotNotFound message).
        continuous_range: If given, continuous joints become revolute joints bounded to ``(lower, upper)`` [rad]
            (type ``revolute`` in the description). Otherwise they keep type ``continuous`` and are written as
            revolute joints about the same axis, whose infinite limits :func:`build_models` sets: the joint-angle
            chart of :mod:`cfpath.model.chart`.
        visual_as_collision: Links without ``<collision>`` whose ``<visual>`` elements are copied as collision ones.

    Raises:
        RobotNotFound: Not a readable XML file with a ``<robot>`` root.
        RobotError: A non-finite or malformed number, a geometry without its required attributes.
    """
    from lxml import etree

    try:
        tree = etree.parse(str(path))
    except (OSError, etree.XMLSyntaxError) as exc:
        raise RobotNotFound(spec, available, f"could not read {path}: {exc}") from exc
    root = tree.getroot()
    if root.tag != "robot":
        raise RobotNotFound(spec, available, f"could not read {path}: the root element is <{root.tag}>, not <robot>")
    _check_numbers(root, path)
    joints: dict[str, UrdfJoint] = {}
    for element in root.findall("joint"):
        name, kind = element.get("name"), element.get("type")
        parent, child = element.find("parent"), element.find("child")
        if parent is None or child is None:
            raise RobotError(f"{path.name}: joint {name!r} has no parent or child link", link=name)
        if kind == "continuous":  # the joint-angle chart: a revolute joint (unbounded, see build_models)
            lo, hi = -math.pi, math.pi  # placeholders: urdfdom refuses infinite limits
            if continuous_range is not None:
                lo, hi = (float(v) for v in continuous_range)
                if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                    raise ValueError(f"continuous_range must be two finite numbers lower < upper [rad], got "
                                     f"{continuous_range!r}")
                kind = "revolute"
            element.set("type", "revolute")
            limit = element.find("limit")
            if limit is None:
                limit = etree.SubElement(element, "limit")
            limit.set("lower", repr(lo))
            limit.set("upper", repr(hi))
        limit, mimic = element.find("limit"), element.find("mimic")
        given = {k: _number(limit, k) for k in ("velocity", "effort")}
        if limit is not None:
            for attribute in ("velocity", "effort"):  # urdfdom refuses the whole file without them: "not given"
                if limit.get(attribute) is None:
                    limit.set(attribute, "0")
        bounded = kind != "continuous"
        joints[name] = UrdfJoint(
            name, kind, parent.get("link"), child.get("link"),
            _number(limit, "lower") if bounded else None, _number(limit, "upper") if bounded else None,
            given["velocity"], given["effort"],
            None if mimic is None else (mimic.get("joint"), _number(mimic, "multiplier") or 1.0,
                                        _number(mimic, "offset") or 0.0),
        )
        if kind in ("revolute", "prismatic") and limit is None:
            raise RobotError(f"{path.name}: {kind} joint {name!r} has no <limit> (URDF requires lower and upper)", link=name)
    links = tuple(link.get("name") for link in root.findall("link"))
    for name in dict.fromkeys(visual_as_collision):
        matches = [link for link in root.findall("link") if link.get("name") == name]
        if not matches:
            raise RobotError(f"visual_as_collision: {path.name} has no link {name!r}", link=name)
        if matches[0].findall("collision"):
            continue  # it has its own collision geometry
        if not matches[0].findall("visual"):
            raise RobotError(f"visual_as_collision: link {name!r} has no <visual> either", link=name)
        for visual in matches[0].findall("visual"):
            collision = etree.SubElement(matches[0], "collision")
            for child in visual:
                if child.tag in ("origin", "geometry"):
                    collision.append(copy.deepcopy(child))
    return UrdfDescription(
        path=path,
        xml=etree.tostring(root, encoding="unicode"),
        joints=joints,
        links=links,
        collisions={link.get("name"): len(link.findall("collision")) for link in root.findall("link")},
        visuals={link.get("name"): len(link.findall("visual")) for link in root.findall("link")},
    )


@contextmanager
def captured_stderr() -> Iterator[list[str]]:
    """Redirect file descriptor 2 (where urdfdom and Pinocchio's C++ code print) into a list of lines."""
    lines: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            lines.extend(line.strip() for line in sink.read().decode(errors="replace").splitlines() if line.strip())


def _said(lines: list[str]) -> str:
    errors = [line for line in lines if line.lower().startswith(("error", "warning"))] or lines
    return f" (urdfdom: {' / '.join(errors[:3])})" if errors else ""


def _count_by_link(model: pin.Model, gmodel: pin.GeometryModel) -> dict[str, int]:
    counts: dict[str, int] = {}
    for go in gmodel.geometryObjects:
        link = model.frames[go.parentFrame].name
        counts[link] = counts.get(link, 0) + 1
    return counts


def _last_line(exc: Exception) -> str:
    lines = [line.strip() for line in str(exc).strip().splitlines() if line.strip()]
    return lines[-1] if lines else type(exc).__name__


def build_models(description: UrdfDescription, package_dirs: Sequence[str], spec: str, available: Sequence[str]
                 ) -> tuple[pin.Model, pin.GeometryModel, Callable[[], pin.GeometryModel]]:
    """Pinocchio model, collision geometry, and a loader of the visual geometry of a parsed URDF; nothing reaches
    stderr.

    The visual model is optional and loaded only when called for (visual meshes are often large, and planning uses
    the collision geometry only): if a visual mesh cannot be found or read, a warning says so and the visual model is
    empty.

    Raises:
        RobotNotFound: Pinocchio cannot build the kinematic model.
        RobotError: A collision mesh cannot be found or read, or a ``<collision>`` element of the file is missing
            from the collision model.
    """
    import warnings

    dirs = [str(d) for d in package_dirs]
    with captured_stderr() as said:
        try:
            model = pin.buildModelFromXML(description.xml)
        except Exception as exc:  # noqa: BLE001 - Pinocchio raises ValueError, RuntimeError, IOError
            model = None
            failure = exc
    if model is None:
        raise RobotError(f"{description.path.name}: Pinocchio cannot build the model: {_last_line(failure)}{_said(said)}")
    unbounded_joints(model, [j.name for j in description.joints.values() if j.type == "continuous"])
    with captured_stderr() as said:
        try:
            collision = pin.buildGeomFromUrdfString(model, description.xml, pin.COLLISION, package_dirs=dirs)
        except Exception as exc:  # noqa: BLE001 - as above
            collision, failure = None, exc
    if collision is None:
        raise RobotError(f"{description.path.name}: collision geometry: {_last_line(failure)} (searched {dirs}){_said(said)}")
    found = _count_by_link(model, collision)
    for link, count in description.collisions.items():
        if found.get(link, 0) < count:
            raise RobotError(
                f"{description.path.name}: link {link!r}: {count - found.get(link, 0)} of its {count} <collision> "
                f"elements could not be parsed{_said(said)}", link=link
            )
    def load_visual() -> pin.GeometryModel:
        with captured_stderr() as said:
            try:
                visual = pin.buildGeomFromUrdfString(model, description.xml, pin.VISUAL, package_dirs=dirs)
            except Exception as exc:  # noqa: BLE001 - visual meshes are optional
                warnings.warn(f"{description.path.name}: no visual geometry ({_last_line(exc)}); planning uses the "
                              "collision geometry only", stacklevel=4)
                return pin.GeometryModel()
        found = _count_by_link(model, visual)
        for link, count in description.visuals.items():
            if found.get(link, 0) < count:
                warnings.warn(f"{description.path.name}: link {link!r}: {count - found.get(link, 0)} of its {count} "
                              f"<visual> elements could not be parsed{_said(said)}", stacklevel=4)
        return visual

    return model, collision, load_visual

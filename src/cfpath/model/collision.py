"""Robot collision geometry: validated convex hulls, and self-collision pairs with their signed distances.

Self-collision pairs are pairs of *links* (each link may carry several geometry objects). They come from the robot's
SRDF when there is one (every pair of non-adjacent links except those the SRDF's ``disable_collisions`` lists: links
on the two sides of one joint are never paired, whether the SRDF disables them or not, e.g. UR5's ``ee_link``, fixed
to ``wrist_3_link``, and ``wrist_2_link``), otherwise from the
usual automatic rule: every pair of links that are not adjacent and are not in collision at every one of
:data:`SAMPLES` random configurations (drawn with ``numpy.random.default_rng(0)``, so the pairs are a function of the
robot alone). Either way, pairs closer than :data:`DEFAULT_SELF_CLEARANCE` at the robot's home configuration are
dropped too (MoveIt's "default" rule: convex hulls of concave links often touch in the documented home pose, e.g. the
z1's upper arm and wrist), and listed in :attr:`SelfCollision.skipped_at_home`. Links fixed to each other (same Pinocchio joint, e.g. after locking a gripper) are never
paired: their distance cannot change during a motion. "Adjacent" means: the parent and child bodies of one moving
joint (a body is the set of links rigidly attached to the same joint).

Distances are Coal's signed distances between the convex hulls (negative when the hulls overlap, by the penetration
depth), which are never larger than the distances between the meshes themselves.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import PlanningError, RobotError
from ._hull import convex_hull
from .urdf import captured_stderr

__all__ = ["DEFAULT_SELF_CLEARANCE", "SAMPLES", "SelfCollision", "convexify"]

#: Random configurations used to find the link pairs that are always in collision (no SRDF).
SAMPLES = 300
#: Distance kept between self-collision pairs by default [m].
DEFAULT_SELF_CLEARANCE = 0.005


def convexify(model: pin.Model, geom_model: pin.GeometryModel) -> pin.GeometryModel:
    """A copy whose meshes are replaced by their convex hulls, after checking each mesh's vertices.

    Raises:
        RobotError: A degenerate mesh (NaN/Inf, fewer than 4 points, flat, zero scale), naming the link and file.
    """
    import coal

    out = geom_model.copy()
    for go in out.geometryObjects:
        geometry = go.geometry
        if isinstance(geometry, coal.BVHModelBase):
            link = model.frames[go.parentFrame].name
            try:
                go.geometry = convex_hull(geometry, f"link {link!r} collision mesh {Path(go.meshPath).name!r}")
            except ValueError as exc:
                raise RobotError(f"{exc} ({go.meshPath})", link=link) from exc
    return out


def _links(model: pin.Model, gmodel: pin.GeometryModel) -> list[str]:
    return [model.frames[go.parentFrame].name for go in gmodel.geometryObjects]


def _bodies(model: pin.Model, gmodel: pin.GeometryModel) -> list[int]:
    return [int(go.parentJoint) for go in gmodel.geometryObjects]


def _candidates(model: pin.Model, gmodel: pin.GeometryModel) -> list[tuple[int, int]]:
    """Geometry pairs on different bodies that are not the two sides of one joint."""
    joints = _bodies(model, gmodel)
    out = []
    for a, b in itertools.combinations(range(gmodel.ngeoms), 2):
        ja, jb = joints[a], joints[b]
        if ja == jb or model.parents[ja] == jb or model.parents[jb] == ja:
            continue
        out.append((a, b))
    return out


def _srdf_allowed(model: pin.Model, gmodel: pin.GeometryModel, srdf: Path) -> set[tuple[int, int]]:
    g = gmodel.copy()
    g.addAllCollisionPairs()
    with captured_stderr():
        try:
            pin.removeCollisionPairs(model, g, str(srdf), False)
        except Exception as exc:
            raise RobotError(f"SRDF {srdf}: {str(exc).strip().splitlines()[-1] if str(exc).strip() else exc}") from exc
    return {tuple(sorted((int(p.first), int(p.second)))) for p in g.collisionPairs}  # type: ignore[misc]


def _sample_configurations(model: pin.Model, n: int) -> np.ndarray:
    rng = np.random.default_rng(0)
    lower = np.maximum(np.array(model.lowerPositionLimit), -np.pi)
    upper = np.minimum(np.array(model.upperPositionLimit), np.pi)
    upper = np.maximum(upper, lower)
    return rng.uniform(lower, upper, size=(n, model.nq))


def _pair_distances(model: pin.Model, gmodel: pin.GeometryModel, pairs: Sequence[tuple[int, int]], q: np.ndarray
                    ) -> np.ndarray:
    g = gmodel.copy()
    g.removeAllCollisionPairs()
    for a, b in pairs:
        g.addCollisionPair(pin.CollisionPair(a, b))
    data, gdata = model.createData(), g.createData()
    pin.computeDistances(model, data, g, gdata, q)
    return np.array([r.min_distance for r in gdata.distanceResults])


class SelfCollision:
    """The self-collision pairs of one robot and their signed distances.

    Build with :meth:`from_srdf` or :meth:`from_sampling`. Immutable once built; every query uses fresh Pinocchio and
    Coal workspaces, so results never depend on earlier queries.

    Attributes:
        pairs: ``(link_a, link_b)`` names, sorted.
    """

    def __init__(self, model: pin.Model, gmodel: pin.GeometryModel, geometry_pairs: Sequence[tuple[int, int]],
                 home: np.ndarray | None = None) -> None:
        links = _links(model, gmodel)
        skipped: set[tuple[str, str]] = set()
        if home is not None and len(geometry_pairs):
            d = _pair_distances(model, gmodel, geometry_pairs, home)
            skipped = {tuple(sorted((links[a], links[b]))) for (a, b), dk in zip(geometry_pairs, d)  # type: ignore[misc]
                       if dk < DEFAULT_SELF_CLEARANCE}
        #: Link pairs dropped because they are closer than the default self clearance at home.
        self.skipped_at_home: tuple[tuple[str, str], ...] = tuple(sorted(skipped))
        geometry_pairs = [(a, b) for a, b in geometry_pairs if tuple(sorted((links[a], links[b]))) not in skipped]
        by_link: dict[tuple[str, str], list[tuple[int, int]]] = {}
        for a, b in geometry_pairs:
            key = tuple(sorted((links[a], links[b])))
            by_link.setdefault(key, []).append((a, b))  # type: ignore[arg-type]
        self.pairs: tuple[tuple[str, str], ...] = tuple(sorted(by_link))  # type: ignore[arg-type]
        self._model = model
        self.geometry_model = gmodel.copy()
        self.geometry_model.removeAllCollisionPairs()
        index = []
        for k, key in enumerate(self.pairs):
            for a, b in by_link[key]:
                self.geometry_model.addCollisionPair(pin.CollisionPair(a, b))
                index.append(k)
        #: For each collision pair of :attr:`geometry_model`, the index of its link pair in :attr:`pairs`.
        self.pair_of: np.ndarray = np.array(index, dtype=int)
        self.pair_of.setflags(write=False)

    @classmethod
    def from_srdf(cls, model: pin.Model, gmodel: pin.GeometryModel, srdf: Path, home: np.ndarray | None = None
                  ) -> SelfCollision:
        """Every pair the SRDF does not disable (minus links fixed to each other, and pairs in contact at ``home``)."""
        allowed = _srdf_allowed(model, gmodel, srdf)
        return cls(model, gmodel, [p for p in _candidates(model, gmodel) if p in allowed], home)

    @classmethod
    def from_sampling(cls, model: pin.Model, gmodel: pin.GeometryModel, home: np.ndarray | None = None,
                      samples: int = SAMPLES) -> SelfCollision:
        """Non-adjacent pairs that are not in collision at every one of ``samples`` seeded random configurations (nor
        in contact at ``home``)."""
        candidates = _candidates(model, gmodel)
        if not candidates:
            return cls(model, gmodel, [], home)
        always = np.ones(len(candidates), dtype=bool)
        for q in _sample_configurations(model, samples):
            always &= _pair_distances(model, gmodel, candidates, q) < 0.0
            if not always.any():
                break
        return cls(model, gmodel, [p for p, a in zip(candidates, always) if not a], home)

    def distances(self, q: np.ndarray) -> np.ndarray:
        """Signed distance of every link pair ``(len(pairs),)`` [m] at ``q``: the smallest over its geometry pairs."""
        out = np.full(len(self.pairs), np.inf)
        if not len(self.pairs):
            return out
        gdata = self.geometry_model.createData()
        pin.computeDistances(self._model, self._model.createData(), self.geometry_model, gdata, q)
        d = np.array([r.min_distance for r in gdata.distanceResults])
        np.minimum.at(out, self.pair_of, d)
        return out

    def check(self, q: np.ndarray, what: str, clearance: float) -> None:
        """Raise ``PlanningError(constraint="self_collision")`` if a pair is closer than ``clearance`` [m]."""
        d = self.distances(q)
        if not len(d):
            return
        k = int(np.argmin(d))
        if d[k] < clearance:
            a, b = self.pairs[k]
            state = f"overlap by {-d[k] * 1e3:.1f} mm" if d[k] < 0 else f"are {d[k] * 1e3:.1f} mm apart"
            raise PlanningError(
                f"{what} is in self-collision: links {a!r} and {b!r} {state} (self clearance {clearance * 1e3:g} mm)",
                constraint="self_collision", obstacle=f"{a}/{b}", amount=float(clearance - d[k]),
            )

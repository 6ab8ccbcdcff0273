"""The cell the robot stands in: robot–obstacle pairs that are not planned against.

* **Fixed contacts**: a robot geometry fixed to the world (parent joint 0: the base, a pedestal) and a static
  obstacle keep the same distance during every motion, so a table, floor or wall the base rests on can neither be
  avoided nor hit. Such a pair closer than :data:`CONTACT_DISTANCE` (touching or overlapping) is left out of the
  obstacle's column (planning against it could only refuse every plan) and reported once, by a ``warnings.warn``
  naming the link and the obstacle, when the scene's distance model of the robot is built. Fixed geometry farther
  away still counts (its distance is computed once, see :class:`~cfpath.geometry.columns.PairColumn`): a start too
  close to it is refused, naming the link.
* **Contacts no motion changes**: a moving robot geometry in contact with a static obstacle at the neutral
  configuration *and* at every one of :data:`CONTACT_SAMPLES` configurations drawn over the joint ranges (a fixed
  seed: the answer is a function of the robot and the scene) — e.g. arm6's first link, a cylinder spinning about the
  vertical axis on the floor its base stands on — is treated like a fixed contact (left out, one warning), by the same
  rule as self-collision pairs that collide at every sampled configuration: no plan could avoid it.
* **Allowed contacts**: ``Scene(..., allowed=[("link", "obstacle"), ...])`` leaves out every pair of that link's
  geometries with that obstacle (e.g. a gripper finger resting in a fixture). Link names are checked against the
  robot when its distance model is built (:class:`ValueError` listing the links otherwise).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import coal
import numpy as np
import pinocchio as pin

from .obstacles import Obstacle

__all__ = ["CONTACT_DISTANCE", "CONTACT_SAMPLES", "link_names", "skipped_geometries"]

#: [m] a fixed robot geometry closer than this to a static obstacle rests on it: not planned against, one warning
CONTACT_DISTANCE = 5e-3
#: configurations drawn over the joint ranges to tell a contact no motion changes (see the module docstring)
CONTACT_SAMPLES = 64


def link_names(model: pin.Model, geometry: pin.GeometryModel) -> list[str]:
    """The link (body frame) name of each geometry of ``geometry``."""
    out = []
    for go in geometry.geometryObjects:
        frame = go.parentFrame if go.parentFrame < len(model.frames) else None
        out.append(model.frames[frame].name if frame is not None else model.names[go.parentJoint])
    return out


def skipped_geometries(model: pin.Model, geometry: pin.GeometryModel, obstacles: Sequence[Obstacle],
                       names: Sequence[str], allowed: Sequence[tuple[str, str]] = ()) -> list[frozenset[int]]:
    """Per obstacle, the robot geometries its column leaves out (fixed to the world, or an allowed link).

    Args:
        model: The robot's kinematic model.
        geometry: Its collision geometries (no pairs needed).
        obstacles: The static obstacles.
        names: Their names.
        allowed: ``(link, obstacle)`` pairs allowed to touch (obstacle names already checked by the scene).

    Raises:
        ValueError: An ``allowed`` link the robot does not have (the message lists the links that carry geometry).
    """
    links = link_names(model, geometry)
    known = sorted(set(links))
    for link, _ in allowed:
        if link not in known:
            raise ValueError(f"allowed: link {link!r} has no collision geometry on this robot; links: "
                             f"{', '.join(known)}")
    data, gdata = model.createData(), geometry.createData()
    pin.updateGeometryPlacements(model, data, geometry, gdata, pin.neutral(model))
    samples: list[pin.GeometryData] | None = None
    out = []
    for ob, name in zip(obstacles, names):
        skip = {k for k, link in enumerate(links) if (link, name) in allowed}
        M = ob.placement()
        shape, tf = ob.shape(), coal.Transform3s(M.rotation, M.translation)

        def distance(g: pin.GeometryData, k: int, shape=shape, tf=tf) -> float:
            Mk = g.oMg[k]
            return coal.distance(geometry.geometryObjects[k].geometry, coal.Transform3s(Mk.rotation, Mk.translation),
                                 shape, tf, coal.DistanceRequest(), coal.DistanceResult())

        for k, go in enumerate(geometry.geometryObjects):
            if k in skip:  # allowed explicitly: no warning
                continue
            d = distance(gdata, k)
            if d >= CONTACT_DISTANCE:
                continue
            if go.parentJoint == 0:
                skip.add(k)
                warnings.warn(
                    f"link {links[k]!r} is {d:.4g} m from obstacle {name!r}: it is fixed to the world, so the "
                    f"contact cannot change during a motion and is not planned against", stacklevel=2)
                continue
            if samples is None:
                samples = _sampled_placements(model, geometry)
            if all(distance(g, k) < CONTACT_DISTANCE for g in samples):
                skip.add(k)
                warnings.warn(
                    f"link {links[k]!r} is {d:.4g} m from obstacle {name!r} and within {CONTACT_DISTANCE} m of it at "
                    f"every one of {CONTACT_SAMPLES} sampled configurations: no motion changes the contact, so it is "
                    f"not planned against (Scene(allowed=...) to say so without this warning)", stacklevel=2)
        out.append(frozenset(skip))
    return out


def _sampled_placements(model: pin.Model, geometry: pin.GeometryModel) -> list[pin.GeometryData]:
    """The geometry placements at :data:`CONTACT_SAMPLES` configurations drawn uniformly over the joint ranges
    (unbounded joints over ±π), from a local generator with a fixed seed."""
    rng = np.random.default_rng(0)
    lower = np.clip(model.lowerPositionLimit, -np.pi, np.pi)
    upper = np.clip(model.upperPositionLimit, -np.pi, np.pi)
    data = model.createData()
    out = []
    for _ in range(CONTACT_SAMPLES):
        g = geometry.createData()
        pin.updateGeometryPlacements(model, data, geometry, g, rng.uniform(lower, upper))
        out.append(g)
    return out

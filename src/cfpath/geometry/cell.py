"""The cell the robot stands in: robot–obstacle pairs that are not planned against.

* **Fixed contacts**: a robot geometry fixed to the world (parent joint 0: the base, a pedestal) and a static
  obstacle keep the same distance during every motion, so a table, floor or wall the base rests on can neither be
  avoided nor hit. Such a pair closer than :data:`CONTACT_DISTANCE` (touching or overlapping) is left out of the
  obstacle's column (planning against it could only refuse every plan) and reported once, by a ``warnings.warn``
  naming the link and the obstacle, when the scene's distance model of the robot is built. Fixed geometry farther
  away still counts (its distance is computed once, see :class:`~cfpath.geometry.columns.PairColumn`): a start too
  close to it is refused, naming the link.
* **Allowed contacts**: ``Scene(..., allowed=[("link", "obstacle"), ...])`` leaves out every pair of that link's
  geometries with that obstacle (e.g. a gripper finger resting in a fixture). Link names are checked against the
  robot when its distance model is built (:class:`ValueError` listing the links otherwise).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import coal
import pinocchio as pin

from .obstacles import Obstacle

__all__ = ["CONTACT_DISTANCE", "link_names", "skipped_geometries"]

#: [m] a fixed robot geometry closer than this to a static obstacle rests on it: not planned against, one warning
CONTACT_DISTANCE = 5e-3


def link_names(model: pin.Model, geometry: pin.GeometryModel) -> list[str]:
    """The link (body frame) name of each geometry of ``geometry``."""
    out = []
    for go in geometry.geometryObjects:
        frame = go.parentFrame if go.parentFrame < len(model.frames) else None
        out.append(model.frames[frame].name if frame is not None else model.names[go.parentJoint])
    return out


def skipped_geometries(model: pin.Model, geometry: pin.GeometryModel, obstacles: Sequence[Obstacle],
                       names: Sequence[str], allowed: Sequence[tuple[str, str]] = ()) -> list[frozenset[int]]:
    """Per obstacle, the robot geometries its column leaves out: an allowed link's, and for a still obstacle those
    fixed to the world that touch it (the contact cannot change; never for a moving obstacle).

    Args:
        model: The robot's kinematic model.
        geometry: Its collision geometries (no pairs needed).
        obstacles: The obstacles (still or moving).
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
    fixed = [k for k, go in enumerate(geometry.geometryObjects) if go.parentJoint == 0]
    data, gdata = model.createData(), geometry.createData()
    if fixed:
        pin.updateGeometryPlacements(model, data, geometry, gdata, pin.neutral(model))
    out = []
    for ob, name in zip(obstacles, names):
        skip = {k for k, link in enumerate(links) if (link, name) in allowed}
        if fixed and getattr(ob, "motion", None) is None:  # a moving obstacle's contact with the base changes
            M = ob.placement()
            shape, tf = ob.shape(), coal.Transform3s(M.rotation, M.translation)
            for k in fixed:
                if k in skip:  # allowed explicitly: no warning
                    continue
                Mk = gdata.oMg[k]
                d = coal.distance(geometry.geometryObjects[k].geometry, coal.Transform3s(Mk.rotation, Mk.translation),
                                  shape, tf, coal.DistanceRequest(), coal.DistanceResult())
                if d < CONTACT_DISTANCE:
                    skip.add(k)
                    warnings.warn(
                        f"link {links[k]!r} is {d:.4g} m from obstacle {name!r}: it is fixed to the world, so the "
                        f"contact cannot change during a motion and is not planned against", stacklevel=2)
        out.append(frozenset(skip))
    return out

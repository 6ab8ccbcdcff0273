"""Motion bounds of a robot's collision geometries: how fast any of their points can move (the certificate's input).

The certificate between two samples needs a bound on how fast a distance can change. Every point of every moving
robot geometry moves at most ``Σ_j R_j |q̇_j|`` [m/s], with the per-joint reach ``R_j`` [m] of :class:`MotionBounds`
(1 per unit of q̇_j for a prismatic joint); :meth:`MotionBounds.reach_within` tightens it over a box of
configurations.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["MotionBounds"]


class MotionBounds:
    """Per-joint reach bounds of the geometries of ``geometry`` that move (parent joint ≠ 0).

    Args:
        model: The robot's kinematic model.
        geometry: Its collision geometries (the bounding spheres of their local AABBs are used).

    Attributes:
        reach: ``(nv,)`` [m]: per joint j, a bound on the distance from joint j's axis to any point of any
            geometry it moves, valid for every configuration.
        robot_geometry: Indices in ``geometry`` of the moving geometries.
    """

    def __init__(self, model: pin.Model, geometry: pin.GeometryModel) -> None:
        self.model = model
        self.base_model = geometry
        self.robot_geometry = [k for k, go in enumerate(geometry.geometryObjects) if go.parentJoint != 0]
        self._axes = self._joint_axes()
        self._spheres = {k: self._bounding_sphere(k) for k in self.robot_geometry}
        self.reach = self._reach()
        self._prepare_box_reach()

    def _joint_axes(self) -> dict[int, np.ndarray | None]:
        """Each joint's rotation axis in its own frame (unit), None for prismatic joints."""
        model = self.model
        data = model.createData()
        q0 = pin.neutral(model)
        axes: dict[int, np.ndarray | None] = {}
        for j in range(1, model.njoints):
            J = np.asarray(pin.computeJointJacobian(model, data, q0, j)).reshape(6, model.nv)  # LOCAL frame
            w = J[3:, model.joints[j].idx_v]
            axes[j] = w / np.linalg.norm(w) if np.linalg.norm(w) > 1e-12 else None
        return axes

    def _bounding_sphere(self, k: int) -> tuple[np.ndarray, float]:
        """Centre (in its joint's frame) and radius of a sphere containing robot geometry ``k`` [m]."""
        go = self.base_model.geometryObjects[k]
        go.geometry.computeLocalAABB()
        return go.placement.act(np.array(go.geometry.aabb_center)), float(go.geometry.aabb_radius)

    def _reach(self) -> np.ndarray:
        """Per joint j, a bound R_j on the distance from joint j's axis to any point of any geometry it moves [m].

        Configuration-independent, so that the speed of every robot point is at most Σ_j R_j |q̇_j| (revolute; 1 per
        unit of q̇_j for prismatic joints). Along the chain from joint j to a geometry, the first offset (joint j to
        its child, fixed in joint j's frame) counts only by its distance from j's axis, the rest by their lengths
        (triangle inequality); a prismatic joint adds its travel (the larger of its |limits|) to every chain
        through it.
        """
        model = self.model
        axes = self._axes

        def off_axis(j: int, p: np.ndarray) -> float:
            u = axes[j]
            return float(np.linalg.norm(p - (p @ u) * u)) if u is not None else float(np.linalg.norm(p))

        reach = np.zeros(model.nv)
        for k in self.robot_geometry:
            centre, radius = self._spheres[k]
            joint = self.base_model.geometryObjects[k].parentJoint
            tail = float(np.linalg.norm(centre)) + radius  # bound on |p − o_joint| for the points p of the geometry
            near = off_axis(joint, centre) + radius  # bound on their distance from the joint's axis
            while joint > 0:
                idx = model.joints[joint].idx_v
                is_prismatic = model.joints[joint].shortname().startswith("JointModelP")
                reach[idx] = max(reach[idx], 1.0 if is_prismatic else near)
                if is_prismatic:  # a slide moves everything beyond it by up to its travel
                    iq = model.joints[joint].idx_q
                    tail += max(abs(float(model.lowerPositionLimit[iq])), abs(float(model.upperPositionLimit[iq])))
                parent = model.parents[joint]
                if parent == 0:
                    break
                offset = np.array(model.jointPlacements[joint].translation)
                near = off_axis(parent, offset) + tail
                tail += float(np.linalg.norm(offset))
                joint = parent
        return reach

    def _prepare_box_reach(self) -> None:
        """What :meth:`reach_within` needs: every moving geometry's bounding sphere (centre in its joint's frame,
        radius), which joints move it, each revolute joint's axis in its own frame, and which joints descend from
        which."""
        model = self.model
        nv = model.nv
        self._box_data = model.createData()
        self._box_centres = np.zeros((len(self.robot_geometry), 3))
        self._box_radii = np.zeros(len(self.robot_geometry))
        self._box_parents = np.zeros(len(self.robot_geometry), dtype=int)
        for g, k in enumerate(self.robot_geometry):
            self._box_centres[g], self._box_radii[g] = self._spheres[k]
            self._box_parents[g] = self.base_model.geometryObjects[k].parentJoint
        self._box_joint = np.zeros(nv, dtype=int)  # joint index of each velocity index
        self._box_axis = np.zeros((nv, 3))  # the revolute joints' axes in their own frames (zero: not revolute)
        moved = np.zeros((nv, model.njoints), dtype=bool)  # [v, j]: joint v is joint j or lies above it
        for j in range(1, model.njoints):
            v = model.joints[j].idx_v
            self._box_joint[v] = j
            axis = self._axes[j]
            if axis is not None:
                self._box_axis[v] = axis
            joint = j
            while joint > 0:
                moved[model.joints[joint].idx_v, j] = True
                joint = model.parents[joint]
        self._box_moves = moved[:, self._box_parents]  # [v, g]: joint v moves geometry g
        descendant = moved[:, self._box_joint] & ~np.eye(nv, dtype=bool)  # [v, w]: joint w lies below joint v
        # a joint k below j moves every point it moves by at most R_k |Δq_k| relative to joint j's axis
        self._box_spread = descendant * self.reach[None, :]
        self._box_revolute = np.abs(self._box_axis).sum(axis=1) > 0.0

    def reach_within(self, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """A per-joint reach bound (as :attr:`reach`) valid for every configuration in the box ``[lower, upper]``
        ``(nq,)`` [rad], usually much tighter than the configuration-independent one for real arms.

        At the box's centre q_c, the distance of revolute joint j's axis from each geometry's bounding sphere is
        computed; anywhere in the box a point moves, relative to joint j's axis, by at most Σ_k R_k Δ_k over the
        joints k below j (Δ: the box's half-widths), so ``min(R_j, ρ_j(q_c) + Σ_k R_k Δ_k)`` bounds joint j's reach
        there. Prismatic joints keep 1.
        """
        centre = 0.5 * (lower + upper)
        half = 0.5 * (upper - lower)
        model, data = self.model, self._box_data
        pin.forwardKinematics(model, data, centre)
        oMi = data.oMi
        placements = np.array([oMi[j].homogeneous for j in range(model.njoints)])  # (njoints, 4, 4)
        parents = placements[self._box_parents]
        centres = (parents[:, :3, :3] @ self._box_centres[:, :, None])[:, :, 0] + parents[:, :3, 3]  # (G, 3) world
        joints = placements[self._box_joint]
        axes = (joints[:, :3, :3] @ self._box_axis[:, :, None])[:, :, 0]  # (nv, 3) world; zero if not revolute
        offset = centres[None, :, :] - joints[:, None, :3, 3]  # (nv, G, 3)
        along = offset @ axes[:, :, None]  # (nv, G, 1)
        off_axis = np.sqrt(np.maximum((offset * offset).sum(axis=2) - along[:, :, 0] ** 2, 0.0))
        rho = np.where(self._box_moves, off_axis + self._box_radii, 0.0).max(axis=1)
        return np.where(self._box_revolute, np.minimum(self.reach, rho + self._box_spread @ half), self.reach)


"""Numeric forward kinematics of one drawn arm: link points, node frame and mesh placements.

Pinocchio's numeric model of the arm's URDF (the one the arm model is built from,
:attr:`ocp.arms.Arm.urdf`), placed by the arm's base: per configuration, the joint frame origins (``data.oMi`` after
``forwardKinematics``), the tool frame and the node (tool times ``tool_offset``), and, when the
URDF has visual meshes (:mod:`ocp.outputs.animate.meshes`), every mesh's placement in the world
(``updateGeometryPlacements``: its joint's placement times the URDF's visual origin).
"""
from __future__ import annotations

import numpy as np

from ocp.errors import ModelError
from ocp.outputs.animate.meshes import load_visual, package_dirs

__all__ = ["Chain"]


def _urdf(arm):
    """(URDF text, its path, the robot set's share folder or None) of an arm: the text the arm
    model is built from (a robot's gripper joints locked, :class:`ocp.arms.robots.ArmUrdf`)."""
    files = arm.urdf
    return files.text(), files.path, None if files.robot is None else files.robot.share


class Chain:
    """One arm, drawn: its numeric Pinocchio model, base placement and meshes.

    Attributes
    ----------
    arm : ocp.arms.Arm
        The arm model (joint order of the nominal's columns).
    base : numpy.ndarray, shape (4, 4)
        The URDF root frame in the world (the spec's ``base``).
    visual : ocp.outputs.animate.meshes.ArmMeshes or None
        The meshes drawn, or None (sticks): the URDF has no visual geometry, or it could not be
        loaded (:attr:`note` says why).
    note : str
        Empty, or why an arm with visual geometry is drawn as sticks.
    """

    def __init__(self, arm):
        import pinocchio as pin

        text, urdf_path, share = _urdf(arm)
        self.pin = pin
        self.arm = arm
        self.model = pin.buildModelFromXML(text)
        self.data = self.model.createData()
        self.frame = self.model.getFrameId(arm.bridge.frame)
        # The nominal's joint order is the arm's; map it onto Pinocchio's configuration vector.
        order = [self.model.getJointId(j) for j in arm.joint_names]
        self.idx_q = [self.model.joints[j].idx_q for j in order]
        if self.model.nq != arm.nq or any(self.model.joints[j].nq != 1 for j in order):
            raise ModelError(f"animate: arm {arm.name!r}: only 1-DOF joints are drawn")
        self.base = np.eye(4)
        self.base[:3, :3], self.base[:3, 3] = arm.base_rotation, arm.base_translation
        self.offset = np.eye(4)
        self.offset[:3, :3], self.offset[:3, 3] = arm.tool_rotation, arm.tool_translation
        self.note = ""
        try:
            self.visual = load_visual(pin, self.model, text, str(urdf_path), package_dirs(urdf_path, share))
        except (ValueError, RuntimeError, OSError) as exc:  # a mesh not found or not readable
            self.visual = None
            self.note = f"arm {arm.name}: its meshes could not be loaded ({str(exc)[:200]}); drawn as sticks"
        self.geom_data = None if self.visual is None else self.visual.geometry.createData()

    def at(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Link points (P, 3), node frame (4, 4) and mesh placements (G, 4, 4) or None, world
        frame, m, at arm configuration q (nq,)."""
        pin = self.pin
        qp = np.zeros(self.model.nq)
        qp[self.idx_q] = q
        pin.forwardKinematics(self.model, self.data, qp)
        pin.updateFramePlacements(self.model, self.data)
        joints = [self.base @ self.data.oMi[i].homogeneous for i in range(self.model.njoints)]
        tool = self.base @ self.data.oMf[self.frame].homogeneous
        node = tool @ self.offset
        pts = [T[:3, 3] for T in joints] + [tool[:3, 3], node[:3, 3]]
        meshes = None
        if self.visual is not None:
            pin.updateGeometryPlacements(self.model, self.data, self.visual.geometry, self.geom_data)
            meshes = np.array([self.base @ M.homogeneous for M in self.geom_data.oMg])
        return np.array(pts), node, meshes

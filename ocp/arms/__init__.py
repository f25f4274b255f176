"""Manipulators from URDF: the arm model and limits, inverse kinematics (258), torques (259).

- :mod:`ocp.arms.model`: :class:`Arm` (URDF, limits, node-frame CasADi functions through the
  compiled bridge), :func:`load_arm`, :func:`check_arm_spec`;
- :mod:`ocp.arms.ik`: :func:`inverse_kinematics`, :func:`forward_kinematics`, :func:`ik_kit` (its
  CasADi functions: task basis, pose error, rate equations);
- :mod:`ocp.arms.ik_qp`: :func:`inverse_kinematics_qp` (joint limits and a posture level, by
  proxsuite), with the position limits' barrier of :mod:`ocp.arms.barrier`;
- :mod:`ocp.arms.torques`: :func:`joint_torques` and the independent route
  :func:`joint_torques_transpose`, :func:`wrench_from_coords`;
- :mod:`ocp.arms.pipeline`: the nominal's joint columns of every arm of a spec, through
  :func:`limited_inverse_kinematics` (the QP IK where the plain one leaves a limit).

What depends on the space (task rows, node pose ↔ frame, the pose error) is the
:class:`ocp.core.space.Space`'s.  Conventions: world frame, gravity along -z; contact forces ``F``
are the world wrench (force, then moment, at the node origin) that the contact applies to the
elastic network, and the tool receives -F.
"""
from ocp.arms.ik import IKResult, forward_kinematics, ik_kit, inverse_kinematics
from ocp.arms.model import Arm, check_arm_spec, load_arm
from ocp.arms.ik_qp import inverse_kinematics_qp
from ocp.arms.pipeline import joint_columns, joint_nominal_columns, limit_violation, limited_inverse_kinematics
from ocp.arms.torques import joint_torques, joint_torques_transpose, wrench_from_coords

__all__ = [
    "Arm", "IKResult", "check_arm_spec", "ik_kit", "load_arm", "forward_kinematics", "inverse_kinematics",
    "joint_torques", "joint_torques_transpose", "wrench_from_coords", "joint_columns",
    "joint_nominal_columns", "inverse_kinematics_qp", "limited_inverse_kinematics", "limit_violation",
]

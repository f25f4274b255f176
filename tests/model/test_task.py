"""The phase task: orders of the unknowns, the reference of the unloaded state, the force
sources and the Stage-1 coordinated force, against hand computations and scipy."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from closed_forms import MODELS, book_object, septic
from conftest import book_leader_data, shipped_spec
from scipy.spatial.transform import Rotation

from ocp.errors import SpecError
from ocp.model.task import Task
from ocp.pipeline import system_of
from ocp.spec import parse


@pytest.mark.parametrize("name, orders", [
    ("book_linear", {"arm1": 0, "arm2": 0}),          # massless, undamped: algebraic
    ("book_linear_damped", {"arm1": 1, "arm2": 1}),   # massless, damped: first order
    ("planar_two_arm", {"arm1": 0, "arm2": 0}),
    ("spatial_three_arm", {"arm1": 0, "arm2": 0, "arm3": 0}),
])
def test_orders_of_the_unknown_nodes(name, orders):
    task = Task(system_of(shipped_spec(name)))
    assert task.prescribed == "object" and task.unknown == tuple(orders)
    assert task.node_order() == orders
    assert task.eq_nodes == (*task.unknown[1:], "object")  # every row but the leader's


def test_leader_conditions_make_the_massive_object_second_order():
    task = Task(system_of(parse(book_leader_data(), MODELS)))
    assert task.prescribed == "arm1" and task.node_order() == {"arm2": 0, "object": 2}


def test_reference_is_the_end_of_gripping_pose_carried_in_motion():
    task = Task(system_of(shipped_spec("book_linear")))
    t = np.array([0.5, 1.0, 1.5, 3.0])
    P, Ps, dP = task.reference_on(t)
    Y, dY, _ = book_object(t)
    # gripping (t ≤ 1, the boundary included): the unloaded state at rest at the end-of-gripping pose
    assert np.allclose(P[:2, 0], 0.2) and np.allclose(dP[:2, 0], 0.0)
    assert np.allclose(Ps[:, 0], 0.2)  # the only gripping phase ends at z = 0.2 m
    assert np.allclose(P[2:, 0], Y[2:], atol=1e-14) and np.allclose(dP[2:, 0], dY[2:], atol=1e-13)
    assert task.phase_of(t).tolist() == [0, 0, 1, 2]


def test_force_sources_per_phase():
    task = Task(system_of(shipped_spec("spatial_three_arm")))
    assert [ph.source for ph in task.phases] == ["prescribed", "coordinated"]
    assert [ph.moving for ph in task.phases] == [False, True]
    free = Task(system_of(shipped_spec("spatial_three_arm")), free=[False, True])
    assert [ph.source for ph in free.phases] == ["prescribed", "free"]


def test_coordinated_forces_need_a_gripping_phase_before():
    """Stage 1 carries the end-of-gripping state: the spec is refused at load without one."""
    data = book_leader_data()
    data["conditions"] = "object"
    data["phases"] = [{"name": "move", "kind": "motion", "t_end": 1.0, "trajectory": {"z": 0.2}, "forces": "coordinated"}]
    with pytest.raises(SpecError, match=r"phases\[0\]\.forces"):
        parse(data, MODELS)


def test_coordinated_force_of_a_massless_follower_rotates_with_the_object():
    """Massless follower: F(t) = R_r (F_end + G) − G with G = 0 and R_r = R(P(t)) R(P_grip)ᵀ (238)."""
    task = Task(system_of(shipped_spec("spatial_three_arm")))
    t = ca.SX.sym("t")
    Y_end = ca.DM(task.model.Yu)  # every node's end-of-gripping pose (only arm2's force is read)
    Y_end[task.model.slice("arm2")] = [0.35, 0.13, 0.5, 0.0, 0.0, 0.0]
    F_end = np.array([1.0, -2.0, 3.0, 0.1, 0.2, -0.3])
    j = task.system.followers.index("arm2")
    F_all = np.zeros(6 * len(task.system.followers))
    F_all[6 * j:6 * j + 6] = F_end
    f = ca.Function("f", [t], [task.coordinated_forces(1, t, Y_end, ca.DM(F_all))[6 * j:6 * j + 6]])
    tk = 2.2
    s = septic((tk - 1.0) / 2.0)
    a = np.array([0.2 * s, 0.0, 0.5 * s])  # the prescribed rotation vector at tk
    Rr = Rotation.from_rotvec(a).as_matrix()  # the grip pose has no rotation
    expected = np.r_[Rr @ F_end[:3], Rr @ F_end[3:]]
    assert np.allclose(np.asarray(f(tk)).ravel(), expected, atol=1e-12)

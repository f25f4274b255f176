"""Arms: composed kinematics, inverse kinematics (258) and torques (259).

References: numeric Pinocchio (``pin`` wheel) with the base placement and the tool offset applied
by hand, closed forms (1-DOF arm), forward kinematics of known joint trajectories, finite
differences in time.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from ocp.arms import (
    check_arm_spec,
    forward_kinematics,
    inverse_kinematics,
    joint_columns,
    joint_torques,
    joint_torques_transpose,
    load_arm,
    wrench_from_coords,
)
from ocp.errors import ModelError, SpecError
from ocp.spec import ArmSpec

MODELS = Path(__file__).parents[2] / "models"
G = 9.81


def spec(urdf, **kw):
    return ArmSpec(urdf=f"urdf/{urdf}.urdf", frame="contact", **kw)


# The planar example's arms (docs/examples.md, 'Planar example'): arm1 at the origin, arm2 mirrored at x = 1 m (yaw pi
# on the base, yaw pi on the tool offset, so its node frame is again a rotation about +y).
PLANAR = {
    "arm1": spec("planar_3r", q_guess=[-1.9, 2.0, -0.1]),
    "arm2": spec("planar_3r", base={"xyz": [1.0, 0.0, 0.0], "rpy": [0.0, 0.0, np.pi]},
                 tool_offset={"rpy": [0.0, 0.0, np.pi]}, q_guess=[-1.9, 2.0, -0.1]),
}
UR5_Q0 = np.array([0.3, -1.2, 1.4, -1.8, -1.57, 0.2])
UR5 = spec("ur5", base={"xyz": [0.2, -0.5, 0.1], "rpy": [0.1, -0.05, 0.7]},
           tool_offset={"xyz": [0.0, 0.0, 0.05], "rpy": [0.0, 0.3, 0.0]}, q_guess=list(UR5_Q0))


@pytest.fixture(scope="module")
def ur5():
    return load_arm("ur", UR5, MODELS)


def septic(s):
    s = np.clip(s, 0.0, 1.0)
    return (35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7,
            140 * s**3 - 420 * s**4 + 420 * s**5 - 140 * s**6,
            420 * s**2 - 1680 * s**3 + 2100 * s**4 - 840 * s**5)


def planar_contact_trajectory(rho, N=4000, T=2.0):
    """Contact at object-frame offset (rho, 0) while the object goes (0.5, 0.4, 0) ->
    (0.6, 0.55, 0.4) by a septic smoothstep; exact rates."""
    t = np.linspace(0.0, T, N)
    s, ds, dds = septic(t / T)
    P0, D = np.array([0.5, 0.4, 0.0]), np.array([0.1, 0.15, 0.4])
    x0, z0, th = (P0[i] + D[i] * s for i in range(3))
    dx0, dz0, dth = (D[i] * ds / T for i in range(3))
    ddx0, ddz0, ddth = (D[i] * dds / T**2 for i in range(3))
    c, sn = np.cos(th), np.sin(th)
    Y = np.c_[x0 + c * rho, z0 - sn * rho, th]  # R(theta) (rho, 0) = (c rho, -s rho)
    dY = np.c_[dx0 - sn * dth * rho, dz0 - c * dth * rho, dth]
    ddY = np.c_[ddx0 - (c * dth**2 + sn * ddth) * rho, ddz0 + (sn * dth**2 - c * ddth) * rho,
                ddth]
    return t, Y, dY, ddY


def pin_node(arm_spec, q):
    """Numeric Pinocchio: node frame in the world = base * oMf(q) * tool_offset, and its
    world-axes Jacobian at the node origin, and the numeric model with gravity in the root."""
    model = pin.buildModelFromXML((MODELS / arm_spec.urdf).read_text())
    base = pin.SE3(pin.rpy.rpyToMatrix(*arm_spec.base.rpy), np.array(arm_spec.base.xyz))
    tool = pin.SE3(pin.rpy.rpyToMatrix(*arm_spec.tool_offset.rpy),
                   np.array(arm_spec.tool_offset.xyz))
    model.gravity.linear = base.rotation.T @ np.array([0.0, 0.0, -G])
    data = model.createData()
    fid = model.getFrameId(arm_spec.frame)
    pin.framesForwardKinematics(model, data, q)
    oMn = base * data.oMf[fid] * tool
    # Velocity of the node as a rigid point of the tool body, world axes.
    Jf = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED).reshape(6, -1)
    r = data.oMf[fid].rotation @ tool.translation
    J = np.vstack([base.rotation @ (Jf[:3] - pin.skew(r) @ Jf[3:]), base.rotation @ Jf[3:]])
    return model, data, oMn, J


# ----------------------------------------------------------------------- composed model

@pytest.mark.parametrize("name", ["arm2", "ur5"])
def test_node_pose_jacobian_and_torques_match_numeric_pinocchio(name):
    arm_spec = PLANAR["arm2"] if name == "arm2" else UR5
    arm = load_arm(name, arm_spec, MODELS)
    rng = np.random.default_rng(0)
    for _ in range(100):
        q = rng.uniform(-np.pi, np.pi, arm.nq)
        dq, ddq, F = rng.normal(size=arm.nq), rng.normal(size=arm.nq), rng.normal(size=6) * 50
        model, data, oMn, J = pin_node(arm_spec, q)
        p, R = arm.pose(q)
        np.testing.assert_allclose(p, oMn.translation, atol=1e-12)
        np.testing.assert_allclose(R, oMn.rotation, atol=1e-12)
        np.testing.assert_allclose(np.asarray(arm.jacobian(q)), J, atol=1e-12)
        # (259) with numeric Pinocchio: the tool receives -F at the node.
        expected = pin.rnea(model, data, q, dq, ddq) + J.T @ F
        got = joint_torques(arm, q[None], dq[None], ddq[None], F[None])[0]
        np.testing.assert_allclose(got, expected, atol=1e-9, rtol=1e-12)
        np.testing.assert_allclose(
            joint_torques_transpose(arm, q[None], dq[None], ddq[None], F[None])[0], expected,
            atol=1e-9, rtol=1e-12)
        back = np.asarray(arm.forward_dynamics(q, dq, got, F)).ravel()
        np.testing.assert_allclose(back, ddq, atol=1e-8)
        H = np.atleast_2d(pin.crba(model, data, q))
        np.testing.assert_allclose(np.asarray(arm.mass_matrix(q)), np.triu(H) + np.triu(H, 1).T,
                                   atol=1e-12)


def test_prismatic_arm_torque_closed_form():
    """Book example, (262)-(263): tau = m (ddq + g) + F, q = tool z."""
    arm = load_arm("arm1", spec("prismatic_1dof"), MODELS)
    t = np.linspace(0.0, 4.0, 8001)
    z, dz, ddz = 0.2 + 0.05 * np.sin(3 * t), 0.15 * np.cos(3 * t), -0.45 * np.sin(3 * t)
    Fz = 285.25 - 40 * np.cos(2 * t)
    ik = inverse_kinematics(arm, "line", t, z, dz, ddz)
    np.testing.assert_allclose(ik.q[:, 0], z, atol=1e-12)
    np.testing.assert_allclose(ik.dq[:, 0], dz, atol=1e-12)
    np.testing.assert_allclose(ik.ddq[:, 0], ddz, atol=1e-12)
    tau = joint_torques(arm, ik.q, ik.dq, ik.ddq, wrench_from_coords("line", Fz[:, None]))
    np.testing.assert_allclose(tau[:, 0], 12.5 * (ddz + G) + Fz, atol=1e-9, rtol=0)
    # docs/examples.md, 'Book example': at t = 0 (gripping, object held) F_c1 = 285.25 N and tau1 ~ 407.9 N.
    tau0 = joint_torques(arm, [[0.16426]], [[0.0]], [[0.0]], [[0, 0, 285.25, 0, 0, 0]])
    assert tau0[0, 0] == pytest.approx(407.875, abs=1e-9)


def test_planar_wrench_coordinates():
    W = wrench_from_coords("planar", [[1.0, 2.0, 3.0]])
    np.testing.assert_array_equal(W, [[1.0, 0.0, 2.0, 0.0, 3.0, 0.0]])
    with pytest.raises(ValueError, match="expected 3 columns"):
        wrench_from_coords("planar", [[1.0, 2.0]])


# ---------------------------------------------------------------------------------- IK

@pytest.mark.parametrize("name, rho", [("arm1", -0.15), ("arm2", 0.15)])
def test_planar_example_contacts_are_reached(name, rho):
    arm = load_arm(name, PLANAR[name], MODELS)
    t, Y, dY, ddY = planar_contact_trajectory(rho)
    ik = inverse_kinematics(arm, "planar", t, Y, dY, ddY)
    assert ik.residual < 1e-9
    np.testing.assert_allclose(forward_kinematics(arm, "planar", ik.q), Y, atol=1e-9)
    # Far from singular all along (elbow well bent).
    J = np.array([np.asarray(arm.jacobian(q))[[0, 2, 4]] for q in ik.q[::100]])
    assert np.linalg.svd(J, compute_uv=False).min() > 0.05
    # The rates are the time derivatives of q (finite differences, interior samples).
    dt = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(ik.q, dt, axis=0)[2:-2], ik.dq[2:-2], atol=1e-6)
    np.testing.assert_allclose(np.gradient(ik.dq, dt, axis=0)[2:-2], ik.ddq[2:-2], atol=1e-5)
    # The torques stay inside the URDF's effort limits under the example's loads.
    F = wrench_from_coords("planar", np.tile([60.0, 49.05, 5.0], (len(t), 1)))
    tau = joint_torques(arm, ik.q, ik.dq, ik.ddq, F)
    assert np.all(np.abs(tau) < arm.effort_limit)


def test_a_position_pass_that_can_stop_early_gives_the_one_pass_numbers():
    """``inverse_kinematics_if`` solves the positions in steps of samples so that it can stop at the
    first step whose samples fail ``accept``: accepted, its joints are those of
    :func:`inverse_kinematics`, bit for bit (the same Newton solves, each from its predecessor);
    refused at a sample past the first step, it returns None, and ``accept`` saw each solved
    sample once, in order, up to that step."""
    from ocp.arms.ik import _CHUNK, inverse_kinematics_if

    arm = load_arm("arm1", PLANAR["arm1"], MODELS)
    t, Y, dY, ddY = planar_contact_trajectory(-0.15, N=3 * _CHUNK + 17)
    ref = inverse_kinematics(arm, "planar", t, Y, dY, ddY)
    seen = []
    got = inverse_kinematics_if(arm, "planar", t, Y, dY, ddY, lambda q: seen.append(q.copy()) or True)
    for a, b in zip(got, ref):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(np.vstack(seen), ref.q)
    stop = _CHUNK + 5  # a sample in the second step
    seen.clear()
    out = inverse_kinematics_if(arm, "planar", t, Y, dY, ddY,
                                lambda q: seen.append(q.copy()) or len(np.vstack(seen)) <= stop)
    assert out is None
    np.testing.assert_array_equal(np.vstack(seen), ref.q[:2 * _CHUNK])


def test_planar_ik_reproduces_random_configurations():
    arm = load_arm("arm1", PLANAR["arm1"], MODELS)
    rng = np.random.default_rng(5)
    for _ in range(50):
        q_true = np.array([rng.uniform(-2.5, -0.5), rng.uniform(0.4, 2.5), rng.uniform(-1, 1)])
        Y = forward_kinematics(arm, "planar", q_true[None])
        arm_k = load_arm("arm1", spec("planar_3r", q_guess=list(q_true + 0.05)), MODELS)
        ik = inverse_kinematics(arm_k, "planar", [0.0], Y, np.zeros((1, 3)), np.zeros((1, 3)))
        np.testing.assert_allclose(ik.q[0], q_true, atol=1e-9)
        assert ik.residual < 1e-9


def _ur5_trajectory(arm, N=8000, T=4.0):
    """A smooth UR5 joint trajectory and its node coordinates and world rates (through the
    numeric Pinocchio node Jacobian and a finite-difference-free Jdot*dq from CasADi)."""
    import casadi as ca

    t = np.linspace(0.0, T, N)
    w = np.array([1.0, 0.7, 1.3, 0.5, 0.9, 1.1])
    q = UR5_Q0 + 0.3 * np.sin(np.outer(t, w))
    dq = 0.3 * w * np.cos(np.outer(t, w))
    ddq = -0.3 * w**2 * np.sin(np.outer(t, w))
    qs, vs = ca.SX.sym("q", 6), ca.SX.sym("v", 6)
    acc = ca.Function("acc", [qs, vs], [ca.jtimes(arm.jacobian(qs) @ vs, qs, vs)])
    Y = forward_kinematics(arm, "spatial", q)
    J = np.array([pin_node(UR5, qk)[3] for qk in q[::400]])  # spot check below
    Jn = np.array([np.asarray(arm.jacobian(qk)) for qk in q])
    np.testing.assert_allclose(Jn[::400], J, atol=1e-12)
    dY = np.einsum("nij,nj->ni", Jn, dq)
    ddY = np.einsum("nij,nj->ni", Jn, ddq) + np.asarray(acc.map(N)(q.T, dq.T)).T
    return t, q, dq, ddq, Y, dY, ddY


def test_spatial_ik_reproduces_a_smooth_trajectory(ur5):
    t, q, dq, ddq, Y, dY, ddY = _ur5_trajectory(ur5)
    tic = time.perf_counter()
    ik = inverse_kinematics(ur5, "spatial", t, Y, dY, ddY)
    elapsed = time.perf_counter() - tic
    assert ik.residual < 1e-9
    np.testing.assert_allclose(ik.q, q, atol=1e-9)
    np.testing.assert_allclose(ik.dq, dq, atol=1e-9)
    np.testing.assert_allclose(ik.ddq, ddq, atol=1e-8)
    assert elapsed < 10.0, f"IK of 8000 samples took {elapsed:.2f} s"


def test_spatial_ik_at_and_away_from_identity_orientation(ur5):
    rng = np.random.default_rng(7)
    for k in range(30):
        q_true = UR5_Q0 + rng.uniform(-0.5, 0.5, 6)
        Y = forward_kinematics(ur5, "spatial", q_true[None])
        if k == 0:  # target orientation exactly the identity: solve for it
            Y[0, 3:] = 0.0
        arm = load_arm("ur", UR5.model_copy(update={"q_guess": list(q_true + 0.03)}), MODELS)
        ik = inverse_kinematics(arm, "spatial", [0.0], Y, np.zeros((1, 6)), np.zeros((1, 6)))
        assert ik.residual < 1e-9
        p, R = arm.pose(ik.q[0])
        np.testing.assert_allclose(p, Y[0, :3], atol=1e-9)
        np.testing.assert_allclose(pin.log3(R), Y[0, 3:], atol=1e-9)


def test_out_of_reach_raises_model_error_with_arm_and_time(ur5):
    t, _, _, _, Y, dY, ddY = _ur5_trajectory(ur5, N=200)
    Y = Y.copy()
    Y[120:, 0] += 3.0  # 3 m away: beyond the UR5's 0.85 m reach
    with pytest.raises(ModelError, match=r"arm 'ur'.*t = 2\.41206 s.*singular value"):
        inverse_kinematics(ur5, "spatial", t, Y, dY, ddY)


def test_singular_pose_raises_model_error():
    """The planar arm fully stretched: reachable, but J has rank 2."""
    arm = load_arm("arm1", spec("planar_3r", q_guess=[0.0, 0.1, 0.0]), MODELS)
    Y = np.array([[0.95, 0.0, 0.0]])
    with pytest.raises(ModelError, match=r"arm 'arm1'.*t = 0 s"):
        inverse_kinematics(arm, "planar", [0.0], Y, np.zeros((1, 3)), np.zeros((1, 3)))


def test_redundant_arm_follows_the_nearest_configuration_rule():
    """A 3R arm in ``line`` (1 constrained row): q is nearest to q_guess on the task manifold,
    dq and ddq its exact time derivatives."""
    q_ref = np.array([-1.2, 1.5, 0.2])
    arm = load_arm("arm3r", spec("planar_3r", q_guess=list(q_ref)), MODELS)
    t = np.linspace(0.0, 4.0, 8000)
    z, dz, ddz = 0.4 + 0.1 * np.sin(t), 0.1 * np.cos(t), -0.1 * np.sin(t)
    ik = inverse_kinematics(arm, "line", t, z, dz, ddz)
    assert ik.residual < 1e-9
    np.testing.assert_allclose(forward_kinematics(arm, "line", ik.q)[:, 0], z, atol=1e-9)
    for q, v in zip(ik.q[::400], ik.dq[::400]):
        Jz = np.asarray(arm.jacobian(q))[2:3]
        null = np.eye(3) - np.linalg.pinv(Jz) @ Jz
        np.testing.assert_allclose(null @ (q - q_ref), 0.0, atol=1e-9)  # KKT stationarity
    Jz = np.array([np.asarray(arm.jacobian(q))[2] for q in ik.q])
    np.testing.assert_allclose(np.einsum("ni,ni->n", Jz, ik.dq), dz, atol=1e-9)
    dt = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(ik.q, dt, axis=0)[2:-2], ik.dq[2:-2], atol=1e-7)
    np.testing.assert_allclose(np.gradient(ik.dq, dt, axis=0)[2:-2], ik.ddq[2:-2], atol=1e-7)


def test_rows_the_arm_cannot_move_are_checked():
    """The 1-DOF arm in ``spatial`` solves z only; x, y and the orientation are checked."""
    arm = load_arm("p", spec("prismatic_1dof"), MODELS)
    zero = np.zeros((1, 6))
    ik = inverse_kinematics(arm, "spatial", [0.0], [[0.0, 0.0, 0.3, 0.0, 0.0, 0.0]], zero, zero)
    assert ik.q[0, 0] == pytest.approx(0.3, abs=1e-12) and ik.residual < 1e-12
    with pytest.raises(ModelError, match=r"arm 'p'.*pose error 0\.1"):
        inverse_kinematics(arm, "spatial", [0.0], [[0.1, 0.0, 0.3, 0.0, 0.0, 0.0]], zero, zero)


def test_too_few_joints_for_the_space_is_refused(tmp_path):
    """Two joints (about z, then y) move more than two of the planar rows: no general IK."""
    (tmp_path / "two.urdf").write_text(
        '<robot name="two"><link name="a"/><link name="b"/><link name="c"/>'
        '<joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>'
        '<limit lower="-3" upper="3" velocity="1" effort="1"/></joint>'
        '<joint name="j2" type="revolute"><parent link="b"/><child link="c"/><axis xyz="0 1 0"/>'
        '<origin xyz="0.3 0 0"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>'
        '</robot>')
    arm = load_arm("two", ArmSpec(urdf="two.urdf", frame="c"), tmp_path)
    with pytest.raises(ModelError, match=r"arm 'two': its 2 joints move [345] of the"):
        inverse_kinematics(arm, "planar", [0.0], np.zeros((1, 3)), np.zeros((1, 3)),
                           np.zeros((1, 3)))


def test_shape_errors_are_value_errors(ur5):
    with pytest.raises(ValueError, match=r"Y: expected shape \(2, 6\)"):
        inverse_kinematics(ur5, "spatial", [0.0, 1.0], np.zeros((2, 3)), np.zeros((2, 6)),
                           np.zeros((2, 6)))
    with pytest.raises(ValueError, match="space"):
        inverse_kinematics(ur5, "cylindrical", [0.0], np.zeros((1, 6)), np.zeros((1, 6)),
                           np.zeros((1, 6)))
    with pytest.raises(ValueError, match=r"expected shape \(N, 6\)"):
        joint_torques(ur5, np.zeros((2, 5)), np.zeros((2, 6)), np.zeros((2, 6)),
                      np.zeros((2, 6)))


# ------------------------------------------------------------------- spec checks, columns

@pytest.mark.parametrize("arm_spec, where, match", [
    (ArmSpec(urdf="urdf/missing.urdf", frame="contact"), "contacts[1].arm.urdf", "not found"),
    (ArmSpec(urdf="urdf/ur5.urdf", frame="tcp"), "contacts[1].arm.frame", "no frame named"),
    (spec("ur5", limits={"velocity": [1.0, 2.0]}), "contacts[1].arm.limits.velocity",
     "expected 6 values"),
    (spec("ur5", limits={"position_lower": [1.0] * 6, "position_upper": [0.0] * 6}),
     "contacts[1].arm.limits", "position_lower > position_upper"),
    (spec("planar_3r", q_guess=[0.0, 1.0]), "contacts[1].arm.q_guess", "expected 3 values"),
])
def test_check_arm_spec_errors(arm_spec, where, match):
    with pytest.raises(SpecError, match=match) as err:
        check_arm_spec(arm_spec, MODELS, "contacts[1].arm")
    assert err.value.path == where


def test_limits_override_the_urdf():
    arm = load_arm("a", spec("planar_3r", limits={"effort": [10.0, 20.0, 30.0]}), MODELS)
    np.testing.assert_array_equal(arm.effort_limit, [10.0, 20.0, 30.0])
    np.testing.assert_array_equal(arm.velocity_limit, [3.0, 3.0, 3.0])  # from the URDF


def test_joint_columns_names_and_units():
    prism = load_arm("arm1", spec("prismatic_1dof"), MODELS)
    cols, units = joint_columns(prism, *(np.full((4, 1), k) for k in range(4)))
    assert list(cols) == ["q.arm1.slide", "dq.arm1.slide", "ddq.arm1.slide", "tau.arm1.slide"]
    assert [units[c] for c in cols] == ["m", "m/s", "m/s^2", "N"]
    np.testing.assert_array_equal(cols["tau.arm1.slide"], [3.0] * 4)
    rev = load_arm("arm2", spec("planar_3r"), MODELS)
    cols, units = joint_columns(rev, *(np.zeros((2, 3)) for _ in range(4)))
    assert list(cols)[:3] == ["q.arm2.joint1", "q.arm2.joint2", "q.arm2.joint3"]
    assert units["q.arm2.joint1"] == "rad" and units["tau.arm2.joint3"] == "N*m"


def test_first_sample_from_a_far_guess_stays_within_half_a_turn_of_the_guess():
    base = {"xyz": [1.05, 0.0, 0.2], "rpy": [0.0, 0.0, np.pi]}
    q_true = np.array([-0.35, -1.45, 2.34, 2.25, -1.22, 1.57])
    target = forward_kinematics(load_arm("a", spec("ur5", base=base), MODELS), "spatial",
                                q_true[None])
    q_guess = np.array([0.0, -1.0, 1.6, -2.2, -1.57, 0.0])
    arm = load_arm("a", spec("ur5", base=base, q_guess=list(q_guess)), MODELS)
    ik = inverse_kinematics(arm, "spatial", [0.0], target, np.zeros((1, 6)), np.zeros((1, 6)))
    assert ik.residual < 1e-9
    assert np.all(np.abs(ik.q[0] - q_guess) <= np.pi + 1e-12)


def test_a_space_object_and_its_name_give_the_same_kinematics(ur5):
    """``space`` may be a name or a :class:`~ocp.core.space.Space`; an unknown name is a ValueError."""
    from scipy.spatial.transform import Rotation

    from ocp.core.space import Space

    rng = np.random.default_rng(11)
    q = UR5_Q0 + 0.2 * rng.normal(size=(20, 6))
    Y = forward_kinematics(ur5, Space.of("spatial"), q)
    np.testing.assert_array_equal(Y, forward_kinematics(ur5, "spatial", q))
    for k in range(0, 20, 5):  # independent: numeric Pinocchio pose, scipy rotation vector
        oMn = pin_node(UR5, q[k])[2]
        np.testing.assert_allclose(Y[k, :3], oMn.translation, atol=1e-12)
        np.testing.assert_allclose(Y[k, 3:], Rotation.from_matrix(oMn.rotation).as_rotvec(), atol=1e-10)
    zero = np.zeros_like(Y[:3])
    a = inverse_kinematics(ur5, Space.of("spatial"), np.arange(3.0), Y[:3], zero, zero)
    b = inverse_kinematics(ur5, "spatial", np.arange(3.0), Y[:3], zero, zero)
    np.testing.assert_array_equal(a.q, b.q)
    with pytest.raises(ValueError, match="space: expected one of"):
        forward_kinematics(ur5, "curved", q)

"""The Space objects: pose ↔ frame, transport (237), wrench rotation, rates, task rows.

References are independent of ocp.core.space: scipy's Rotation and homogeneous transforms built by
hand, explicit rotation matrices, numeric Pinocchio frames and Jacobians with finite
differences, and the elastic model's forces (frame invariance of the connection potential).
"""
from __future__ import annotations

import math
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from ocp.core.space import COORDS, POSITION_DIM, ROTATION_DIM, SPACES, Space

MODELS = Path(__file__).parents[2] / "models"
RNG = np.random.default_rng(7)
AXIS = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])


def random_pose(space: Space, rng=RNG, angle: float | None = None) -> np.ndarray:
    """Random node pose; spatial rotation of a given angle if ``angle`` (rad)."""
    p = rng.uniform(-1, 1, space.position_dim)
    if space.rotation_dim == 0:
        return p
    if space.rotation_dim == 1:
        return np.r_[p, rng.uniform(-3, 3) if angle is None else angle]
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    return np.r_[p, axis * (rng.uniform(0, 3) if angle is None else angle)]


def world_frame(space: Space, Y) -> tuple[np.ndarray, np.ndarray]:
    """Independent frame of a node pose: scipy for the rotation, the README's conventions."""
    if space.name == "line":
        return np.array([0, 0, Y[0]]), np.eye(3)
    if space.name == "planar":
        return np.array([Y[0], 0, Y[1]]), Rotation.from_rotvec([0, Y[2], 0]).as_matrix()
    return np.asarray(Y[:3]), Rotation.from_rotvec(Y[3:]).as_matrix()


def sym(fn, *args):
    """Evaluate ``fn`` on SX symbols of the shapes of ``args``, numerically at ``args``."""
    xs = [ca.SX.sym(f"a{i}", *np.atleast_2d(np.asarray(a, float).T).T.shape) for i, a in enumerate(args)]
    outs = fn(*xs)
    outs = list(outs) if isinstance(outs, tuple) else [outs]
    f = ca.Function("f", xs, outs)
    res = f(*[np.asarray(a, float) for a in args])
    res = res if isinstance(res, (list, tuple)) else [res]
    out = [np.asarray(r).squeeze() for r in res]
    return out if len(out) > 1 else out[0]


def test_tables_and_instances():
    assert Space.of("planar") is SPACES["planar"]
    assert COORDS["spatial"] == ("x", "y", "z", "rx", "ry", "rz")
    assert POSITION_DIM == {"line": 1, "planar": 2, "spatial": 3}
    assert ROTATION_DIM == {"line": 0, "planar": 1, "spatial": 3}
    assert SPACES["planar"].units("F") == ("N", "N", "N*m")
    assert [SPACES[k].coords[SPACES[k].vertical] for k in SPACES] == ["z"] * 3
    with pytest.raises(ValueError, match="expected one of"):
        Space.of("cubic")
    import copy
    import pickle
    assert pickle.loads(pickle.dumps(SPACES["line"])) is SPACES["line"]
    assert copy.deepcopy(SPACES["spatial"]) is SPACES["spatial"]


@pytest.mark.parametrize("name", list(SPACES))
def test_frame_against_scipy_and_round_trip(name):
    S = SPACES[name]
    for _ in range(20):
        Y = random_pose(S)
        p, R = S.frame(Y)
        p_ref, R_ref = world_frame(S, Y)
        np.testing.assert_allclose(p, p_ref, atol=1e-15)
        np.testing.assert_allclose(R, R_ref, atol=1e-14)
        np.testing.assert_allclose(S.pose_of_frame(p, R), Y, atol=1e-12)
        ps, Rs = sym(S.frame, Y)
        np.testing.assert_allclose(ps, p_ref, atol=1e-15)
        np.testing.assert_allclose(Rs, R_ref, atol=1e-14)
        np.testing.assert_allclose(sym(S.pose_of_frame, p, R), Y, atol=1e-12)
        if S.position_dim > 1:
            np.testing.assert_allclose(S.rotation(Y), R_ref[np.ix_([0, 2], [0, 2])] if name == "planar"
                                       else R_ref, atol=1e-14)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-7, 1e-3, 1.0, 3.0, math.pi - 1e-4, math.pi - 1e-7])
def test_spatial_round_trip_at_and_near_identity_and_pi(angle):
    S = SPACES["spatial"]
    Y = np.r_[0.1, -0.2, 0.3, angle * AXIS]
    R_ref = Rotation.from_rotvec(angle * AXIS).as_matrix()
    np.testing.assert_allclose(S.frame(Y)[1], R_ref, atol=1e-14)
    # log near π loses digits as 1/sin(θ) grows; the matrix it gives back is exact to 1e-14
    back = S.pose_of_frame(Y[:3], R_ref)
    np.testing.assert_allclose(back, Y, atol=1e-14 if angle < 3 else 2e-9)
    np.testing.assert_allclose(S.frame(back)[1], R_ref, atol=1e-14)
    np.testing.assert_allclose(sym(S.pose_of_frame, Y[:3], R_ref), back, atol=1e-9 if angle > 3 else 1e-14)


def test_batched_pose_of_frame():
    for S in SPACES.values():
        Ys = np.array([random_pose(S) for _ in range(5)])
        frames = [S.frame(Y) for Y in Ys]
        p = np.array([f[0] for f in frames])
        R = np.array([f[1] for f in frames])
        np.testing.assert_allclose(S.pose_of_frame(p, R), Ys.reshape(5, S.n), atol=1e-12)


def homogeneous(p, R):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


@pytest.mark.parametrize("name", list(SPACES))
def test_transport_against_homogeneous_transforms(name):
    """(237): every node frame premultiplied by T_to T_from⁻¹ (scipy frames, 4×4 algebra)."""
    S = SPACES[name]
    for _ in range(10):
        Y, P_from, P_to = (random_pose(S) for _ in range(3))
        T = homogeneous(*world_frame(S, P_to)) @ np.linalg.inv(homogeneous(*world_frame(S, P_from)))
        T_node = T @ homogeneous(*world_frame(S, Y))
        out = S.transport(Y, P_from, P_to)
        p_ref, R_ref = T_node[:3, 3], T_node[:3, :3]
        p, R = S.frame(out)
        np.testing.assert_allclose(p, p_ref, atol=1e-13)
        np.testing.assert_allclose(R, R_ref, atol=1e-13)
        if name == "planar":  # angles add exactly, no wrapping
            assert out[2] == Y[2] + (P_to[2] - P_from[2])
        np.testing.assert_allclose(sym(S.transport, Y, P_from, P_to), out, atol=1e-13)
        # the pole itself goes to P_to; the relative rotation is the increment of the frames
        np.testing.assert_allclose(S.transport(P_from, P_from, P_to), P_to, atol=1e-13)
        Rr = S.relative_rotation(P_from, P_to)
        full = T[:3, :3]
        expected = {"line": np.eye(1), "planar": full[np.ix_([0, 2], [0, 2])], "spatial": full}[name]
        np.testing.assert_allclose(Rr, expected, atol=1e-13)
        np.testing.assert_allclose(sym(S.relative_rotation, P_from, P_to), expected.squeeze(), atol=1e-13)


@pytest.mark.parametrize("name", list(SPACES))
def test_increment_moved_deviation(name):
    S = SPACES[name]
    for _ in range(10):
        A, B = random_pose(S), random_pose(S)
        y = S.increment(A, B)
        np.testing.assert_allclose(S.moved(A, y), B, atol=1e-12)
        np.testing.assert_allclose(sym(S.increment, A, B), y, atol=1e-12)
        np.testing.assert_allclose(sym(S.moved, A, y), S.moved(A, y), atol=1e-12)
        d = S.deviation(B, A)
        np.testing.assert_allclose(sym(S.deviation, B, A), d, atol=1e-12)
        if name == "spatial":  # world increment R_B R_Aᵀ, deviation R_Aᵀ R_B (scipy)
            RA, RB = (Rotation.from_rotvec(x[3:]) for x in (A, B))
            np.testing.assert_allclose(y[3:], (RB * RA.inv()).as_rotvec(), atol=1e-12)
            np.testing.assert_allclose(d[3:], (RA.inv() * RB).as_rotvec(), atol=1e-12)
        else:
            np.testing.assert_allclose(y, B - A, atol=0)
            np.testing.assert_allclose(d, B - A, atol=0)


def test_wrench_rotation_against_explicit_matrices():
    th = 0.7
    c, s = math.cos(th), math.sin(th)
    R2 = np.array([[c, s], [-s, c]])  # README: R(θ) on (x, z)
    w = np.array([3.0, -2.0, 0.5])
    P = SPACES["planar"]
    np.testing.assert_allclose(P.rotate_wrench(R2, w), np.block([[R2, np.zeros((2, 1))], [0, 0, 1]]) @ w, atol=1e-15)
    np.testing.assert_allclose(P.wrench_in_frame(R2, P.rotate_wrench(R2, w)), w, atol=1e-15)
    S = SPACES["spatial"]
    R3 = Rotation.from_rotvec([0.2, -0.4, 1.1]).as_matrix()
    w6 = RNG.normal(size=6)
    blk = np.block([[R3, np.zeros((3, 3))], [np.zeros((3, 3)), R3]])
    np.testing.assert_allclose(S.rotate_wrench(R3, w6), blk @ w6, atol=1e-15)
    np.testing.assert_allclose(S.wrench_in_frame(R3, w6), blk.T @ w6, atol=1e-15)
    np.testing.assert_allclose(sym(S.rotate_wrench, R3, w6), blk @ w6, atol=1e-15)
    np.testing.assert_allclose(sym(P.rotate_wrench, R2, w), P.rotate_wrench(R2, w), atol=1e-15)
    np.testing.assert_allclose(SPACES["line"].rotate_wrench(np.eye(1), [4.0]), [4.0])
    # embedding into (force; moment): planar (F_x, F_z, M_y)
    np.testing.assert_array_equal(P.embed6(w), [3.0, 0, -2.0, 0, 0.5, 0])
    np.testing.assert_array_equal(P.embed6(np.vstack([w, 2 * w])), [[3.0, 0, -2.0, 0, 0.5, 0], [6.0, 0, -4.0, 0, 1.0, 0]])
    np.testing.assert_array_equal(sym(P.embed6, w), [3.0, 0, -2.0, 0, 0.5, 0])
    np.testing.assert_array_equal(SPACES["line"].embed6([2.5]), [0, 0, 2.5, 0, 0, 0])
    with pytest.raises(ValueError, match="expected 3 coordinates"):
        P.embed6(np.zeros(6))


def test_twist_and_rates_against_finite_differences():
    """ω = vee(Ṙ Rᵀ) of R(t) = exp(a(t)) by central differences (scipy), for the spatial twist."""
    S = SPACES["spatial"]
    for angle in (0.0, 1e-6, 0.5, 2.5):
        Y = np.r_[0.1, 0.2, 0.3, angle * AXIS]
        dY = RNG.normal(size=6)
        h = 1e-6
        Rp, Rm = (Rotation.from_rotvec(Y[3:] + sgn * h * dY[3:]).as_matrix() for sgn in (1, -1))
        W = (Rp - Rm) / (2 * h) @ Rotation.from_rotvec(Y[3:]).as_matrix().T
        omega = 0.5 * np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]])
        nu = S.twist(Y, dY)
        np.testing.assert_allclose(nu[:3], dY[:3], atol=0)
        np.testing.assert_allclose(nu[3:], omega, atol=1e-8)
        np.testing.assert_allclose(S.rates(Y, nu), dY, atol=1e-12)
        if angle > 1e-3:  # the symbolic left Jacobian's Taylor switch is at θ² = 1e-16
            np.testing.assert_allclose(sym(S.twist, Y, dY), nu, atol=1e-13)
            np.testing.assert_allclose(sym(S.rates, Y, nu), dY, atol=1e-12)
    P = SPACES["planar"]
    np.testing.assert_array_equal(P.twist([0.0, 0.0, 1.0], [1.0, 2.0, 3.0]), [1.0, 2.0, 3.0])


def test_rigid_motions_are_the_derivative_of_transport():
    """Column k: d/ds transport(Y, 0, s e_k) at s = 0 in increment coordinates (pole at 0)."""
    for S in SPACES.values():
        Y = random_pose(S)
        M = S.rigid_motions(Y)
        zero = np.zeros(S.n)
        h = 1e-6
        for k in range(S.n):
            e = np.zeros(S.n)
            e[k] = h
            d = (S.increment(Y, S.transport(Y, zero, e)) - S.increment(Y, S.transport(Y, zero, -e))) / (2 * h)
            np.testing.assert_allclose(M[:, k], d, atol=1e-8)


def test_transported_loaded_state_keeps_rotated_forces():
    """A loaded static state carried rigidly: the elastic forces rotate with it (frame invariance)."""
    from conftest import model_of
    from ocp.spec import load

    for file in ("planar_two_arm.yaml", "spatial_three_arm.yaml"):
        spec = load(MODELS / file)
        S, model = SPACES[spec.space], model_of(spec)
        n, k = S.n, len(model.names)
        Y = model.Yu + 0.01 * RNG.normal(size=model.Yu.size)  # loaded: deformed connections
        P_from, P_to = Y[model.slice(spec.object.name)], random_pose(S)
        Yt = np.concatenate([S.transport(Y[n * j:n * j + n], P_from, P_to) for j in range(k)])
        zero = np.zeros(n)
        Fe = np.asarray(model.elastic(Y, zero, zero)).ravel()
        Ft = np.asarray(model.elastic(Yt, zero, zero)).ravel()
        Rr = S.relative_rotation(P_from, P_to)
        expected = np.concatenate([S.rotate_wrench(Rr, Fe[n * j:n * j + n]) for j in range(k)])
        # moments in the world are taken about each node's origin, which moves with the node
        np.testing.assert_allclose(Ft, expected, atol=1e-9 * np.abs(Fe).max())
        assert np.abs(Fe).max() > 1.0  # the state is loaded


@pytest.mark.parametrize("name", list(SPACES))
def test_task_rows_against_pinocchio(name):
    """Task rows of a numeric Pinocchio frame Jacobian (LOCAL_WORLD_ALIGNED) give the rates of
    the space's coordinates of the frame (finite differences of its numeric placement)."""
    urdf = {"line": "prismatic_1dof", "planar": "planar_3r", "spatial": "ur5"}[name]
    S = SPACES[name]
    model = pin.buildModelFromXML((MODELS / "urdf" / f"{urdf}.urdf").read_text())
    data = model.createData()
    fid = model.getFrameId("contact")
    rng = np.random.default_rng(3)

    def placement(q):
        pin.framesForwardKinematics(model, data, q)
        M = data.oMf[fid]
        return M.translation.copy(), M.rotation.copy()

    for _ in range(5):
        q = rng.uniform(-1, 1, model.nq) * (0.1 if name == "line" else 1.0)
        dq = rng.normal(size=model.nv)
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED).reshape(6, model.nv)
        h = 1e-6
        Yp, Ym = (S.pose_of_frame(*placement(q + s * h * dq)) for s in (1, -1))
        Y = S.pose_of_frame(*placement(q))
        nu = S.twist(Y, (Yp - Ym) / (2 * h))
        np.testing.assert_allclose(S.reduce6(J) @ dq, nu, atol=1e-7)
        np.testing.assert_allclose(np.reshape(sym(S.reduce6, J), (S.n, -1)) @ dq, nu, atol=1e-7)
        if name == "planar":  # the planar arm stays in the plane: its fixed rows are zero
            np.testing.assert_allclose(S.reduce6(J, S.fixed_rows), 0, atol=1e-14)
        # the wrench embedding is the power dual of the task rows: (J dq)·embed6(F) = ν·F
        F = rng.normal(size=S.n)
        np.testing.assert_allclose((J @ dq) @ S.embed6(F), nu @ F, atol=1e-6 * np.abs(F).sum())


def test_pose_error_against_pinocchio_log():
    """Rotation rows are 2 tan(φ/2) u with φ u = log3(R R_tᵀ) (Pinocchio); zero at the target."""
    for name in SPACES:
        S = SPACES[name]
        Y = random_pose(S)
        p_t, R_t = world_frame(S, Y)
        np.testing.assert_allclose(S.pose_error(p_t, R_t, Y), 0, atol=1e-14)
        dR = Rotation.from_rotvec(RNG.normal(size=3) * 0.8).as_matrix()
        dp = RNG.normal(size=3)
        e = S.pose_error(p_t + dp, dR @ R_t, Y)
        phi_u = pin.log3(dR)
        phi = np.linalg.norm(phi_u)
        np.testing.assert_allclose(e[:3], dp, atol=1e-14)
        np.testing.assert_allclose(e[3:], 2 * math.tan(phi / 2) * phi_u / phi, atol=1e-13)
        np.testing.assert_allclose(sym(S.pose_error, p_t + dp, dR @ R_t, Y), e, atol=1e-13)
        pos, ang = S.pose_distance(p_t + dp, dR @ R_t, Y)
        np.testing.assert_allclose(pos, dp[[r for r in S.task_rows if r < 3]], atol=1e-14)
        assert ang == pytest.approx(0.0 if name == "line" else phi, abs=1e-13)


# ---------------------------------------------------------------- node poses of the elastic model

def pose_from_T(space: Space, T) -> np.ndarray:
    """Node pose of a 4×4 frame (independent: scipy for the rotation vector)."""
    p, R = T[:3, 3], T[:3, :3]
    if space.name == "line":
        return p[2:3]
    if space.name == "planar":
        return np.array([p[0], p[2], math.atan2(R[0, 2], R[0, 0])])
    return np.r_[p, Rotation.from_matrix(R).as_rotvec()]


def local_frame(space: Space, local) -> np.ndarray:
    """4×4 of an offset ρ with orientation φ (in the space's coordinates)."""
    return homogeneous(*world_frame(space, local))


@pytest.mark.parametrize("name", list(SPACES))
def test_compose_and_deformation_against_homogeneous_transforms(name):
    S = SPACES[name]
    for _ in range(10):
        Y0, local, Y = random_pose(S), random_pose(S), random_pose(S)
        local = local * 0.5
        rho, phi = local[:S.position_dim], local[S.position_dim:]
        T0 = homogeneous(*world_frame(S, Y0))
        if name == "planar":  # angles add exactly (no wrap to (−π, π])
            ref = np.r_[pose_from_T(S, T0 @ local_frame(S, local))[:2], Y0[2] + phi[0]]
        else:
            ref = pose_from_T(S, T0 @ local_frame(S, local))
        np.testing.assert_allclose(S.compose(Y0, local), ref, atol=1e-12)
        np.testing.assert_allclose(sym(S.compose, Y0, local), ref, atol=1e-12)
        # δ: the node's pose in the frame of Y0, minus (ρ, φ); zero at the composed pose
        np.testing.assert_allclose(S.deformation(S.split(Y0), S.split(S.compose(Y0, local)), rho, phi), 0, atol=1e-12)
        rel = np.linalg.inv(T0) @ homogeneous(*world_frame(S, Y))
        if name == "line":
            expected = rel[2:3, 3] - rho
        elif name == "planar":
            expected = np.r_[rel[[0, 2], 3] - rho, Y[2] - Y0[2] - phi[0]]
        else:
            Phi = Rotation.from_rotvec(phi)
            expected = np.r_[rel[:3, 3] - rho, (Phi.inv() * Rotation.from_matrix(rel[:3, :3])).as_rotvec()]
        np.testing.assert_allclose(S.deformation(S.split(Y0), S.split(Y), rho, phi), expected, atol=1e-12)
        sym_d = sym(lambda a, b: S.deformation(S.split(a), S.split(b), rho, phi), Y0, Y)
        np.testing.assert_allclose(sym_d, expected.squeeze(), atol=1e-12)


@pytest.mark.parametrize("name", list(SPACES))
def test_displacement_undoes_the_reference_motion(name):
    """(237): the node frame carried back by T(Ps) T(P)⁻¹, then its increment from Yu."""
    S = SPACES[name]
    for _ in range(10):
        Y, P, Ps, Yu = (random_pose(S) for _ in range(4))
        back = homogeneous(*world_frame(S, Ps)) @ np.linalg.inv(homogeneous(*world_frame(S, P)))
        T = back @ homogeneous(*world_frame(S, Y))
        Tu = homogeneous(*world_frame(S, Yu))
        if name == "line":
            expected = T[2:3, 3] - Yu
        elif name == "planar":
            expected = np.r_[T[[0, 2], 3] - Yu[:2], Y[2] - (P[2] - Ps[2]) - Yu[2]]
        else:
            dR = Rotation.from_matrix(T[:3, :3] @ Tu[:3, :3].T).as_rotvec()
            expected = np.r_[T[:3, 3] - Yu[:3], dR]
        np.testing.assert_allclose(S.displacement(S.split(Y), P, Ps, Yu), expected, atol=1e-12)
        got = sym(lambda y, a, b: S.displacement(S.split(y), a, b, Yu), Y, P, Ps)
        np.testing.assert_allclose(got, expected.squeeze(), atol=1e-12)


@pytest.mark.parametrize("name", list(SPACES))
def test_perturb_is_the_twist_increment_to_first_order(name):
    """The perturbed node differs from the node moved by the twist increment (transport of the
    node by a rotation about its own origin, then a translation) by O(|ε|²) only."""
    S = SPACES[name]
    Y = random_pose(S)
    for h in (1e-3, 1e-4):
        eps = h * RNG.normal(size=S.n)
        p, o = S.perturb(S.split(Y), eps)
        exact = S.moved(Y, eps)  # positions add, the rotation increment applied in the world
        p_e, o_e = S.split(exact)
        err = np.abs(np.asarray(p) - np.asarray(p_e)).max()
        if o is not None:
            err = max(err, np.abs(np.asarray(S.matrix(o)) - np.asarray(S.matrix(o_e))).max())
            np.testing.assert_allclose(np.asarray(S.matrix(S.split(Y)[1])), np.asarray(S.rotation(Y)).squeeze(), atol=1e-15)
        assert err <= 2 * h**2 * 10


def test_mass_matrix_and_inertial_wrench_against_euler_equations():
    m, Ib = 2.5, np.array([[0.3, 0.01, 0.0], [0.01, 0.5, 0.02], [0.0, 0.02, 0.4]])
    S = SPACES["spatial"]
    R = Rotation.from_rotvec([0.3, -0.2, 0.9]).as_matrix()
    nu, dnu = RNG.normal(size=6), RNG.normal(size=6)
    W = np.asarray(ca.DM(S.mass_matrix(m, Ib, ca.DM(R))))
    Iw = R @ Ib @ R.T
    np.testing.assert_allclose(W, np.block([[m * np.eye(3), np.zeros((3, 3))], [np.zeros((3, 3)), Iw]]), atol=1e-15)
    f = S.inertial_wrench(W, nu, dnu)
    np.testing.assert_allclose(f, np.r_[m * dnu[:3], Iw @ dnu[3:] + np.cross(nu[3:], Iw @ nu[3:])], atol=1e-14)
    np.testing.assert_allclose(sym(S.inertial_wrench, W, nu, dnu), f, atol=1e-14)
    # a massless node has no gyroscopic term, also symbolically (no ω × 0ω left in the graph)
    W0 = S.mass_matrix(0.0, np.zeros((3, 3)), ca.SX.sym("R", 3, 3))
    w = ca.SX.sym("nu", 6)
    assert ca.SX(S.inertial_wrench(W0, w, ca.SX.sym("dnu", 6))).is_zero()
    P = SPACES["planar"]
    Wp = np.asarray(ca.DM(P.mass_matrix(m, 0.7, None)))
    np.testing.assert_array_equal(Wp, np.diag([m, m, 0.7]))
    np.testing.assert_allclose(P.inertial_wrench(Wp, nu[:3], dnu[:3]), [m * dnu[0], m * dnu[1], 0.7 * dnu[2]])
    assert float(ca.DM(SPACES["line"].mass_matrix(m, None, None))) == m

"""The CasADi elastic model: stiffness, null space, finite differences, frame invariance."""
import numpy as np
import pytest

from closed_forms import CK, CP, MODELS
from conftest import matrix_data, shipped_spec
from conftest import model_of
from ocp.spec.linear import rigid_basis, stiffness_damping, unloaded_poses
from ocp.core.rotations import np_matrix_to_rotvec, np_planar_matrix, np_rotvec_to_matrix
from ocp.spec import parse

SPECS = ["book_linear", "planar_two_arm", "spatial_three_arm"]


def _perturb(space, Y, eps, n):
    """Node poses moved by twist increments (exact rotation composition in spatial)."""
    Y = Y.copy()
    for j in range(Y.size // n):
        sl = slice(n * j, n * j + n)
        if space == "spatial":
            Y[sl][:3] += eps[sl][:3]
            R = np_rotvec_to_matrix(eps[sl][3:]) @ np_rotvec_to_matrix(Y[sl][3:])
            Y[sl.start + 3:sl.stop] = np_matrix_to_rotvec(R)
        else:
            Y[sl] += eps[sl]
    return Y


def _fe(model, Y, P=None, Ps=None):
    n = model.n
    P = np.zeros(n) if P is None else P
    Ps = P if Ps is None else Ps
    return np.asarray(model.elastic(Y, P, Ps)).ravel()


def _stiffness_fd(model, Y, h=1e-6):
    size = model.size
    K = np.zeros((size, size))
    for k in range(size):
        e = np.zeros(size)
        e[k] = h
        K[:, k] = (_fe(model, _perturb(model.space, Y, e, model.n)) - _fe(model, _perturb(model.space, Y, -e, model.n))) / (2 * h)
    return K


@pytest.mark.parametrize("name", SPECS)
def test_model_stiffness_equals_hand_assembly_and_has_rigid_null_space(name):
    spec = shipped_spec(name)
    model = model_of(spec)
    K_fd = _stiffness_fd(model, model.Yu)
    K_lin, _ = stiffness_damping(spec)
    scale = np.abs(K_lin).max()
    assert np.abs(K_fd - K_lin).max() < 1e-6 * scale
    N = rigid_basis(spec, unloaded_poses(spec))
    assert np.abs(K_fd @ N).max() < 1e-6 * scale
    assert np.linalg.matrix_rank(K_lin, tol=1e-9 * scale) == K_lin.shape[0] - spec.n


def test_book_stiffness_matrix():
    spec = shipped_spec("book_linear")
    K, _ = stiffness_damping(spec)
    order = [spec.node_names.index(nm) for nm in ("arm1", "object", "arm2")]
    K = K[np.ix_(order, order)]
    expected = np.array([[CP, -CP, 0], [-CP, CP + CK, -CK], [0, -CK, CK]])
    assert np.array_equal(K, expected)


@pytest.mark.parametrize("name", SPECS)
def test_small_displacements_give_K_y(name):
    spec = shipped_spec(name)
    model = model_of(spec)
    rng = np.random.default_rng(1)
    y = rng.standard_normal(model.size)
    for scale in (1e-3, 1e-4):
        F = _fe(model, _perturb(spec.space, model.Yu, scale * y, spec.n))
        err = np.abs(F - model.K @ (scale * y)).max()
        assert err < 50 * np.abs(model.K).max() * scale**2  # second order in the displacement


def _loaded_state(model, seed=0, size=2e-3):
    y = np.random.default_rng(seed).standard_normal(model.size) * size
    return _perturb(model.space, model.Yu, y, model.n)


def _transport(space, Y, n, angle, shift):
    """Rigid motion of every node: rotate about the origin, then translate."""
    out = Y.copy()
    for j in range(Y.size // n):
        sl = slice(n * j, n * j + n)
        if space == "planar":
            out[sl.start:sl.start + 2] = np_planar_matrix(angle) @ Y[sl][:2] + shift
            out[sl.start + 2] = Y[sl][2] + angle
        elif space == "spatial":
            R = np_rotvec_to_matrix(angle)
            out[sl.start:sl.start + 3] = R @ Y[sl][:3] + shift
            out[sl.start + 3:sl.stop] = np_matrix_to_rotvec(R @ np_rotvec_to_matrix(Y[sl][3:]))
        else:
            out[sl] = Y[sl] + shift
    return out


def _rotate_forces(space, F, n, angle):
    out = F.copy()
    for j in range(F.size // n):
        sl = slice(n * j, n * j + n)
        if space == "planar":
            out[sl.start:sl.start + 2] = np_planar_matrix(angle) @ F[sl][:2]
        elif space == "spatial":
            R = np_rotvec_to_matrix(angle)
            out[sl.start:sl.start + 3] = R @ F[sl][:3]
            out[sl.start + 3:sl.stop] = R @ F[sl][3:]
    return out


@pytest.mark.parametrize(
    "name, angle, shift",
    [
        ("planar_two_arm", 0.0, np.zeros(2)),
        ("planar_two_arm", 2.5, np.array([0.3, -1.2])),
        ("planar_two_arm", -3.0, np.array([-2.0, 0.5])),
        ("spatial_three_arm", np.zeros(3), np.zeros(3)),
        ("spatial_three_arm", np.array([1.0, -2.0, 0.5]), np.array([0.2, 0.1, -0.4])),
        ("spatial_three_arm", np.array([0.0, 3.0, 0.0]), np.array([1.0, 0.0, 0.0])),
    ],
)
def test_frame_invariance_of_a_loaded_state(name, angle, shift):
    spec = shipped_spec(name)
    model = model_of(spec)
    Y = _loaded_state(model)
    F = _fe(model, Y)
    assert np.abs(F).max() > 1.0  # really loaded
    F_moved = _fe(model, _transport(spec.space, Y, spec.n, angle, shift))
    assert np.allclose(F_moved, _rotate_forces(spec.space, F, spec.n, angle), atol=1e-8 * np.abs(F).max())
    # the elastic energy is invariant too
    V = float(model.potential(Y, np.zeros(spec.n), np.zeros(spec.n)))
    V2 = float(model.potential(_transport(spec.space, Y, spec.n, angle, shift), np.zeros(spec.n), np.zeros(spec.n)))
    assert V2 == pytest.approx(V, rel=1e-9)


def _matrix_spec(name):
    """The same system with K given as a matrix (the connection model's linearization)."""
    return parse(matrix_data(name), base_dir=MODELS)


@pytest.mark.parametrize("name, angle", [("planar_two_arm", 1.2), ("spatial_three_arm", np.array([0.4, -0.9, 1.3]))])
def test_matrix_K_co_rotates_with_the_reference(name, angle):
    """Eqs. (237)–(238): carried by the reference, a matrix-K loaded state keeps its (rotated) forces."""
    spec = _matrix_spec(name)
    model = model_of(spec)
    n = spec.n
    Y = _loaded_state(model, seed=3)
    Ps = model.Yu[model.slice(spec.object.name)]
    F = _fe(model, Y, Ps, Ps)
    shift = np.array([0.1, 0.2]) if spec.space == "planar" else np.array([0.1, -0.2, 0.3])
    Ym = _transport(spec.space, Y, n, angle, shift)
    P = _transport(spec.space, Ps, n, angle, shift)
    F_moved = _fe(model, Ym, P, Ps)
    assert np.allclose(F_moved, _rotate_forces(spec.space, F, n, angle), atol=1e-9 * np.abs(F).max())
    # without the co-rotation (reference left behind) the forces would be wrong
    assert not np.allclose(_fe(model, Ym, Ps, Ps), _rotate_forces(spec.space, F, n, angle), atol=1e-3 * np.abs(F).max())


@pytest.mark.parametrize("name", ["planar_two_arm", "spatial_three_arm"])
def test_rigid_motion_dissipates_nothing(name):
    spec = shipped_spec(name)
    model = model_of(spec)
    Y = _loaded_state(model, seed=5)
    n = spec.n
    rng = np.random.default_rng(7)
    v, w = rng.standard_normal(3), rng.standard_normal(3)
    nu = np.zeros(model.size)
    for j in range(len(model.names)):
        sl = model.slice(model.names[j])
        if spec.space == "planar":
            p = Y[sl][:2]
            nu[sl] = [v[0] + w[1] * p[1], v[2] - w[1] * p[0], w[1]]
        else:
            nu[sl] = np.r_[v + np.cross(w, Y[sl][:3]), w]
    Fd = np.asarray(model.damping(Y, nu, np.zeros(n), np.zeros(n), np.zeros(n))).ravel()
    assert np.abs(Fd).max() < 1e-10
    Fd_rand = np.asarray(model.damping(Y, rng.standard_normal(model.size), np.zeros(n), np.zeros(n), np.zeros(n))).ravel()
    assert np.abs(Fd_rand).max() > 1e-3


def test_spatial_moment_is_the_rotation_derivative_of_the_energy():
    spec = shipped_spec("spatial_three_arm")
    model = model_of(spec)
    Y = _loaded_state(model, seed=11, size=5e-2)
    F = _fe(model, Y)
    z = np.zeros(spec.n)
    h = 1e-6
    for k in range(model.size):
        e = np.zeros(model.size)
        e[k] = h
        dV = (float(model.potential(_perturb("spatial", Y, e, 6), z, z)) - float(model.potential(_perturb("spatial", Y, -e, 6), z, z))) / (2 * h)
        assert dV == pytest.approx(F[k], abs=1e-6 * np.abs(F).max())

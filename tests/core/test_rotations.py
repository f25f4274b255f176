"""Rotation conventions: rotation vector ↔ matrix, the left Jacobian, planar R(θ), URDF rpy.

References are independent: scipy's Rotation, explicit axis rotations, finite differences.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from ocp.core.rotations import (
    left_jacobian,
    matrix_to_rotvec,
    np_left_jacobian,
    np_matrix_to_rotvec,
    np_planar_matrix,
    np_rotvec_to_matrix,
    np_rpy_to_matrix,
    planar_matrix,
    rotvec_to_matrix,
    skew,
    vee,
)

_a = ca.SX.sym("a", 3)
_R = ca.SX.sym("R", 3, 3)
_th = ca.SX.sym("th")
EXP = ca.Function("exp", [_a], [rotvec_to_matrix(_a)])
LOG = ca.Function("log", [_R], [matrix_to_rotvec(_R)])
JL = ca.Function("jl", [_a], [left_jacobian(_a)])
PLANAR = ca.Function("planar", [_th], [planar_matrix(_th)])

AXIS = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
ANGLES = [0.0, 1e-12, 1e-9, 1e-6, 1e-3, 0.3, 1.0, 2.0, 3.0, math.pi - 1e-3, math.pi - 1e-6]


def sym_exp(a):
    return np.asarray(EXP(a))


def sym_log(R):
    return np.asarray(LOG(R)).ravel()


@pytest.mark.parametrize("angle", ANGLES)
def test_exp_matches_scipy(angle):
    a = angle * AXIS
    ref = Rotation.from_rotvec(a).as_matrix()
    np.testing.assert_allclose(sym_exp(a), ref, atol=1e-14)
    np.testing.assert_allclose(np_rotvec_to_matrix(a), ref, atol=1e-14)


@pytest.mark.parametrize("angle", ANGLES)
def test_log_exp_round_trip(angle):
    a = angle * AXIS
    R = Rotation.from_rotvec(a).as_matrix()
    # near π the axis comes from R − Rᵀ ∝ sin θ, so the error grows like ε/sin θ
    tol = 1e-14 + 1e-15 / max(math.sin(angle), 1e-15) if angle > 1 else 1e-14
    np.testing.assert_allclose(sym_log(R), a, atol=tol)
    np.testing.assert_allclose(np_matrix_to_rotvec(R), a, atol=tol)


def test_identity_exactly():
    np.testing.assert_array_equal(sym_exp(np.zeros(3)), np.eye(3))
    np.testing.assert_array_equal(sym_log(np.eye(3)), np.zeros(3))
    np.testing.assert_array_equal(np_matrix_to_rotvec(np.eye(3)), np.zeros(3))
    np.testing.assert_array_equal(np.asarray(JL(np.zeros(3))), np.eye(3))


def test_derivative_of_exp_is_smooth_at_identity():
    """d exp(a)/da at a = 0 is the generator [e_k]×: the Taylor branch carries derivatives."""
    J = ca.Function("J", [_a], [ca.jacobian(ca.vec(rotvec_to_matrix(_a)), _a)])
    D = np.asarray(J(np.zeros(3)))
    for k in range(3):
        e = np.zeros(3)
        e[k] = 1.0
        np.testing.assert_allclose(D[:, k].reshape(3, 3, order="F"), skew(e), atol=1e-15)


@pytest.mark.parametrize("angle", [0.0, 1e-7, 0.4, 2.5])
def test_left_jacobian_gives_world_angular_velocity(angle):
    """Ṙ Rᵀ = [ω]× with ω = J_l(a) ȧ, checked by central differences along a(t) = a + t ȧ."""
    a = angle * AXIS
    adot = np.array([0.2, 0.7, -0.4])
    h = 1e-6
    Rdot = (sym_exp(a + h * adot) - sym_exp(a - h * adot)) / (2 * h)
    omega = vee(Rdot @ sym_exp(a).T)
    np.testing.assert_allclose(np.asarray(JL(a)) @ adot, omega, atol=1e-8)
    np.testing.assert_allclose(np_left_jacobian(a) @ adot, omega, atol=1e-8)


def _exact_series(th2, first: int, derivative: bool = False) -> float:
    """Σ (−θ²)^k/(2k + first)! (or its derivative in θ²) in exact rational arithmetic."""
    if derivative:
        return float(sum(k * (-1) ** k * th2 ** (k - 1) / math.factorial(2 * k + first) for k in range(1, 40)))
    return float(sum((-th2) ** k / math.factorial(2 * k + first) for k in range(40)))


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-7, 1e-4, 0.3, 0.316, 0.317, 0.999, 1.0, 1.001, 3.0])
def test_left_jacobian_is_the_closed_form(angle):
    """I + (1 − cos θ)/θ² A + (θ − sin θ)/θ³ A², its coefficients summed as exact rational
    series (Σ (−θ²)^k/(2k+2)!, Σ (−θ²)^k/(2k+3)!), across the Taylor switches (numeric at
    θ² = 0.1, symbolic at θ² = 1): both to 1e-15 at every angle."""
    from fractions import Fraction

    a = angle * AXIS
    A = skew(a)
    th2 = sum(Fraction(float(x)) ** 2 for x in a)
    b, c = _exact_series(th2, 2), _exact_series(th2, 3)
    np.testing.assert_allclose(np_left_jacobian(a), np.eye(3) + b * A + c * (A @ A), rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.asarray(JL(a)), np.eye(3) + b * A + c * (A @ A), rtol=0, atol=1e-15)


_DJL = ca.Function("djl", [_a], [ca.jacobian(ca.vec(left_jacobian(_a)), _a)])


@pytest.mark.parametrize("angle", [1e-9, 1e-6, 1e-4, 1e-2, 0.5, 0.999, 1.001, 2.0])
def test_left_jacobian_derivative_is_exact_near_the_identity(angle):
    """∂J_l/∂a_j = 2 a_j (b′ A + c′ A²) + b E_j + c (E_j A + A E_j) (E_j = [e_j]×, b′, c′ the
    coefficients' derivatives in θ²), exact rational series again: what twist rates and their
    sensitivities differentiate.  The quotients as written lose every digit of c′ by θ ≈ 1e-3."""
    from fractions import Fraction

    a = angle * AXIS
    A = skew(a)
    th2 = sum(Fraction(float(x)) ** 2 for x in a)
    b, c = _exact_series(th2, 2), _exact_series(th2, 3)
    db, dc = _exact_series(th2, 2, True), _exact_series(th2, 3, True)
    D = np.asarray(_DJL(a))
    for j in range(3):
        E = skew(np.eye(3)[j])
        ref = 2 * a[j] * (db * A + dc * (A @ A)) + b * E + c * (E @ A + A @ E)
        np.testing.assert_allclose(D[:, j].reshape(3, 3, order="F"), ref, rtol=0, atol=2e-15)


def test_skew_vee_inverse():
    w = np.array([1.0, -2.0, 3.0])
    np.testing.assert_array_equal(vee(skew(w)), w)
    np.testing.assert_allclose(skew(w) @ np.array([0.5, 0.1, -0.3]), np.cross(w, [0.5, 0.1, -0.3]))


# ------------------------------------------------------------------------------------ planar

@pytest.mark.parametrize("theta", [0.0, 0.4, -1.3, 3.0])
def test_planar_matrix_is_rotation_about_plus_y(theta):
    """R(θ) = [[cos, sin], [−sin, cos]] on (x, z) is the (x, z) block of a right-handed +y turn."""
    R3 = Rotation.from_rotvec([0.0, theta, 0.0]).as_matrix()
    block = R3[np.ix_([0, 2], [0, 2])]
    np.testing.assert_allclose(np_planar_matrix(theta), block, atol=1e-15)
    np.testing.assert_allclose(np.asarray(PLANAR(theta)), block, atol=1e-15)
    c, s = math.cos(theta), math.sin(theta)
    np.testing.assert_allclose(np_planar_matrix(theta), [[c, s], [-s, c]])


def test_planar_positive_angle_turns_x_towards_minus_z():
    # about +y, right-handed: x̂ → (cos θ, −sin θ) in (x, z)
    np.testing.assert_allclose(np_planar_matrix(math.pi / 2) @ [1.0, 0.0], [0.0, -1.0], atol=1e-15)


@settings(max_examples=50, deadline=None)
@given(a=st.floats(-10, 10), b=st.floats(-10, 10))
def test_planar_composition(a, b):
    np.testing.assert_allclose(np_planar_matrix(a) @ np_planar_matrix(b), np_planar_matrix(a + b), atol=1e-12)
    np.testing.assert_allclose(np_planar_matrix(a).T, np_planar_matrix(-a), atol=1e-15)


# ------------------------------------------------------------------------------- properties

_unit = st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda v: np.linalg.norm(v) > 1e-3)


@settings(max_examples=60, deadline=None)
@given(axis=_unit, angle=st.floats(0.0, math.pi - 1e-4))
def test_round_trip_property(axis, angle):
    a = angle * np.asarray(axis) / np.linalg.norm(axis)
    R = np_rotvec_to_matrix(a)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-13)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-13)
    np.testing.assert_allclose(np_matrix_to_rotvec(R), a, atol=1e-10)
    np.testing.assert_allclose(sym_log(sym_exp(a)), a, atol=1e-10)


@settings(max_examples=40, deadline=None)
@given(a=_unit, b=_unit)
def test_composition_matches_scipy(a, b):
    a, b = np.asarray(a), np.asarray(b)
    ref = (Rotation.from_rotvec(a) * Rotation.from_rotvec(b)).as_rotvec()
    np.testing.assert_allclose(np_matrix_to_rotvec(np_rotvec_to_matrix(a) @ np_rotvec_to_matrix(b)), ref, atol=1e-10)


@settings(max_examples=30, deadline=None)
@given(rpy=st.tuples(*[st.floats(-math.pi, math.pi)] * 3))
def test_urdf_rpy_is_fixed_axis_xyz(rpy):
    """URDF: R = Rz(yaw) Ry(pitch) Rx(roll), i.e. extrinsic x-y-z."""
    np.testing.assert_allclose(np_rpy_to_matrix(rpy), Rotation.from_euler("xyz", rpy).as_matrix(), atol=1e-13)


# ---------------------------------------------------------------- at and near a half-turn

HALF_TURN_AXES = [np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0]),
                  AXIS, np.array([-0.6, 0.0, 0.8]), np.array([1.0, 1.0, 1.0]) / math.sqrt(3)]
NEAR_PI = [math.pi, math.pi - 1e-12, math.pi - 1e-9, math.pi - 1e-6, math.pi - 1e-4, math.pi - 2e-3]


def _same_rotation_vector(a, ref, angle):
    """At a half-turn π u and −π u are one rotation: accept either sign."""
    if angle == math.pi:
        return min(np.abs(a - ref).max(), np.abs(a + ref).max())
    return np.abs(a - ref).max()


@pytest.mark.parametrize("axis", HALF_TURN_AXES, ids=lambda u: np.array2string(u, precision=2))
@pytest.mark.parametrize("angle", NEAR_PI)
def test_np_log_at_and_near_a_half_turn_matches_scipy(axis, angle):
    R = Rotation.from_rotvec(angle * axis).as_matrix()
    ref = Rotation.from_matrix(R).as_rotvec()
    a = np_matrix_to_rotvec(R)
    assert np.linalg.norm(a) == pytest.approx(angle, abs=1e-12)
    assert _same_rotation_vector(a, ref, angle) < 1e-9  # scipy's own digits near π are ~1e-10
    np.testing.assert_allclose(Rotation.from_rotvec(a).as_matrix(), R, atol=1e-14)


def test_np_log_half_turn_of_an_exact_matrix():
    # diag(1, −1, −1) is exactly the half-turn about x: w = 0, the axis only in the symmetric part
    a = np_matrix_to_rotvec(np.diag([1.0, -1.0, -1.0]))
    np.testing.assert_allclose(np.abs(a), [math.pi, 0.0, 0.0], atol=1e-15)


@pytest.mark.parametrize("angle", [math.pi - 1e-3, math.pi - 1e-6])
def test_symbolic_log_near_a_half_turn_matches_scipy(angle):
    R = Rotation.from_rotvec(angle * AXIS).as_matrix()
    ref = Rotation.from_matrix(R).as_rotvec()
    # w = sin θ u holds the axis to ~1e-16 / sin θ
    np.testing.assert_allclose(sym_log(R), ref, atol=1e-9)


@pytest.mark.parametrize("angle", [math.pi - 1e-9, math.pi])
def test_symbolic_log_within_1e_8_of_a_half_turn_is_about_zero_as_documented(angle):
    # the documented limit of the symbolic log (its docstring): ≈ w = sin θ u, not θ u
    R = Rotation.from_rotvec(angle * AXIS).as_matrix() if angle < math.pi else np.diag([1.0, -1.0, -1.0])
    assert np.linalg.norm(sym_log(R)) < 1e-8

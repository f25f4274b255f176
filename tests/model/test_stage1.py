"""Stage 1 of the general motion (5.4.3 and 5.4.4, :mod:`ocp.model.stage1`) against hand computations.

Each test evaluates the phase's Stage-1 Function at an end-of-gripping state and a pole jet it
chooses, and rebuilds the book's steps with numpy: the rigid transfer (237)/(252), the rotated
forces (238)/(253)/(254), the rigid-motion dynamic forces (244), K from a numeric Hessian of the
elastic energy written here, the quasi-static displacement (245)/(256) and the contact forces.
"""
from __future__ import annotations

import numpy as np
import pytest
from closed_forms import CK, CP, MODELS, S1, S3, G, M, rot
from conftest import spec_data

from ocp.model.task import Task
from ocp.pipeline import system_of
from ocp.spec import parse

# ---------------------------------------------------------------------- helpers


def _task(data):
    return Task(system_of(parse(data, MODELS)))


def _eval(task, i, Ys, Fs, jet, Ps):
    out = task.stage1_function(i)(Ys, Fs, np.concatenate(jet), Ps)
    return [np.asarray(o, float).ravel() for o in out]


def _hessian(V, y0, h=1e-4):
    """Central-difference Hessian of a scalar function (an energy that is quadratic near y0)."""
    k = y0.size
    H = np.zeros((k, k))
    E = np.eye(k) * h
    for a in range(k):
        for b in range(k):
            H[a, b] = (V(y0 + E[a] + E[b]) - V(y0 + E[a] - E[b]) - V(y0 - E[a] + E[b]) + V(y0 - E[a] - E[b])) / (4 * h * h)
    return H


def _gradient(V, y, h=1e-6):
    E = np.eye(y.size) * h
    return np.array([(V(y + e) - V(y - e)) / (2 * h) for e in E])


# ---------------------------------------------------------------------- line: the book example

def _book(conditions):
    data = spec_data("book_linear")
    data["conditions"] = conditions
    data["dt"] = 0.05
    if conditions == "leader":  # the leader (arm1, below) is held during gripping, then lifted
        data["phases"][0]["trajectory"] = {"z": 0.15}
        data["phases"][1]["trajectory"] = {"z": {"kind": "smoothstep", "start": 0.15, "end": 0.25}}
        data["phases"][2]["trajectory"] = {"z": {"kind": "sine", "offset": 0.25, "amplitude": 0.02, "period": 1.0}}
    for ph in data["phases"][1:]:
        ph["forces"] = "coordinated"
    return _task(data)


def _book_end_state():
    """The static end of gripping of the book example (F_c2 = −100 N, object at 0.2 m)."""
    F2 = -100.0
    F1 = M * G - F2
    Y2 = 0.2
    Y1, Y3 = Y2 - S1 + F1 / CP, Y2 + S3 + F2 / CK
    return np.array([Y1, Y3, Y2]), np.array([F2]), F1  # internal order: arm1, arm2, object


@pytest.mark.parametrize("jet", [(0.23, 0.4, 3.0, -20.0, 100.0), (0.2, 0.0, -7.0, 0.0, 0.0)])
def test_object_pole_line_equals_the_closed_form_of_the_coordinated_motion(jet):
    """Massless, undamped connections (5.4.3): the follower force stays F_c2^s (today's rule
    R_r (F^s + G) − G with G = 0 and R_r = I), the object is on its trajectory, arm2 moves with
    it and arm1 takes the object's inertia: Y1 = Y2 − s1 + (m(Ÿ2 + g) − F_c2)/c_p (docs/examples.md)."""
    task = _book("object")
    Ys, Fs, _ = _book_end_state()
    P, dP, ddP = jet[:3]
    Y, dY, ddY, Fc, Fe = _eval(task, 1, Ys, Fs, [np.array([v]) for v in jet], np.array([0.2]))
    F1 = M * (ddP + G) - Fs[0]
    assert Fc[1] == pytest.approx(Fs[0], abs=1e-10)
    assert Fc[0] == pytest.approx(F1, abs=1e-9)
    assert Y[2] == pytest.approx(P, abs=1e-14)
    assert Y[1] == pytest.approx(P + S3 + Fs[0] / CK, abs=1e-13)
    assert Y[0] == pytest.approx(P - S1 + F1 / CP, abs=1e-13)
    # (246)'s rates by differentiation: Ẏ1 = Ṗ + m P⃛/c_p, Ÿ1 = P̈ + m P⁗/c_p
    assert dY[0] == pytest.approx(dP + M * jet[3] / CP, abs=1e-12)
    assert ddY[0] == pytest.approx(ddP + M * jet[4] / CP, abs=1e-12)
    # the object's row of Newton's law holds on the quasi-static motion: m Ÿ2 = F_e... (241)
    assert M * ddY[2] + Fe[2] == pytest.approx(-M * G, abs=1e-9)


def test_leader_pole_line_is_the_books_253_to_256():
    """5.4.4 on the book example: the contacts keep their transferred positions, the object's
    equation of (256), (c_p + c_k) y_0 = −m ÿ_v, gives y_0 (the static end hovers), and the
    contacts' equation gives F_c = F_c^s + b_r y_0 with b_r = (−c_p, −c_k)."""
    task = _book("leader")
    assert task.prescribed == "arm1"
    Ys, Fs, F1s = _book_end_state()
    jet = (0.19, 0.3, 2.5, 4.0, -30.0)
    P = jet[0]
    Ps = np.array([Ys[0]])
    Y, dY, ddY, Fc, _ = _eval(task, 1, Ys, Fs, [np.array([v]) for v in jet], Ps)
    shift = P - Ys[0]
    y0 = -M * jet[2] / (CP + CK)
    assert Y[0] == pytest.approx(P, abs=1e-14)
    assert Y[1] == pytest.approx(Ys[1] + shift, abs=1e-14)
    assert Y[2] == pytest.approx(Ys[2] + shift + y0, abs=1e-13)
    assert Fc[0] == pytest.approx(F1s - CP * y0, abs=1e-9)
    assert Fc[1] == pytest.approx(Fs[0] - CK * y0, abs=1e-9)
    # the object's displacement follows the leader's jerk and snap: ẏ_0 = −m P⃛/(c_p + c_k)
    assert dY[2] == pytest.approx(jet[1] - M * jet[3] / (CP + CK), abs=1e-12)
    assert ddY[2] == pytest.approx(jet[2] - M * jet[4] / (CP + CK), abs=1e-12)
    # the two contact forces carry the object: F_1 + F_2 = m (g + ÿ_v)
    assert Fc[0] + Fc[1] == pytest.approx(M * (G + jet[2]), abs=1e-9)


# ---------------------------------------------------------------------- planar


RHO = {"arm1": np.array([-0.15, 0.0]), "arm2": np.array([0.15, 0.0])}
CST = {"arm1": np.array([20e3, 20e3, 200.0]), "arm2": np.array([15e3, 15e3, 150.0])}
P0 = np.array([0.5, 0.4, 0.0])
GV = 9.81


def _planar(conditions, m2=0.0, I2=0.0):
    data = spec_data("planar_two_arm")
    data["conditions"] = conditions
    data["dt"] = 0.05
    if m2:
        data["contacts"][1].update(mass=m2, inertia=I2)
    if conditions == "leader":  # arm1 held at its unloaded pose, then carried and turned
        data["phases"][0]["trajectory"] = {"x": 0.35, "z": 0.4, "ry": 0.0}
        data["phases"][1]["trajectory"] = {"x": {"kind": "smoothstep", "start": 0.35, "end": 0.45},
                                           "z": {"kind": "smoothstep", "start": 0.4, "end": 0.55},
                                           "ry": {"kind": "smoothstep", "start": 0.0, "end": 0.4}}
    data["phases"][1]["forces"] = "coordinated"
    return _task(data)


def _energy(Y):
    """Elastic energy of the planar example: ½ Σ δᵀ C δ, δ = (R0ᵀ(p_j − p_0) − ρ_j, θ_j − θ_0);
    Y internal order (arm1, arm2, object), each (x, z, θ)."""
    p0, th0 = Y[6:8], Y[8]
    V = 0.0
    for j, nm in enumerate(("arm1", "arm2")):
        d = np.r_[rot(th0).T @ (Y[3 * j:3 * j + 2] - p0) - RHO[nm], Y[3 * j + 2] - th0]
        V += 0.5 * d @ (CST[nm] * d)
    return V


_YU = np.r_[P0[:2] + RHO["arm1"], 0.0, P0[:2] + RHO["arm2"], 0.0, P0]


def _transport(Y, Ps, P):
    a = P[2] - Ps[2]
    return np.r_[P[:2] + rot(a) @ (Y[:2] - Ps[:2]), Y[2] + a]


def _wrench(a):
    """A_r on one planar node's wrench or twist: forces rotate, the moment about y does not."""
    A = np.eye(3)
    A[:2, :2] = rot(a)
    return A


def _rigid_acc(Y, Ps, jet):
    """Acceleration (ẍ, z̈, θ̈) of a node carried rigidly with the pole whose jet is given:
    r = P + R(a) ρ, r̈ = P̈ + (R'(a) ä + R''(a) ȧ²) ρ with R'' = −R."""
    a, da, dda = jet[0][2] - Ps[2], jet[1][2], jet[2][2]
    c, s = np.cos(a), np.sin(a)
    Rp = np.array([[-s, c], [-c, -s]])
    rho = Y[:2] - Ps[:2]
    return np.r_[jet[2][:2] + (Rp * dda - rot(a) * da**2) @ rho, dda]


def _end_state(m2=0.0):
    """A static end of gripping of the planar example with the object at P0: arm2 squeezes with
    f2 (world) and the elastic forces balance gravity and the contact forces at arm2 and the
    object, ∂V/∂Y_2 = G_2 + f_2, ∂V/∂Y_0 = G_0 (solved here with scipy on the hand energy)."""
    from scipy.optimize import fsolve

    f2 = np.array([-60.0, 49.05 + m2 * GV, 0.1])
    G2, G0 = np.array([0.0, -m2 * GV, 0.0]), np.array([0.0, -10.0 * GV, 0.0])

    def eqs(y):
        g = _gradient(_energy, np.r_[y, P0])
        return np.r_[g[3:6] - G2 - f2, g[6:9] - G0]

    y = fsolve(eqs, _YU[:6], xtol=1e-12)
    assert np.max(np.abs(eqs(y))) < 1e-7
    return np.r_[y, P0], f2


@pytest.mark.parametrize("jet_rot", [(0.3, 0.0, 0.0), (0.25, 0.8, -2.0)])
def test_leader_pole_planar_is_the_books_253_to_256(jet_rot):
    """5.4.4 on a rotating planar motion: (252) rigid transfer about the leader, (253)/(254) the
    rotated elastic forces, Step 6 the object's inertial force of the rigid motion, K_r = A_r K A_rᵀ
    (Step 7), y_0 from the object's equation of (256) and the contact forces from its first."""
    task = _planar("leader")
    assert task.prescribed == "arm1"
    Ys, f2 = _end_state()
    Ps = Ys[0:3]
    jet = [np.array([0.4, 0.47, jet_rot[0]]), np.array([0.1, -0.2, jet_rot[1]]), np.array([0.5, 1.5, jet_rot[2]]),
           np.array([2.0, 0.0, 1.0]), np.array([0.0, 3.0, -4.0])]
    Y, _, _, Fc, Fe = _eval(task, 1, Ys, f2, jet, Ps)
    a = jet[0][2] - Ps[2]
    A = _wrench(a)
    Y0s = np.r_[jet[0], _transport(Ys[3:6], Ps, jet[0]), _transport(Ys[6:9], Ps, jet[0])]
    Fe_s = _gradient(_energy, Ys)
    K = _hessian(_energy, _YU)
    acc0 = _rigid_acc(Ys[6:9], Ps, jet)
    Fi0 = np.array([10.0, 10.0, 0.2]) * acc0
    G0 = np.array([0.0, -10.0 * GV, 0.0])
    r0 = G0 - Fi0 - A @ Fe_s[6:9]  # (256), second row: d_r y_0 = G_0 − F_d0 − F_e0^{0s}
    y0 = A @ np.linalg.solve(K[6:9, 6:9], A.T @ r0)
    np.testing.assert_allclose(Y[:6], Y0s[:6], atol=1e-13)
    np.testing.assert_allclose(Y[6:9], Y0s[6:9] + y0, atol=1e-8)
    for j in range(2):  # (256), first row: F_c = F_e^{0s} − G + F_dc + b_r y_0 (massless contacts)
        bj = A @ K[3 * j:3 * j + 3, 6:9] @ A.T
        np.testing.assert_allclose(Fc[3 * j:3 * j + 3], A @ Fe_s[3 * j:3 * j + 3] + bj @ y0, atol=1e-6)
    # the object's equation holds: its elastic force balances its weight and inertia
    np.testing.assert_allclose(Fe[6:9], G0 - Fi0, atol=1e-9)


def test_object_pole_massive_follower_gravity_term():
    """5.4.3 at a turned pose reached quasi-statically (all rates zero), massive follower: the
    follower keeps its rotated contact force and its load changes by (I − A_r) G (gravity keeps
    its direction); the contacts displace by K_r⁻¹ of that (245) with the object on its pose."""
    m2, I2 = 3.0, 0.01
    task = _planar("object", m2, I2)
    Ys, f2 = _end_state(m2)
    Ps = P0
    P = np.array([0.55, 0.5, 0.5])
    jet = [P] + [np.zeros(3)] * 4
    Y, _, _, Fc, _ = _eval(task, 1, Ys, f2, jet, Ps)
    a = P[2] - Ps[2]
    A = _wrench(a)
    Y0s = np.r_[_transport(Ys[0:3], Ps, P), _transport(Ys[3:6], Ps, P), P]
    Fe_s = _gradient(_energy, Ys)
    K = _hessian(_energy, _YU)
    G = np.array([0, 0, 0, 0, -m2 * GV, 0, 0, -10.0 * GV, 0])
    Ar = np.kron(np.eye(3), A)
    Fc_s = np.r_[np.zeros(3), f2, np.zeros(3)]
    k, u = np.r_[3:9], np.r_[0:6]
    r = (G + Ar @ Fc_s - Ar @ Fe_s)[k]  # (I − A_r) G at the end of a static gripping
    np.testing.assert_allclose(r, ((np.eye(9) - Ar) @ G)[k], atol=1e-6)
    du = Ar[np.ix_(u, u)] @ np.linalg.solve(K[np.ix_(k, u)], Ar[np.ix_(k, k)].T @ r)
    np.testing.assert_allclose(Y[:6], Y0s[:6] + du, atol=1e-9)
    np.testing.assert_allclose(Y[6:], P, atol=1e-14)
    # the follower's contact force is the rotated end-of-gripping one; its weight is carried by
    # the further deformation (Step 9 with zero rates)
    np.testing.assert_allclose(Fc[3:6], A @ f2, atol=1e-9)
    # the leader takes the rest: the network's elastic forces balance (Σ forces = 0)
    np.testing.assert_allclose(Fc[0:2] + Fc[3:5], -(G[0:2] + G[3:5] + G[6:8]), atol=1e-8)
    assert np.linalg.norm(du) > 1e-5  # the gravity term really displaces the nodes


def test_object_pole_massive_follower_dynamic_load():
    """5.4.3 with rates: the rigid motion's inertial forces of the object and of the massive
    follower (244) enter the load; the displacement (245) against a hand computation."""
    m2, I2 = 3.0, 0.01
    task = _planar("object", m2, I2)
    Ys, f2 = _end_state(m2)
    Ps = P0
    jet = [np.array([0.52, 0.45, 0.2]), np.array([0.1, 0.2, 0.6]), np.array([1.0, -0.5, 2.0]),
           np.zeros(3), np.zeros(3)]
    Y, *_ = _eval(task, 1, Ys, f2, jet, Ps)
    A = _wrench(jet[0][2] - Ps[2])
    Ar = np.kron(np.eye(3), A)
    Fe_s = _gradient(_energy, Ys)
    K = _hessian(_energy, _YU)
    G = np.array([0, 0, 0, 0, -m2 * GV, 0, 0, -10.0 * GV, 0])
    Fi = np.r_[np.zeros(3), np.array([m2, m2, I2]) * _rigid_acc(Ys[3:6], Ps, jet),
               np.array([10.0, 10.0, 0.2]) * jet[2]]
    Fc_s = np.r_[np.zeros(3), f2, np.zeros(3)]
    k, u = np.r_[3:9], np.r_[0:6]
    r = (G + Ar @ Fc_s - Fi - Ar @ Fe_s)[k]  # (244) − (238)
    du = Ar[np.ix_(u, u)] @ np.linalg.solve(K[np.ix_(k, u)], Ar[np.ix_(k, k)].T @ r)
    Y0s = np.r_[_transport(Ys[0:3], Ps, jet[0]), _transport(Ys[3:6], Ps, jet[0])]
    np.testing.assert_allclose(Y[:6], Y0s + du, atol=1e-9)


def test_massless_undamped_object_pole_is_the_rotated_contact_force():
    """Today's rule R_r (F^s + G) − G + W ν̇ (massless: R_r F^s) and the book's Stage 1 agree to
    round-off for massless, undamped connections, at any jet of a rotating object."""
    task = _planar("object")
    Ys, f2 = _end_state()
    jet = [np.array([0.52, 0.45, 0.3]), np.array([0.1, 0.2, 0.6]), np.array([1.0, -0.5, 2.0]),
           np.array([3.0, 1.0, -5.0]), np.array([0.0, 2.0, 7.0])]
    _, _, _, Fc, _ = _eval(task, 1, Ys, f2, jet, P0)
    np.testing.assert_allclose(Fc[3:6], _wrench(0.3) @ f2, atol=1e-11, rtol=0)

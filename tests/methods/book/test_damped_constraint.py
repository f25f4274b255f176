"""The damped object-MC constraint (243) in planar and spatial space against independent integrations.

With damping in the nominal and massless contacts, the object's row of Newton's law with its
trajectory prescribed, F_e0(Y) + F_t0(Y, Ẏ) = G_0 − m Ÿ_0, is a non-holonomic constraint on the
contacts (243), and with the follower's own row it is a first-order ODE in the contacts' poses.
Here it is written by hand (the planar connections' deformation, stiffness and damping) and
integrated by scipy's Radau, then compared with the book method's nominal of a rotating motion.
"""
from __future__ import annotations

import numpy as np
import pytest
from closed_forms import (
    MODELS,
    P0,
    RHO,
    d2septic,
    dseptic,
    planar_follower_force,
    planar_object,
    rot,
    septic,
)
from conftest import spec_data
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from ocp.methods import book
from ocp.model.task import Task
from ocp.pipeline import system_of
from ocp.spec import parse

C = {"arm1": np.array([20e3, 20e3, 200.0]), "arm2": np.array([15e3, 15e3, 150.0])}
D = {"arm1": np.array([50.0, 50.0, 0.5]), "arm2": np.array([50.0, 50.0, 0.5])}
PM, PI, GV = 10.0, 0.2, 9.81
END = np.array([0.6, 0.55, 0.4])


def _object(t):
    """Pose, velocity and acceleration of the object (gripping: at rest; transport: septic)."""
    pos, acc = planar_object(np.array([t]))
    tau = min(max((t - 1.0) / 2.0, 0.0), 1.0)
    return pos[0], (END - P0) * dseptic(tau) / 2.0, acc[0]


def _jacobian(Yj, Y0):
    """∂δ/∂(Y_j, Y_0) of δ = (R0ᵀ(p_j − p_0) − ρ, θ_j − θ_0) (3 × 6)."""
    th = Y0[2]
    c, s = np.cos(th), np.sin(th)
    RT = rot(th).T
    dRT = np.array([[-s, -c], [c, -s]])  # d R0ᵀ / dθ0
    J = np.zeros((3, 6))
    J[:2, :2], J[:2, 3:5], J[:2, 5] = RT, -RT, dRT @ (Yj[:2] - Y0[:2])
    J[2, 2], J[2, 5] = 1.0, -1.0
    return J


def _forces(Y):
    """Elastic wrenches of every node (arm1, arm2, object), each (x, z, M), and the damping
    matrix B: the damping wrenches are B Ẏ (Jᵀ D J, summed over the connections)."""
    Fe, B = np.zeros(9), np.zeros((9, 9))
    Y0 = Y[6:9]
    for j, nm in enumerate(("arm1", "arm2")):
        Yj = Y[3 * j:3 * j + 3]
        d = np.r_[rot(Y0[2]).T @ (Yj[:2] - Y0[:2]) - RHO[nm], Yj[2] - Y0[2]]
        J = _jacobian(Yj, Y0)
        rows = np.r_[3 * j:3 * j + 3, 6:9]
        Fe[rows] += J.T @ (C[nm] * d)
        B[np.ix_(rows, rows)] += J.T @ (D[nm][:, None] * J)
    return Fe, B


def _rhs(t, y):
    P, dP, ddP = _object(t)
    w2 = planar_follower_force(np.array([t]))[0]
    F2 = np.r_[rot(P[2]) @ w2[:2], w2[2]]  # object-frame force, in the world
    G2, G0 = np.zeros(3), np.array([0.0, -PM * GV, 0.0])
    rhs = np.r_[G2 + F2, G0 - np.array([PM, PM, PI]) * ddP]  # rows of arm2 and of the object
    Fe, B = _forces(np.r_[y, P])
    rows = np.r_[3:9]  # (243) with the follower's row: B[rows, contacts] ẏ = rhs − F_e − B[rows, object] Ẏ_0
    return np.linalg.solve(B[rows][:, :6], rhs - Fe[rows] - B[rows][:, 6:] @ dP)


def _reference(t_out):
    y0 = fsolve(lambda y: _rhs_static(y), np.r_[P0[:2] + RHO["arm1"], 0.0, P0[:2] + RHO["arm2"], 0.0], xtol=1e-13)
    out = [y0]
    y = y0
    for a, b in ((0.0, 1.0), (1.0, 3.0)):  # the force profile's kink at 1 s: integrate piece by piece
        tt = t_out[(t_out > a + 1e-12) & (t_out <= b + 1e-12)]
        sol = solve_ivp(_rhs, (a, b), y, method="Radau", t_eval=tt, rtol=1e-11, atol=1e-13)
        assert sol.success, sol.message
        out += list(sol.y.T)
        y = sol.y[:, -1]
    return np.array(out)


def _rhs_static(y):
    """The start at rest: elastic rows of arm2 and the object balance the loads."""
    w2 = planar_follower_force(np.array([0.0]))[0]
    Fe, _ = _forces(np.r_[y, P0])
    return Fe[3:9] - np.r_[w2, 0.0, -PM * GV, 0.0]


@pytest.mark.heavy
def test_planar_damped_object_constraint_243_matches_an_independent_integration():
    data = spec_data("planar_two_arm")
    data.update(damping=True, dt=0.05)
    nom = book.solve_book(Task(system_of(parse(data, MODELS))))
    ref = _reference(nom.t)
    for j, nm in enumerate(("arm1", "arm2")):
        for k, c in enumerate(("x", "z", "ry")):
            np.testing.assert_allclose(nom[f"Y.{nm}.{c}"], ref[:, 3 * j + k], atol=1e-9, rtol=0, err_msg=f"{nm}.{c}")
    # damping matters here: the leader lags its undamped place by more than the tolerance
    from closed_forms import planar

    und = planar(nom.t)
    assert np.abs(nom["Y.arm1.x"] - und["arm1"][0][:, 0]).max() > 1e-6


# ---------------------------------------------------------------------- spatial


def _spatial_data():
    """The spatial example without gravity and vertical forces, moved along x only: every
    follower force points through the object's centre along its offset and the leader's too, so
    no moment arises, the orientations stay at zero and each contact's deformation obeys
    C_j δ_j + D_j δ̇_j = f_j(t) with δ_j = p_j − p_0 − ρ_j (R_0 = I)."""
    data = spec_data("spatial_three_arm")
    data.update(gravity=0.0, damping=True, dt=0.05)
    grip, move = data["phases"]
    for nm in ("arm2", "arm3"):
        grip["forces"][nm].pop("z")
    move["trajectory"] = {"x": {"kind": "smoothstep", "start": 0.5, "end": 0.6}, "y": 0.0, "z": 0.5,
                          "rx": 0.0, "ry": 0.0, "rz": 0.0}
    move["forces"] = {nm: {"frame": "object", "x": grip["forces"][nm]["x"]["end"], "y": grip["forces"][nm]["y"]["end"]}
                      for nm in ("arm2", "arm3")}
    return data


@pytest.mark.heavy
def test_spatial_damped_object_constraint_243_matches_an_independent_integration():
    data = _spatial_data()
    nom = book.solve_book(Task(system_of(parse(data, MODELS))))
    conn = {c["contact"]: c for c in data["elastic"]["connections"]}
    grip = data["phases"][0]["forces"]
    m = data["object"]["mass"]

    def follower_force(nm, t):
        f = grip[nm]
        s = septic(min(max(t, 0.0), 1.0))
        return np.array([f["x"]["start"] + (f["x"]["end"] - f["x"]["start"]) * s,
                         f["y"]["start"] + (f["y"]["end"] - f["y"]["start"]) * s, 0.0])

    def obj_acc(t):
        tau = min(max((t - 1.0) / 2.0, 0.0), 1.0)
        return np.array([0.1 * d2septic(tau) / 4.0, 0.0, 0.0])

    def forces(t):
        f = {nm: follower_force(nm, t) for nm in ("arm2", "arm3")}
        f["arm1"] = m * obj_acc(t) - f["arm2"] - f["arm3"]  # the object's row: Σ (C δ + D δ̇) = m a_0
        return f

    names = ("arm1", "arm2", "arm3")
    Cs = np.concatenate([np.asarray(conn[nm]["stiffness"][:3], float) for nm in names])
    Ds = np.concatenate([np.asarray(conn[nm]["damping"][:3], float) for nm in names])

    def rhs(t, d):
        f = forces(t)
        return (np.concatenate([f[nm] for nm in names]) - Cs * d) / Ds

    d = np.concatenate([forces(0.0)[nm] for nm in names]) / Cs
    out = [d]
    for a, b in ((0.0, 1.0), (1.0, 3.0)):
        tt = nom.t[(nom.t > a + 1e-12) & (nom.t <= b + 1e-12)]
        sol = solve_ivp(rhs, (a, b), d, method="Radau", t_eval=tt, rtol=1e-11, atol=1e-14)
        assert sol.success, sol.message
        out += list(sol.y.T)
        d = sol.y[:, -1]
    delta = np.array(out)
    x0 = np.array([0.5 + 0.1 * septic(min(max((t - 1.0) / 2.0, 0.0), 1.0)) for t in nom.t])
    for j, nm in enumerate(names):
        rho = np.asarray(conn[nm]["offset"], float)
        ref = np.c_[x0, np.zeros_like(x0), np.full_like(x0, 0.5)] + rho + delta[:, 3 * j:3 * j + 3]
        for k, c in enumerate(("x", "y", "z")):
            np.testing.assert_allclose(nom[f"Y.{nm}.{c}"], ref[:, k], atol=1e-9, rtol=0, err_msg=f"{nm}.{c}")
        for c in ("rx", "ry", "rz"):
            np.testing.assert_allclose(nom[f"Y.{nm}.{c}"], 0.0, atol=1e-12, err_msg=f"{nm}.{c}")
    # the damping shows: the deformations lag their static values f/C by far more than the tolerance
    static = np.array([np.concatenate([forces(t)[nm] for nm in names]) / Cs for t in nom.t])
    assert np.abs(delta - static).max() > 1e-6

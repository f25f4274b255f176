"""The hardening connection (``kind: hardening``, :mod:`ocp.elements.hardening`) against closed forms.

Its spring force per coordinate of the object-frame deformation is ``c δ + k₃ δ³``; with
massless connections each pad carries its contact's force exactly, so the book example's and the
planar example's closed forms (tests/closed_forms.py) hold with ``δ = F / c`` replaced by the real
root of ``k₃ δ³ + c δ − F`` (``numpy.roots``, independently of the model).  Also: the book and the
collocation agree with an ODE reference on a motion with a massive object; the sensitivities to
k₃ equal a closed form and differences of re-solves; ``k₃ = 0`` is the linear connection to 1e-12.
"""
from __future__ import annotations

import re

import casadi as ca
import numpy as np
import pytest
import yaml
from closed_forms import (
    CK,
    CP,
    GVEC,
    MODELS,
    PI,
    PM,
    RHO,
    S1,
    S3,
    G,
    M,
    book_follower_force,
    book_object,
    cross,
    planar_follower_force,
    planar_object,
    rot,
    septic,
)
from closed_forms import C as PLANAR_C
from conftest import book_leader_data, model_of, spec_data
from scipy.integrate import solve_ivp
from test_elastic import _fe, _loaded_state, _rotate_forces, _stiffness_fd, _transport
from test_sensitivity_book import _check_against_differences

from ocp.cli.sensitivity import sensitivities
from ocp.core.rotations import (
    np_matrix_to_rotvec,
    np_planar_matrix,
    np_rotvec_to_matrix,
)
from ocp.elements.hardening import HardeningElastic
from ocp.errors import SpecError
from ocp.methods.book.solver import statics_at_start
from ocp.model.task import Task
from ocp.pipeline import solve, system_of
from ocp.spec import load, parse
from ocp.spec.linear import stiffness_damping
from ocp.spec.parameters import parameters_of

K3 = 1.0e8  # N/m³, both pads of models/book_hardening.yaml
PLANAR_K3 = {"arm1": [5.0e8, 5.0e8, 1.0e3], "arm2": [4.0e8, 4.0e8, 1.0e3]}
COLL = {"intervals": 200, "tol": 1e-10}


def root(c: float, k: float, F: float) -> float:
    """The one real root of ``k δ³ + c δ − F`` (c > 0, k ≥ 0: the spring force is monotone)."""
    if k == 0:
        return F / c
    r = np.roots([k, 0.0, c, -F])
    real = r[np.abs(r.imag) <= 1e-9 * np.abs(r).max()].real
    assert real.size == 1, r
    return float(real[0])


def roots(c, k, F) -> np.ndarray:
    return np.array([root(c, k, f) for f in np.ravel(F)])


def _line(dt: float = 0.01, cubic=(K3, K3)) -> dict:
    data = spec_data("book_hardening")
    data["dt"] = dt
    for conn, k3 in zip(data["elastic"]["connections"], cubic):
        conn["cubic"] = k3
    return data


def _planar(dt: float = 0.01, cubic=PLANAR_K3) -> dict:
    data = spec_data("planar_two_arm")
    data.update(name="planar_hardening", dt=dt)
    data["elastic"]["kind"] = "hardening"
    for conn in data["elastic"]["connections"]:
        conn["cubic"] = list(cubic[conn["contact"]])
    return data


def _solve(data: dict, method: str):
    options = COLL if method == "collocation" else {}
    return solve(parse(data, MODELS), method=method, joints=False, **options)


# ------------------------------------------------------------------ closed forms

@pytest.mark.parametrize("method", ["book", "collocation"])
def test_each_pad_deforms_by_the_root_of_its_cubic_on_the_line(method):
    """Object conditions, no damping: F1 = m (Ÿ0 + g) − F2, F2 prescribed, and each pad's δ
    solves c δ + k₃ δ³ = F — statically in gripping (the start by Newton statics), and in motion."""
    nom = _solve(_line(), method)
    t = nom.t
    Y0, _, a0 = book_object(t)
    F2 = book_follower_force(t)
    F1 = M * (a0 + G) - F2
    d1, d2 = roots(CP, K3, F1), roots(CK, K3, F2)
    assert np.abs(nom["Y.object.z"] - Y0).max() < 1e-12
    assert np.abs(nom["Y.arm1.z"] - (Y0 - S1 + d1)).max() < 1e-10
    assert np.abs(nom["Y.arm2.z"] - (Y0 + S3 + d2)).max() < 1e-10
    assert np.abs(nom["F.arm1.z"] - F1).max() < 1e-6 * np.abs(F1).max()
    assert np.abs(nom["F.arm2.z"] - F2).max() < 1e-9 * np.abs(F2).max()
    assert np.abs(d1 - F1 / CP).max() > 5e-3  # the cubic matters: a third of the linear deformation


def test_the_start_statics_solve_the_cubics_where_the_linear_statics_do_not():
    spec = parse(_line(), MODELS)
    system = system_of(spec)
    assert not system.model.linear
    st = statics_at_start(Task(system), spec.t_start)
    F2 = float(book_follower_force(0.0))
    F1 = M * G - F2
    assert st.node("arm2")[0][0] == pytest.approx(root(CK, K3, F2), abs=1e-14)
    assert st.node("arm1")[0][0] == pytest.approx(root(CP, K3, F1), abs=1e-14)
    assert st.node("arm1")[1][0] == pytest.approx(F1, rel=1e-12)
    assert abs(st.node("arm1")[0][0] - F1 / CP) > 1e-3


def _planar_closed_form(t):
    """The planar example's closed form (tests/closed_forms.py, ``planar``) with each coordinate's
    deformation the root of its cubic: object-frame forces and the moments per coordinate."""
    pose0, acc0 = planar_object(t)
    w2 = planar_follower_force(t)
    c1, c2 = PLANAR_C["arm1"], PLANAR_C["arm2"]
    k1, k2 = PLANAR_K3["arm1"], PLANAR_K3["arm2"]
    out = {"arm1": ([], []), "arm2": ([], [])}
    for k in range(len(t)):
        p0, th0 = pose0[k, :2], pose0[k, 2]
        R0 = rot(th0)
        d2 = np.array([root(c2[r], k2[r], w2[k, r]) for r in range(3)])
        p2 = p0 + R0 @ (RHO["arm2"] + d2[:2])
        f2 = R0 @ w2[k, :2]
        f1 = PM * (acc0[k, :2] - GVEC) - f2
        local = R0.T @ f1
        d1 = np.array([root(c1[r], k1[r], local[r]) for r in range(2)] + [0.0])
        p1 = p0 + R0 @ (RHO["arm1"] + d1[:2])
        M1 = PI * acc0[k, 2] - w2[k, 2] - cross(p2 - p0, f2) - cross(p1 - p0, f1)
        d1[2] = root(c1[2], k1[2], M1)
        out["arm1"][0].append([p1[0], p1[1], th0 + d1[2]])
        out["arm1"][1].append([f1[0], f1[1], M1])
        out["arm2"][0].append([p2[0], p2[1], th0 + d2[2]])
        out["arm2"][1].append([f2[0], f2[1], w2[k, 2]])
    return {a: (np.array(v[0]), np.array(v[1])) for a, v in out.items()}


@pytest.mark.parametrize("method", ["book", "collocation"])
def test_planar_transport_with_rotation_against_the_cubic_closed_form(method):
    nom = _solve(_planar(), method)
    ref = _planar_closed_form(nom.t)
    for arm, (pose, force) in ref.items():
        assert np.abs(nom.block("Y", arm) - pose).max() < 1e-9, arm
        assert np.abs(nom.block("F", arm) - force).max() < 1e-6 * np.abs(force).max(), arm
    linear = _solve(spec_data("planar_two_arm") | {"dt": 0.01}, "book")
    assert max(np.abs(nom.block("Y", a) - linear.block("Y", a)).max() for a in ref) > 1e-4  # the cubic matters


# ------------------------------------------------------------------ a motion with dynamics

def _leader(dt: float = 0.004) -> dict:
    """The book example under leader conditions (tests/conftest.py) with hardening pads: the
    massive object is a second-order state that CVODES (book) and the collocation integrate."""
    data = book_leader_data(dt)
    data["elastic"]["kind"] = "hardening"
    for conn in data["elastic"]["connections"]:
        conn["cubic"] = K3
    return data


@pytest.mark.parametrize("method", ["book", "collocation"])
def test_a_massive_object_on_hardening_pads_against_an_ode(method):
    """Leader held at 0.15 m, follower force −20 → −100 N by the septic smoothstep:
    m Ÿ0 = c_p δ1 + k₃ δ1³ + F2 − m g with δ1 = 0.15 − Y0 + s1, from the static start."""
    nom = _solve(_leader(), method) if method == "book" else solve(parse(_leader(), MODELS), method=method,
                                                                    joints=False, intervals=250, tol=1e-10)

    def F2(t):
        return -20.0 - 80.0 * septic(np.clip(t, 0.0, 1.0))

    def rhs(t, y):
        d1 = 0.15 - y[0] + S1
        return [y[1], (CP * d1 + K3 * d1**3 + F2(t) - M * G) / M]

    y0 = 0.15 + S1 - root(CP, K3, M * G - F2(0.0))
    sol = solve_ivp(rhs, (0.0, 1.0), [y0, 0.0], method="Radau", rtol=1e-12, atol=1e-14, t_eval=nom.t)
    Y0 = sol.y[0]
    assert np.ptp(Y0) > 1e-3  # it moves
    assert np.abs(nom["Y.object.z"] - Y0).max() < 1e-7
    assert np.abs(nom["Y.arm2.z"] - (Y0 + S3 + roots(CK, K3, F2(nom.t)))).max() < 1e-7
    d1 = 0.15 - Y0 + S1
    assert np.abs(nom["F.arm1.z"] - (CP * d1 + K3 * d1**3)).max() < 1e-4


def test_the_book_and_the_collocation_agree_on_the_shipped_motion():
    spec = load(MODELS / "book_hardening.yaml")
    book = solve(spec, method="book", joints=False)
    coll = solve(spec, method="collocation", joints=False)
    for c in book.columns:
        if c.split(".")[0] in ("Y", "F"):
            scale = max(np.abs(book[c]).max(), 1.0)
            assert np.abs(book[c] - coll[c]).max() < 1e-8 * scale, c


@pytest.mark.heavy
def test_the_book_and_the_collocation_agree_in_space():
    """The spatial example on hardening pads (rotations: k₃ of the rotation-vector deformation)."""
    data = _spatial() | {"dt": 0.02}
    book, coll = _solve(data, "book"), _solve(data, "collocation")
    linear = _solve(spec_data("spatial_three_arm") | {"dt": 0.02}, "book")
    for c in book.columns:
        if c.split(".")[0] in ("Y", "F"):
            assert np.abs(book[c] - coll[c]).max() < 1e-7 * max(np.abs(book[c]).max(), 1.0), c
    assert max(np.abs(book[c] - linear[c]).max() for c in book.columns if c.startswith("Y.")) > 1e-4


# ------------------------------------------------------------------ sensitivities

@pytest.mark.parametrize("method", ["book", "collocation"])
def test_the_sensitivity_to_k3_is_the_implicit_derivative_of_the_cubic(method):
    """c δ + k₃ δ³ = F with F fixed: ∂δ/∂k₃ = −δ³ / (c + 3 k₃ δ²); the object's motion and the
    prescribed force do not move, the leader's force neither."""
    spec = parse(_line(0.02), MODELS)
    options = {"intervals": 100} if method == "collocation" else {}
    nom, sens = sensitivities(spec, ["elastic.connections[0].cubic", "elastic.connections[1].cubic"],
                              method=method, joints=False, **options)
    Y0, _, a0 = book_object(nom.t)
    F2 = book_follower_force(nom.t)
    d1, d2 = roots(CP, K3, M * (a0 + G) - F2), roots(CK, K3, F2)
    S = sens.columns
    for col, j, d, c in (("Y.arm1.z", 0, d1, CP), ("Y.arm2.z", 1, d2, CK)):
        ref = -d**3 / (c + 3 * K3 * d**2)  # m per N/m³: about 1e-11 (k₃ = 1e8)
        assert np.abs(S[col][:, j] - ref).max() < 1e-8 * np.abs(ref).max(), col
        assert np.abs(S[col][:, 1 - j]).max() < 1e-12 * np.abs(ref).max(), col  # the other pad's k₃
    for c in ("Y.object.z", "F.arm1.z", "F.arm2.z"):
        assert np.abs(S[c]).max() < 1e-12, c
    assert sens.parameters.units == ("N/m^3", "N/m^3")


@pytest.mark.parametrize("make, paths", [
    (lambda: _line(0.01), ["elastic.connections[0].cubic", "elastic.connections[1].cubic",
                           "elastic.connections[1].stiffness", "object.mass"]),
    (lambda: _leader(0.01), ["elastic.connections[0].cubic", "elastic.connections[0].stiffness"]),
    (lambda: _planar(0.02), ["elastic.connections[0].cubic[0]", "elastic.connections[0].cubic[2]",
                             "elastic.connections[1].cubic[1]"]),
], ids=["line", "line_leader", "planar"])
def test_book_sensitivities_to_k3_equal_differences_of_re_solves(make, paths):
    _check_against_differences(make(), paths)


# ------------------------------------------------------------------ k₃ = 0 is the linear connection

def _same(a, b, tol=1e-12):
    assert set(a.columns) == set(b.columns)
    for c in a.columns:
        scale = max(np.abs(b[c]).max(), 1.0)
        assert np.abs(a[c] - b[c]).max() <= tol * scale, c


@pytest.mark.parametrize("method", ["book", "collocation"])
def test_zero_cubic_reproduces_the_linear_connection_on_the_line(method):
    linear = spec_data("book_linear") | {"dt": 0.01}
    _same(_solve(_line(0.01, cubic=(0.0, 0.0)), method), _solve(linear, method))


def test_zero_cubic_reproduces_the_linear_connection_in_the_plane():
    zero = {a: [0.0, 0.0, 0.0] for a in PLANAR_K3}
    _same(_solve(_planar(0.02, cubic=zero), "book"), _solve(spec_data("planar_two_arm") | {"dt": 0.02}, "book"))


# ------------------------------------------------------------------ the model

def _spatial(cubic=(2.0e8, 2.0e8, 2.0e8, 50.0, 50.0, 50.0)) -> dict:
    data = spec_data("spatial_three_arm")
    data["elastic"]["kind"] = "hardening"
    for conn in data["elastic"]["connections"]:
        conn["cubic"] = list(cubic)
    return data


def _delta(space: str, Y0: np.ndarray, Yi: np.ndarray, rho, phi) -> np.ndarray:
    """The deformation of a connection, written out in numpy (docs/spec.md, `kind: connections`)."""
    rho, phi = np.atleast_1d(np.asarray(rho, float)), np.atleast_1d(np.asarray(phi, float))
    if space == "line":
        return Yi - Y0 - rho
    if space == "planar":
        R0 = np_planar_matrix(Y0[2])
        return np.r_[R0.T @ (Yi[:2] - Y0[:2]) - rho, Yi[2] - Y0[2] - phi]
    R0, R, Phi = (np_rotvec_to_matrix(v) for v in (Y0[3:], Yi[3:], phi))
    return np.r_[R0.T @ (Yi[:3] - Y0[:3]) - rho, np_matrix_to_rotvec(Phi.T @ R0.T @ R)]


@pytest.mark.parametrize("make", [_line, _planar, _spatial], ids=["line", "planar", "spatial"])
def test_the_models_stiffness_at_rest_is_the_connections_and_its_energy_has_the_quartic(make):
    spec = parse(make(), MODELS)
    model = model_of(spec)
    K, _ = stiffness_damping(spec)
    assert np.abs(_stiffness_fd(model, model.Yu) - K).max() < 1e-6 * np.abs(K).max()
    # a loaded state: V = Σ ½ δᵀ C δ + ¼ Σ k₃ δ⁴
    Y, n = _loaded_state(model, seed=2, size=5e-3), spec.n
    Y0 = Y[model.slice(spec.object.name)]
    quadratic = quartic = 0.0
    for conn in make()["elastic"]["connections"]:
        d = _delta(spec.space, Y0, Y[model.slice(conn["contact"])], conn["offset"], conn.get("angle", 0.0))
        C = np.diag(np.atleast_1d(np.asarray(conn["stiffness"], float)))
        quadratic += 0.5 * d @ C @ d
        quartic += 0.25 * np.dot(np.broadcast_to(np.asarray(conn["cubic"], float), (n,)), d**4)
    assert quartic > 1e-3 * quadratic
    z = np.zeros(n)
    assert float(model.potential(Y, z, z)) == pytest.approx(quadratic + quartic, rel=1e-12)


def test_spatial_hardening_is_frame_invariant():
    spec = parse(_spatial(), MODELS)
    model = model_of(spec)
    Y = _loaded_state(model, seed=8, size=2e-2)
    angle, shift = np.array([0.7, -1.1, 0.4]), np.array([0.3, -0.2, 0.1])
    F = _fe(model, Y)
    F_moved = _fe(model, _transport("spatial", Y, spec.n, angle, shift))
    assert np.allclose(F_moved, _rotate_forces("spatial", F, spec.n, angle), atol=1e-9 * np.abs(F).max())


def test_the_cubic_enters_the_parametric_model_as_a_quarter_of_delta_to_the_fourth():
    spec = parse(_line(), MODELS)
    theta = parameters_of(spec, ["elastic.connections[1].cubic"])
    model = model_of(spec, theta)
    Y, z = model.Yu + np.array([0.0, 0.007, 0.0]), np.zeros(1)
    th = ca.SX.sym("t", 1)
    dV = ca.Function("dV", [th], [ca.jacobian(model.parametric["potential"](Y, z, z, th), th)])
    delta = Y[spec.node_names.index("arm2")] - Y[spec.node_names.index("object")] - S3
    assert float(dV(K3)) == pytest.approx(0.25 * delta**4, rel=1e-12)


# ------------------------------------------------------------------ the spec

def test_the_spec_takes_the_hardening_kind_and_checks_its_cubic():
    spec = load(MODELS / "book_hardening.yaml")
    assert isinstance(spec.elastic, HardeningElastic) and not spec.elastic.linear and spec.elastic.simulable
    bad = {"-1": (-1.0, "expected values ≥ 0"), "size": ([1.0, 2.0], "expected 1 value")}
    for value, match in bad.values():
        data = _line()
        data["elastic"]["connections"][0]["cubic"] = value
        with pytest.raises(SpecError, match=match) as err:
            parse(data, MODELS)
        assert err.value.path == "elastic.connections[0].cubic"
    data = _planar()
    data["elastic"]["connections"][1]["cubic"] = 1.0e8
    with pytest.raises(SpecError, match="mixed units"):
        parse(data, MODELS)
    data["elastic"]["connections"][1]["cubic"] = 0.0  # none, in any space
    assert parse(data, MODELS).elastic.cubic(1, 3).tolist() == [0.0, 0.0, 0.0]
    data = _line()
    del data["elastic"]["connections"][0]["cubic"]
    with pytest.raises(SpecError, match="cubic"):
        parse(data, MODELS)


def test_the_docs_example_is_the_shipped_file():
    blocks = [yaml.safe_load(b) for b in re.findall(r"```yaml\n(.*?)```", (MODELS.parent / "docs" / "spec.md").read_text(), re.S)]
    [elastic] = [b["elastic"] for b in blocks if isinstance(b, dict) and b.get("elastic", {}).get("kind") == "hardening"]
    assert elastic == spec_data("book_hardening")["elastic"]


def _zero_scalar_planar() -> dict:
    data = _planar()
    data["elastic"]["connections"][1]["cubic"] = 0.0
    return data


def test_the_cubic_leaves_and_their_units():
    theta = parameters_of(parse(_planar(), MODELS), ["elastic.connections[0].cubic[0]", "elastic.connections[1].cubic[2]"])
    assert theta.units == ("N/m^3", "N*m/rad^3")
    with pytest.raises(SpecError, match="expected a numeric leaf"):
        parameters_of(parse(_planar(), MODELS), ["elastic.connections[0].cubic"])
    with pytest.raises(SpecError, match=r"cubic itself when one number \(line\), or .*cubic\[r\] of its list"):
        parameters_of(parse(_zero_scalar_planar(), MODELS), ["elastic.connections[1].cubic"])
    with pytest.raises(SpecError, match="expected each leaf once"):
        parameters_of(parse(_line(), MODELS), ["elastic.connections[0].cubic", "elastic.connections[0].cubic"])
    # the connections' own leaves stay leaves of the hardening element
    theta = parameters_of(parse(_line(), MODELS), ["elastic.connections[0].stiffness", "elastic.connections[1].offset"])
    assert theta.units == ("N/m", "m")


@pytest.mark.heavy
def test_the_gripping_on_hardening_pads_is_reproduced_open_loop():
    """The arms driven by the nominal torques hold the nominal until the force profile's kink (1 s)."""
    from ocp.outputs.simulate import simulate

    data = _line(0.002)
    data["phases"] = data["phases"][:1]
    spec = parse(data, MODELS)
    nom = solve(spec, method="book")
    sim = simulate(system_of(spec), nom)
    for node in ("arm1", "arm2", "object"):
        assert np.abs(sim.Y[node] - nom.block("Y", node)).max() < 1e-8

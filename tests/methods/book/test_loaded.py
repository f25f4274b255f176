"""``reference: loaded``: the unloaded state derived from measured, loaded poses
(ocp/methods/book/loaded.py, ocp/spec/reference.py, docs/method.md "The unloaded state from a
measured, loaded one").

Each case writes a loaded spec from an unloaded one: its poses are the unloaded spec's plus the
static displacements at t_start, computed here with numpy alone (K by hand on the line; the
exact equilibrium of the planar connections, whose displacement in the object frame is the
connection's compliance times its wrench).  The loaded spec must then give the unloaded spec's
nominal, by both methods.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

import ocp
from conftest import MODELS, book_leader_data, spec_data
from ocp.errors import SpecError
from ocp.pipeline import loaded_reference
from ocp.results.nominal import read
from ocp.spec import parse

G = 9.81
CP, CK, M0 = 20.0e3, 10.0e3, 25.0  # the book example: c_p, c_k (N/m), object mass (kg)


def _short_book(conditions: str = "object") -> dict:
    """The book example on a short horizon and a coarse grid (gripping 0.2 s, lifting 0.2 s)."""
    if conditions == "leader":
        data = book_leader_data(dt=0.01)
        data["phases"][0]["t_end"] = 0.3
        return data
    data = spec_data("book_linear")
    data["dt"] = 0.01
    data["phases"] = data["phases"][:2]
    data["phases"][0]["t_end"], data["phases"][1]["t_end"] = 0.2, 0.4
    return data


def _book_K() -> np.ndarray:
    """K of the book example by hand, nodes (arm1, arm2, object): c_p joins arm1 and the object,
    c_k the object and arm2."""
    return np.array([[CP, 0.0, -CP], [0.0, CK, -CK], [-CP, -CK, CP + CK]])


def _loaded_line(data: dict, Y: dict) -> dict:
    """``data`` with the measured poses ``Y`` (name -> z): contact poses and their offsets."""
    out = yaml.safe_load(yaml.safe_dump(data))
    out["reference"] = "loaded"
    z0 = Y["object"]
    for c, conn in zip(out["contacts"], out["elastic"]["connections"]):
        c["pose"] = [float(Y[c["name"]])]
        conn["offset"] = float(Y[c["name"]] - z0)
    out["object"]["pose"] = [float(z0)]
    return out


def _max_diff(a, b, prefix=("Y.", "F.")) -> float:
    return max(float(np.abs(a[c] - b[c]).max()) for c in a.columns if c.startswith(prefix))


def _same_nominal(data: dict, loaded, method: str):
    """The nominals of the unloaded spec ``data`` and of the loaded spec ``loaded`` agree: node
    poses to 1e-9 m (rad), contact forces to 1e-6 N.  Returns the loaded one's."""
    a = ocp.solve(parse(data, MODELS), method=method, joints=False)
    b = ocp.solve(loaded, method=method, joints=False)
    assert _max_diff(a, b, ("Y.",)) <= 1e-9, method
    assert _max_diff(a, b, ("F.",)) <= 1e-6, method
    assert not a.meta.reference  # an unloaded spec records none
    return b


def test_book_example_displacement_by_hand():
    # object conditions at t = 0: y_0 = 0, F_e0 = G_0 = −m g, F_e2 = F_c2(0) = 2·F0 = −40 N (268);
    # the leader's force balances: F_c1 = m g − F_c2 = 285.25 N, so y_1 = −F_c1/c_p... as a spring
    # on the object's side: Y1 = Y2 − s1 + F_c1/c_p, Y3 = Y2 + s3 + F_c2/c_k (docs/spec.md)
    Fc2 = -40.0
    Fc1 = M0 * G - Fc2
    assert Fc1 == pytest.approx(285.25)
    y1, y3 = Fc1 / CP, Fc2 / CK
    assert (0.15 + y1, 0.25 + y3) == pytest.approx((0.16426, 0.246), abs=5e-6)  # docs/examples.md
    # the same from K y = F_e with y_0 = 0 (numpy), variant (222)
    K = _book_K()
    y12 = np.linalg.solve(K[:2, :2], [Fc1, Fc2])
    assert y12 == pytest.approx([y1, y3], abs=1e-15)
    loaded = parse(_loaded_line(_short_book(), {"arm1": 0.15 + y1, "arm2": 0.25 + y3, "object": 0.2}), MODELS)
    ref = loaded_reference(loaded)
    assert ref.variant == "(222)" and ref.fixed == "object" and ref.iterations == 0
    assert ref.unloaded["arm1"] == pytest.approx([0.15], abs=1e-15)
    assert ref.unloaded["arm2"] == pytest.approx([0.25], abs=1e-15)
    assert ref.unloaded["object"] == pytest.approx([0.2], abs=0)
    assert ref.displacement["arm1"] == pytest.approx([y1], abs=1e-15)
    assert ref.displacement["arm2"] == pytest.approx([y3], abs=1e-15)
    assert ref.forces["arm1"] == pytest.approx([Fc1], abs=1e-9)  # the leader's balancing force, (222)'s F_ev


@pytest.mark.parametrize("method", ["book", "collocation"])
def test_loaded_book_example_gives_the_unloaded_nominal(method):
    data = _short_book()
    K = _book_K()
    y12 = np.linalg.solve(K[:2, :2], [M0 * G + 40.0, -40.0])
    Y = {"arm1": 0.15 + y12[0], "arm2": 0.25 + y12[1], "object": 0.2}
    rec = _same_nominal(data, parse(_loaded_line(data, Y), MODELS), method).meta.reference
    assert rec["kind"] == "loaded" and rec["measured"]["arm1"] == pytest.approx([Y["arm1"]], abs=0)
    assert rec["unloaded"]["arm1"] == pytest.approx([0.15], abs=1e-14)


def test_loaded_leader_conditions_fix_the_leader():
    # leader conditions, variant (229)-(230): y_v = 0, F_e2 = F_c2(0) = −20 N, F_e0 = G_0
    data = _short_book("leader")
    K = _book_K()
    y20 = np.linalg.solve(K[1:, 1:], [-20.0, -M0 * G])  # (y_2, y_0) with y_1 = 0
    Y = {"arm1": 0.15, "arm2": 0.25 + y20[0], "object": 0.2 + y20[1]}
    loaded = parse(_loaded_line(data, Y), MODELS)
    ref = loaded_reference(loaded)
    assert ref.variant == "(229)-(230)" and ref.fixed == "arm1"
    for name, u in (("arm1", 0.15), ("arm2", 0.25), ("object", 0.2)):
        assert ref.unloaded[name] == pytest.approx([u], abs=1e-14)
    for method in ("book", "collocation"):
        _same_nominal(data, loaded, method)


def test_loaded_hardening_is_newton_on_the_model():
    # a nonlinear element: each connection's force F deforms it by the real root of c δ + k₃ δ³ = F
    data = _short_book()
    for conn in data["elastic"]["connections"]:
        conn["cubic"] = 4.0e7
    data["elastic"]["kind"] = "hardening"
    d = []
    for c, F in ((CP, M0 * G + 40.0), (CK, -40.0)):
        r = np.roots([4.0e7, 0.0, c, -F])
        d.append(float(r[np.abs(r.imag) < 1e-12].real[0]))
    Y = {"arm1": 0.15 + d[0], "arm2": 0.25 + d[1], "object": 0.2}
    loaded = parse(_loaded_line(data, Y), MODELS)
    ref = loaded_reference(loaded)
    assert ref.iterations >= 1  # the linear statics alone miss the cubic term
    assert ref.unloaded["arm1"] == pytest.approx([0.15], abs=1e-12)
    assert ref.unloaded["arm2"] == pytest.approx([0.25], abs=1e-12)
    _same_nominal(data, loaded, "book")


def test_loaded_matrix_on_the_line():
    # kind: matrix (docs/spec.md's K of the book example): the contacts' poses are the measured ones
    data = _short_book()
    data["elastic"] = {"kind": "matrix", "order": ["arm1", "object", "arm2"],
                       "K": [[CP, -CP, 0.0], [-CP, CP + CK, -CK], [0.0, -CK, CK]]}
    data["contacts"][0]["pose"], data["contacts"][1]["pose"] = [0.15], [0.25]
    y12 = np.linalg.solve(_book_K()[:2, :2], [M0 * G + 40.0, -40.0])
    loaded = yaml.safe_load(yaml.safe_dump(data))
    loaded["reference"] = "loaded"
    loaded["contacts"][0]["pose"], loaded["contacts"][1]["pose"] = [0.15 + float(y12[0])], [0.25 + float(y12[1])]
    loaded = parse(loaded, MODELS)
    ref = loaded_reference(loaded)
    assert ref.unloaded["arm1"] == pytest.approx([0.15], abs=1e-15)
    assert ref.unloaded["arm2"] == pytest.approx([0.25], abs=1e-15)
    _same_nominal(data, loaded, "book")


# ------------------------------------------------------------------ planar, exact equilibrium

def _rot(th: float) -> np.ndarray:
    return np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])  # docs/spec.md, planar R(θ)


def _planar_loaded(data: dict) -> dict:
    """The planar example's equilibrium at t_start with the object held at its pose (y_0 = 0):
    each massless contact's wrench (f, m) deforms its connection by δ = C⁻¹ (R0ᵀ f, m), so
    p_i = p0 + R0 (ρ_i + δ_p), θ_i = θ0 + φ_i + δ_θ; the leader's wrench balances the object:
    Σ f = 0 and Σ (M + r_z f_x − r_x f_z) = 0 over the nodes, the object's weight included."""
    obj = data["object"]
    p0, th0 = np.array(obj["pose"][:2]), obj["pose"][2]
    R0 = _rot(th0)
    conns = {c["contact"]: c for c in data["elastic"]["connections"]}
    fol = data["phases"][0]["forces"]["arm2"]
    start = {k: (v["start"] if isinstance(v, dict) else v) for k, v in fol.items() if k in ("x", "z", "ry")}
    f2 = R0 @ np.array([start["x"], start["z"]])  # frame: object
    m2 = start["ry"]
    G0 = np.array([0.0, -obj["mass"] * G])

    def place(name, f, m):
        c = conns[name]
        C = np.diag(np.asarray(c["stiffness"], dtype=float))
        dlt = np.linalg.solve(C, np.r_[R0.T @ f, m])
        return p0 + R0 @ (np.asarray(c["offset"], dtype=float) + dlt[:2]), th0 + float(c["angle"]) + dlt[2]

    def moment(p, f):
        return p[1] * f[0] - p[0] * f[1]

    p2, th2 = place("arm2", f2, m2)
    f1 = -f2 - G0
    m1 = 0.0
    for _ in range(60):  # m1 enters p1 only through a coupled C (none here): a fixed point
        p1, th1 = place("arm1", f1, m1)
        m1 = -(moment(p1, f1) + m2 + moment(p2, f2) + moment(p0, G0))
    p1, th1 = place("arm1", f1, m1)
    return _loaded_planar(data, (p0, th0), {"arm1": (p1, th1), "arm2": (p2, th2)})


def _loaded_planar(data: dict, obj: tuple, contacts: dict) -> dict:
    """``data`` with ``reference: loaded`` and the measured poses: the object's ``(p0, θ0)``, each
    contact's ``(p, θ)`` and its placement in the object frame as its connection's offset and angle."""
    (p0, th0), out = obj, yaml.safe_load(yaml.safe_dump(data))
    out["reference"] = "loaded"
    out["object"]["pose"] = [float(p0[0]), float(p0[1]), float(th0)]
    for c in out["contacts"]:
        p, th = contacts[c["name"]]
        c["pose"] = [float(p[0]), float(p[1]), float(th)]
        conn = next(k for k in out["elastic"]["connections"] if k["contact"] == c["name"])
        conn["offset"] = (_rot(th0).T @ (p - p0)).tolist()
        conn["angle"] = float(th - th0)
    return out


def _short_planar() -> dict:
    data = spec_data("planar_two_arm")
    data["dt"] = 0.01
    data["phases"][0]["t_end"], data["phases"][1]["t_end"] = 0.1, 0.3
    return data


@pytest.mark.parametrize("method", ["book", "collocation"])
def test_loaded_planar_gives_the_unloaded_nominal(method):
    data = _short_planar()
    loaded = parse(_planar_loaded(data), MODELS)
    ref = loaded_reference(loaded)
    # the unloaded contacts of the spec: the connections' offsets from the object
    assert ref.unloaded["arm1"] == pytest.approx([0.35, 0.4, 0.0], abs=1e-12)
    assert ref.unloaded["arm2"] == pytest.approx([0.65, 0.4, 0.0], abs=1e-12)
    _same_nominal(data, loaded, method)


def test_planar_object_conditions_are_exact_with_the_measured_K():
    # with the object held (y_0 = 0) each contact's object-frame deformation is linear in its own
    # wrench, and the object's rows of K taken at the measured state carry the moments at the
    # displaced contacts: the book's linear step with that K is already the exact equilibrium
    ref = loaded_reference(parse(_planar_loaded(_short_planar()), MODELS))
    assert ref.iterations == 0
    assert ref.displacement["arm1"][2] != 0.0  # the leader's moment turns it


def _planar_leader() -> dict:
    """The planar example under leader conditions: the leader held at its unloaded pose for
    0.2 s while arm2 squeezes, carrying less than half the weight and a moment, so that the
    object hangs turned (the object, massive, is found by the methods)."""
    data = _short_planar()
    data.update(conditions="leader", name="planar_leader")
    data["phases"] = [{"name": "gripping", "kind": "gripping", "t_end": 0.2,
                       "forces": {"arm2": {"frame": "object", "x": {"kind": "smoothstep", "start": -10.0, "end": -60.0},
                                           "z": 20.0, "ry": 1.5}}}]
    return data


def _planar_leader_loaded(data: dict) -> dict:
    """Its equilibrium at t_start with the leader held (y_v = 0), by numpy: the leader's wrench
    (f1, M1) balances the follower's and the object's weight; the leader's connection, deformed by
    δ1 = C1⁻¹ (R0ᵀ f1, M1), places the object, p0 = p1 − R0 (ρ1 + δ1_p), θ0 = θ1 − φ1 − δ1_θ;
    the follower sits at δ2 = C2⁻¹ (R0ᵀ f2, M2) from it.  A fixed point in (θ0, M1)."""
    conns = {c["contact"]: c for c in data["elastic"]["connections"]}
    C = {k: np.diag(np.asarray(c["stiffness"], dtype=float)) for k, c in conns.items()}
    rho = {k: np.asarray(c["offset"], dtype=float) for k, c in conns.items()}
    phi = {k: float(c["angle"]) for k, c in conns.items()}
    obj = data["object"]
    q0 = np.asarray(obj["pose"], dtype=float)
    p1 = q0[:2] + _rot(q0[2]) @ rho["arm1"]
    th1 = q0[2] + phi["arm1"]  # the leader's unloaded (= measured) pose
    w2 = np.array([-10.0, 20.0])  # arm2's start force in the object frame, and its moment M2
    M2 = 1.5
    G0 = np.array([0.0, -obj["mass"] * G])

    def moment(p, f):
        return p[1] * f[0] - p[0] * f[1]

    th0, M1 = q0[2], 0.0
    for _ in range(200):
        R0 = _rot(th0)
        f2 = R0 @ w2
        f1 = -f2 - G0
        d1 = np.linalg.solve(C["arm1"], np.r_[R0.T @ f1, M1])
        th0 = th1 - phi["arm1"] - d1[2]
        R0 = _rot(th0)
        p0 = p1 - R0 @ (rho["arm1"] + d1[:2])
        d2 = np.linalg.solve(C["arm2"], np.r_[w2, M2])
        p2 = p0 + R0 @ (rho["arm2"] + d2[:2])
        M1 = -(moment(p1, f1) + M2 + moment(p2, f2) + moment(p0, G0))
    th2 = th0 + phi["arm2"] + d2[2]
    return _loaded_planar(data, (p0, th0), {"arm1": (p1, th1), "arm2": (p2, th2)})


@pytest.mark.parametrize("method", ["book", "collocation"])
def test_loaded_planar_leader_conditions(method):
    data = _planar_leader()
    loaded = parse(_planar_leader_loaded(data), MODELS)
    ref = loaded_reference(loaded)
    assert ref.variant == "(229)-(230)" and ref.iterations >= 1  # the object turns: K at the measured state misses
    assert ref.unloaded["object"] == pytest.approx([0.5, 0.4, 0.0], abs=1e-11)
    assert ref.unloaded["arm2"] == pytest.approx([0.65, 0.4, 0.0], abs=1e-11)
    _same_nominal(data, loaded, method)


# ------------------------------------------------------------------ spatial, exact equilibrium

def _hat(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _exp(a: np.ndarray) -> np.ndarray:
    th, A = np.linalg.norm(a), _hat(a)
    if th < 1e-12:
        return np.eye(3) + A
    return np.eye(3) + np.sin(th) / th * A + (1 - np.cos(th)) / th**2 * A @ A


def _log(R: np.ndarray) -> np.ndarray:
    th = np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2
    return v if th < 1e-12 else th / np.sin(th) * v


def _jr(a: np.ndarray) -> np.ndarray:
    """The right Jacobian of SO(3): log(exp(a) exp(b)) = a + J_r(a)⁻¹ b + O(b²)."""
    th, A = np.linalg.norm(a), _hat(a)
    if th < 1e-12:
        return np.eye(3) - 0.5 * A
    return np.eye(3) - (1 - np.cos(th)) / th**2 * A + (th - np.sin(th)) / th**3 * A @ A


def _spatial_loaded(data: dict) -> dict:
    """The spatial example's equilibrium at t_start with the object held (y_0 = 0), by numpy: a
    contact's deformation δ = (R0ᵀ(p − p0) − ρ, log(Φᵀ R0ᵀ R)) carries the world wrench
    f = R0 (Cδ)_p, M = R J_r(δ_r)⁻ᵀ (Cδ)_r (a world rotation increment ω of the contact moves δ_r
    by J_r⁻¹ Rᵀ ω), inverted by a fixed point; the leader's wrench balances the object:
    Σ f = 0 and Σ (M + p × f) = 0 over the nodes, the object's weight included."""
    obj = data["object"]
    q0 = np.asarray(obj["pose"], dtype=float)
    p0, R0 = q0[:3], _exp(q0[3:])
    conns = {c["contact"]: c for c in data["elastic"]["connections"]}
    G0 = np.array([0.0, 0.0, -obj["mass"] * G])

    def place(name, f, M):
        c = conns[name]
        C = np.diag(np.asarray(c["stiffness"], dtype=float))
        rho, Phi = np.asarray(c["offset"], dtype=float), _exp(np.asarray(c["angle"], dtype=float))
        dr = np.zeros(3)
        for _ in range(100):
            R = R0 @ Phi @ _exp(dr)
            d = np.linalg.solve(C, np.r_[R0.T @ f, _jr(dr).T @ R.T @ M])
            dr = d[3:]
        return p0 + R0 @ (rho + d[:3]), R0 @ Phi @ _exp(dr)

    forces = {}
    for name, fp in data["phases"][0]["forces"].items():
        w = np.array([(fp.get(k, 0.0)["start"] if isinstance(fp.get(k, 0.0), dict) else fp.get(k, 0.0))
                      for k in ("x", "y", "z", "rx", "ry", "rz")], dtype=float)
        if fp.get("frame") == "object":
            w = np.r_[R0 @ w[:3], R0 @ w[3:]]
        forces[name] = w
    poses = {name: place(name, w[:3], w[3:]) for name, w in forces.items()}
    f1 = -sum(w[:3] for w in forces.values()) - G0
    rest = sum(w[3:] + np.cross(poses[nm][0], w[:3]) for nm, w in forces.items()) + np.cross(p0, G0)
    M1 = np.zeros(3)
    for _ in range(100):
        p1, R1 = place(data["leader"], f1, M1)
        M1 = -(rest + np.cross(p1, f1))
    poses[data["leader"]] = place(data["leader"], f1, M1)
    out = yaml.safe_load(yaml.safe_dump(data))
    out["reference"] = "loaded"
    for c in out["contacts"]:
        p, R = poses[c["name"]]
        c["pose"] = [*map(float, p), *map(float, _log(R))]
        conn = next(k for k in out["elastic"]["connections"] if k["contact"] == c["name"])
        conn["offset"] = (R0.T @ (p - p0)).tolist()
        conn["angle"] = _log(R0.T @ R).tolist()
    return out


def _short_spatial() -> dict:
    """The spatial example on a short horizon, its followers carrying unequal shares of the
    weight and arm2 a moment, so that every contact turns."""
    data = spec_data("spatial_three_arm")
    data["dt"] = 0.02
    data["phases"][0]["t_end"], data["phases"][1]["t_end"] = 0.1, 0.3
    forces = data["phases"][0]["forces"]
    forces["arm2"].update(z=14.0, rx=0.8, ry=-0.5)
    forces["arm3"].update(z=25.0, rz={"kind": "linear", "start": 0.3, "end": 0.6})
    return data


@pytest.mark.parametrize("method", ["book", pytest.param("collocation", marks=pytest.mark.slow)])
def test_loaded_spatial_gives_the_unloaded_nominal(method):
    data = _short_spatial()
    loaded = parse(_spatial_loaded(data), MODELS)
    ref = loaded_reference(loaded)
    for name in ("arm1", "arm2", "arm3"):
        assert np.abs(ref.displacement[name][3:]).max() > 1e-3, name  # every contact turns
    for k, c in enumerate(data["elastic"]["connections"]):
        assert ref.unloaded[c["contact"]][:3] == pytest.approx(np.r_[0.5, 0.0, 0.5] + np.asarray(c["offset"], float),
                                                               abs=1e-12)
        assert ref.unloaded[c["contact"]][3:] == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    _same_nominal(data, loaded, method)


# ------------------------------------------------------------------ what the run reports

def test_solve_reports_the_measured_and_the_unloaded_state(tmp_path, capsys):
    from ocp.cli import main

    data = _short_book()
    for c in data["contacts"]:
        c.pop("arm")
    K = _book_K()
    y12 = np.linalg.solve(K[:2, :2], [M0 * G + 40.0, -40.0])
    loaded = _loaded_line(data, {"arm1": 0.15 + y12[0], "arm2": 0.25 + y12[1], "object": 0.2})
    path = tmp_path / "loaded.yaml"
    path.write_text(yaml.safe_dump(loaded))
    assert main(["validate", str(path)]) == 0
    assert "unloaded state derived" in capsys.readouterr().out
    assert main(["solve", str(path), "--out", str(tmp_path / "run"), "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "reference: loaded" in out and "arm1 [0.15]" in out
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["reference"]["measured"]["arm1"] == pytest.approx([0.15 + y12[0]], abs=0)
    assert summary["reference"]["unloaded"]["arm2"] == pytest.approx([0.25], abs=1e-14)
    assert summary["reference"]["displacement"]["arm1"] == pytest.approx([y12[0]], abs=1e-15)
    back = read(tmp_path / "run")  # the nominal's metadata holds it too, through nominal.npz
    assert back.meta.reference["measured"] == summary["reference"]["measured"]


# ------------------------------------------------------------------ refused

def test_unset_reference_keeps_every_hash():
    data = spec_data("book_linear")
    plain = parse(data, MODELS)
    assert "reference" not in plain.model_dump()
    data["reference"] = "unloaded"
    assert parse(data, MODELS).hash == plain.hash


def test_loaded_trajectory_must_start_at_the_measured_pose():
    data = _short_book()
    data["phases"][0]["trajectory"] = {"z": 0.21}
    data["phases"][1]["trajectory"]["z"]["start"] = 0.21
    with pytest.raises(SpecError, match=r"phases\[0\]\.trajectory\.z: expected the object pose to start at its measured"):
        parse(_loaded_line(data, {"arm1": 0.16, "arm2": 0.246, "object": 0.2}), MODELS)


def test_loaded_matrix_outside_the_line_is_refused():
    planar = _short_planar()
    from ocp.pipeline import system_of

    K = system_of(parse(planar, MODELS)).model.K
    order = ["arm1", "arm2", "object"]
    planar["elastic"] = {"kind": "matrix", "order": order, "K": K.tolist()}
    for c, x in zip(planar["contacts"], (0.35, 0.65)):
        c["pose"] = [x, 0.4, 0.0]
    parse(planar, MODELS)  # the unloaded spec is fine
    planar["reference"] = "loaded"
    with pytest.raises(SpecError, match=r"^reference: kind: matrix takes a loaded reference only in space: line"):
        parse(planar, MODELS)


def test_loaded_sensitivities_are_refused():
    from ocp.spec.parameters import parameters_of

    loaded = parse(_loaded_line(_short_book(), {"arm1": 0.16, "arm2": 0.246, "object": 0.2}), MODELS)
    with pytest.raises(SpecError, match=r"^reference: expected reference: unloaded for parameters"):
        parameters_of(loaded, ["object.mass"])


def test_shipped_book_loaded_is_the_book_example_measured():
    from ocp.spec.linear import unloaded_poses

    loaded, plain = spec_data("book_loaded"), spec_data("book_linear")
    for key in ("phases", "dt", "conditions", "object", "leader", "gravity"):
        assert loaded[key] == plain[key], key
    ref = loaded_reference(parse(loaded, MODELS))
    for name, pose in unloaded_poses(parse(plain, MODELS)).items():
        assert ref.unloaded[name] == pytest.approx(pose, abs=1e-15), name
    short = _short_book()
    loaded.update(dt=short["dt"], phases=short["phases"])
    a = ocp.solve(parse(short, MODELS), method="book", joints=False)
    b = ocp.solve(parse(loaded, MODELS), method="book", joints=False)
    assert _max_diff(a, b, ("Y.",)) <= 1e-9

"""Statics at the end of gripping, (217)–(230): each seed variant against the book's own formulas."""
import numpy as np
import pytest

from conftest import shipped_spec
from ocp.methods.book.statics import solve_statics
from ocp.errors import ModelError
from ocp.spec.linear import block, stiffness_damping


@pytest.fixture(scope="module", params=["book_linear", "planar_two_arm", "spatial_three_arm"])
def system(request):
    spec = shipped_spec(request.param)
    K, _ = stiffness_damping(spec)
    v, s, o = spec.leader, list(spec.followers), spec.object.name
    parts = {
        "u_v": block(K, spec, [v], [v]), "u_s": block(K, spec, [v], s), "u_0": block(K, spec, [v], [o]),
        "A_v": block(K, spec, s, [v]), "A_s": block(K, spec, s, s), "A_0": block(K, spec, s, [o]),
        "c_v": block(K, spec, [o], [v]), "c_s": block(K, spec, [o], s), "c_0": block(K, spec, [o], [o]),
    }
    rng = np.random.default_rng(0)
    n = spec.n
    G = np.zeros(K.shape[0])
    zi = n - 1 if spec.space == "line" else (1 if spec.space == "planar" else 2)
    G[-n + zi] = -spec.object.mass * spec.gravity
    return spec, K, parts, rng, G


def _split(spec, vec):
    n = spec.n
    nm = spec.node_names
    return {name: vec[n * j:n * j + n] for j, name in enumerate(nm)}


def test_217_all_displacements_known(system):
    spec, K, p, rng, G = system
    y = rng.standard_normal(K.shape[0]) * 1e-3
    y[-spec.n:] = 0.0  # y_0 = 0
    res = solve_statics(K, spec.node_names, spec.n, _split(spec, y), {})
    assert np.allclose(res.Fe, K @ y, rtol=0, atol=1e-9 * np.abs(K).max())


def test_218_forces_at_contacts_known(system):
    spec, K, p, rng, G = system
    n, o = spec.n, spec.object.name
    F_ec = rng.standard_normal(K.shape[0] - n) * 10.0
    known_F = {nm: F_ec[n * j:n * j + n] for j, nm in enumerate(spec.node_names[:-1])}
    res = solve_statics(K, spec.node_names, n, {o: np.zeros(n)}, known_F)
    Kcc = K[:-n, :-n]
    assert np.allclose(res.y[:-n], np.linalg.solve(Kcc, F_ec))  # (218): y_c = A⁻¹ F_ec with y_0 = 0
    assert np.allclose(res.Fe[-n:], K[-n:, :-n] @ res.y[:-n])


def test_222_object_force_and_follower_forces_known(system):
    """Object hovers (F_e0 = G_0, y_0 = 0), followers' forces given: leader and followers' displacements."""
    spec, K, p, rng, G = system
    n, o, v = spec.n, spec.object.name, spec.leader
    F_es = {nm: rng.standard_normal(n) * 10 for nm in spec.followers}
    F_e0 = G[-n:]
    res = solve_statics(K, spec.node_names, n, {o: np.zeros(n)}, {**F_es, o: F_e0})
    # (222) from the partition: [A_v A_s; c_v c_s] (y_v, y_s) = (F_es, F_e0)
    lhs = np.block([[p["A_v"], p["A_s"]], [p["c_v"], p["c_s"]]])
    rhs = np.concatenate([*F_es.values(), F_e0])
    y_vs = np.linalg.solve(lhs, rhs)
    assert np.allclose(res.y[:-n], y_vs, atol=1e-12)
    F_ev = p["u_v"] @ y_vs[:n] + p["u_s"] @ y_vs[n:]
    assert np.allclose(res.node(v)[1], F_ev, atol=1e-9)
    # internal forces balance: the leader carries the rest (null space of K)
    total = res.Fe.reshape(-1, n)[:, : (1 if spec.space == "line" else (2 if spec.space == "planar" else 3))].sum(axis=0)
    assert np.allclose(total, 0.0, atol=1e-9)


def test_227_228_leader_and_followers_displacements_with_object_force(system):
    """Leader conditions: y_v, y_s and F_e0 known; y_0 from (227), F_ev and F_es from (228)."""
    spec, K, p, rng, G = system
    n, o, v = spec.n, spec.object.name, spec.leader
    y_v = rng.standard_normal(n) * 1e-3
    y_s = rng.standard_normal(n * len(spec.followers)) * 1e-3
    F_e0 = G[-n:]
    known_y = {v: y_v, **{nm: y_s[n * j:n * j + n] for j, nm in enumerate(spec.followers)}}
    res = solve_statics(K, spec.node_names, n, known_y, {o: F_e0})
    c0i = np.linalg.inv(p["c_0"])
    y0 = -c0i @ p["c_s"] @ y_s - c0i @ p["c_v"] @ y_v + c0i @ F_e0  # (227)
    F_ev = (p["u_s"] - p["u_0"] @ c0i @ p["c_s"]) @ y_s + (p["u_v"] - p["u_0"] @ c0i @ p["c_v"]) @ y_v + p["u_0"] @ c0i @ F_e0
    F_es = (p["A_s"] - p["A_0"] @ c0i @ p["c_s"]) @ y_s + (p["A_v"] - p["A_0"] @ c0i @ p["c_v"]) @ y_v + p["A_0"] @ c0i @ F_e0
    assert np.allclose(res.node(o)[0], y0, atol=1e-12)
    assert np.allclose(res.node(v)[1], F_ev, atol=1e-8)
    assert np.allclose(res.Fe[n:-n], F_es, atol=1e-8)


def test_229_230_leader_displacement_follower_forces_object_force(system):
    spec, K, p, rng, G = system
    n, o, v = spec.n, spec.object.name, spec.leader
    y_v = rng.standard_normal(n) * 1e-3
    F_es = rng.standard_normal(n * len(spec.followers)) * 10
    F_e0 = G[-n:]
    known_F = {**{nm: F_es[n * j:n * j + n] for j, nm in enumerate(spec.followers)}, o: F_e0}
    res = solve_statics(K, spec.node_names, n, {v: y_v}, known_F)
    c0i = np.linalg.inv(p["c_0"])
    S = p["A_s"] - p["A_0"] @ c0i @ p["c_s"]
    T = p["A_v"] - p["A_0"] @ c0i @ p["c_v"]
    y_s = np.linalg.solve(S, F_es - T @ y_v - p["A_0"] @ c0i @ F_e0)  # (229), first line
    y_0 = -c0i @ p["c_s"] @ y_s - c0i @ p["c_v"] @ y_v + c0i @ F_e0
    F_ev = (p["u_s"] - p["u_0"] @ c0i @ p["c_s"]) @ y_s + (p["u_v"] - p["u_0"] @ c0i @ p["c_v"]) @ y_v + p["u_0"] @ c0i @ F_e0  # (230)
    assert np.allclose(res.y[n:-n], y_s, atol=1e-12)
    assert np.allclose(res.node(o)[0], y_0, atol=1e-12)
    assert np.allclose(res.node(v)[1], F_ev, atol=1e-8)


def test_forces_only_is_underdetermined(system):
    spec, K, p, rng, G = system
    n = spec.n
    known_F = {nm: np.zeros(n) for nm in spec.node_names}
    with pytest.raises(ModelError, match="singular.*det K = 0"):
        solve_statics(K, spec.node_names, n, {}, known_F)


def test_wrong_count_of_knowns_is_an_error(system):
    spec, K, p, rng, G = system
    n, o, v = spec.n, spec.object.name, spec.leader
    with pytest.raises(ModelError, match="under-determined"):
        solve_statics(K, spec.node_names, n, {o: np.zeros(n)}, {})
    with pytest.raises(ModelError, match="over-determined"):
        solve_statics(K, spec.node_names, n, {nm: np.zeros(n) for nm in spec.node_names}, {o: np.zeros(n)})
    with pytest.raises(ModelError, match="unknown node"):
        solve_statics(K, spec.node_names, n, {"nobody": np.zeros(n)}, {})

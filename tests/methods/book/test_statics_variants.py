"""Every statics variant (217)–(230) reached from a spec, against a hand computation on the book
example (section 5.4.5: c_p = 20 kN/m, c_k = 10 kN/m, m_0 = 25 kg on a vertical line; nodes in
the internal order arm1 (leader, v), arm2 (follower, s), object (0)).

Which variant a spec selects (docs/method.md, "Prescribed positions and a support"):

- conditions: object, follower forces (today's default) ........................ (222)
- conditions: object, follower positioned ..................................... (219)/(221)
- conditions: object, on a support, leader and follower positioned ............ (217)
- conditions: object, on a support, the leader's and the follower's forces .... (218)
- conditions: leader, follower forces (today's default) ........................ (229)/(230)
- conditions: leader, follower positioned ..................................... (227)/(228)
- conditions: leader, on a support, follower positioned ....................... (223)

(224)/(225) (leader conditions, every contact force known, the object free on its support) is not a
phase a method can integrate (the leader's row holds no acceleration of the massive object: an
index-2 DAE), so it is checked on the partitioned solve itself, with (218).
"""
import numpy as np
import pytest

from closed_forms import MODELS
from conftest import book_leader_data, spec_data
from ocp.methods.book.solver import statics_at_start
from ocp.methods.book.statics import solve_statics
from ocp.model.task import Task
from ocp.pipeline import system_of
from ocp.spec import parse

C_P, C_K, G0 = 20.0e3, 10.0e3, -25.0 * 9.81  # N/m, N/m, the object's weight (N, along z)
# K of the book's line by hand: the springs arm1–object (c_p) and arm2–object (c_k)
K = np.array([[C_P, 0.0, -C_P], [0.0, C_K, -C_K], [-C_P, -C_K, C_P + C_K]])
u_v, u_s, u_0 = K[0, 0], K[0, 1], K[0, 2]
A_v, A_s, A_0 = K[1, 0], K[1, 1], K[1, 2]
c_v, c_s, c_0 = K[2, 0], K[2, 1], K[2, 2]
Y_S = -0.005  # the follower's prescribed displacement, m
Y_V = 0.004  # the leader's, m (where it is prescribed)


def _statics(data):
    for c in data["contacts"]:
        c.pop("arm", None)
    task = Task(system_of(parse(data, MODELS)))
    st = statics_at_start(task, task.system.t_start)
    return st.y, st.Fe  # stacked (arm1, arm2, object)


def _object(**grip):
    d = spec_data("book_linear")
    d["phases"] = d["phases"][:1]
    d["phases"][0].update(grip)
    return d


def _leader(**grip):
    d = book_leader_data()
    d["phases"][0].update(grip)
    return d


def _pos(name, y0, where=None):
    unloaded = {"arm1": 0.15, "arm2": 0.25}[name]
    return {name: {"z": {"kind": "linear", "start": unloaded + y0, "end": unloaded + y0}}}


def test_222_object_conditions_with_the_follower_force():
    y, F = _statics(_object())
    F_es = 2 * -20.0  # the exponential (268) starts at 2·base
    y_v, y_s = np.linalg.solve([[A_v, A_s], [c_v, c_s]], [F_es, G0])  # (222) with y_0 = 0
    assert np.allclose(y, [y_v, y_s, 0.0], atol=1e-15)
    assert F[0] == pytest.approx(u_v * y_v + u_s * y_s, abs=1e-9) and F[1] == pytest.approx(F_es, abs=1e-9)


def test_219_221_object_conditions_with_the_follower_positioned():
    y, F = _statics(_object(forces={}, positions=_pos("arm2", Y_S)))
    y_v = (G0 - c_s * Y_S) / c_v  # (219): the object row with y_0 = 0, F_e0 = G_0
    F_ev, F_es = u_v * y_v + u_s * Y_S, A_v * y_v + A_s * Y_S  # (221)
    assert np.allclose(y, [y_v, Y_S, 0.0], atol=1e-15)
    assert np.allclose(F, [F_ev, F_es, G0], atol=1e-9)
    assert y_v == pytest.approx(0.0147625, abs=1e-12)  # (245.25 + 50) N / 20 kN/m


def test_217_object_conditions_on_a_support_with_both_contacts_positioned():
    d = _object(forces={}, positions={**_pos("arm2", Y_S), **_pos("arm1", Y_V)})
    d["object"]["support"] = True
    y, F = _statics(d)
    y_c = np.array([Y_V, Y_S])
    assert np.allclose(y, [Y_V, Y_S, 0.0], atol=1e-15)
    # (217): F_ec = A y_c, F_e0 = c y_c with y_0 = 0; the support carries F_e0 − G_0
    assert np.allclose(F[:2], K[:2, :2] @ y_c, atol=1e-9) and F[2] == pytest.approx(K[2, :2] @ y_c, abs=1e-9)


def test_218_object_conditions_on_a_support_with_every_contact_force():
    d = _object(forces={"arm1": {"z": {"kind": "linear", "start": 150.0, "end": 345.25}},
                        "arm2": {"z": {"kind": "linear", "start": -60.0, "end": -100.0}}})
    d["object"]["support"] = True
    y, F = _statics(d)
    F_ec = np.array([150.0, -60.0])
    y_c = np.linalg.solve(K[:2, :2], F_ec)  # (218): y_c = A⁻¹ F_ec with y_0 = 0, F_e0 = c y_c
    assert np.allclose(y, [*y_c, 0.0], atol=1e-15)
    assert np.allclose(F, [*F_ec, K[2, :2] @ y_c], atol=1e-9)


def test_229_230_leader_conditions_with_the_follower_force():
    y, F = _statics(_leader())
    F_es = -20.0  # the smoothstep's start
    c0i = 1.0 / c_0
    y_s = (F_es - A_0 * c0i * G0) / (A_s - A_0 * c0i * c_s)  # (229) with y_v = 0
    y_0 = c0i * (G0 - c_s * y_s)
    assert np.allclose(y, [0.0, y_s, y_0], atol=1e-15)
    assert F[0] == pytest.approx((u_s - u_0 * c0i * c_s) * y_s + u_0 * c0i * G0, abs=1e-9)  # (230)


def test_227_228_leader_conditions_with_the_follower_positioned():
    y, F = _statics(_leader(forces={}, positions=_pos("arm2", Y_S)))
    y_0 = (G0 - c_s * Y_S) / c_0  # (227) with y_v = 0
    F_ev, F_es = u_s * Y_S + u_0 * y_0, A_s * Y_S + A_0 * y_0  # (228)
    assert np.allclose(y, [0.0, Y_S, y_0], atol=1e-15)
    assert np.allclose(F, [F_ev, F_es, G0], atol=1e-9)


def test_223_leader_conditions_on_a_support_with_the_follower_positioned():
    d = _leader(forces={}, positions=_pos("arm2", Y_S), trajectory={"z": 0.15 + Y_V})
    d["object"]["support"] = True
    y, F = _statics(d)
    assert np.allclose(y, [Y_V, Y_S, 0.0], atol=1e-15)
    assert np.allclose(F, K @ np.array([Y_V, Y_S, 0.0]), atol=1e-9)  # (223): F_e = K y


def test_218_and_224_225_with_every_contact_force_known():
    """(218): y_0 = 0, F_ec → y_c = A⁻¹F_ec, F_e0 = c y_c.  (224)/(225): y_v, F_ec → y_s, y_0, F_e0."""
    names, F_ec = ("arm1", "arm2", "object"), np.array([150.0, -60.0])
    st = solve_statics(K, names, 1, {"object": [0.0]}, {"arm1": F_ec[:1], "arm2": F_ec[1:]})
    y_c = np.linalg.solve(K[:2, :2], F_ec)
    assert np.allclose(st.y, [*y_c, 0.0], atol=1e-15) and st.Fe[2] == pytest.approx(K[2, :2] @ y_c, abs=1e-9)
    st = solve_statics(K, names, 1, {"arm1": [Y_V]}, {"arm1": F_ec[:1], "arm2": F_ec[1:]})
    # (224): [u_s u_0; A_s A_0] (y_s, y_0) = F_ec − (u_v, A_v) y_v; (225): F_e0 = c_v y_v + c_s y_s + c_0 y_0
    y_s, y_0 = np.linalg.solve([[u_s, u_0], [A_s, A_0]], F_ec - np.array([u_v, A_v]) * Y_V)
    assert np.allclose(st.y, [Y_V, y_s, y_0], atol=1e-15)
    assert st.Fe[2] == pytest.approx(c_v * Y_V + c_s * y_s + c_0 * y_0, abs=1e-9)

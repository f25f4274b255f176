"""``phases[i].positions``: a follower's coordinate prescribed instead of its force.

The reference is the force-prescribed nominal: its follower's own Y column, written to a CSV
table and prescribed as that follower's position, must give back the force the first spec
prescribed (the spec's profile, evaluated in closed form) and the same leader motion, with both
methods, damping off and on.
"""
import copy

import numpy as np
import pytest

from conftest import spec_data
from ocp import solve
from ocp.spec import parse

# the book example's gripping (F_c2 by (268)) and a short lifting with its force held
BASE, FOLLOWER, LEADER = -20.0, "arm2", "arm1"


def _data(name: str, dt: float, lifting: bool) -> dict:
    d = spec_data(name)
    for c in d["contacts"]:
        c.pop("arm", None)  # no joints: the contacts' motion and forces are the point here
    d["dt"] = dt
    d["phases"] = d["phases"][:2] if lifting else d["phases"][:1]
    if lifting:
        d["phases"][1].update(t_end=1.25, trajectory={"z": {"kind": "smoothstep", "start": 0.2, "end": 0.205}})
    return d


def _force(t):
    """The book's gripping force (268): F_c2 = F0 (1 + exp(c_f t)), c_f = ln(Fs/F0 − 1)/T, F0 = −20 N, Fs = −100 N, T = 1 s."""
    c = np.log(-100.0 / BASE - 1.0) / 1.0
    return BASE * (1.0 + np.exp(c * np.asarray(t)))


def _positioned(d: dict, nominal, tmp_path) -> dict:
    grip = d["phases"][0]
    t = nominal.t
    keep = t <= grip["t_end"] + 1e-12  # the gripping samples: the table's spline then ends with the phase
    np.savetxt(tmp_path / "y2.csv", np.column_stack([t[keep], nominal.columns[f"Y.{FOLLOWER}.z"][keep]]),
               delimiter=",", header="t,y2", comments="")
    out = copy.deepcopy(d)
    out["phases"][0]["forces"] = {}
    out["phases"][0]["positions"] = {FOLLOWER: {"z": {"kind": "table", "file": "y2.csv", "column": "y2"}}}
    return out


# Damping on: the follower's velocity enters its force (d_k · dy), and the table's spline has its
# largest derivative error at its first sample (measured 4.0e-6 N at t = 0, 3e-7 N after 0.1 s, dt = 2 ms)
@pytest.mark.heavy
@pytest.mark.parametrize("name, method, dt, f_tol, y_tol", [
    ("book_linear", "book", 0.01, 1e-6, 1e-9),
    ("book_linear_damped", "book", 0.002, 1e-5, 1e-6),
    ("book_linear", "collocation", 0.01, 1e-6, 1e-9),
    ("book_linear_damped", "collocation", 0.002, 1e-5, 1e-6),
])
def test_position_from_a_force_nominal_gives_the_force_back(tmp_path, name, method, dt, f_tol, y_tol):
    d = _data(name, dt, lifting=method == "book")
    forced = solve(parse(copy.deepcopy(d), tmp_path), method=method)
    spec = parse(_positioned(d, forced, tmp_path), tmp_path)
    pos = solve(spec, method=method)
    grip = pos.t <= 1.0 + 1e-12
    F = pos.columns[f"F.{FOLLOWER}.z"]
    # the force the first spec prescribed, in closed form
    assert np.abs(F[grip] - _force(pos.t[grip])).max() < f_tol
    assert np.abs(pos.columns[f"Y.{LEADER}.z"] - forced.columns[f"Y.{LEADER}.z"]).max() < y_tol
    assert np.abs(pos.columns[f"F.{LEADER}.z"] - forced.columns[f"F.{LEADER}.z"]).max() < max(f_tol, 1e-6) * 10
    # the positioned follower moves as prescribed
    assert np.abs(pos.columns[f"Y.{FOLLOWER}.z"] - forced.columns[f"Y.{FOLLOWER}.z"]).max() < y_tol


@pytest.mark.heavy
@pytest.mark.parametrize("method", ["book", "collocation"])
def test_planar_follower_positioned_in_x_and_z_with_its_moment_forced(method, tmp_path):
    """Planar: arm2's x and z from its own Y columns, its moment still a force (mixed per coordinate)."""
    d = spec_data("planar_two_arm")
    for c in d["contacts"]:
        c.pop("arm", None)
    d.update(dt=0.01)
    d["phases"] = d["phases"][:1]
    d["phases"][0]["forces"]["arm2"]["frame"] = "world"  # the object does not turn while gripping
    forced = solve(parse(copy.deepcopy(d), tmp_path), method=method)
    t = forced.t
    np.savetxt(tmp_path / "y2.csv", np.column_stack([t, forced.columns["Y.arm2.x"], forced.columns["Y.arm2.z"]]),
               delimiter=",", header="t,x,z", comments="")
    d["phases"][0]["forces"] = {"arm2": {"ry": 0.0}}
    d["phases"][0]["positions"] = {"arm2": {c: {"kind": "table", "file": "y2.csv", "column": c} for c in ("x", "z")}}
    pos = solve(parse(d, tmp_path), method=method)
    Fx = _septic(-10.0, -60.0, t)  # the prescribed squeeze and half the weight
    assert np.abs(pos.columns["F.arm2.x"] - Fx).max() < 1e-6
    assert np.abs(pos.columns["F.arm2.z"] - 49.05).max() < 1e-6
    assert np.abs(pos.columns["F.arm2.ry"]).max() < 1e-9
    for c in ("x", "z", "ry"):
        assert np.abs(pos.columns[f"Y.arm1.{c}"] - forced.columns[f"Y.arm1.{c}"]).max() < 1e-9


# ---------------------------------------------------------------- the support (models/book_positions.yaml)

C_P, C_K, G0 = 20.0e3, 10.0e3, 25.0 * 9.81  # the book example's c_p, c_k (N/m) and the object's weight (N)


def _septic(a, b, t, t0=0.0, t1=1.0):
    s = (np.asarray(t) - t0) / (t1 - t0)
    return a + (b - a) * s**4 * (35 - 84 * s + 70 * s**2 - 20 * s**3)


def _supported(dt: float = 0.01, leader_end: float = 0.1672625) -> dict:
    d = spec_data("book_positions")
    for c in d["contacts"]:
        c.pop("arm", None)
    d["dt"] = dt
    d["phases"][0]["positions"]["arm1"]["z"]["end"] = leader_end
    return d


@pytest.mark.heavy
@pytest.mark.parametrize("method", ["book", "collocation"])
def test_supported_gripping_by_positions_against_the_springs(method, tmp_path):
    """Object on its support, both contacts positioned (statics (217)): each contact's force is its
    spring's, F_v = c_p (Y_v − Y_v^u), F_s = −c_k (Y_s^u − Y_s), and the support carries the rest of
    the weight, S = G_0 − F_v − F_s; at the end of gripping the example's numbers make S = 0."""
    nom = solve(parse(_supported(), tmp_path), method=method)
    t = nom.t
    grip = t <= 1.0 + 1e-12
    Yv, Ys = _septic(0.15, 0.1672625, t[grip]), _septic(0.25, 0.24, t[grip])
    Fv, Fs = C_P * (Yv - 0.15), -C_K * (0.25 - Ys)
    assert np.abs(nom.columns["Y.arm1.z"][grip] - Yv).max() < 1e-12
    assert np.abs(nom.columns["F.arm1.z"][grip] - Fv).max() < 1e-7
    assert np.abs(nom.columns["F.arm2.z"][grip] - Fs).max() < 1e-7
    assert np.abs(nom.columns["F_support.z"][grip] - (G0 - Fv - Fs)).max() < 1e-7
    assert abs(nom.columns["F_support.z"][grip][-1]) < 1e-7 and np.all(nom.columns["F_support.z"][~grip] == 0)
    assert nom.meta.status.value == "solved"


@pytest.mark.parametrize("method", ["book", "collocation"])
def test_supported_gripping_by_the_leaders_force(method, tmp_path):
    """On the support with the leader's force given instead of its position (statics (218)): the
    leader's spring carries its force, Y_v = Y_v^u + F_v / c_p, and the support the rest."""
    d = _supported()
    d["phases"] = d["phases"][:1]
    d["phases"][0]["positions"] = {"arm2": d["phases"][0]["positions"]["arm2"]}
    d["phases"][0]["forces"] = {"arm1": {"z": {"kind": "smoothstep", "start": 0.0, "end": 345.25}}}
    nom = solve(parse(d, tmp_path), method=method)
    t = nom.t
    Fv, Fs = _septic(0.0, 345.25, t), -C_K * (0.25 - _septic(0.25, 0.24, t))
    assert np.abs(nom.columns["F.arm1.z"] - Fv).max() < 1e-7
    assert np.abs(nom.columns["Y.arm1.z"] - (0.15 + Fv / C_P)).max() < 1e-12
    assert np.abs(nom.columns["F.arm2.z"] - Fs).max() < 1e-7
    assert np.abs(nom.columns["F_support.z"] - (G0 - Fv - Fs)).max() < 1e-7


def test_a_support_that_would_pull_makes_the_nominal_inaccurate(tmp_path):
    """The leader rising past c_p⁻¹(G_0 − F_s) lifts the object off: the support would pull."""
    d = _supported(leader_end=0.18)
    d["phases"] = d["phases"][:1]
    nom = solve(parse(d, tmp_path), method="book")
    S_end = G0 - C_P * 0.03 + C_K * 0.01  # −254.75 N at t = 1 s
    assert nom.columns["F_support.z"][-1] == pytest.approx(S_end, abs=1e-7)
    assert nom.meta.status.value == "inaccurate"
    assert any("support pulls" in m and "254.75 N" in m for m in nom.meta.messages)


def test_a_supported_leader_conditions_phase_holds_the_object_at_its_unloaded_pose(tmp_path):
    """Leader conditions on a support with the follower positioned (statics (223)): every displacement
    is known, the object stays at its unloaded pose, F_e = K y."""
    from conftest import book_leader_data

    d = book_leader_data(dt=0.01)
    for c in d["contacts"]:
        c.pop("arm", None)
    d["object"]["support"] = True
    d["phases"][0]["trajectory"] = {"z": {"kind": "smoothstep", "start": 0.15, "end": 0.16}}
    d["phases"][0]["forces"] = {}
    d["phases"][0]["positions"] = {"arm2": {"z": {"kind": "smoothstep", "start": 0.25, "end": 0.245}}}
    for method in ("book", "collocation"):
        nom = solve(parse(copy.deepcopy(d), tmp_path), method=method)
        t = nom.t
        Fv, Fs = C_P * (_septic(0.15, 0.16, t) - 0.15), -C_K * (0.25 - _septic(0.25, 0.245, t))
        assert np.abs(nom.columns["Y.object.z"] - 0.2).max() < 1e-12
        assert np.abs(nom.columns["F.arm1.z"] - Fv).max() < 1e-7
        assert np.abs(nom.columns["F.arm2.z"] - Fs).max() < 1e-7
        assert np.abs(nom.columns["F_support.z"] - (G0 - Fv - Fs)).max() < 1e-7


@pytest.mark.heavy
def test_book_sensitivities_in_the_positions_leaves():
    """The book's derivatives in a position profile's numbers equal differences of re-solves."""
    from test_sensitivity_book import _check_against_differences

    d = spec_data("book_positions")
    d["dt"] = 0.02
    _check_against_differences(d, ["phases[0].positions.arm2.z.end", "phases[0].positions.arm1.z.end"])


@pytest.mark.heavy
@pytest.mark.parametrize("method", ["book", "collocation"])
def test_the_shipped_positions_example_solves_with_both_methods(method):
    """models/book_positions.yaml as shipped (arms, 1 ms): solved, the support free at the release
    and the lifting's follower force the carried −100 N (238)."""
    from closed_forms import MODELS
    from ocp import load

    nom = solve(load(MODELS / "book_positions.yaml"), method=method)
    assert nom.meta.status.value == "solved"
    t = nom.t
    assert abs(nom.columns["F_support.z"][np.searchsorted(t, 1.0)]) < 1e-6
    assert np.abs(nom.columns["F.arm2.z"][t > 1.0] + 100.0).max() < 1e-6
    assert any(k.startswith("tau.arm1.") for k in nom.columns)  # the joints (258), (259) from the contacts


@pytest.mark.heavy
@pytest.mark.parametrize("method", ["book", "collocation"])
def test_positions_beside_coordinated_forces_in_a_motion_phase(method, tmp_path):
    """Lifting by Stage 1 (forces: coordinated): the follower positioned along its own Stage-1 motion
    gives back its Stage-1 force, −100 N carried rigidly (238), and the same leader motion."""
    d = _supported(dt=0.01)
    d["phases"][1]["t_end"] = 1.5
    d["phases"][1]["trajectory"] = {"z": {"kind": "smoothstep", "start": 0.2, "end": 0.21}}
    first = solve(parse(copy.deepcopy(d), tmp_path), method=method)
    t = first.t
    lift = t >= 1.0 - 1e-12
    np.savetxt(tmp_path / "lift.csv", np.column_stack([t[lift], first.columns["Y.arm2.z"][lift]]),
               delimiter=",", header="t,y2", comments="")
    d["phases"][1]["positions"] = {"arm2": {"z": {"kind": "table", "file": "lift.csv", "column": "y2"}}}
    nom = solve(parse(d, tmp_path), method=method)
    assert np.abs(nom.columns["F.arm2.z"][t > 1.0] + 100.0).max() < 1e-6
    assert np.abs(nom.columns["Y.arm1.z"] - first.columns["Y.arm1.z"]).max() < 1e-9
    assert np.abs(nom.columns["F.arm1.z"] - first.columns["F.arm1.z"]).max() < 1e-6

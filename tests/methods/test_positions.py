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

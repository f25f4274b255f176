"""The book nominal's derivatives in spec leaves (ocp.methods.book.sensitivity) against independent references.

References: central finite differences of full book re-solves of specs with the leaf moved,
and closed forms of the book example.  Each parameter kind is checked on the line, planar and
spatial examples on a coarse output grid (fast); the shipped grids are ``slow``.
"""
from __future__ import annotations

import numpy as np
import pytest

from closed_forms import MODELS
from conftest import book_leader_data, spec_data
from ocp.methods import book
from ocp.methods.book import sensitivity
from ocp.model.task import Task
from ocp.pipeline import system_of
from ocp.spec.parameters import parameters_of
from ocp.spec import parse
from conftest import matrix_data
from test_parameters import _massive_planar_data, _variant


def solve_book(spec):
    """The book nominal of a spec's task (no joints)."""
    return book.solve_book(Task(system_of(spec)))


def book_sensitivities(spec, theta):
    """The book's node sensitivities of a spec in the leaves ``theta``."""
    return sensitivity.book_sensitivities(Task(system_of(spec, theta)))


def _dump(spec) -> dict:
    return spec.model_dump(mode="json", warnings=False)


def _check_against_differences(data: dict, paths: list[str], rel: float = 1e-5) -> None:
    """Every column's derivative within ``rel`` of the central difference of two re-solves.

    A column's tolerance is ``rel`` times the largest difference quotient of the columns of
    its kind and unit (``ddY`` in m/s², ...), plus the difference quotient's own uncertainty:
    the re-solves are exact to their tolerances (1e-12), which the quotient divides by the
    step, and it has an O(h²) truncation; both show in how it changes from step h to 10h (the
    noise shrinks tenfold, the truncation, about 1e-8 relative at 10h, grows a hundredfold),
    and the first is at most about 1e-11 of the columns' size over h.
    """
    spec = parse(data, MODELS)
    theta = parameters_of(spec, paths)
    S = book_sensitivities(spec, theta)
    nominal = solve_book(spec)
    assert set(S) == {k for k in nominal.columns if k.split(".")[0] in ("Y", "dY", "ddY", "F")}
    dump = _dump(spec)
    for j, path in enumerate(paths):
        v = theta.values[j]
        h = 1e-5 * max(abs(v), 1.0, _matrix_scale(dump, path))
        sols = {s: solve_book(_variant(dump, path, v + s)) for s in (-10 * h, -h, h, 10 * h)}
        fd = {k: (sols[h].columns[k] - sols[-h].columns[k]) / (2 * h) for k in S}
        fd2 = {k: (sols[10 * h].columns[k] - sols[-10 * h].columns[k]) / (20 * h) for k in S}
        groups: dict = {}
        for k in S:
            groups.setdefault((k.split(".")[0], nominal.units[k]), []).append(k)
        for keys in groups.values():
            scale = max(np.abs(fd[k]).max() for k in keys)
            floor = 1e-11 * max(np.abs(nominal.columns[k]).max() for k in keys) / h
            for k in keys:
                err = np.abs(S[k][:, j] - fd[k]).max()
                unc = np.abs(fd[k] - fd2[k]).max()
                assert err <= rel * scale + 2 * unc + floor, (path, k, err, scale, unc, floor)
        assert max(np.abs(fd[k]).max() for k in S) > 0  # the leaf moves the nominal


def _matrix_scale(data: dict, path: str) -> float:
    """The largest entry of the matrix K or D a path names (1 for other leaves): its step's scale."""
    return float(np.abs(data["elastic"][path[8]]).max()) if path.startswith(("elastic.K", "elastic.D")) else 1.0


def _coarse(name: str, dt: float) -> dict:
    data = spec_data(name)
    data["dt"] = dt
    return data


def _rotated_spatial(dt: float) -> dict:
    """The spatial example turned by 0.3 rad about z at the start: its rotation vectors stay away
    from the identity (the ``spatial`` case starts at it)."""
    data = _coarse("spatial_three_arm", dt)
    data["object"]["pose"][5] = 0.3
    grip, move = data["phases"]
    grip["trajectory"]["rz"] = 0.3
    move["trajectory"]["rz"] = {"kind": "smoothstep", "start": 0.3, "end": 0.8}
    # the connections' frames turn with the object: offsets in the object frame are unchanged,
    # the followers' object-frame forces too; the contact poses are derived
    return data


def _massive(data: dict, dt: float, i: int, **contact) -> dict:
    """``data`` with contact ``i`` massive: a second-order node whose states CVODES integrates
    (a heavy one: a light contact on its stiff connection rings at hundreds of rad/s, where the
    re-solves' own integration error dominates their difference quotients)."""
    data["dt"] = dt
    data["contacts"][i].update(contact)
    return data


CASES = {
    "line": (lambda dt: _coarse("book_linear", dt), 0.01,
             ["object.mass", "elastic.connections[0].stiffness", "elastic.connections[1].offset", "gravity",
              "phases[2].trajectory.z.amplitude", "phases[2].trajectory.z.period", "phases[0].forces.arm2.z.base",
              "phases[2].forces.arm2.z.amplitude"]),
    "line_damped": (lambda dt: _coarse("book_linear_damped", dt), 0.01,
                    ["object.mass", "elastic.connections[0].stiffness", "elastic.connections[1].damping",
                     "elastic.connections[1].offset", "phases[2].trajectory.z.period", "gravity"]),
    "line_leader": (lambda dt: book_leader_data(dt), 0.01,
                    ["object.mass", "elastic.connections[0].stiffness", "elastic.connections[0].offset",
                     "phases[0].forces.arm2.z.end", "phases[0].trajectory.z.value", "gravity"]),
    "planar": (lambda dt: _coarse("planar_two_arm", dt), 0.01,
               ["object.mass", "object.inertia", "elastic.connections[1].stiffness[2]",
                "phases[0].forces.arm2.z", "elastic.connections[0].offset[1]", "elastic.connections[1].angle",
                "phases[1].trajectory.ry.end", "phases[0].forces.arm2.x.end", "gravity"]),
    "planar_massive": (lambda dt: _massive(_massive_planar_data(), dt, 1, mass=5.0, inertia=0.05), 0.01,
                       ["contacts[1].mass", "contacts[1].inertia", "object.mass", "elastic.connections[1].stiffness[0]"]),
    "spatial_massive": (lambda dt: _massive(_rotated_spatial(dt), dt, 2, mass=3.0,
                                            inertia=[[0.2, 0.01, 0.0], [0.01, 0.3, 0.0], [0.0, 0.0, 0.4]]), 0.02,
                        ["contacts[2].mass", "contacts[2].inertia[2][2]", "contacts[2].inertia[0][1]"]),
    "matrix": (lambda dt: {**matrix_data("planar_two_arm"), "dt": dt}, 0.02,
               ["elastic.K[2][2]", "elastic.K[0][3]", "object.mass"]),
    "spatial": (lambda dt: _coarse("spatial_three_arm", dt), 0.02,
                ["object.mass", "object.inertia[2]", "elastic.connections[1].stiffness[3]",
                 "elastic.connections[0].offset[1]", "elastic.connections[2].angle[0]", "phases[1].trajectory.rz.end",
                 "phases[0].forces.arm2.x.end", "gravity"]),
}


# spatial_massive integrates a 3-arm spatial DAE with forward sensitivities (about half a minute);
# planar_massive keeps the massive-follower path in the fast suite.
HEAVY = {"spatial_massive"}


@pytest.mark.heavy
@pytest.mark.parametrize("case", [pytest.param(c, marks=pytest.mark.slow) if c in HEAVY else c for c in sorted(CASES)])
def test_book_sensitivities_equal_differences_of_re_solves(case):
    make, dt, paths = CASES[case]
    _check_against_differences(make(dt), paths)


INTEGRATED = ("line_damped", "planar_massive", "spatial_massive")  # CVODES and its forward sensitivities


@pytest.mark.slow
@pytest.mark.parametrize("case", INTEGRATED)
def test_book_sensitivities_on_the_shipped_grids(case):
    """The integrated cases on their shipped output grids (the algebraic cases solve sample by
    sample: the coarse grid above checks them as well as any)."""
    make, _, paths = CASES[case]
    data = make(0.01)
    data["dt"] = spec_data({"line_damped": "book_linear_damped", "planar_massive": "planar_two_arm",
                            "spatial_massive": "spatial_three_arm"}[case])["dt"]
    # A massive contact on its stiff connection rings (about 55 rad/s here) over the whole run:
    # on the fine grid the integrations' own error (CVODES, tolerances 1e-12, the re-solves'
    # and the forward sensitivities' alike) reaches a few 1e-5 of its acceleration's derivative
    # (tightening the sensitivities' tolerances to 1e-14 moves them by 2.5e-5 relative).
    rel = 1e-4 if case == "planar_massive" else 1e-5
    _check_against_differences(data, paths[:2], rel)


@pytest.mark.parametrize("dt", [0.01, pytest.param(None, marks=pytest.mark.slow)])
def test_book_example_closed_forms(dt):
    """The book example without damping, object conditions, massless contacts.

    The contacts carry no mass, so the object's Newton law with both connection forces is
    ``m (Ÿ2 + g) = F_c1 + F_c2``: ``F_c1 = m (Ÿ2 + g) − F_c2`` with Ÿ2 prescribed and F_c2
    prescribed, hence ``∂F_c1/∂m = Ÿ2 + g`` and ``∂F_c1/∂c_p = 0``.  The massless leader's
    own law is ``F_c1 = c_p δ1`` with δ1 = Y1 − Y2 − s1 (the spring's stretch, s1 its offset),
    so ``Y1 = Y2 + s1 + F_c1/c_p`` and, F_c1 held, ``∂Y1/∂c_p = −F_c1/c_p²``.
    """
    data = spec_data("book_linear")
    if dt is not None:
        data["dt"] = dt
    spec = parse(data, MODELS)
    theta = parameters_of(spec, ["object.mass", "elastic.connections[0].stiffness"])
    S = book_sensitivities(spec, theta)
    nom = solve_book(spec)
    g, cp = spec.gravity, spec.elastic.connections[0].stiffness
    Fc1, ddY2 = nom.columns["F.arm1.z"], nom.columns["ddY.object.z"]
    np.testing.assert_allclose(S["F.arm1.z"][:, 0], ddY2 + g, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(S["F.arm1.z"][:, 1], 0.0, atol=1e-12 * np.abs(Fc1).max())
    np.testing.assert_allclose(S["Y.arm1.z"][:, 1], -Fc1 / cp**2, rtol=1e-9, atol=1e-15)


JOINT_CASES = {
    "book_linear": ["object.mass", "elastic.connections[0].stiffness", "gravity"],
    "planar_two_arm": ["object.mass", "elastic.connections[0].offset[1]", "phases[1].trajectory.ry.end", "gravity"],
    "spatial_three_arm": ["object.mass", "elastic.connections[0].offset[1]", "phases[1].trajectory.rz.end", "gravity"],
}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n == "spatial_three_arm" else n
                                  for n in sorted(JOINT_CASES)])
def test_joint_chain_equals_differences_of_re_solved_joints(name):
    """d(q, dq, ddq, tau)/dθ from the node derivatives (IK and RNEA Jacobians, and gravity's
    direct pull on the arms' links) = central differences of full re-solves with joints."""
    from ocp.outputs.sensitivity.joints import joint_sensitivities
    from ocp.pipeline import solve, system_of

    data = _coarse(name, 0.02)
    spec = parse(data, MODELS)
    paths = JOINT_CASES[name]
    theta = parameters_of(spec, paths)
    nominal = solve(spec, method="book")
    D = joint_sensitivities(system_of(spec), nominal, book_sensitivities(spec, theta), theta)
    assert set(D) == {k for k in nominal.columns if k.split(".")[0] in ("q", "dq", "ddq", "tau")}
    dump = _dump(spec)
    for j, path in enumerate(paths):
        v = theta.values[j]
        h = 1e-5 * max(abs(v), 1.0)
        sols = {s: solve(_variant(dump, path, v + s), method="book") for s in (-10 * h, -h, h, 10 * h)}
        for kind in ("q", "dq", "ddq", "tau"):
            keys = [k for k in D if k.split(".")[0] == kind]
            fd = {k: (sols[h].columns[k] - sols[-h].columns[k]) / (2 * h) for k in keys}
            fd2 = {k: (sols[10 * h].columns[k] - sols[-10 * h].columns[k]) / (20 * h) for k in keys}
            scale = max(np.abs(fd[k]).max() for k in keys)
            floor = 1e-11 * max(np.abs(nominal.columns[k]).max() for k in keys) / h
            for k in keys:
                err = np.abs(D[k][:, j] - fd[k]).max()
                assert err <= 1e-5 * scale + 2 * np.abs(fd[k] - fd2[k]).max() + floor, (path, k, err, scale)


def test_a_distributed_load_is_refused_with_its_path():
    from ocp.errors import SpecError

    data = spec_data("two_panda_ur5")
    data["phases"][1]["forces"] = "distributed"
    spec = parse(data, MODELS)
    with pytest.raises(SpecError) as err:
        book_sensitivities(spec, parameters_of(spec, ["object.mass"]))
    assert err.value.path == "phases[1].forces" and "distributed" in str(err.value)

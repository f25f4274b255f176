"""Sensitivities of nominals against fourth-order central differences of full re-solves, and closed forms.

The reference for ``∂c/∂p`` is ``(−c(p+2h) + 8c(p+h) − 8c(p−h) + c(p−2h)) / 12h`` of four
complete solves of the spec with the leaf changed (``h`` = 1e-3 of the value): truncation
O(h⁴), and the solver's noise divided by ``h``, which second derivatives of the polynomials
amplify on a fine mesh; that uncertainty is measured (the same quotient with step 2h) and
allowed for, on top of 1e-5 of the derivative.  A column is compared where the parameter
moves it at all: ``|∂c/∂p| · |p|`` at least 1e-6 of the column's range (a 100 % change of the
parameter moving it by a part per million), and the column not zero to rounding (its range above
1e-9 of the largest range of the columns in its unit); there ``max |error| / max |∂c/∂p|`` must
be below 1e-5.
"""
from __future__ import annotations

import numpy as np
import pytest

from conftest import MODELS
from ocp.cli import main
from ocp.errors import SpecError
from ocp.cli.sensitivity import sensitivities
from ocp.pipeline import solve
from ocp.spec import load, parse
from ocp.outputs.sweep.paths import set_leaf
from ocp.core.yamlio import load_file

# A coarse fixed mesh (the re-solves must not move it) on a coarse output grid: the sensitivity is
# the derivative of the discrete nominal, whatever the mesh, and most output samples fall between
# collocation points, where the columns come from the rows (ocp.methods.collocation.rates) alone.
COLL = {"intervals": 200, "tol": 1e-9}


def _fd_worst(name: str, paths, method: str = "collocation", options=None, rel_h: float = 1e-3, dt: float = 0.01,
              joints: bool = True):
    """(nominal, sensitivity, {path: (worst excess, column, compared columns)}).

    The reference is the fourth-order quotient with step h; its own uncertainty is measured as
    its difference from the same quotient with step 2h (the re-solves' noise, divided by h, and
    the truncation); a column passes when ``|∂c/∂p − fd_h| ≤ 1e-5 max|fd_h| + 2 |fd_h − fd_2h|``
    sample by sample, and the excess over that bound, relative to ``max|fd_h|``, is reported.
    ``joints=False``: re-solves without the arms, the node columns only (the joint chain is the
    book's too, checked against re-solves in tests/methods/book/test_sensitivity_book.py)."""
    options = COLL if options is None and method == "collocation" else (options or {})
    data = load_file(MODELS / f"{name}.yaml")
    data["dt"] = dt
    if data["elastic"]["kind"] == "connections":  # contact poses follow the offsets (a changed offset moves them)
        for c in data["contacts"]:
            c.pop("pose", None)
    spec = parse(data, base_dir=MODELS)
    nom, sens = sensitivities(spec, paths, method=method, **options)
    out = {}
    for j, p in enumerate(sens.parameters.items):
        h = rel_h * max(abs(p.value), 1e-2)
        sols = {s: solve(parse(set_leaf(data, p.path, p.value + s * h), base_dir=MODELS), method=method,
                         joints=joints, **options)
                for s in (-4, -2, -1, 1, 2, 4)}
        worst, compared = (0.0, ""), 0
        spans = {c: float(np.ptp(nom[c])) or float(np.abs(nom[c]).max()) for c in sens.columns}
        largest = {}
        for c, v in spans.items():
            largest[nom.units[c]] = max(largest.get(nom.units[c], 0.0), v)
        for c, d in sens.columns.items():
            if c not in sols[1].columns:
                continue
            fd = (-sols[2][c] + 8 * sols[1][c] - 8 * sols[-1][c] + sols[-2][c]) / (12 * h)
            fd2 = (-sols[4][c] + 8 * sols[2][c] - 8 * sols[-2][c] + sols[-4][c]) / (24 * h)
            span = spans[c]
            if span < 1e-9 * largest[nom.units[c]]:  # a column that is zero to rounding (e.g. a rotation about an idle axis)
                continue
            if np.abs(fd).max() * max(abs(p.value), 1e-2) < 1e-6 * span or np.abs(fd).max() == 0:
                continue
            compared += 1
            bound = 1e-5 * np.abs(fd).max() + 2 * np.abs(fd - fd2)
            excess = float(np.max(np.abs(d[:, j] - fd) - bound) / np.abs(fd).max())
            worst = max(worst, (max(excess, 0.0), c))
        out[p.path] = (*worst, compared)
    return nom, sens, out


def _assert_fd(result):
    bad = {path: (f"{err:.2e}", col) for path, (err, col, compared) in result.items() if not err <= 0.0}
    assert not bad, f"outside the reference's 1e-5 and its measured uncertainty: {bad}"
    assert all(compared > 0 for _, _, compared in result.values()), "a parameter moved no column"


LINE = ["object.mass", "elastic.connections[0].stiffness", "elastic.connections[1].offset", "gravity",
        "phases[2].trajectory.z.amplitude", "phases[2].trajectory.z.period",
        "phases[0].forces.arm2.z.base", "phases[0].forces.arm2.z.end", "phases[2].forces.arm2.z.offset"]


@pytest.mark.heavy
def test_collocation_line_every_kind_against_central_differences():
    nom, sens, res = _fd_worst("book_linear", LINE, options={"intervals": 100, "tol": 1e-9}, dt=0.02)
    _assert_fd(res)
    assert "tau.arm1.slide" in sens.columns  # the joints' and torques' too


@pytest.mark.slow
def test_collocation_line_damping_against_central_differences():
    # 800 intervals: the damped nodes' positions are the polynomials' values, and a fixed mesh whose
    # polynomials miss Newton's law by more than 1e-6 between the collocation points is refused (200 do)
    _, _, res = _fd_worst("book_linear_damped", ["elastic.connections[0].damping", "elastic.connections[1].damping",
                                                 "object.mass"], options={**COLL, "intervals": 800})
    _assert_fd(res)


PLANAR = ["object.mass", "object.inertia", "elastic.connections[1].offset[0]", "elastic.connections[0].angle",
          "elastic.connections[0].stiffness[2]", "phases[1].trajectory.ry.end", "phases[0].forces.arm2.x.end"]


@pytest.mark.slow
def test_collocation_planar_against_central_differences():
    _, _, res = _fd_worst("planar_two_arm", PLANAR)
    _assert_fd(res)


SPATIAL = ["object.inertia[2]", "elastic.connections[0].angle[2]", "elastic.connections[1].stiffness[0]",
           "phases[0].forces.arm2.x.end"]


@pytest.mark.slow
def test_collocation_spatial_against_central_differences():
    """An inertia, a connection angle, a translational stiffness entry and a force end (the rotation
    maps exact near the identity: the angular-velocity derivatives agree too), node columns."""
    _, _, res = _fd_worst("spatial_three_arm", SPATIAL, options={"intervals": 60, "tol": 1e-9}, dt=0.05, joints=False)
    _assert_fd(res)


def test_book_example_closed_forms():
    """Book example, no damping, object conditions (docs/examples.md).  The leader is massless and
    the object's motion prescribed, so the object's law gives F_c1 = m (Ÿ2 + g) − F_c2 with F_c2
    prescribed: ∂F_c1/∂m = Ÿ2 + g on the whole grid.  The leader's spring carries F_c1, whatever
    c_p: F_c1 = c_p (Y1 − Y2 − s1) (the force arm1 exerts on the network, s1 its unloaded offset),
    so Y1 = Y2 + s1 + F_c1 / c_p and, F_c1 held, ∂Y1/∂c_p = −F_c1 / c_p²; Y2 and F_c1 do not move."""
    spec = load(MODELS / "book_linear.yaml")
    # a coarse mesh: the rows hold at every output sample, collocation point or not (ocp.methods.collocation.rates)
    nom, sens = sensitivities(spec, ["object.mass", "elastic.connections[0].stiffness"], method="collocation",
                              intervals=50)
    ddY2 = nom["ddY.object.z"]
    assert np.allclose(sens.columns["F.arm1.z"][:, 0], ddY2 + spec.gravity, rtol=0, atol=1e-9 * (1 + np.abs(ddY2).max()))
    cp, F1 = 20.0e3, nom["F.arm1.z"]
    assert np.allclose(sens.columns["Y.arm1.z"][:, 1], -F1 / cp**2, rtol=1e-9, atol=1e-15)
    assert np.abs(sens.columns["F.arm1.z"][:, 1]).max() < 1e-9
    assert np.abs(sens.columns["Y.object.z"][:, 1]).max() == 0.0


def test_summary_ranks_the_torque_effects():
    spec = load(MODELS / "book_linear.yaml")
    _, sens = sensitivities(spec, ["object.mass", "elastic.connections[1].stiffness"], delta=0.1,
                            method="collocation", intervals=400)
    s = sens.summary()
    assert [r["path"] for r in s["ranking"]] == ["object.mass", "elastic.connections[1].stiffness"]
    # |∂τ1/∂m| · δm: the slide carries the object's weight and inertia, τ1 = F1 + m1 (Ÿ1 + g)
    effect = s["largest_torque_effect"]["object.mass"]["tau.arm1.slide"]
    assert effect == pytest.approx(np.abs(sens.columns["tau.arm1.slide"][:, 0]).max() * 2.5, rel=1e-12)
    units = {c["name"]: c["unit"] for c in s["columns"]}
    assert units["d(F.arm1.z)/d(object.mass)"] == "N/kg"
    assert units["d(Y.arm1.z)/d(elastic.connections[1].stiffness)"] == "m/(N/m)"


def test_a_structural_or_unknown_leaf_is_a_spec_error_naming_it():
    spec = load(MODELS / "spatial_three_arm.yaml")
    for path in ("contacts[1].mass", "dt", "object.masss", "phases[0].t_end"):
        with pytest.raises(SpecError) as err:
            sensitivities(spec, [path])
        assert err.value.path == path


@pytest.mark.heavy
def test_cli_writes_the_csv_the_bands_and_the_ranking(tmp_path, capsys):
    out = tmp_path / "s"
    rc = main(["sensitivity", str(MODELS / "book_linear.yaml"), "--wrt", "object.mass", "--delta", "0.2",
               "--out", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "object.mass ± 5 kg: largest torque change" in text
    import json

    from ocp.results.nominal import read

    summary = json.loads((out / "summary.json").read_text())
    assert summary["sensitivity"]["parameters"][0] == {"path": "object.mass", "value": 25.0, "unit": "kg",
                                                       "kind": "model", "delta": 5.0}
    assert (out / "sensitivity_object_mass.png").stat().st_size > 10_000
    read(out)  # the manifest covers sensitivity.csv and the figures
    head = (out / "sensitivity.csv").read_text().splitlines()[0].split(",")
    assert head[0] == "t" and "d(F.arm1.z)/d(object.mass)" in head and "d(tau.arm2.slide)/d(object.mass)" in head


def test_cli_bad_path_is_exit_2_naming_it(tmp_path, capsys):
    rc = main(["sensitivity", str(MODELS / "book_linear.yaml"), "--wrt", "object.volume", "--out", str(tmp_path / "x")])
    assert rc == 2
    err = capsys.readouterr().err
    assert "object.volume" in err and "Traceback" not in err
    assert not (tmp_path / "x").exists()


def test_band_figure_units_legend_outside_and_a_thin_band_says_so():
    """A synthetic sensitivity: a visible band on F.arm1.z, one of 3e-9 N·m on tau.arm1.j0."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from ocp.spec.parameters import Parameter, Parameters
    from ocp.outputs.sensitivity import Sensitivity
    from ocp.outputs.sensitivity.figures import BAND_LABEL, band_figure
    from test_plots import rigid_carry

    nom = rigid_carry("line", arms=("arm1",), joints=1, n=301)
    cols = {"F.arm1.z": np.ones((nom.t.size, 1)), "tau.arm1.j0": np.full((nom.t.size, 1), 3e-8)}
    sens = Sensitivity(nom.t, Parameters((Parameter("object.mass", 25.0, "kg", "model"),), None),
                       np.array([0.1]), cols, {c: nom.units[c] for c in cols}, "book")
    fig = band_figure(nom, sens, 0)
    assert [a.get_ylabel() for a in fig.axes] == ["F.arm1.z (N)", "tau.arm1.j0 (N·m)"]
    assert fig.axes[-1].get_xlabel() == "t (s)" and fig.get_layout_engine() is None
    first, thin = ([x.get_text() for x in a.get_legend().get_texts()] for a in fig.axes)
    assert first == [BAND_LABEL, "nominal"] and thin == ["± 3e-9 N·m: thinner than a line", "nominal"]
    r = FigureCanvasAgg(fig).get_renderer()
    for a in fig.axes:
        assert a.get_legend().get_window_extent(r).x0 >= a.get_window_extent(r).x1

"""The book's Figs. 27–31 (:mod:`ocp.outputs.book_figures`): files, captions, units, and Fig. 29's
lines against an independent open-loop integration of the book example's gripping."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import MODELS, spec_data
from scipy.integrate import solve_ivp

from ocp.errors import ModelError
from ocp.outputs.book_figures import (
    CAPTIONS,
    book_figures,
    check_shape,
    write_book_figures,
)
from ocp.pipeline import solve, system_of
from ocp.spec import parse

G, M, M1, M2, CP, CK = 9.81, 25.0, 12.5, 12.5, 20e3, 10e3


@pytest.fixture(scope="module")
def book():
    data = spec_data("book_linear")
    data["dt"] = 0.002
    spec = parse(data, base_dir=MODELS)
    nom = solve(spec)
    system = system_of(spec)
    return system, nom, book_figures(system, nom)


def _lines(ax):
    return {ln.get_label(): ln for ln in ax.get_lines()}


def test_titles_carry_the_captions_and_phases_and_every_axis_its_unit(book):
    _, _, figs = book
    assert sorted(figs) == [27, 28, 29, 30, 31]
    for k, fig in figs.items():
        title = fig._suptitle.get_text().replace("\n", " ")
        assert title.startswith(f"Fig. {k}. {CAPTIONS[k]} — phase")
        assert ("gripping" in title) == (k <= 29) and ("lifting, motion" in title) == (k >= 30)
        axes = fig.get_axes()
        assert axes[-1].get_xlabel() == "t (s)"
        for ax in axes:
            assert ax.get_ylabel().endswith(("(m)", "(N)", "(m/s)")), ax.get_ylabel()
    assert [a.get_ylabel() for a in figs[28].get_axes()] == ["joint coordinate q (m)", "joint rate dq/dt (m/s)",
                                                            "driving torque τ (N)"]
    assert [a.get_ylabel() for a in figs[27].get_axes()] == ["position z (m)", "contact force F_z (N)"]


def test_figures_27_and_30_draw_the_nominal_over_their_phases(book):
    _, nom, figs = book
    grip = nom.t <= 1.0 + 1e-12
    line = _lines(figs[27].get_axes()[0])["object (MC)"]
    assert np.array_equal(line.get_xdata(), nom.t[grip]) and np.array_equal(line.get_ydata(), nom["Y.object.z"][grip])
    move = nom.t >= 1.0 - 1e-12
    line = _lines(figs[31].get_axes()[2])["arm2"]
    assert np.array_equal(line.get_ydata(), nom["tau.arm2.slide"][move])


def test_figure_29_is_the_open_loop_simulation_of_gripping(book):
    """The lines of Fig. 29 against scipy's integration of (262) and the object's law under the
    nominal torques (linear between samples), no feedback."""
    _, nom, figs = book
    grip = nom.t <= 1.0 + 1e-12
    t = nom.t[grip]
    tau = np.column_stack([nom["tau.arm1.slide"][grip], nom["tau.arm2.slide"][grip]])

    def rhs(s, x):
        q, y2 = x[:2], x[4]
        u = np.array([np.interp(s, t, tau[:, 0]), np.interp(s, t, tau[:, 1])])
        F1, F3 = CP * (q[0] - y2 + 0.05), CK * (q[1] - y2 - 0.05)
        return [x[2], x[3], (u[0] - M1 * G - F1) / M1, (u[1] - M2 * G - F3) / M2, x[5], (F1 + F3 - M * G) / M]

    x0 = [*(nom[f"{k}.{nm}.z"][0] for k in ("Y", "dY") for nm in ("arm1", "arm2")), nom["Y.object.z"][0], nom["dY.object.z"][0]]
    ref = solve_ivp(rhs, (0.0, 1.0), x0, t_eval=t, rtol=1e-11, atol=1e-13, method="DOP853", max_step=0.002)
    pos, force = (_lines(a) for a in figs[29].get_axes())
    assert np.array_equal(pos["arm1"].get_xdata(), t)
    for name, row in (("arm1", 0), ("arm2", 1), ("object (MC)", 4)):
        assert np.abs(pos[name].get_ydata() - ref.y[row]).max() < 1e-8, name
    F1 = CP * (ref.y[0] - ref.y[4] + 0.05)
    assert np.abs(force["F_c at arm1"].get_ydata() - F1).max() < 1e-4
    # the trajectories themselves, not deviations: the positions are where the nodes are
    assert pos["arm2"].get_ydata().min() > 0.23 and "arm2 (nominal)" in pos


def test_files_are_written_and_other_shapes_refused(book, tmp_path):
    system, nom, _ = book
    paths = write_book_figures(system, nom, tmp_path)
    assert [p.name for p in paths] == [f"fig{k}.png" for k in range(27, 32)]
    assert all(p.stat().st_size > 10_000 for p in paths)
    data = spec_data("book_linear")
    data.update(dt=0.01, phases=data["phases"][:1])
    spec = parse(data, base_dir=MODELS)
    with pytest.raises(ModelError, match="needs a gripping phase and a motion phase"):
        check_shape(system_of(spec), solve(spec))


@pytest.mark.heavy
def test_cli_plot_book_refuses_another_shape_with_exit_2(tmp_path):
    import subprocess
    import sys

    import yaml

    data = spec_data("book_linear")
    data.update(dt=0.01, phases=data["phases"][:1])
    for c in data["contacts"]:
        c["arm"]["urdf"] = str(MODELS / c["arm"]["urdf"])
    (tmp_path / "grip.yaml").write_text(yaml.safe_dump(data))

    def run(*a):
        return subprocess.run([sys.executable, "-m", "ocp", *map(str, a)], capture_output=True, text=True, check=False)

    assert run("solve", tmp_path / "grip.yaml", "--out", tmp_path / "g", "--no-plots").returncode == 0
    before = sorted(p.name for p in (tmp_path / "g").iterdir())
    r = run("plot", tmp_path / "g", "--book")
    assert r.returncode == 2 and "--book" in r.stderr and "needs a gripping phase and a motion phase" in r.stderr
    assert sorted(p.name for p in (tmp_path / "g").iterdir()) == before  # nothing written

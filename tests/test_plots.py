"""Tests of ocp.plots: files, axes layout, plotted data, phase marks, no global state."""
from __future__ import annotations

import numpy as np
import pytest

from ocp.nominal import COORDS, Meta, Nominal, Phase, read, write
from test_nominal import PHASES, book_nominal

matplotlib = pytest.importorskip("matplotlib")
from ocp import plots  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


def rigid_carry(space: str, arms=("arm1", "arm2"), joints: int = 2, n: int = 601) -> Nominal:
    """A rigid translation/rotation z(t) = sin-ramp of every node, with made-up forces."""
    t = np.linspace(0.0, 3.0, n)
    w = 0.5 * np.pi
    path = [0.1 * np.sin(w * t), 0.1 * w * np.cos(w * t), -0.1 * w**2 * np.sin(w * t)]
    nodes = (*arms, "object")
    cols, units = {}, {}
    for i, node in enumerate(nodes):
        for c in COORDS[space]:
            rot = c.startswith("r")
            for k, kind in enumerate(("Y", "dY", "ddY")):
                cols[f"{kind}.{node}.{c}"] = path[k] + (0.1 * i if k == 0 else 0.0)
                units[f"{kind}.{node}.{c}"] = (("rad", "rad/s", "rad/s^2") if rot
                                               else ("m", "m/s", "m/s^2"))[k]
    for j, arm in enumerate(arms):
        for c in COORDS[space]:
            cols[f"F.{arm}.{c}"] = (j + 1) * np.cos(t)
            units[f"F.{arm}.{c}"] = "N*m" if c.startswith("r") else "N"
        for q in range(joints):
            for k, kind in enumerate(("q", "dq", "ddq")):
                cols[f"{kind}.{arm}.j{q}"] = path[k]
                units[f"{kind}.{arm}.j{q}"] = ("rad", "rad/s", "rad/s^2")[k]
            cols[f"tau.{arm}.j{q}"], units[f"tau.{arm}.j{q}"] = np.sin(t + q), "N*m"
    return Nominal(t=t, columns=cols, units=units, phases=(Phase("grip", 0, 1), Phase("move", 1, 3)),
                   space=space, nodes=nodes, contacts=tuple(arms),
                   meta=Meta(method="collocation", status="solved", spec_name=f"{space}_demo"))


def visible_axes(fig):
    return [a for a in fig.axes if a.get_visible()]


@pytest.fixture(scope="module")
def book():
    return book_nominal()


def test_write_figures_from_saved_files(book, tmp_path):
    write(book, tmp_path / "run")
    paths = plots.write_figures(read(tmp_path / "run"), tmp_path / "run")
    assert [p.name for p in paths] == ["nodes.png", "forces.png", "joints.png", "torques.png"]
    for p in paths:
        assert p.read_bytes()[:8] == PNG and p.stat().st_size > 10_000
    assert not list((tmp_path / "run").glob(".*.tmp"))       # no temporary files left


def test_figures_without_joint_columns(book, tmp_path):
    kinematic = Nominal(t=book.t, columns={n: book[n] for n in book.columns
                                           if n.split(".")[0] in ("Y", "dY", "ddY", "F")},
                        units={n: u for n, u in book.units.items()
                               if n.split(".")[0] in ("Y", "dY", "ddY", "F")},
                        phases=PHASES, space="line", nodes=book.nodes, contacts=book.contacts,
                        meta=book.meta)
    assert [p.name for p in plots.write_figures(kinematic, tmp_path)] == ["nodes.png", "forces.png"]
    with pytest.raises(ValueError, match="no 'tau.' columns"):
        plots.plot_torques(kinematic)


@pytest.mark.parametrize("space, n_axes", [("line", 1), ("planar", 3), ("spatial", 6)])
def test_one_subplot_per_coordinate(space, n_axes):
    nom = rigid_carry(space)
    for fn in (plots.plot_nodes, plots.plot_forces):
        fig = fn(nom)
        assert len(visible_axes(fig)) == n_axes
        assert all(len(a.get_lines()) >= 3 for a in visible_axes(fig))  # series + boundary


def test_plotted_data_labels_and_phases(book):
    fig = plots.plot_nodes(book)
    (ax,) = fig.axes
    data = {ln.get_label(): ln for ln in ax.get_lines() if not ln.get_label().startswith("_")}
    assert set(data) == {"arm1", "arm2", "object (MC)"}
    x, y = data["object (MC)"].get_xdata(), data["object (MC)"].get_ydata()
    idx = np.searchsorted(book.t, x)   # decimated to the pixel columns: samples of the column
    np.testing.assert_array_equal(book.t[idx], x)
    np.testing.assert_array_equal(book["Y.object.z"][idx], y)
    assert y.max() == book["Y.object.z"].max() and y.min() == book["Y.object.z"].min()
    assert ax.get_ylabel() == "position z (m)" and ax.get_xlabel() == "t (s)"
    assert {t.get_text() for t in ax.texts} == {"gripping", "lifting", "motion"}
    vlines = sorted(ln.get_xdata()[0] for ln in ax.get_lines() if ln.get_label().startswith("_")
                    and ln.get_linestyle() == "--")
    assert vlines == [1.0, 2.0]
    assert ax.get_legend() is not None and "book" in fig.get_suptitle()
    assert plots.plot_forces(book).axes[0].get_ylabel() == "force F_z (N)"


def test_joints_and_torques_per_arm():
    nom = rigid_carry("planar", arms=("left", "right", "third"), joints=2)
    fig = plots.plot_joints(nom)
    assert [a.get_ylabel() for a in fig.axes] == ["left: q (rad)", "right: q (rad)",
                                                  "third: q (rad)"]
    assert [len(a.get_legend().get_texts()) for a in fig.axes] == [2, 2, 2]
    assert plots.plot_torques(nom).axes[0].get_ylabel() == "left: τ (N·m)"
    five = plots.plot_joints(rigid_carry("line", arms=tuple(f"a{i}" for i in range(5))))
    assert len(five.axes) == 5                                        # 3 x 2 grid, one removed
    assert sum(a.get_xlabel() == "t (s)" for a in five.axes) == 2     # bottom of each column


def test_caller_axes_are_used(book):
    from matplotlib.figure import Figure
    fig = Figure()
    axes = fig.subplots(1, 2)
    assert plots.plot_forces(book, ax=axes[1]) is fig
    assert len(axes[1].get_lines()) >= 2 and not axes[0].get_lines()
    with pytest.raises(ValueError, match="expected at least 3 axes"):
        plots.plot_nodes(rigid_carry("planar"), ax=axes)


def test_overlay_difference_panel(book, tmp_path):
    b = book_nominal(method="collocation", perturb={"Y.object.z": lambda t: 1e-4 * np.sin(t)})
    fig = plots.plot_overlay(book, b, "Y.")
    top, bottom = fig.axes
    diffs = [ln.get_ydata() for ln in bottom.get_lines() if not ln.get_label().startswith("_")
             or ln.get_linestyle() == "-"]
    assert any(np.allclose(ln.get_ydata(), 1e-4 * np.sin(ln.get_xdata()), rtol=0, atol=1e-15)
               for ln in bottom.get_lines() if len(ln.get_ydata()) > 2) and diffs
    assert "collocation − book" in bottom.get_ylabel()
    assert len(visible_axes(plots.plot_overlay(rigid_carry("planar"), rigid_carry("planar"),
                                               "F."))) == 6
    coarse = book_nominal(n=401)
    paths = plots.write_comparison_figures(book, coarse, tmp_path)
    assert [p.name for p in paths] == ["overlay_nodes.png", "overlay_forces.png",
                                       "overlay_joints.png", "overlay_torques.png"]
    assert all(p.read_bytes()[:8] == PNG for p in paths)
    with pytest.raises(ValueError, match="no common 'Fe.' columns"):
        plots.plot_overlay(book, coarse, "Fe.")


def test_no_global_matplotlib_state(book, tmp_path):
    import sys
    before = dict(matplotlib.rcParams)
    had_pyplot = "matplotlib.pyplot" in sys.modules
    plots.write_figures(book, tmp_path)
    plots.write_comparison_figures(book, book, tmp_path)
    assert dict(matplotlib.rcParams) == before
    assert had_pyplot or "matplotlib.pyplot" not in sys.modules


def test_roundoff_difference_panel_says_so_instead_of_a_barcode(book):
    """A difference of a few ulps is written as such; a real one (1e-9 m) is still drawn."""
    y = book["Y.object.z"]
    ulps = np.spacing(np.abs(y).max()) * np.where(np.arange(y.size) % 2, 3.0, -2.0)  # alternating
    tiny = book_nominal(method="collocation", perturb={"Y.object.z": lambda t: ulps})
    fig = plots.plot_overlay(book, tiny, "Y.")
    bottom = fig.axes[1]
    texts = [t.get_text() for t in bottom.texts]
    worst = float(np.abs(tiny["Y.object.z"] - y).max())
    assert worst > 0 and texts == [f"difference at round-off, max {worst:.1g} m"]
    assert not [ln for ln in bottom.get_lines() if len(ln.get_ydata()) > 2]  # no barcode
    real = book_nominal(method="collocation", perturb={"Y.object.z": lambda t: 1e-9 * np.sin(t)})
    bottom = plots.plot_overlay(book, real, "Y.").axes[1]
    assert not bottom.texts
    assert any(np.allclose(ln.get_ydata(), 1e-9 * np.sin(ln.get_xdata()), rtol=0, atol=1e-15)
               for ln in bottom.get_lines() if len(ln.get_ydata()) > 2)
    same = plots.plot_overlay(book, book, "F.").axes[1]
    assert [t.get_text() for t in same.texts] == ["no difference (identical)"]


def test_simulation_figure_is_titled_by_what_was_simulated(book):
    """A stand-in simulation equal to the nominal: zero deviation, the title says the mode."""
    from types import SimpleNamespace

    q = {arm: np.column_stack([book[c] for c in book.names(f"q.{arm}.")]) for arm in book.contacts}
    Y = {node: book.block("Y", node) for node in book.nodes}
    sim = SimpleNamespace(t=book.t, q=q, Y=Y, stabilized=True)
    fig = plots.plot_simulation(book, sim, what="joint PD, kp = 2000, kd = 100, nominal torques")
    assert " ".join(fig._suptitle.get_text().split()) == (
        "Forward simulation (joint PD, kp = 2000, kd = 100, nominal torques): deviation from the book nominal")
    assert all(np.all(ln.get_ydata() == 0) for ax in fig.axes for ln in ax.get_lines()
               if len(ln.get_ydata()) == book.t.size)

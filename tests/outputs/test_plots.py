"""Tests of ocp.outputs.plots: files, axes layout, plotted data, phase marks, no global state."""
from __future__ import annotations

import numpy as np
import pytest

from ocp.results.nominal import COORDS, Meta, Nominal, Phase, read, write
from test_nominal import PHASES, book_nominal

matplotlib = pytest.importorskip("matplotlib")
from ocp.outputs import plots, simulation_figure  # noqa: E402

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
    fig = simulation_figure.plot_simulation(book, sim, what="joint PD, kp = 2000, kd = 100, nominal torques")
    assert " ".join(fig._suptitle.get_text().split()) == (
        "Forward simulation (joint PD, kp = 2000, kd = 100, nominal torques): deviation from the book nominal")
    assert all(np.all(ln.get_ydata() == 0) for ax in fig.axes for ln in ax.get_lines()
               if len(ln.get_ydata()) == book.t.size)


# ---------------------------------------------------------------- issue 23: figures a reader trusts
UNIT_LABEL = __import__("re").compile(r"^(?P<what>.+) \((?P<unit>[^()]+)\)$")
READABLE = {"m", "rad", "m/s", "rad/s", "m/s²", "rad/s²", "N", "N·m", "s"}


def with_prismatic(nom: Nominal) -> Nominal:
    """``nom`` with every arm's first joint prismatic (m, m/s, m/s², N): arms mix two units."""
    units = dict(nom.units)
    for arm in nom.contacts:
        for kind, unit in (("q", "m"), ("dq", "m/s"), ("ddq", "m/s^2"), ("tau", "N")):
            units[f"{kind}.{arm}.j0"] = unit
    return Nominal(t=nom.t, columns={n: nom[n] for n in nom.columns}, units=units, phases=nom.phases,
                   space=nom.space, nodes=nom.nodes, contacts=nom.contacts, meta=nom.meta)


def axis_unit(ax) -> str:
    m = UNIT_LABEL.match(ax.get_ylabel().replace("\n", " "))
    assert m, f"no unit in the y label {ax.get_ylabel()!r}"
    return m["unit"]


def assert_legends_outside(fig):
    """Every legend's box lies right of its axes' box (none covers data) and inside the figure."""
    renderer = fig.canvas.get_renderer() if hasattr(fig.canvas, "get_renderer") else None
    if renderer is None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        renderer = FigureCanvasAgg(fig).get_renderer()
    legends = [a.get_legend() for a in fig.axes if a.get_legend() is not None]
    assert legends, "no legend"
    for a in fig.axes:
        leg = a.get_legend()
        if leg is None:
            continue
        box, frame = leg.get_window_extent(renderer), a.get_window_extent(renderer)
        assert box.x0 >= frame.x1, (a.get_ylabel(), box, frame)
        assert box.x1 <= fig.bbox.x1 + 0.5, (a.get_ylabel(), box.x1, fig.bbox.x1)


@pytest.mark.parametrize("space", ["line", "planar", "spatial"])
def test_every_axis_has_one_unit_and_the_legends_are_outside(space):
    nom = with_prismatic(rigid_carry(space, n=301))
    for fn in (plots.plot_nodes, plots.plot_forces, plots.plot_joints, plots.plot_torques):
        fig = fn(nom)
        for ax in visible_axes(fig):
            unit = axis_unit(ax)
            assert unit in READABLE, (fn.__name__, ax.get_ylabel())
            # the units of the columns drawn on the axes: one, the label's
            drawn = {ln.get_label() for ln in ax.get_lines() if not ln.get_label().startswith("_")}
            kind = {"plot_nodes": "Y", "plot_forces": "F", "plot_joints": "q", "plot_torques": "tau"}[fn.__name__]
            cols = [n for n in nom.names(kind + ".") if n.split(".", 2)[2] in drawn
                    and (kind not in ("q", "tau") or ax.get_ylabel().startswith(n.split(".")[1] + ":"))]
            if kind in ("q", "tau"):
                assert cols and {plots.pretty_unit(nom.units[c]) for c in cols} == {unit}, (ax.get_ylabel(), cols)
        assert {ax.get_xlabel() for ax in visible_axes(fig)} <= {"t (s)", ""}
        assert any(ax.get_xlabel() == "t (s)" for ax in visible_axes(fig))
        assert_legends_outside(fig)
    joints = plots.plot_joints(nom)
    assert {a.get_ylabel() for a in joints.axes} == {"arm1: q (m)", "arm1: q (rad)", "arm2: q (m)",
                                                     "arm2: q (rad)"}  # split by unit
    forces = [a.get_ylabel() for a in plots.plot_forces(nom).axes]
    assert all(u.endswith("(N)") for u in forces if "force" in u) and all(
        u.endswith("(N·m)") for u in forces if "moment" in u)


def test_decimate_keeps_the_extremes_of_every_pixel_column():
    from ocp.outputs.plot_layout import decimate

    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 2.0, 20_001)
    y = np.sin(7 * t) + rng.normal(scale=0.3, size=t.size)
    y[12_345] = 9.0                                      # a one-sample spike
    width = 300
    t2, y2 = decimate(t, y, width)
    assert t2.size <= 2 * width + 2 and np.all(np.diff(t2) > 0)
    assert t2[0] == t[0] and t2[-1] == t[-1] and 9.0 in y2
    col, col2 = (np.minimum((x / 2.0 * width).astype(int), width - 1) for x in (t, t2))
    for c in range(width):
        assert y2[col2 == c].max() == y[col == c].max() and y2[col2 == c].min() == y[col == c].min()
    np.testing.assert_array_equal(np.interp(t2, t, y), y2)   # kept samples, not new values
    short_t, short_y = decimate(t[:900], y[:900], width)
    assert short_t.size == 900                               # few samples: drawn as given


def test_simulation_figure_splits_units_draws_the_tolerance_and_fits_its_title(book):
    from types import SimpleNamespace

    nom = with_prismatic(rigid_carry("planar", n=301))
    q = {arm: np.column_stack([nom[c] for c in nom.names(f"q.{arm}.")]) for arm in nom.contacts}
    q["arm1"][:, 1] += 3e-9 * np.sin(nom.t)              # too small to see against ± 2e-3
    q["arm2"][:, 0] += 5e-4 * np.sin(nom.t)
    Y = {node: nom.block("Y", node) for node in nom.nodes}
    sim = SimpleNamespace(t=nom.t, q=q, Y=Y, stabilized=True)
    what = "joint PD, kp = 2000, kd = 100, torques joined linearly through 5 points per phase"
    fig = simulation_figure.plot_simulation(nom, sim, what=what, tolerance=2e-3)
    labels = [a.get_ylabel() for a in fig.axes]
    assert labels == ["arm1: q − q_nom (m)", "arm1: q − q_nom (rad)", "arm2: q − q_nom (m)",
                      "arm2: q − q_nom (rad)", "object: Y − Y_nom (m)", "object: Y − Y_nom (rad)"]
    for ax in fig.axes:
        unit = axis_unit(ax)
        tol = sorted(ln.get_ydata()[0] for ln in ax.get_lines() if ln.get_linestyle() == ":")
        assert tol == [-2e-3, 2e-3]
        texts = [t.get_text() for t in ax.get_legend().get_texts()]
        assert f"± tolerance 0.002 {unit}" in texts
    assert "j1: max 3e-9 rad, thinner than a line" in [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    assert fig.axes[-1].get_xlabel() == "t (s)"
    assert_legends_outside(fig)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    box = fig._suptitle.get_window_extent(FigureCanvasAgg(fig).get_renderer())
    assert fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1 and box.y1 <= fig.bbox.y1  # not cut
    assert "5 points per phase" in fig._suptitle.get_text()
    bare = simulation_figure.plot_simulation(nom, sim, tolerance=None)
    assert not [ln for ax in bare.axes for ln in ax.get_lines() if ln.get_linestyle() == ":"]


def test_fixed_layout_no_constrained_layout(book):
    for fig in (plots.plot_nodes(book), plots.plot_torques(book), plots.plot_overlay(book, book, "F.")):
        assert fig.get_layout_engine() is None
        assert_legends_outside(fig)

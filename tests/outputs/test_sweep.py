"""Parameter sweeps (ocp.outputs.sweep): paths, plans, the engines, the table and a rerun.

The references are independent of the sweep: a single solve of each variant, the closed form
of the book example (tests/closed_forms.py), the Latin-hypercube strata, hand-made paths.
"""
from __future__ import annotations

import json
import math
import os
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from closed_forms import G, book_follower_force, book_object
from conftest import MODELS
from ocp.results import runfolder
from ocp.cli import main
from ocp.errors import SpecError
from ocp.results.nominal import read
from ocp.pipeline import solve
from ocp.spec import parse
from ocp.cli.plan import plan
from ocp.outputs.sweep import parse_sample, parse_set, sweep
from ocp.outputs.sweep.paths import get_leaf, parse_path, set_leaf, without_leaves
from ocp.spec.variants import points, structure_hash
from ocp.outputs.sweep.progress import Progress
from ocp.outputs.sweep.table import JOURNAL, PARQUET, read_journal, read_table, write_table
from ocp.core.yamlio import load_file

# several seconds a test (or a module fixture that is): `make test-fast` leaves them out
pytestmark = pytest.mark.heavy

MERIT = ("status", "max_F.arm1", "max_F.arm2", "max_tau.arm1.slide", "max_tau.arm2.slide",
         "tau_ratio.arm1.slide", "min_squeeze", "max_deviation", "residual", "spec_hash", "key")


def spec_data(name: str) -> dict:
    """The spec file's data as the CLI reads it (YAML 1.2 numbers: 10.0e3 is a number)."""
    return load_file(MODELS / f"{name}.yaml")


def _book_plan(masses, method="book", data=None):
    data = spec_data("book_linear") if data is None else data
    spec = parse(data, MODELS, str(MODELS / "book_linear.yaml"))
    axes = [parse_set("object.mass=" + ",".join(repr(m) for m in masses))]
    return spec, plan(spec, data, axes, method)


# ---------------------------------------------------------------------------------- paths

def test_paths_address_numeric_leaves():
    data = spec_data("book_linear")
    assert parse_path("elastic.connections[1].stiffness") == ("elastic", "connections", 1, "stiffness")
    assert get_leaf(data, "object.mass") == 25.0
    assert get_leaf(data, "elastic.connections[1].stiffness") == 10e3
    assert get_leaf(data, "phases[2].trajectory.z.amplitude") == 0.02
    assert get_leaf(data, "object.pose[0]") == 0.2
    out = set_leaf(data, "elastic.connections[0].damping", 750.0)
    assert out["elastic"]["connections"][0]["damping"] == 750.0
    assert data["elastic"]["connections"][0]["damping"] == 500.0  # the input is untouched
    marked = without_leaves(data, ["object.mass"])
    assert marked["object"]["mass"] == "<swept>" and marked["dt"] == data["dt"]


@pytest.mark.parametrize("path, match", [
    ("object.mas", r"object\.mas: object\.mas is not in the spec \(keys here: mass, name, pose\)"),
    ("elastic.connections[5].stiffness", r"has 2 entries, so \[5\] names nothing"),
    ("object.name", r"object\.name: expected a numeric leaf of the spec, got str"),
    ("object", r"expected a numeric leaf"),
    ("object..mass", r"expected keys joined by dots"),
    ("[0].mass", r"expected keys joined by dots"),
    ("phases.z", r"phases is not a mapping"),
])
def test_paths_name_the_bad_path(path, match):
    with pytest.raises(SpecError, match=match):
        get_leaf(spec_data("book_linear"), path)


# ----------------------------------------------------------------------------------- plans

def test_grids_lists_and_their_product():
    assert parse_set("object.mass=20:40:5").values == (20.0, 25.0, 30.0, 35.0, 40.0)
    assert parse_set("a.b=1e3, 2e3,5").values == (1e3, 2e3, 5.0)
    pts = points([parse_set("a=1,2"), parse_set("b=10:30:3")])
    assert pts == [(1, 10), (1, 20), (1, 30), (2, 10), (2, 20), (2, 30)]  # the first varies slowest


@pytest.mark.parametrize("text, box, match", [
    ("object.mass", False, r"--set: expected PATH=VALUES"),
    ("object.mass=20:40", False, r"--set object.mass: expected a:b:n or a list"),
    ("object.mass=20:40:1", False, r"expected n >= 2"),
    ("object.mass=20:40:x", False, r"expected a whole count"),
    ("object.mass=a,b", False, r"expected a number, got 'a'"),
    ("object.mass=nan", False, r"expected a finite number"),
    ("object.mass=20:40:3", True, r"expected a box LOW:HIGH"),
    ("object.mass=40:20", True, r"expected LOW < HIGH"),
])
def test_bad_sets_are_named(text, box, match):
    with pytest.raises(SpecError, match=match):
        parse_set(text, box=box)


def test_latin_hypercube_fills_every_stratum_and_repeats_with_its_seed():
    axes = [parse_set("a=0:10", box=True), parse_set("b=-1:1", box=True)]
    n = 16
    pts = np.array(points(axes, parse_sample(f"latin:{n}"), seed=3))
    for k, (lo, hi) in enumerate([(0, 10), (-1, 1)]):
        strata = np.floor((pts[:, k] - lo) / (hi - lo) * n).astype(int)
        assert sorted(strata) == list(range(n))  # one point in each of the n equal slices
    assert np.array_equal(pts, np.array(points(axes, ("latin", n), seed=3)))
    assert not np.array_equal(pts, np.array(points(axes, ("latin", n), seed=4)))
    rnd = np.array(points(axes, ("random", 50), seed=1))
    assert rnd.shape == (50, 2) and rnd[:, 0].min() >= 0 and rnd[:, 0].max() <= 10
    with pytest.raises(SpecError, match=r"--sample: expected latin:N or random:N"):
        parse_sample("sobol:8")
    with pytest.raises(SpecError, match=r"positive whole number"):
        parse_sample("latin:0")


def test_every_variant_is_validated_when_it_is_made():
    data = spec_data("book_linear")
    spec = parse(data, MODELS)
    bad = plan(spec, data, [parse_set("object.mass=25,-5")], "book")  # nothing built, nothing refused yet
    assert len(bad) == 2 and bad[0].error == ""
    assert bad[1].error.startswith("object.mass: ") and bad[1].spec_hash == "" and bad[1].params == {"object.mass": -5.0}
    with pytest.raises(SpecError, match=r"--set object\.mass: given twice"):
        plan(spec, data, [parse_set("object.mass=25"), parse_set("object.mass=30")], "book")
    _, vs = _book_plan([20.0, 30.0])
    assert [v.params for v in vs] == [{"object.mass": 20.0}, {"object.mass": 30.0}]
    assert vs[0].spec_hash == parse(set_leaf(data, "object.mass", 20.0), MODELS).hash
    assert len({v.key for v in vs}) == 2
    assert structure_hash(vs[0].data, ["object.mass"]) == structure_hash(vs[1].data, ["object.mass"])
    assert structure_hash(vs[0].data, []) != structure_hash(vs[1].data, [])


def test_progress_counts_rate_and_time_left():
    now = [0.0]
    lines = []
    p = Progress(4, lines.append, clock=lambda: now[0])
    now[0] = 2.0
    p.finished(True)
    now[0] = 4.0
    p.finished(False)
    assert p.done == 1 and p.failed == 1 and p.remaining == 2
    assert lines[-1] == "sweep: 1 done, 1 failed, 2 remaining of 4; 0.50 variants/s, ~4 s left"


# ------------------------------------------------------------------------- whole sweeps

def test_mass_sweep_reproduces_single_solves_and_the_closed_form(tmp_path):
    masses = [20.0, 30.0, 40.0]
    spec, vs = _book_plan(masses)
    res = sweep(vs, tmp_path / "sw", workers=2, keep_nominals=True)
    assert (res.run, res.skipped, res.solved, res.failed) == (3, 0, 3, 0)
    rows = read_table(tmp_path / "sw")
    assert [float(r["object.mass"]) for r in rows] == masses
    runfolder.verify(tmp_path / "sw", "sweep.json")
    for v, row in zip(vs, rows):
        single = solve(parse(v.data, MODELS), method="book")
        kept = read(tmp_path / "sw" / "nominals" / v.key)
        assert kept.names() == single.names()
        for name in single.names():
            np.testing.assert_allclose(kept[name], single[name], rtol=1e-12, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(float(row["max_F.arm1"]), np.abs(single["F.arm1.z"]).max(), rtol=1e-12)
        np.testing.assert_allclose(float(row["max_tau.arm1.slide"]),
                                   np.abs(single["tau.arm1.slide"]).max(), rtol=1e-12)
        assert float(row["tau_ratio.arm1.slide"]) == pytest.approx(float(row["max_tau.arm1.slide"]) / 2000.0)
        # F_c1 = m (Ÿ2 + g) − F_c2 (the book example's closed form), its peak over the grid
        t = single.t
        f1 = v.params["object.mass"] * (book_object(t)[2] + G) - book_follower_force(t)
        np.testing.assert_allclose(float(row["max_F.arm1"]), np.abs(f1).max(), rtol=1e-9)
        # the follower pushes down on the object from above: squeeze = −F_c2, least at t = 0 (40 N)
        assert float(row["min_squeeze"]) == pytest.approx(np.min(-book_follower_force(t)), rel=1e-12)
    peaks = np.array([float(r["max_F.arm1"]) for r in rows])
    assert np.all(np.diff(peaks) > 0.9 * G * np.diff(masses))  # grows with m at about m·(Ÿ2 + g)
    env = np.load(tmp_path / "sw" / "envelope.npz")
    names = list(env["names"])
    k = names.index("tau.arm1.slide")
    ends = [read(tmp_path / "sw" / "nominals" / v.key)["tau.arm1.slide"] for v in vs]
    np.testing.assert_array_equal(env["high"][k], np.max(ends, axis=0))
    np.testing.assert_array_equal(env["low"][k], np.min(ends, axis=0))
    assert (tmp_path / "sw" / "merit_object.mass.png").is_file() and (tmp_path / "sw" / "envelope.png").is_file()


def _coarse_collocation():
    data = spec_data("book_linear")
    data["dt"] = 0.01
    data["collocation"] = {"intervals": 400}
    return data


def test_a_failed_variant_is_a_row_and_a_rerun_skips_done_work(tmp_path):
    # 3 mesh intervals over 4 s on the damped example (its nodes' positions are the polynomials' values,
    # whose rates break Newton's law between the collocation points): the variant is refused
    data = _coarse_collocation()
    data["damping"] = True
    spec = parse(data, MODELS)
    vs = plan(spec, data, [parse_set("collocation.intervals=3,1600")], "collocation")
    lines = []
    res = sweep(vs, tmp_path / "sw", method="collocation", workers=2, report=lines.append)
    assert (res.solved, res.failed) == (1, 1)
    rows = {int(r["collocation.intervals"]): r for r in read_table(tmp_path / "sw")}
    assert rows[3]["status"] == "inaccurate" and "the fixed mesh is too coarse" in rows[3]["message"]
    assert rows[1600]["status"] == "solved" and rows[1600]["message"] == ""
    assert lines[-1].startswith("sweep: 1 done, 1 failed, 0 remaining of 2")
    # a rerun with one more variant runs only that one, and says so
    more = plan(spec, data, [parse_set("collocation.intervals=3,1600,2000")], "collocation")
    lines.clear()
    res2 = sweep(more, tmp_path / "sw", method="collocation", workers=1, report=lines.append)
    assert (res2.run, res2.skipped, res2.solved, res2.failed) == (1, 2, 2, 1)
    assert f"sweep: 2 of 3 variants already done in {tmp_path / 'sw'} (by hash), skipped" in lines
    journal = (tmp_path / "sw" / JOURNAL).read_text().splitlines()
    assert len(journal) == 3 and len(read_journal(tmp_path / "sw")) == 3
    assert json.loads((tmp_path / "sw" / "sweep.json").read_text())["skipped"] == 2
    table = _parquet_holds_the_csv(tmp_path / "sw")
    failed = table.column("status").to_pylist().index("inaccurate")
    assert math.isnan(table.column("residual")[failed].as_py())
    assert math.isnan(table.column("max_F.arm1")[failed].as_py()) and table.column("iterations")[failed].as_py() is None
    assert PARQUET in json.loads((tmp_path / "sw" / "sweep.json").read_text())["files"]


# ------------------------------------------------------------------------------- Parquet

def _pyarrow():
    """pyarrow (the test extra installs it; on CI its absence fails, elsewhere it skips)."""
    if os.environ.get("CI"):
        import pyarrow.parquet  # noqa: F401
    pytest.importorskip("pyarrow.parquet")
    import pyarrow as pa
    import pyarrow.parquet as pq

    return pa, pq


def _parquet_holds_the_csv(folder):
    """sweep.parquet cell by cell against sweep.csv (read by the Parquet column's type); the table."""
    pa, pq = _pyarrow()
    table = pq.read_table(folder / PARQUET)
    rows = read_table(folder)
    assert table.column_names == list(rows[0]) and table.num_rows == len(rows)
    for name in table.column_names:
        kind = table.schema.field(name).type
        for row, got in zip(rows, table.column(name).to_pylist()):
            cell = row[name]
            if pa.types.is_floating(kind):
                assert math.isnan(got) if cell in ("", "nan") else got == float(cell), (name, cell, got)
            elif pa.types.is_integer(kind):
                assert got == (None if cell == "" else int(cell)), (name, cell, got)
            elif pa.types.is_boolean(kind):
                assert got == {"": None, "True": True, "False": False}[cell], (name, cell, got)
            else:
                assert pa.types.is_string(kind) and (got or "") == cell, (name, cell, got)  # CSV: "" = none
    types = {f.name: str(f.type) for f in table.schema}
    assert {k: types[k] for k in ("index", "key", "status", "message", "time", "cpu", "residual", "worker")} == {
        "index": "int64", "key": "string", "status": "string", "message": "string", "time": "double",
        "cpu": "double", "residual": "double", "worker": "int64"}
    return table


def test_parquet_types_and_missing_values(tmp_path):
    rows = [
        {"index": 0, "object.mass": 20.0, "key": "a", "status": "solved", "message": "", "iterations": 1,
         "time": 0.5, "warm": False, "reused": True, "worker": 11, "max_F.arm1": 321.25, "tau_ratio.arm1.slide": None},
        {"index": 1, "object.mass": 30.0, "key": "b", "status": "failed", "message": "violates Newton's law",
         "time": 0.25, "warm": True, "worker": 12},
    ]
    write_table(tmp_path, rows, ["object.mass"])
    table = _parquet_holds_the_csv(tmp_path)
    col = {n: table.column(n).to_pylist() for n in table.column_names}
    assert col["object.mass"] == [20.0, 30.0] and col["iterations"] == [1, None]
    assert col["warm"] == [False, True] and col["reused"] == [True, None]
    assert col["max_F.arm1"][0] == 321.25 and math.isnan(col["max_F.arm1"][1])  # a failed row: NaN
    assert all(math.isnan(x) for x in col["tau_ratio.arm1.slide"])  # no finite limit, and failed
    assert str(table.schema.field("iterations").type) == "int64" and str(table.schema.field("warm").type) == "bool"


def test_a_torn_journal_line_is_ignored(tmp_path):
    (tmp_path / JOURNAL).write_text('{"key": "a", "status": "solved"}\n{"key": "b", "sta')
    assert list(read_journal(tmp_path)) == ["a"]


def test_a_folder_of_other_files_is_refused(tmp_path):
    (tmp_path / "sw").mkdir()
    (tmp_path / "sw" / "notes.txt").write_text("mine")
    spec, vs = _book_plan([25.0])
    with pytest.raises(runfolder.RunFolderError, match="not a sweep"):
        sweep(vs, tmp_path / "sw", workers=1)


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_dask_local_cluster_gives_the_process_pool_table(tmp_path):
    pytest.importorskip("distributed")
    spec, vs = _book_plan([20.0, 35.0])
    sweep(vs, tmp_path / "pool", workers=2)
    with ThreadPoolExecutor(1) as runner:  # bounded: a cluster that hangs fails the test
        res = runner.submit(sweep, vs, tmp_path / "dask", workers=2, dask_local=True).result(timeout=240)
    assert "Dask LocalCluster of 2 worker processes" in res.engine
    a, b = read_table(tmp_path / "pool"), read_table(tmp_path / "dask")
    assert [{k: r[k] for k in MERIT} for r in a] == [{k: r[k] for k in MERIT} for r in b]
    assert all(r["status"] == "solved" for r in b)
    pids = {int(r["worker"]) for r in b}
    assert os.getpid() not in pids  # worker processes, not threads of this one
    deadline = time.monotonic() + 30
    while not all(_gone(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert all(_gone(p) for p in pids)  # the cluster is shut down with the sweep


def test_a_running_scheduler_takes_the_variants(tmp_path):
    distributed = pytest.importorskip("distributed")
    spec, vs = _book_plan([20.0, 35.0])
    sweep(vs, tmp_path / "pool", workers=1)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=":0") as cluster:
        address = cluster.scheduler_address
        with ThreadPoolExecutor(1) as runner:
            res = runner.submit(sweep, vs, tmp_path / "tcp", scheduler=address).result(timeout=240)
    assert res.engine == f"the Dask scheduler {address} (1 worker now)"
    a, b = read_table(tmp_path / "pool"), read_table(tmp_path / "tcp")
    assert [{k: r[k] for k in MERIT} for r in a] == [{k: r[k] for k in MERIT} for r in b]


def test_a_second_sweep_into_a_busy_folder_is_refused(tmp_path):
    from ocp.outputs.sweep.run import _locked

    spec, vs = _book_plan([25.0])
    with _locked(tmp_path / "sw", "ocp sweep (the first)"):
        with pytest.raises(runfolder.BusyError, match=r"in use by another run: pid \d+ \(ocp sweep \(the first\)\)"):
            sweep(vs, tmp_path / "sw", workers=1)


def test_cli_sweep_and_its_errors(tmp_path, capsys):
    spec_file = str(MODELS / "book_linear.yaml")
    assert main(["sweep", spec_file, "--set", "object.mas=20:40:3", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["ocp: invalid spec: object.mas: object.mas is not in the spec (keys here: mass, name, pose)"]
    assert main(["sweep", spec_file, "--set", "object.mass=20,30", "--out", str(tmp_path / "y"),
                 "--workers", "1"]) == 0
    out = capsys.readouterr()
    assert "2 variants, 2 solved, 0 failed" in out.out
    assert out.err == ""  # progress goes to a terminal only (or with --verbose), never into a pipe
    assert not (tmp_path / "x").exists()


def test_cli_latin_sample_stays_in_its_box(tmp_path, capsys):
    assert main(["sweep", str(MODELS / "book_linear.yaml"), "--set", "object.mass=20:30",
                 "--set", "elastic.connections[0].stiffness=1.5e4:2.5e4", "--sample", "latin:3",
                 "--seed", "7", "--out", str(tmp_path / "s"), "--workers", "2"]) == 0
    rows = read_table(tmp_path / "s")
    masses = np.array([float(r["object.mass"]) for r in rows])
    assert len(rows) == 3 and np.all((20 <= masses) & (masses <= 30))
    assert sorted(np.floor((masses - 20) / 10 * 3).astype(int)) == [0, 1, 2]
    record = json.loads((tmp_path / "s" / "sweep.json").read_text())
    assert record["definition"] == {"set": ["object.mass=20:30", "elastic.connections[0].stiffness=1.5e4:2.5e4"],
                                    "sample": "latin:3", "seed": 7}
    assert main(["sweep", str(MODELS / "book_linear.yaml"), "--set", "object.mass=20:30:3",
                 "--sample", "latin:3", "--out", str(tmp_path / "t")]) == 2
    assert "--set object.mass: expected a box LOW:HIGH for a sample" in capsys.readouterr().err


def test_figures_draw_each_merit_and_the_envelope():
    from ocp.outputs.sweep.figures import plot_envelope, plot_merit
    from ocp.outputs.sweep.table import Envelope

    rows = [{"status": "solved", "object.mass": m, "max_F.arm1": 10.0 * m, "min_squeeze": 40.0}
            for m in (20.0, 30.0)] + [{"status": "failed", "object.mass": 40.0, "message": "x"}]
    fig = plot_merit(rows, "object.mass", ["object.mass"])
    shown = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_ylabel() for ax in shown] == ["max_F.arm1 (N)", "min_squeeze (N)"]
    assert list(shown[0].lines[0].get_ydata()) == [200.0, 300.0]  # the failed row is not drawn
    env = Envelope()
    t = np.linspace(0, 1, 5)
    env.add("a", t, {"tau.arm1.slide": np.sin(t)})
    env.add("b", t, {"tau.arm1.slide": np.cos(t)})
    assert not env.add("c", t[:3], {"tau.arm1.slide": t[:3]})  # another grid: refused, envelope off
    fig = plot_envelope(env)
    np.testing.assert_array_equal(fig.axes[0].lines[1].get_ydata(), np.maximum(np.sin(t), np.cos(t)))


def test_sweep_figures_label_units_keep_dots_and_name_the_min_max_lines():
    from ocp.core.yamlio import load_file
    from ocp.outputs.sweep.figures import plot_envelope, plot_merit, torque_units, unit_of
    from ocp.outputs.sweep.table import Envelope
    from ocp.pipeline import system_of
    from ocp.spec import load

    spec = load(MODELS / "planar_two_arm.yaml")
    swept = plan(spec, load_file(MODELS / "planar_two_arm.yaml"),
                 [parse_set("object.mass=20,30"), parse_set("elastic.connections[0].stiffness[2]=1,2")], "book")
    units = {**swept.units(), **torque_units(system_of(spec))}
    assert units["object.mass"] == "kg" and units["elastic.connections[0].stiffness[2]"] == "N*m/rad"
    assert units["tau.arm1.joint1"] == "N*m"                      # revolute: from the arm's URDF
    assert unit_of("max_tau.arm1.joint1", units) == "N*m" and unit_of("contacts[0].mass") == "kg"
    rows = [{"status": "solved", "object.mass": m, "max_F.arm1": 10.0 * m, "max_tau.arm1.slide": 2.0 * m,
             "tau_ratio.arm1.slide": 0.1} for m in (20.0, 30.0)]
    fig = plot_merit(rows, "object.mass", ["object.mass"], units={"tau.arm1.slide": "N"})
    shown = [ax for ax in fig.axes if ax.get_visible()]
    assert {ax.get_xlabel() for ax in shown} == {"object.mass (kg)"}
    assert [ax.get_ylabel() for ax in shown] == ["max_F.arm1 (N)", "max_tau.arm1.slide (N)", "tau_ratio.arm1.slide (1)"]
    assert [ax.get_title(loc="left") for ax in shown] == ["max_F.arm1", "max_tau.arm1.slide", "tau_ratio.arm1.slide"]
    env = Envelope()
    t = np.linspace(0, 1, 50)
    env.add("a", t, {"tau.arm1.slide": np.sin(t), "tau.arm1.turn": t})
    env.add("b", t, {"tau.arm1.slide": np.cos(t), "tau.arm1.turn": 2 * t})
    fig = plot_envelope(env, {"tau.arm1.slide": "N", "tau.arm1.turn": "N*m"})
    assert [ax.get_ylabel() for ax in fig.axes] == ["tau.arm1.slide (N)", "tau.arm1.turn (N·m)"]
    assert fig.axes[-1].get_xlabel() == "t (s)"
    texts = [x.get_text() for x in fig.axes[0].get_legend().get_texts()]
    assert texts == ["min–max over the sweep", "min over the sweep", "max over the sweep"]
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    r = FigureCanvasAgg(fig).get_renderer()
    assert fig.axes[0].get_legend().get_window_extent(r).x0 >= fig.axes[0].get_window_extent(r).x1
    assert plot_envelope(env).axes[0].get_ylabel() == "tau.arm1.slide (unit ?)"  # no guess when unknown


def test_pool_workers_get_one_blas_thread_each(monkeypatch):
    from ocp.outputs.sweep.engines import THREADS, executor

    for k in THREADS:
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "3")  # the user's own choice is kept
    with executor(workers=2) as (pool, _):
        seen = [pool.submit(os.getenv, k).result(timeout=120) for k in THREADS]
    assert seen == ["3", "1", "1"]
    assert "OPENBLAS_NUM_THREADS" not in os.environ and "MKL_NUM_THREADS" not in os.environ  # restored

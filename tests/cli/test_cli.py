"""The command line: files written, failures leave nothing that looks complete, exit codes."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest
import yaml

from closed_forms import MODELS, book_undamped


def ocp(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "ocp", *map(str, args)], capture_output=True, text=True, cwd=cwd)


def test_solve_book_writes_csv_npz_json_and_plots(tmp_path):
    out = tmp_path / "book"
    r = ocp("solve", MODELS / "book_linear.yaml", "--method", "book", "--out", out)
    assert r.returncode == 0, r.stderr
    for f in ("nominal.csv", "nominal.npz", "summary.json", "nodes.png", "forces.png"):
        assert (out / f).is_file(), f
    header = (out / "nominal.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t"
    for col in ("Y.arm1.z", "Y.object.z", "Y.arm2.z", "dY.arm1.z", "ddY.object.z", "F.arm1.z", "F.arm2.z"):
        assert col in header
    data = np.loadtxt(out / "nominal.csv", delimiter=",", skiprows=1)
    t = data[:, 0]
    Y1 = data[:, header.index("Y.arm1.z")]
    mask = (np.abs(t - 1) > 1e-9) & (np.abs(t - 2) > 1e-9)
    assert np.abs(Y1 - book_undamped(t)[0])[mask].max() < 1e-9  # the file holds the real numbers
    summary = json.loads((out / "summary.json").read_text())
    assert summary["method"] == "book" and summary["status"] == "solved"
    assert len(summary["spec_hash"]) == 64
    assert summary["residuals"]["equilibrium_relative"] < 1e-10
    assert "casadi" in summary["versions"]


def test_failed_solve_exits_nonzero_and_leaves_nothing_complete(tmp_path):
    data = yaml.safe_load((MODELS / "spatial_three_arm.yaml").read_text())
    # a follower moment of 10 kN·m on a 250 N·m/rad connection: no static equilibrium within |δ| < π
    data["phases"][0]["forces"]["arm2"]["rx"] = 1.0e4
    for c in data["contacts"]:  # written to tmp_path, where the URDFs are not
        c.pop("arm")
    spec = tmp_path / "bad.yaml"
    spec.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    out.mkdir()
    # a stale result of an earlier run (a run of this tool, holding only its own record) must not survive
    (out / "summary.json").write_text(json.dumps({"tool": "ocp-nominals", "format": 1, "manifest": {}}))
    r = ocp("solve", spec, "--out", out, "--no-joints")
    assert r.returncode == 1, (r.stdout, r.stderr)
    assert "failed" in r.stderr
    assert not (out / "summary.json").exists() and not (out / "nominal.csv").exists()
    failed = json.loads((out / "FAILED.json").read_text())
    assert failed["status"] in ("failed", "nan", "infeasible")
    # the failure names its spec and carries a copy of it
    assert failed["spec"]["name"] == data["name"] and len(failed["spec"]["hash"]) == 64
    assert (out / failed["spec"]["file"]).read_bytes() == spec.read_bytes()


def test_validate_and_schema(tmp_path):
    r = ocp("validate", MODELS / "planar_two_arm.yaml")
    assert r.returncode == 0 and "valid" in r.stdout
    data = yaml.safe_load((MODELS / "book_linear.yaml").read_text())
    data["phases"][1]["t_end"] = 0.5
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data))
    r = ocp("validate", bad)
    assert r.returncode == 2
    assert "phases[1].t_end" in r.stderr
    r = ocp("schema")
    schema = json.loads(r.stdout)
    assert {"space", "object", "contacts", "elastic", "phases"} <= set(schema["properties"])


def test_plot_redraws_from_saved_files(tmp_path):
    out = tmp_path / "p"
    assert ocp("solve", MODELS / "planar_two_arm.yaml", "--out", out, "--no-plots", "--no-joints").returncode == 0
    assert not (out / "nodes.png").exists()
    r = ocp("plot", out)
    assert r.returncode == 0, r.stderr
    assert (out / "nodes.png").is_file() and (out / "forces.png").is_file()


# ------------------------------------------------------------------ failures, options, help

def test_acceptable_and_nan_are_failures_that_replace_the_previous_run(monkeypatch, tmp_path, capsys):
    from ocp.cli import main
    from ocp.errors import SolveError
    from ocp.results.nominal import Status

    out = tmp_path / "out"
    assert main(["solve", str(MODELS / "book_linear.yaml"), "--out", str(out)]) == 0
    assert (out / "summary.json").is_file() and (out / "nodes.png").is_file()
    capsys.readouterr()
    from ocp import pipeline as solve_mod
    from test_nominal import book_nominal

    monkeypatch.setattr(solve_mod, "solve", lambda *a, **k: book_nominal(n=401).with_meta(status=Status.ACCEPTABLE))
    assert main(["solve", str(MODELS / "book_linear.yaml"), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "ended 'acceptable', not 'solved'" in err and "FAILED.json" in err
    assert {p.name for p in out.iterdir()} == {"FAILED.json", "nominal.partial.csv", "spec"}
    rec = json.loads((out / "FAILED.json").read_text())
    assert rec["status"] == "acceptable" and rec["partial_meta"]["status"] == "acceptable"
    assert set(rec["manifest"]) == {"nominal.partial.csv", "spec/book_linear.yaml",
                                    "spec/urdf/prismatic_1dof.urdf"}
    assert rec["spec"]["name"] == "book_linear" and rec["spec"]["file"] == "spec/book_linear.yaml"
    partial = np.loadtxt(out / "nominal.partial.csv", delimiter=",", skiprows=1)
    assert partial.shape == (401, 20)

    bad = {"t": np.linspace(0, 1, 5), "Y.object.z": [0.0, 0.1, np.nan, np.nan, np.nan]}
    def nan(*a, **k):
        raise SolveError("collocation: NaN in the NLP at object_mc[k=2]", partial=bad, status=Status.NAN)
    monkeypatch.setattr(solve_mod, "solve", nan)
    assert main(["solve", str(MODELS / "book_linear.yaml"), "--out", str(out)]) == 1
    rec = json.loads((out / "FAILED.json").read_text())
    assert rec["status"] == "nan" and "object_mc[k=2]" in rec["message"]
    assert not (out / "summary.json").exists() and not (out / "nominal.csv").exists()
    assert (out / "nominal.partial.csv").read_text().splitlines()[3] == "0.5,nan"


def test_unexpected_error_is_one_line_and_leaves_the_folder(monkeypatch, tmp_path, capsys):
    from ocp import pipeline as solve_mod
    from ocp.cli import main

    out = tmp_path / "out"
    assert main(["solve", str(MODELS / "book_linear.yaml"), "--out", str(out), "--no-plots"]) == 0
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    capsys.readouterr()
    for exc in (MemoryError(), RuntimeError("a library bug")):
        def boom(*a, exc=exc, **k):
            raise exc
        monkeypatch.setattr(solve_mod, "solve", boom)
        assert main(["solve", str(MODELS / "book_linear.yaml"), "--out", str(out)]) == 1
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and "nothing written" in err
        assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before


def test_iteration_limit_through_solver_option_is_a_failure(tmp_path):
    out = tmp_path / "lim"
    r = ocp("solve", MODELS / "planar_two_arm.yaml", "--method", "collocation", "--out", out,
            "--no-plots", "--no-joints", "--solver-option", "ipopt.max_iter=0")
    assert r.returncode == 1, r.stderr
    assert "iteration_limit" in r.stderr and "Maximum_Iterations_Exceeded" in r.stderr
    rec = json.loads((out / "FAILED.json").read_text())
    assert rec["status"] == "iteration_limit"
    assert not (out / "summary.json").exists() and not (out / "nominal.csv").exists()


def test_solver_option_goes_through_the_spec_check(tmp_path):
    """--solver-option is merged into collocation.solver_options and checked like the YAML."""
    from ocp.cli import _load, _parser
    from ocp.errors import SpecError
    from ocp.spec import load

    args = _parser().parse_args(["solve", str(MODELS / "book_linear.yaml"), "--out", "x",
                                 "--solver-option", "ipopt.max_iter=7", "--solver-option", "ipopt.tol=1e-9",
                                 "--solver-option", "ipopt.hessian_approximation=limited-memory"])
    spec = _load(args)
    assert spec.collocation.solver_options == {"ipopt.max_iter": 7, "ipopt.tol": 1e-9,
                                               "ipopt.hessian_approximation": "limited-memory"}
    assert spec.hash != load(MODELS / "book_linear.yaml").hash
    # an option the spec layer refuses in a YAML file is refused on the command line, exit 2
    data = yaml.safe_load((MODELS / "book_linear.yaml").read_text())
    data["collocation"] = {"solver_options": {"ipopt.output_file": str(tmp_path / "x.log")}}
    for c in data["contacts"]:  # the spec is written to tmp_path, where the URDFs are not
        c["arm"]["urdf"] = str(MODELS / c["arm"]["urdf"])
    yml = tmp_path / "s.yaml"
    yml.write_text(yaml.safe_dump(data))
    try:
        load(yml)
        refused = False
    except SpecError:
        refused = True
    r = ocp("solve", MODELS / "book_linear.yaml", "--out", tmp_path / "o", "--no-plots", "--no-joints",
            "--solver-option", f"ipopt.output_file={tmp_path / 'x.log'}")
    assert (r.returncode == 2) is refused, r.stderr
    if refused:
        assert "--solver-option" in r.stderr and "Traceback" not in r.stderr
    r = ocp("solve", MODELS / "book_linear.yaml", "--out", tmp_path / "o", "--solver-option", "novalue")
    assert r.returncode == 2 and "expected KEY=VALUE" in r.stderr


def test_memory_budget_is_set_before_the_spec_is_loaded(monkeypatch):
    from ocp import spec as spec_mod
    from ocp.cli import main

    monkeypatch.delenv("OCP_MEMORY_BUDGET_GB", raising=False)
    seen = []
    real = spec_mod.load
    monkeypatch.setattr(spec_mod, "load", lambda p: seen.append(os.environ.get("OCP_MEMORY_BUDGET_GB")) or real(p))
    assert main(["validate", str(MODELS / "book_linear.yaml"), "--memory-budget", "7.5"]) == 0
    assert seen == ["7.5"]
    r = ocp("validate", MODELS / "book_linear.yaml", "--memory-budget", "-1")
    assert r.returncode == 2 and "positive number of GB" in r.stderr


def test_help_documents_every_option_with_its_default():
    import argparse

    from ocp.cli import _parser

    parser = _parser()
    subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert set(subs.choices) == {"solve", "compare", "simulate", "animate", "validate", "schema", "plot", "sweep", "sensitivity", "reach", "export"}
    for name, sub in subs.choices.items():
        text = " ".join(sub.format_help().split())
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            assert action.help, f"{name} {action.dest}: no help"
            shown = " ".join(action.option_strings) or action.metavar or action.dest
            assert shown.split()[0] in text, (name, shown)
            if action.option_strings and not action.required:
                default = action.default
                documented = (f"(default: {default})" in text if default not in (None, [])
                              else "default" in action.help)
                assert documented, f"{name} {shown}: default {default!r} not documented"


def test_csv_time_column_is_the_grid_without_float_noise(tmp_path):
    out = tmp_path / "b"
    assert ocp("solve", MODELS / "book_linear.yaml", "--out", out, "--no-plots", "--no-joints").returncode == 0
    rows = (out / "nominal.csv").read_text().splitlines()[1:]
    times = [r.split(",", 1)[0] for r in rows]
    assert times[:3] == ["0.0", "0.0005", "0.001"] and times[-1] == "4.0"
    assert np.array_equal(np.array(times, dtype=float), np.round(np.arange(8001) * 0.0005, 12))
    other = rows[1].split(",")[1:]
    assert any(len(v) > 15 for v in other)  # the other columns keep every digit


@pytest.mark.heavy
def test_simulate_prints_header_verdict_files_and_records_what_it_did(tmp_path):
    out = tmp_path / "p"
    assert ocp("solve", MODELS / "planar_two_arm.yaml", "--out", out, "--no-plots").returncode == 0
    r = ocp("simulate", MODELS / "planar_two_arm.yaml", out, "--kp", "2000", "--kd", "100",
            "--torque-points", "2")
    assert r.returncode in (0, 1), r.stderr  # 1: it strays beyond --tolerance (checked below)
    lines = r.stdout.splitlines()
    assert lines[0].startswith("simulate: planar_two_arm: the book nominal in")
    assert "locally stabilized by joint PD" in lines[1] and "kp = 2000" in lines[2] and "kd = 100" in lines[2]
    assert "2 equally spaced instants" in lines[3] and "Step 6a" in lines[3]
    assert any(ln.strip().startswith("max |q.arm1") and ln.endswith(" rad") for ln in lines)
    verdicts = [ln.strip() for ln in lines if ln.strip().startswith("verdict: ")]
    assert len(verdicts) == 1
    assert [ln.split()[-1] for ln in lines if ln.startswith("  wrote")] == [
        str(out / f) for f in ("simulation.csv", "simulation.json", "simulation.png")]
    assert lines[-1] == f"wrote {out}: simulation.csv, simulation.json, simulation.png (summary.json updated)"
    info = json.loads((out / "simulation.json").read_text())
    assert info["torque_points"] == 2 and info["kp"] == 2000 and info["mode"] == "stabilized"
    assert info["units"]["q.arm1"] == "rad" and info["tolerance"] == 1e-3
    worst = max(info["max_deviation"].values())
    assert info["follows_nominal"] == (worst <= 1e-3)
    assert r.returncode == (0 if info["follows_nominal"] else 1)
    assert ("strays from the nominal" in r.stderr) == (not info["follows_nominal"])
    assert verdicts[0].startswith("verdict: follows" if worst <= 1e-3 else "verdict: strays")
    assert f"{worst:.3g}" in verdicts[0]
    nominal_cols = (out / "nominal.csv").read_text().split("\n", 1)[0].split(",")
    sim_cols = (out / "simulation.csv").read_text().split("\n", 1)[0].split(",")
    q_cols = [c for c in nominal_cols if c.startswith(("q.", "dq."))]
    assert [c for c in sim_cols if c.startswith(("q.", "dq."))] == q_cols and len(q_cols) == 12
    assert set(c for c in sim_cols if c.startswith("Y.")) == set(c for c in nominal_cols if c.startswith("Y."))
    # the simulation files joined the run: the manifest covers them and the nominal still reads
    from ocp.results.nominal import read
    from ocp.results.runfolder import verify
    assert {"simulation.csv", "simulation.json", "simulation.png"} <= set(verify(out)["manifest"])
    assert read(out).meta.status.value == "solved"


@pytest.mark.heavy
def test_compare_is_one_run_and_a_failed_method_replaces_it_whole(tmp_path):
    from ocp.results.nominal import read
    from ocp.results.runfolder import verify

    out = tmp_path / "cmp"
    r = ocp("compare", MODELS / "book_linear.yaml", "--out", out, "--no-joints")
    assert r.returncode == 0, r.stderr
    listed = set(verify(out, "comparison.json")["manifest"])
    on_disk = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()} - {"comparison.json"}
    assert listed == on_disk and {"book/summary.json", "collocation/nominal.npz", "overlay_nodes.png"} <= listed
    book, colloc = read(out / "book"), read(out / "collocation")   # each sub-run checks on its own
    assert np.abs(colloc["Y.arm1.z"] - book["Y.arm1.z"]).max() < 1e-6
    # the row 'realizable': without joints there are no torques to simulate, and it says so
    assert "| realizable (forward simulation) | not simulated: simulate: the nominal has no torques" in \
        (out / "comparison.md").read_text(encoding="utf-8")
    assert "realizable (book, forward simulation): not simulated" in r.stdout
    # the collocation stopped at once: the whole comparison is a failed run, nothing of the last
    r = ocp("compare", MODELS / "book_linear.yaml", "--out", out, "--no-joints",
            "--solver-option", "ipopt.max_iter=0")
    assert r.returncode == 1 and "collocation failed (iteration_limit)" in r.stderr
    assert {p.name for p in out.iterdir()} == {"FAILED.json", "book", "collocation"}
    assert "collocation:" in verify(out, "FAILED.json")["message"]
    assert (out / "collocation" / "FAILED.json").is_file() and not (out / "collocation" / "summary.json").exists()
    assert read(out / "book").meta.status.value == "solved"

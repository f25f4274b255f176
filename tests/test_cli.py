"""The command line: files written, failures leave nothing that looks complete, exit codes."""
import json
import subprocess
import sys

import numpy as np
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
    (out / "summary.json").write_text("{}")  # a stale result from an earlier run must not survive
    r = ocp("solve", spec, "--out", out, "--no-joints")
    assert r.returncode == 1, (r.stdout, r.stderr)
    assert "failed" in r.stderr
    assert not (out / "summary.json").exists() and not (out / "nominal.csv").exists()
    failed = json.loads((out / "FAILED.json").read_text())
    assert failed["status"] in ("failed", "nan", "infeasible")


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

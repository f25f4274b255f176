"""A sweep that loses nothing and trusts nothing blindly (issue 19, the sweep's part).

Each test reproduces one finding: a killed sweep's workers outliving it, a grid too large to
plan, an integer leaf set from a float, a journal or folder a crash left behind, a signal lost
while planning, a Dask sweep interrupted, an engine flag that is not one.
"""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from conftest import MODELS
from ocp.results import runfolder
from ocp.core import interrupts as signals
from ocp.cli import main
from ocp.errors import SpecError
from ocp.spec import parse
from ocp.cli.plan import plan
from ocp.outputs.sweep import parse_set, sweep
from ocp.outputs.sweep.journal import JOURNAL, Journal, read_journal
from ocp.outputs.sweep.limits import check_scheduler
from ocp.spec.axes import MAX_VARIANTS
from ocp.outputs.sweep.table import read_table
from ocp.core.yamlio import load_file

# several seconds a test (or a module fixture that is): `make test-fast` leaves them out
pytestmark = pytest.mark.heavy

BOOK = MODELS / "book_linear.yaml"


def _book(text: str, data=None):
    data = load_file(BOOK) if data is None else data
    spec = parse(data, MODELS, str(BOOK))
    return spec, plan(spec, data, [parse_set(text)], "book")


def _ocp(*args, cwd: Path, **kw):
    """``ocp ARGS`` in a subprocess, its output into files of ``cwd`` (a pipe would be held open
    by any worker that outlives it, and reading it would wait for that worker)."""
    with open(cwd / "stdout.txt", "w") as out, open(cwd / "stderr.txt", "w") as err:
        return subprocess.Popen([sys.executable, "-m", "ocp", *map(str, args)], cwd=cwd, stdout=out,
                                stderr=err, **kw)


def _output(cwd: Path) -> tuple[str, str]:
    return (cwd / "stdout.txt").read_text(), (cwd / "stderr.txt").read_text()


def _wait_for_rows(folder: Path, proc, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        journal = folder / JOURNAL
        if journal.is_file() and journal.read_bytes().count(b"\n") >= 1:
            return
        if proc.poll() is not None:
            pytest.fail(f"the sweep ended before its first row: {_output(folder.parent)}")
        time.sleep(0.1)
    proc.kill()
    pytest.fail("no journal row in time")


def _dead(p: psutil.Process) -> bool:
    try:
        return not p.is_running() or p.status() == psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return True


# ------------------------------------------------------------------- workers die with the sweep

def test_kill_9_of_a_two_worker_sweep_leaves_no_child_alive(tmp_path):
    proc = _ocp("sweep", BOOK, "--set", "object.mass=20:40:40", "--workers", "2", "--out", tmp_path / "sw",
                cwd=tmp_path)
    try:
        _wait_for_rows(tmp_path / "sw", proc)
        children = psutil.Process(proc.pid).children(recursive=True)
        assert len(children) >= 3  # two workers and the resource tracker
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    deadline = time.monotonic() + 5.0
    while not all(_dead(c) for c in children) and time.monotonic() < deadline:
        time.sleep(0.1)
    alive = [(c.pid, c.cmdline()) for c in children if not _dead(c)]
    for c in children:  # never leave them behind, even when the test fails
        if not _dead(c):
            c.kill()
    assert alive == []


# --------------------------------------------------------------------------- the plan's budget

@pytest.mark.parametrize("sets", [["object.mass=0:1:100000000"], ["object.mass=20:40:1000000"],
                                  ["object.mass=20:40:1000", "elastic.connections[0].stiffness=1e4:2e4:1000"]])
def test_a_grid_over_the_budget_is_refused_at_once(tmp_path, capsys, sets):
    tic = time.perf_counter()
    code = main(["sweep", str(BOOK), *[a for s in sets for a in ("--set", s)], "--out", str(tmp_path / "sw")])
    took = time.perf_counter() - tic
    err = capsys.readouterr().err
    assert code == 2 and took < 1.0, (code, took, err)
    assert f"--set: expected at most {MAX_VARIANTS} variants" in err and "GB" in err
    assert not (tmp_path / "sw").exists() and not (tmp_path / ".sw.lock").exists()


def test_a_sample_over_the_budget_and_a_budget_from_the_environment(monkeypatch):
    data = load_file(BOOK)
    spec = parse(data, MODELS)
    box = [parse_set("object.mass=20:40", box=True)]
    with pytest.raises(SpecError, match=r"^--sample: expected at most 100000 variants .*got 100001 variants"):
        plan(spec, data, box, "book", ("latin", MAX_VARIANTS + 1))
    monkeypatch.setenv("OCP_SWEEP_MAX_VARIANTS", "3")
    with pytest.raises(SpecError, match=r"at most 3 variants .*got 4 variants \[4 \(object\.mass\)\]"):
        plan(spec, data, [parse_set("object.mass=20:40:4")], "book")


def test_a_plan_builds_no_variant_until_asked():
    tic = time.perf_counter()
    spec, vs = _book(f"object.mass=20:40:{MAX_VARIANTS}")  # 2.5 ms a variant if each were validated
    assert time.perf_counter() - tic < 1.0
    assert len(vs) == MAX_VARIANTS and vs[-1].params == {"object.mass": 40.0} and vs[0].spec_hash


def test_an_invalid_variant_is_a_failed_row_not_an_abort(tmp_path, capsys):
    assert main(["sweep", str(BOOK), "--set", "object.mass=25,-5", "--out", str(tmp_path / "sw"),
                 "--workers", "1"]) == 1
    rows = read_table(tmp_path / "sw")
    assert [r["status"] for r in rows] == ["solved", "invalid"]
    assert rows[1]["message"].startswith("object.mass: ") and rows[1]["spec_hash"] == ""
    assert "1 solved, 1 failed" in capsys.readouterr().out


def test_integer_leaves_take_whole_numbers_in_the_c_int_range(tmp_path, capsys):
    text = BOOK.read_text().replace("urdf/", f"{MODELS}/urdf/") + "collocation: {max_iter: 100}\n"
    (tmp_path / "book.yaml").write_text(text)
    for values in ("1e300", "3e9", "100,150.5"):
        assert main(["sweep", str(tmp_path / "book.yaml"), "--set", f"collocation.max_iter={values}",
                     "--out", str(tmp_path / "sw")]) == 2
        err = capsys.readouterr().err.strip()
        assert re.match(r"^ocp: invalid \w+: --set collocation\.max_iter: expected whole numbers from "
                        r"-2147483648 to 2147483647 \(the spec file writes this leaf as an integer\), got ", err), err
    assert not (tmp_path / "sw").exists()


# ----------------------------------------------------------------------------- engine flags

@pytest.mark.parametrize("flags, named", [
    (["--scheduler", "file:///etc/passwd"], "--scheduler"),
    (["--scheduler", "tcp://[::1"], "--scheduler"),
    (["--scheduler", ""], "--scheduler"),
    (["--scheduler", "tcp://host"], "--scheduler"),
    (["--workers", "99999999999999999999"], "--workers"),
    (["--workers", "0"], "--workers"),
])
def test_bad_engine_flags_are_refused_before_the_folder_is_touched(tmp_path, capsys, flags, named):
    assert main(["sweep", str(BOOK), "--set", "object.mass=20,30", "--out", str(tmp_path / "sw"), *flags]) == 2
    err = capsys.readouterr().err.strip()
    assert re.match(rf"^ocp: invalid \w+: {named}: expected", err) and len(err.splitlines()) == 1, err
    assert not (tmp_path / "sw").exists() and not (tmp_path / ".sw.lock").exists()


def test_scheduler_addresses_that_are_fine():
    for address in ("tcp://10.0.0.5:8786", "tls://head.cluster.local:8786", "tcp://[::1]:8786", "tcp://[fe80::1]:1"):
        assert check_scheduler(address) == address
    with pytest.raises(SpecError, match=r"^--scheduler: expected tcp://HOST:PORT .*got 'tcp://\[zz\]:8786'"):
        check_scheduler("tcp://[zz]:8786")


def test_workers_are_capped_at_the_cores_and_the_variants(tmp_path):
    spec, vs = _book("object.mass=20,30")
    lines = []
    res = sweep(vs, tmp_path / "sw", workers=1000, report=lines.append)
    cores = len(os.sched_getaffinity(0))
    n = min(cores, 2)
    assert res.engine == f"a local pool of {n} worker process{'es' if n > 1 else ''}"
    assert any(line.startswith("sweep: running on ") and f"(--workers 1000 capped at {n}: " in line for line in lines)


# ------------------------------------------------------------------------- journal and folder

def test_a_torn_last_line_does_not_swallow_the_next_row(tmp_path):
    (tmp_path / JOURNAL).write_bytes(b'{"key": "a", "status": "solved"}\n{"key": "b", "sta')
    warned = []
    assert list(read_journal(tmp_path, warn=warned.append)) == ["a"]
    assert len(warned) == 1 and "line 2 skipped" in warned[0] and "torn" in warned[0]
    with Journal(tmp_path) as journal:
        journal.append({"key": "c", "status": "solved", "t": [0.0], "tau": {}})
    assert list(read_journal(tmp_path)) == ["a", "c"]
    assert (tmp_path / JOURNAL).read_bytes().endswith(b'\n{"key": "c", "status": "solved"}\n')


def test_a_bad_journal_line_is_skipped_with_a_warning_and_its_variant_rerun(tmp_path):
    spec, vs = _book("object.mass=20,30,40")
    sweep(vs, tmp_path / "sw", workers=1)
    lines = (tmp_path / "sw" / JOURNAL).read_bytes().splitlines(keepends=True)
    assert len(lines) == 3
    bad = [lines[0][:10] + b"\xff" + lines[0][10:],  # not UTF-8
           b'{"key": "' + vs[1].key.encode() + b'"}\n',  # no status
           lines[2]]
    (tmp_path / "sw" / JOURNAL).write_bytes(b"".join(bad))
    warned = []
    res = sweep(vs, tmp_path / "sw", workers=1, report=warned.append)
    assert (res.run, res.skipped, res.solved) == (2, 1, 3)
    skipped = [w for w in warned if "skipped" in w and JOURNAL in w]
    assert len(skipped) == 2 and "not UTF-8" in skipped[0] and "no status" in skipped[1]
    assert {r["key"] for r in read_journal(tmp_path / "sw").values()} == {v.key for v in vs}
    runfolder.verify(tmp_path / "sw", "sweep.json")


def test_a_killed_sweeps_temporary_files_are_never_sealed(tmp_path):
    spec, vs = _book("object.mass=20,30")
    sweep(vs, tmp_path / "sw", workers=1)
    leftover = tmp_path / "sw" / ".merit_object.mass.png.k3j_9x2a.tmp"  # atomic_path's name, 0 bytes
    leftover.write_bytes(b"")
    (tmp_path / "sw" / "nominals").mkdir()
    (tmp_path / "sw" / "nominals" / ".0123456789abcdef.tmp-1a2b3c4d").mkdir()  # a worker's run cut short
    sweep(plan(spec, load_file(BOOK), [parse_set("object.mass=20,30,40")], "book"), tmp_path / "sw", workers=1)
    record = json.loads((tmp_path / "sw" / "sweep.json").read_text())
    assert not [n for n in record["manifest"] if n.startswith(".") or "/." in n]
    assert all(e["size"] > 0 for e in record["manifest"].values())
    assert not leftover.exists()
    runfolder.verify(tmp_path / "sw", "sweep.json")  # the folder holds what it lists and nothing else


# ---------------------------------------------------------------------------------- signals

def test_a_signal_swallowed_while_planning_stops_the_walk():
    spec, vs = _book("object.mass=20:40:50")
    made = []
    with pytest.raises(signals.Interrupted) as caught:
        with signals.interrupts():
            try:
                signal.raise_signal(signal.SIGTERM)
            except signals.Interrupted:
                pass  # what a library that catches everything does with it
            for v in vs:
                made.append(v)
    assert caught.value.exit_code == 143 and made == []


def test_ctrl_c_of_a_dask_local_sweep_is_quiet(tmp_path):
    pytest.importorskip("distributed")
    proc = _ocp("sweep", BOOK, "--set", "object.mass=20:40:30", "--dask", "local", "--workers", "1",
                "--out", tmp_path / "sw", cwd=tmp_path, start_new_session=True)
    try:
        _wait_for_rows(tmp_path / "sw", proc, timeout=180)
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the whole process group
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    _, err = _output(tmp_path)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "CommClosedError" not in err, err
    assert "interrupted by SIGINT" in err

"""Result folders: one complete run or nothing that looks complete, whatever happens to a run.

In-process tests of :mod:`ocp.results.runfolder` and :func:`ocp.results.nominal.read`; subprocess tests of
``ocp solve`` run concurrently, killed (SIGKILL) at seeded random moments, interrupted (SIGINT,
SIGTERM), and aimed at unusable folders.
"""
from __future__ import annotations

import hashlib
import json
import os
import random
import shutil
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from closed_forms import MODELS
from ocp.results import runfolder
from ocp.results.nominal import read, write, write_failure
from ocp.results.runfolder import BusyError, ManifestError, Run, RunFolderError
from test_nominal import book_nominal

BOOK = MODELS / "book_linear.yaml"


@pytest.fixture(scope="module")
def nom():
    return book_nominal(n=401)


def ocp(*args, **kw):
    return subprocess.run([sys.executable, "-m", "ocp", *map(str, args)], capture_output=True,
                          text=True, **kw)


def popen(*args):
    return subprocess.Popen([sys.executable, "-m", "ocp", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def complete(out: Path) -> bool:
    """True if ``out`` holds one complete run whose manifest matches (independent check)."""
    summary = json.loads((out / "summary.json").read_text())
    files = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()} - {"summary.json"}
    return set(summary["manifest"]) == files and all(
        sha(out / n) == e["sha256"] and (out / n).stat().st_size == e["size"]
        for n, e in summary["manifest"].items())


def tree(out: Path) -> dict[str, str]:
    """SHA-256 of every file under ``out``, by relative name."""
    return {p.relative_to(out).as_posix(): sha(p) for p in sorted(out.rglob("*")) if p.is_file()}


def looks_complete(out: Path) -> bool:
    return (out / "summary.json").exists() or (out / "nominal.csv").exists()


def leftovers(out: Path) -> list[str]:
    return sorted(p.name for p in out.parent.iterdir()
                  if p.name.startswith(f".{out.name}.") and not p.name.endswith(".lock"))


# ------------------------------------------------------------------------------ in process

def test_manifest_lists_every_file_and_read_checks_it(nom, tmp_path):
    out = tmp_path / "run"
    write(nom, out)
    assert complete(out)
    assert read(out).equals(nom)
    # one byte of the CSV changed: refused, the file named
    csv = out / "nominal.csv"
    text = csv.read_bytes()
    csv.write_bytes(text[:-2] + (b"0" if text[-2:-1] != b"0" else b"1") + text[-1:])
    with pytest.raises(ManifestError, match="nominal.csv does not match the manifest"):
        read(out)
    csv.write_bytes(text)
    assert read(out).equals(nom)
    (out / "nominal.npz").unlink()
    with pytest.raises(ManifestError, match="nominal.npz is listed in the manifest of summary.json but missing"):
        read(out)
    summary = json.loads((out / "summary.json").read_text())
    del summary["manifest"]
    (out / "summary.json").write_text(json.dumps(summary))
    with pytest.raises(ManifestError, match="no manifest"):
        read(out)


def test_cli_plot_refuses_a_folder_that_does_not_match(tmp_path):
    out = tmp_path / "p"
    assert ocp("solve", BOOK, "--out", out, "--no-plots", "--no-joints").returncode == 0
    npz = out / "nominal.npz"
    npz.write_bytes(npz.read_bytes() + b"\0")
    r = ocp("plot", out)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "nominal.npz does not match the manifest" in r.stderr
    assert not (out / "nodes.png").exists()


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o002])
def test_file_modes_follow_the_umask(nom, tmp_path, mask):
    old = os.umask(mask)
    try:
        out = write(nom, tmp_path / "run")["csv"].parent
    finally:
        os.umask(old)
    assert stat.S_IMODE(out.stat().st_mode) == 0o777 & ~mask
    for name in ("nominal.csv", "nominal.npz", "summary.json"):
        assert stat.S_IMODE((out / name).stat().st_mode) == 0o666 & ~mask, name


def test_a_rerun_replaces_the_whole_folder_and_leaves_nothing_beside_it(nom, tmp_path):
    out = tmp_path / "run"
    write(nom, out)
    write_failure(out, RuntimeError("diverged"), {"t": nom.t[:3], "Y.object.z": [0.0, 1.0, np.nan]})
    assert {p.name for p in out.iterdir()} == {"FAILED.json", "nominal.partial.csv"}
    failed = runfolder.verify(out, "FAILED.json")
    assert set(failed["manifest"]) == {"nominal.partial.csv"}
    write(nom, out)
    assert {p.name for p in out.iterdir()} == {"nominal.csv", "nominal.npz", "summary.json"}
    assert leftovers(out) == [] and complete(out)


def test_stale_temporary_folders_are_cleaned_and_an_interrupted_swap_is_undone(nom, tmp_path):
    out = tmp_path / "run"
    write(nom, out)
    before = sha(out / "summary.json")
    dead = tmp_path / ".run.tmp-0123abcd"          # a run killed while writing
    dead.mkdir()
    (dead / "summary.json").write_text("{}")
    other = tmp_path / ".run.tmp-x.tmp-0123abcd"   # another target's name: not ours to remove
    other.mkdir()
    # a swap killed between its two renames: the previous run aside, no target
    os.rename(out, tmp_path / ".run.old-89abcdef")
    with Run(out) as run:
        assert sha(out / "summary.json") == before      # put back before anything else
        assert not dead.exists() and other.exists()
        assert run.dir.parent == tmp_path and run.dir.name.startswith(".run.tmp-")
    assert leftovers(out) == [other.name] and complete(out)   # left without commit: untouched


def test_a_second_run_is_refused_and_told_who_holds_the_folder(nom, tmp_path):
    out = tmp_path / "run"
    write(nom, out)
    before = sha(out / "summary.json")
    with Run(out, command="ocp solve first.yaml"):
        with pytest.raises(BusyError, match=rf"in use by another run: pid {os.getpid()} \(ocp solve first.yaml\), started 20"):
            write(nom, out)
        r = ocp("solve", BOOK, "--out", out, "--no-plots")
        assert r.returncode == runfolder.EXIT_BUSY == 3
        assert f"pid {os.getpid()} (ocp solve first.yaml)" in r.stderr and "Traceback" not in r.stderr
    assert sha(out / "summary.json") == before


def test_unusable_targets_are_refused(nom, tmp_path, monkeypatch):
    a_file = tmp_path / "a.txt"
    a_file.write_text("not a folder")
    with pytest.raises(RunFolderError, match="it is an existing file"):
        write(nom, a_file)
    with pytest.raises(RunFolderError, match="cannot write beside it"):
        write(nom, a_file / "sub")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    with pytest.raises(RunFolderError, match="not an ocp run"):
        write(nom, mine)
    assert (mine / "thesis.tex").read_text() == "precious"
    assert a_file.read_text() == "not a folder"
    run_dir = write(nom, tmp_path / "here")["csv"].parent
    monkeypatch.chdir(run_dir)
    with pytest.raises(RunFolderError, match="current directory"):
        write(nom, ".")
    assert complete(run_dir)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_cli_unwritable_parent_exits_2(tmp_path):
    parent = tmp_path / "ro"
    parent.mkdir()
    parent.chmod(0o555)
    try:
        r = ocp("solve", BOOK, "--out", parent / "out", "--no-plots")
    finally:
        parent.chmod(0o755)
    assert r.returncode == 2 and "cannot write beside it" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("where", ["file", "under_file", "foreign"])
def test_cli_out_unusable_exits_2_without_traceback(tmp_path, where):
    target = tmp_path / "f"
    target.write_text("x")
    out = {"file": target, "under_file": target / "out", "foreign": tmp_path}[where]
    if where == "foreign":
        (tmp_path / "notes.txt").write_text("mine")
    r = ocp("solve", BOOK, "--out", out, "--no-plots")
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert str(out) in r.stderr
    assert target.read_text() == "x"


# ------------------------------------------------------------------------------ processes

def _wait_for_lock(out: Path, proc, timeout=60.0) -> None:
    """Until the run holds the lock (it has written its name): it is inside its run."""
    lock = out.parent / f".{out.name}.lock"
    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None:
        if lock.exists() and lock.read_text():
            return
        time.sleep(0.005)
    raise AssertionError(f"the run never took the lock (rc {proc.poll()})")


def test_two_solves_into_one_folder_at_once(tmp_path):
    out = tmp_path / "run"
    procs = [popen("solve", BOOK, "--out", out, "--no-plots") for _ in range(2)]
    results = [(p.wait(timeout=120), p.stderr.read()) for p in procs]
    codes = sorted(rc for rc, _ in results)
    assert codes in ([0, 0], [0, 3]), results       # never a mix, never both writing at once
    for rc, err in results:
        if rc == 3:
            assert "in use by another run: pid" in err and "(ocp solve " in err
    assert complete(out) and leftovers(out) == []
    assert read(out).meta.status.value == "solved"


def _kill_reruns(tmp_path, n_kills: int, seed: int):
    out = tmp_path / "run"
    tic = time.monotonic()
    assert ocp("solve", BOOK, "--out", out, "--no-plots").returncode == 0
    duration = time.monotonic() - tic
    rng = random.Random(seed)
    outcomes = []
    for _ in range(n_kills):
        proc = popen("solve", BOOK, "--out", out, "--no-plots")
        time.sleep(rng.uniform(0.2, 1.1) * duration)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        outcomes.append(proc.returncode)
        if looks_complete(out):
            assert complete(out), "a folder that looks complete must match its manifest"
            assert read(out).meta.status.value == "solved"
    # the next run cleans up after the killed ones
    assert ocp("solve", BOOK, "--out", out, "--no-plots").returncode == 0
    assert complete(out) and leftovers(out) == []
    return outcomes


@pytest.mark.heavy
def test_reruns_killed_at_random_moments_leave_one_complete_run(tmp_path):
    outcomes = _kill_reruns(tmp_path, n_kills=5, seed=7)
    assert -signal.SIGKILL in outcomes


@pytest.mark.slow
def test_reruns_killed_at_random_moments_long(tmp_path):
    _kill_reruns(tmp_path, n_kills=25, seed=2026)


def test_a_signal_inside_a_callback_is_recorded_without_a_traceback(monkeypatch):
    """A signal whose handler runs inside a callback Python cannot raise from (here a weakref
    callback, as in the import machinery's module locks) does not reach the unraisable-exception
    hook (which prints 'Exception ignored' and a traceback), and check_interrupted still raises
    it; any other exception there still reaches the hook."""
    import os
    import weakref

    from ocp.core.interrupts import Interrupted, check_interrupted, interrupts

    seen = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(type(u.exc_value)))

    class Thing:
        pass

    def signalled(_ref):
        os.kill(os.getpid(), signal.SIGTERM)
        for _ in range(100_000):  # the handler runs here, inside the callback
            pass

    def failing(_ref):
        raise ValueError("not a signal")

    with interrupts():
        for callback in (signalled, failing):
            thing = Thing()
            ref = weakref.ref(thing, callback)
            del thing
            assert ref() is None
        with pytest.raises(Interrupted) as err:
            check_interrupted()
    assert err.value.signum == signal.SIGTERM
    assert seen == [ValueError]


@pytest.mark.parametrize("sig, code, method, delay", [
    (signal.SIGINT, 130, "book", 0.0), (signal.SIGINT, 130, "book", 0.05),
    (signal.SIGINT, 130, "book", 0.2), (signal.SIGTERM, 143, "collocation", 0.3)])
@pytest.mark.heavy
def test_interrupt_exits_with_one_line_and_leaves_the_previous_run(tmp_path, sig, code, method, delay):
    """Delays after the run took its lock: inside the statics, the phases, the collocation."""
    out = tmp_path / "run"
    assert ocp("solve", BOOK, "--out", out, "--no-plots").returncode == 0
    before = tree(out)
    proc = popen("solve", BOOK, "--method", method, "--out", out, "--no-plots")
    _wait_for_lock(out, proc)
    time.sleep(delay)
    proc.send_signal(sig)
    rc = proc.wait(timeout=60)
    err = proc.stderr.read()
    assert rc == code, err
    assert err.strip().splitlines() == [err.strip()] and "interrupted" in err
    assert "Traceback" not in err and "failed" not in err and "worst" not in err
    assert tree(out) == before
    assert not (out / "FAILED.json").exists() and leftovers(out) == []


def test_a_signal_during_the_swap_is_held_until_the_run_is_complete(nom, tmp_path):
    """SIGINT raised while the folder is being swapped: the swap finishes, then the interrupt."""
    out = tmp_path / "run"
    write(nom, out)
    real = runfolder._exchange

    def exchange_then_signal(a, b):
        os.kill(os.getpid(), signal.SIGINT)   # blocked here: must not cut the swap in half
        return real(a, b)

    with runfolder.interrupts():
        runfolder._exchange, saved = exchange_then_signal, real
        try:
            with pytest.raises(runfolder.Interrupted) as info:
                with Run(out) as run:
                    (run.dir / "summary.json").write_text(json.dumps({"new": True}))
                    run.commit("summary.json")
        finally:
            runfolder._exchange = saved
    assert info.value.exit_code == 130 and info.value.written == out
    assert json.loads((out / "summary.json").read_text())["new"] is True and leftovers(out) == []


def test_a_symlinked_target_is_followed(nom, tmp_path):
    real = tmp_path / "disk" / "run"
    real.parent.mkdir()
    link = tmp_path / "run"
    link.symlink_to(real, target_is_directory=True)
    write(nom, link)
    write(nom, link)
    assert link.is_symlink() and complete(real) and read(link).equals(nom)
    assert leftovers(real) == []


# ------------------------------------------------------------------ only our runs are replaced

def _thesis(folder: Path) -> dict:
    """The folder of issue 19: a summary.json of someone else's, a thesis and a subfolder."""
    (folder / "sub").mkdir(parents=True)
    (folder / "sub" / "data.txt").write_text("measurements")
    (folder / "summary.json").write_text("{}\n")
    (folder / "thesis.tex").write_text("x\n")
    return tree(folder)


@pytest.mark.parametrize("command", [
    ["solve", BOOK, "--method", "book", "--no-plots"], ["compare", BOOK, "--no-joints"],
    ["sensitivity", BOOK, "--method", "book", "--wrt", "object.mass", "--no-plots"]])
def test_a_folder_that_is_not_a_run_survives_every_command(tmp_path, command):
    out = tmp_path / "p"
    before = _thesis(out)
    r = ocp(*command, "--out", out)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert "names no tool and folder format" in r.stderr and "remove this one yourself" in r.stderr
    assert "another folder" in r.stderr and str(out) in r.stderr
    assert tree(out) == before and leftovers(out) == []


def test_a_run_with_a_file_added_is_refused_and_one_holding_its_files_is_replaced(nom, tmp_path):
    out = tmp_path / "run"
    write(nom, out)
    (out / "notes.txt").write_text("mine")
    before = tree(out)
    with pytest.raises(RunFolderError, match=r"holds 'notes.txt', which its run's manifest does not list; nothing was removed"):
        write(nom, out)
    (out / "notes.txt").unlink()
    (out / "plots").mkdir()
    with pytest.raises(RunFolderError, match=r"holds 'plots/' \(a folder\)"):
        write(nom, out)
    (out / "plots").rmdir()
    (out / "link").symlink_to(out / "nominal.csv")
    with pytest.raises(RunFolderError, match=r"holds 'link' \(a symbolic link\)"):
        write(nom, out)
    (out / "link").unlink()
    before.pop("notes.txt")
    assert tree(out) == before
    write_failure(out, RuntimeError("diverged"))  # exactly its files: replaced whole
    assert {p.name for p in out.iterdir()} == {"FAILED.json"} and leftovers(out) == []


def test_a_file_that_appears_during_the_run_is_kept(nom, tmp_path):
    out = tmp_path / "run"
    write(nom, out)
    with Run(out) as run:
        (out / "late.tex").write_text("written while the run ran")
        (run.dir / "summary.json").write_text("{}")
        run.commit("summary.json")
    kept = [p for p in tmp_path.iterdir() if p.name.startswith("run.kept-")]
    assert len(kept) == 1 and sorted(p.name for p in kept[0].iterdir()) == ["late.tex"]
    assert (kept[0] / "late.tex").read_text() == "written while the run ran"
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]


@pytest.mark.heavy
def test_a_run_is_self_contained_when_its_spec_moves(tmp_path):
    specs = tmp_path / "specs"
    shutil.copytree(MODELS, specs, ignore=shutil.ignore_patterns("*.yaml"))
    shutil.copy(BOOK, specs / "book_linear.yaml")
    out = tmp_path / "run"
    assert ocp("solve", specs / "book_linear.yaml", "--method", "book", "--no-plots", "--out", out).returncode == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["spec"]["file"] == "spec/book_linear.yaml" and summary["tool"] == "ocp-nominals"
    assert {"spec/book_linear.yaml", "spec/urdf/prismatic_1dof.urdf"} <= set(summary["manifest"])
    assert (out / "spec/book_linear.yaml").read_bytes() == BOOK.read_bytes()
    shutil.move(specs, tmp_path / "moved")
    r = ocp("animate", out, "--no-simulation", "--samples", "3")
    assert r.returncode == 0, r.stderr
    r = ocp("simulate", out, "--tolerance", "1")
    assert r.returncode == 0, r.stderr
    assert complete(out) and {"animation.html", "simulation.csv"} <= set(verify_names(out))


def verify_names(out: Path) -> set[str]:
    return set(runfolder.verify(out)["manifest"])


def test_a_run_inside_another_run_is_not_changed_on_its_own(tmp_path):
    """A compare run's book/ is a run and also files of the compare run's manifest: adding to it
    alone (ocp plot cmp/book) would leave the outer manifest stale and a lock file the outer run
    does not list, so that the compare run could no longer be replaced.  It is refused, and
    nothing is written beside it."""
    outer = tmp_path / "cmp"
    with Run(outer) as run:
        inner = run.dir / "book"
        inner.mkdir()
        (inner / "nominal.csv").write_text("t\n0\n")
        runfolder.write_json(inner / "summary.json", {"status": "solved"})
        runfolder.seal(inner, "summary.json")
        runfolder.write_json(run.dir / "comparison.json", {"status": "solved"})
        run.commit("comparison.json")
    before = sorted(p.name for p in outer.iterdir())
    with pytest.raises(RunFolderError, match="is part of the run in"):
        with Run(outer / "book", update=True):
            pass
    assert sorted(p.name for p in outer.iterdir()) == before  # no .book.lock, no temporary folder
    runfolder.verify(outer, "comparison.json")  # the outer run is whole, and can be replaced
    with Run(outer) as run:
        runfolder.write_json(run.dir / "comparison.json", {"status": "solved"})
        run.commit("comparison.json")
    assert not (outer / "book").exists()

"""The command line answers at once, shows progress and says what it wrote (issue 23).

Progress goes to stderr only when it is a terminal (here a pseudo-terminal from ``pty``), as
one updating line; piped stderr gets none, ``--verbose`` a log line per stage, ``--quiet``
nothing.  Every command's last line names the folder and the files it wrote.  The runs use the
book example on a coarse output grid: what is tested is the channel, not the numbers.
"""
from __future__ import annotations

import json
import os
import pty
import select
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "models"
CLEAR = "\r\x1b[K"


def _env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "OCP_PROGRESS"}
    env.update(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", **extra)
    return env


@pytest.fixture(scope="module")
def coarse(tmp_path_factory) -> Path:
    """models/book_linear.yaml on a 10 ms grid (401 samples), with its URDF beside it."""
    where = tmp_path_factory.mktemp("spec")
    (where / "urdf").mkdir()
    shutil.copy(MODELS / "urdf" / "prismatic_1dof.urdf", where / "urdf")
    text = (MODELS / "book_linear.yaml").read_text()
    assert "dt: 0.0005\n" in text
    (where / "coarse.yaml").write_text(text.replace("dt: 0.0005\n", "dt: 0.01\n"))
    return where / "coarse.yaml"


def _on_pty(*args, cwd: Path) -> tuple[str, str, int]:
    """Run ``ocp ARGS`` with a pseudo-terminal as stderr (stdout piped): stdout, stderr, exit code."""
    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "ocp", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=slave, cwd=cwd, env=_env())
    os.close(slave)
    err = b""
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        ready, _, _ = select.select([master], [], [], 0.2)
        if ready:
            try:
                chunk = os.read(master, 65536)
            except OSError:  # the child closed its end
                chunk = b""
            if not chunk:
                break
            err += chunk
        elif proc.poll() is not None:
            break
    out = proc.stdout.read().decode()
    proc.wait(30)
    os.close(master)
    return out, err.decode(errors="replace"), proc.returncode


def _piped(*args, cwd: Path, **env) -> subprocess.CompletedProcess:
    """Run ``ocp ARGS`` with stdout and stderr piped (read as bytes: ``\r`` kept)."""
    r = subprocess.run([sys.executable, "-m", "ocp", *map(str, args)], capture_output=True, cwd=cwd,
                       env=_env(**env), timeout=120)
    return subprocess.CompletedProcess(r.args, r.returncode, r.stdout.decode(), r.stderr.decode())


@pytest.fixture(scope="module")
def solved(coarse, tmp_path_factory):
    """``ocp solve`` of the coarse spec with a pseudo-terminal as stderr, figures off."""
    folder = tmp_path_factory.mktemp("runs") / "book"
    out, err, code = _on_pty("solve", coarse, "--out", folder, "--no-plots", cwd=coarse.parent)
    assert code == 0, err
    return folder, out, err


def test_solve_on_a_terminal_draws_one_updating_line_and_names_its_files(solved):
    folder, out, err = solved
    assert CLEAR in err and "\n" not in err.replace("\r\n", "\n").strip("\n")  # one line, redrawn
    frames = [f for f in err.split(CLEAR) if f]
    assert any(f.startswith("ocp solve: book › phases ") and "/3" in f for f in frames), frames
    assert any(f.startswith("ocp solve: inverse kinematics ") for f in frames), frames
    assert all(f.rstrip().endswith("]") and " s" in f for f in frames)  # the elapsed time closes each
    assert err.endswith(CLEAR)  # taken off the terminal at the end
    assert out.splitlines()[-1] == f"wrote {folder}: nominal.csv, summary.json, nominal.npz, spec/"


def test_piped_stderr_gets_no_progress_and_verbose_a_log_line_per_stage(solved):
    folder, _, _ = solved
    r = _piped("plot", folder, cwd=folder.parent)
    assert r.returncode == 0 and r.stderr == ""
    assert r.stdout.splitlines()[-1] == (f"wrote {folder}: nodes.png, forces.png, joints.png, torques.png "
                                         "(summary.json updated)")
    r = _piped("animate", folder, "--verbose", "--samples", "20", cwd=folder.parent)
    assert r.returncode == 0, r.stderr
    assert [ln for ln in r.stderr.splitlines() if ln.startswith("ocp animate: [") and "animation done in" in ln]
    assert CLEAR not in r.stderr
    assert r.stdout.splitlines()[-1] == f"wrote {folder}: animation.html (summary.json updated)"


@pytest.mark.heavy
def test_compare_prints_a_short_table_and_names_comparison_md(coarse, tmp_path):
    # the updating line forced on a pipe (OCP_PROGRESS=tty, for tests): the pty path is tested above
    r = _piped("compare", coarse, "--out", tmp_path / "cmp", "--no-joints", cwd=coarse.parent, OCP_PROGRESS="tty")
    assert r.returncode == 0, r.stderr
    frames = [f for f in r.stderr.split(CLEAR) if f]
    assert any(f.startswith("ocp compare: book") for f in frames)
    assert any(f.startswith("ocp compare: collocation › mesh round") for f in frames), frames
    assert "# Comparison" not in r.stdout and "largest differences collocation − book" in r.stdout
    last = r.stdout.splitlines()[-1]
    assert last.startswith(f"wrote {tmp_path / 'cmp'}: comparison.md, comparison.json, ")
    assert last.endswith("book/, collocation/")
    q = _piped("compare", coarse, "--out", tmp_path / "cmp2", "--no-joints", "--quiet", cwd=coarse.parent,
               OCP_PROGRESS="tty")
    assert q.returncode == 0 and q.stderr == ""


def test_a_mistyped_flag_is_answered_with_the_closest_one(capsys):
    from ocp.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["solve", str(MODELS / "book_linear.yaml"), "--metod", "collocation", "--out", "x"])
    assert exc.value.code == 2
    assert "unrecognized arguments: --metod (did you mean --method?)" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["solve", str(MODELS / "book_linear.yaml"), "--ouut", "out/x"])
    err = capsys.readouterr().err
    assert "unrecognized argument --ouut (did you mean --out?); the following arguments are required: --out" in err
    with pytest.raises(SystemExit):
        main(["plot", "x", "--quite"])
    assert "--quite (did you mean --quiet?)" in capsys.readouterr().err


def test_a_folder_that_is_no_run_is_named_for_what_it_is(tmp_path, capsys):
    from ocp.cli import main

    assert main(["plot", str(tmp_path / "missing")]) == 2
    assert f"{tmp_path / 'missing'} does not exist" in capsys.readouterr().err
    cmp_ = tmp_path / "cmp"
    for sub in ("book", "collocation"):
        (cmp_ / sub).mkdir(parents=True)
    (cmp_ / "comparison.json").write_text("{}")
    assert main(["plot", str(cmp_)]) == 2
    assert f"a compare folder (`ocp compare`): its runs are {cmp_ / 'book'} and {cmp_ / 'collocation'}" in \
        capsys.readouterr().err
    sweep = tmp_path / "sw"
    sweep.mkdir()
    (sweep / "sweep.json").write_text("{}")
    assert main(["animate", str(sweep)]) == 2
    assert "is a sweep folder (`ocp sweep`), not one run" in capsys.readouterr().err
    (tmp_path / "other").mkdir()
    assert main(["simulate", str(tmp_path / "other")]) == 2
    assert "holds no summary.json: not a result folder" in capsys.readouterr().err


_LOADED = ("import sys, ocp.cli\n"
           "try:\n    ocp.cli.main(sys.argv[1:])\nexcept SystemExit:\n    pass\n"
           "heavy = ('matplotlib', 'scipy.interpolate', 'ocp._pinbridge')\n"
           "print(','.join(m for m in heavy if m in sys.modules))")


def _loaded(*argv, cwd=ROOT) -> list[str]:
    r = subprocess.run([sys.executable, "-c", _LOADED, *map(str, argv)], capture_output=True, text=True,
                       cwd=cwd, env=_env(), timeout=60)
    assert r.returncode == 0, r.stderr
    return [m for m in r.stdout.splitlines()[-1].split(",") if m]


def test_validate_help_and_schema_load_no_plotting_interpolation_or_bridge(tmp_path):
    # a spec with arms needs Pinocchio's URDF parser (the compiled bridge) to check them
    assert _loaded("validate", "models/book_linear.yaml") == ["ocp._pinbridge"]
    data = (MODELS / "book_linear.yaml").read_text().replace(
        "    arm: {urdf: urdf/prismatic_1dof.urdf, frame: contact}\n", "")
    (tmp_path / "no_arms.yaml").write_text(data)
    assert _loaded("validate", tmp_path / "no_arms.yaml") == []
    assert _loaded("--help") == [] and _loaded("schema") == [] and _loaded("solve", "--help") == []


def test_solving_a_spec_without_distribution_imports_no_interpolation_or_plotting(coarse):
    code = ("import sys\nfrom ocp.pipeline import solve\n"
            f"solve({str(coarse)!r}, joints=False)\n"
            "print([m for m in ('matplotlib', 'scipy.interpolate') if m in sys.modules])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=_env(), timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[-1] == "[]"


def test_the_progress_channel_is_silent_and_cheap_when_nothing_listens():
    from ocp.core import progress

    with progress.stage("x", total=3) as st:
        st.advance()
    assert progress.steps("y", [1, 2]) == [1, 2] and not progress.active()
    heard = []

    class Listener:
        def started(self, st):
            heard.append(("start", st.name, st.total))

        def advanced(self, st):
            heard.append(("step", st.name, st.done, st.note))

        def finished(self, st, failed):
            heard.append(("end", st.name, failed))

    with progress.listening(Listener()):
        for _ in progress.steps("rounds", iter(range(10)), total=10, label=lambda k: f"round {k}"):
            break  # a loop that stops early: the stage closes as done
        with pytest.raises(ValueError), progress.stage("bad"):
            raise ValueError
    assert heard == [("start", "rounds", 10), ("step", "rounds", 0, "round 0"), ("end", "rounds", False),
                     ("start", "bad", None), ("end", "bad", True)]
    assert progress.stage("z") is progress.stage("w")  # the shared silent stage again

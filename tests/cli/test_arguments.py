"""Command-line arguments: each bad one is refused with exit 2 and one line naming the flag,
before any spec is solved or any file or folder (the output, its ``.<name>.lock``) is made.

The cases are the reproductions of issue 19's findings: non-finite, negative or zero numbers
(``--fps inf``, ``--kp -1``, ``--tolerance nan``, ``--delta inf``, ``--torque-points 0``),
integers that wrap in a solver's C int (``ipopt.max_iter=4294967296``), knobs that size the
run past the memory budget (``--torque-points 100000000``, a thousand ``--wrt``), a video
that names a folder, and text from input that would act on the terminal.
"""
from __future__ import annotations

import time

import pytest

from closed_forms import MODELS
from ocp.cli import main

BOOK = str(MODELS / "book_linear.yaml")


def run(argv, capsys):
    """``ocp argv`` in-process: (exit code, stdout, stderr)."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as stop:  # argparse's own refusal
        code = stop.code
    out, err = capsys.readouterr()
    return code, out, err


def _untouched(tmp_path, name="out"):
    """Nothing was made in ``tmp_path``: no output, no lock, no private run folder."""
    return sorted(p.name for p in tmp_path.iterdir()) == []


def _snapshot(root):
    """Every entry under ``root`` with its size and modification time (a lock taken rewrites its file)."""
    return {str(p): (p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(root.rglob("*"))}


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    """A book-method result folder of the book example, with joints (what simulate and animate read)."""
    root = tmp_path_factory.mktemp("result")
    assert main(["solve", BOOK, "--out", str(root / "res"), "--no-plots"]) == 0
    return root


# (id, argv with {out} for the output folder, the flag the message names)
BAD = [
    ("kp_negative", ["simulate", BOOK, "{dir}", "--kp", "-1"], "--kp"),
    ("kp_nan", ["simulate", BOOK, "{dir}", "--kp", "nan"], "--kp"),
    ("kd_inf", ["simulate", BOOK, "{dir}", "--kd", "inf"], "--kd"),
    ("torque_points_0", ["simulate", BOOK, "{dir}", "--torque-points", "0"], "--torque-points"),
    ("torque_points_float", ["simulate", BOOK, "{dir}", "--torque-points", "2.5"], "--torque-points"),
    ("torque_points_past_int", ["simulate", BOOK, "{dir}", "--torque-points", "4294967297"], "--torque-points"),
    ("torque_points_1e8", ["simulate", BOOK, "{dir}", "--torque-points", "100000000"], "--torque-points"),
    ("tolerance_nan", ["simulate", BOOK, "{dir}", "--tolerance", "nan"], "--tolerance"),
    ("tolerance_negative", ["simulate", BOOK, "{dir}", "--tolerance", "-1e-3"], "--tolerance"),
    ("tolerance_zero", ["simulate", BOOK, "{dir}", "--tolerance", "0"], "--tolerance"),
    ("fps_inf", ["animate", BOOK, "{dir}", "--fps", "inf"], "--fps"),
    ("fps_zero", ["animate", BOOK, "{dir}", "--fps", "0"], "--fps"),
    ("fps_huge", ["animate", BOOK, "{dir}", "--fps", "1e308"], "--fps"),
    ("samples_1", ["animate", BOOK, "{dir}", "--samples", "1"], "--samples"),
    ("samples_past_grid", ["animate", BOOK, "{dir}", "--samples", "100000"], "--samples"),
    ("video_suffix", ["animate", BOOK, "{dir}", "--video", "{out}.avi"], "--video"),
    ("delta_inf", ["sensitivity", BOOK, "--wrt", "object.mass", "--delta", "inf", "--out", "{out}"], "--delta"),
    ("delta_nan", ["sensitivity", BOOK, "--wrt", "object.mass", "--delta", "nan", "--out", "{out}"], "--delta"),
    ("delta_zero", ["sensitivity", BOOK, "--wrt", "object.mass", "--delta", "0", "--out", "{out}"], "--delta"),
    ("wrt_twice", ["sensitivity", BOOK, "--wrt", "object.mass", "--wrt", "object.mass", "--out", "{out}"], "--wrt"),
    ("wrt_1000", ["sensitivity", BOOK, *["--wrt", "object.mass", "--wrt", "gravity"] * 500, "--out", "{out}"], "--wrt"),
    ("wrt_pose_jump", ["sensitivity", BOOK, "--wrt", "phases[1].trajectory.z.start", "--out", "{out}"],
     "--wrt phases[1].trajectory.z.start"),
    ("max_iter_2_32", ["solve", BOOK, "--out", "{out}", "--solver-option", "ipopt.max_iter=4294967296"], "--solver-option"),
    ("max_iter_2_32_plus_1", ["solve", BOOK, "--out", "{out}", "--solver-option", "ipopt.max_iter=4294967297"],
     "--solver-option"),
    ("max_iter_2_31", ["solve", BOOK, "--out", "{out}", "--solver-option", "ipopt.max_iter=2147483648"], "--solver-option"),
    ("fatrop_max_iter_2_31", ["solve", BOOK, "--method", "collocation", "--out", "{out}", "--solver", "fatrop",
                              "--solver-option", "fatrop.max_iter=2147483648"], "--solver-option"),
    ("solver_option_5000_digits", ["solve", BOOK, "--out", "{out}", "--solver-option", "ipopt.max_iter=" + "9" * 5000],
     "--solver-option"),
    ("memory_budget_nan", ["solve", BOOK, "--out", "{out}", "--memory-budget", "nan"], "--memory-budget"),
]


@pytest.mark.parametrize("argv, flag", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_argument_exits_2_naming_the_flag_before_any_work(argv, flag, result, tmp_path, capsys):
    out = tmp_path / "out"
    capsys.readouterr()
    before = _snapshot(result)
    tic = time.perf_counter()
    code, stdout, err = run([a.replace("{out}", str(out)).replace("{dir}", str(result / "res")) for a in argv], capsys)
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and flag in err and "expected" in err, err
    assert "Traceback" not in err and "unexpected" not in err
    assert _untouched(tmp_path), sorted(p.name for p in tmp_path.iterdir())
    assert _snapshot(result) == before  # the result folder read, its lock not even taken
    assert time.perf_counter() - tic < 5.0  # refused before the work, not after it


def test_integer_options_stop_at_the_c_int(capsys, tmp_path):
    """2³¹ − 1 is the largest max_iter the solver gets; the message says the C type's range."""
    from ocp.errors import SpecError
    from ocp.spec.solvers import check_solver_options

    assert check_solver_options("ipopt", {"ipopt.max_iter": 2**31 - 1}) == {"ipopt.max_iter": 2**31 - 1}
    for value in (2**31, 2**32, 2**32 + 1, 10**30):
        with pytest.raises(SpecError, match=r"\[0, 2147483647\] \(the solver's C int\)") as info:
            check_solver_options("ipopt", {"ipopt.max_iter": value})
        assert info.value.path == "collocation.solver_options.ipopt.max_iter"
    with pytest.raises(SpecError, match="fatrop.max_iter"):
        check_solver_options("fatrop", {"fatrop.max_iter": 2**31})


def test_sensitivity_parameter_count_is_in_the_budget():
    """A thousand parameters of a fine grid: refused naming --wrt, the estimate and the limit."""
    from ocp.spec.budget import check_run
    from ocp.errors import SpecError
    from ocp.spec import load

    spec = load(BOOK)
    check_run(spec, parameters=14, joints=2)  # what the shipped examples differentiate in
    with pytest.raises(SpecError) as info:
        check_run(spec, parameters=1000, joints=2)
    msg = str(info.value)
    assert info.value.path == "--wrt" and "1,000 parameters" in msg and "memory budget of" in msg and "GB" in msg


def test_torque_points_and_drawn_samples_are_in_the_budget(monkeypatch):
    from ocp.spec.budget import check_run
    from ocp.errors import SpecError
    from ocp.spec import load

    spec = load(BOOK)  # 8 001 output samples
    check_run(spec, torque_points=8001, samples=8001)
    for kw, flag in ((dict(torque_points=8002), "--torque-points"), (dict(samples=8002), "--samples")):
        with pytest.raises(SpecError, match="8,001") as info:
            check_run(spec, **kw)
        assert info.value.path == flag
    monkeypatch.setenv("OCP_MEMORY_BUDGET_GB", "0.16")
    with pytest.raises(SpecError, match="budget of 0.16 GB") as info:
        check_run(spec, torque_points=8001)
    assert info.value.path == "--torque-points"


def test_video_naming_a_folder_is_refused_before_the_html(tmp_path, capsys):
    out = tmp_path / "res"
    assert run(["solve", BOOK, "--out", out, "--no-plots"], capsys)[0] == 0
    before = sorted(p.name for p in out.iterdir())
    (tmp_path / "clips").mkdir()
    code, _, err = run(["animate", BOOK, out, "--video", tmp_path / "clips"], capsys)
    assert code == 2 and "--video" in err and "existing folder" in err, err
    assert sorted(p.name for p in out.iterdir()) == before  # no animation.html
    code, _, err = run(["animate", BOOK, out, "--out", tmp_path / "clips"], capsys)
    assert code == 2 and "--out" in err
    assert not list((tmp_path / "clips").iterdir())


def test_unexpected_error_after_the_commit_does_not_claim_nothing_written(tmp_path, capsys, monkeypatch):
    from ocp.cli import runs

    def boom(*a, **k):
        raise RuntimeError("a bug in the report")
    monkeypatch.setattr(runs, "_print_solved", boom)
    out = tmp_path / "out"
    code, _, err = run(["solve", BOOK, "--out", out, "--no-plots", "--no-joints"], capsys)
    assert code == 1 and "a bug in the report" in err
    assert "nothing written" not in err and f"{out} written before it" in err
    assert (out / "summary.json").is_file()


def test_printable_escapes_what_would_act_on_the_terminal():
    from ocp.core.names import printable

    assert printable("arm1 → ü, 5 N·m") == "arm1 → ü, 5 N·m"
    assert printable("a\x1b[2Jb\rc\u202ed\u2028e\x00") == "a\\x1b[2Jb\\rc\\u202ed\\u2028e\\x00"


def test_control_characters_of_a_path_are_not_printed(tmp_path, capsys):
    bad = tmp_path / "spec\x1b[2J\r\u202e.yaml"
    code, out, err = run(["validate", bad], capsys)
    assert code == 2 and "\\x1b[2J" in err and "\\u202e" in err
    assert not any(ch in out + err for ch in "\x1b\r\u202e")


def test_good_arguments_still_parse():
    from ocp.cli.parser import _parser

    args = _parser().parse_args(["simulate", BOOK, "d", "--kp", "2000", "--kd", "0", "--torque-points", "2",
                                 "--tolerance", "1e-3"])
    assert (args.kp, args.kd, args.torque_points, args.tolerance) == (2000.0, 0.0, 2, 1e-3)
    args = _parser().parse_args(["animate", "d", "--fps", "12.5"])
    assert args.fps == 12.5
    args = _parser().parse_args(["sensitivity", BOOK, "--delta", "0.05", "--out", "o"])
    assert args.delta == 0.05

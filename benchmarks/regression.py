"""Refactoring guard: every number of the shipped examples against an earlier revision's.

A change that only reshapes the code (modules, packages, the hand-off between layers) must leave
every nominal, sensitivity and sweep table as it was. This script checks that. It runs the same
command lines with the sources of an earlier revision (a ``git worktree``, with the compiled
bridge of this checkout's ``.venv``) and with the working tree. Then it compares every numeric
column of what they wrote: ``nominal.csv``, ``sensitivity.csv`` and ``sweep.csv``.

It is a tool, not a test. The reference here is the code's own earlier output, which is the
right check for a refactoring and the wrong one for correctness. The tests check correctness
against closed forms, other methods and numeric Pinocchio.

Usage::

    .venv/bin/python benchmarks/regression.py REV [--tol 1e-12] [--keep DIR]

It exits 0 when every column agrees to ``--tol``, relative to the column's largest magnitude
(at least 1), and 1 otherwise, naming the file and the column.
"""
from __future__ import annotations

import argparse
import csv
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ["book_linear", "book_linear_damped", "planar_two_arm", "spatial_three_arm", "two_panda_ur5"]
# (label, argument list relative to the repository, the file to compare)
# (the showcase by collocation is left out: its adaptive mesh takes minutes)
CASES = [(f"{name}-{method}", ["solve", f"models/{name}.yaml", "--method", method, "--no-plots"], "nominal.csv")
         for name in EXAMPLES for method in ("book", "collocation") if (name, method) != ("two_panda_ur5", "collocation")]
CASES += [
    ("sensitivity-book", ["sensitivity", "models/book_linear.yaml", "--method", "book", "--no-plots",
                          "--wrt", "object.mass", "--wrt", "elastic.connections[0].stiffness"], "sensitivity.csv"),
    ("sensitivity-collocation", ["sensitivity", "models/planar_two_arm.yaml", "--method", "collocation",
                                 "--no-plots", "--wrt", "object.mass"], "sensitivity.csv"),
    ("sweep-book", ["sweep", "models/book_linear.yaml", "--set", "object.mass=20:40:3", "--workers", "1"],
     "sweep.csv"),
]


def _env(src: Path) -> dict:
    """The environment that runs ``python -m ocp`` from the sources in ``src``."""
    site = Path(sysconfig.get_paths()["purelib"])
    env = dict(os.environ, PYTHONPATH=str(src), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
               LD_LIBRARY_PATH=os.pathsep.join([str(site / "cmeel.prefix" / "lib"), str(site / "casadi"),
                                                os.environ.get("LD_LIBRARY_PATH", "")]))
    return env


def _with_bridge(src: Path) -> None:
    """Put this venv's compiled bridge beside the sources (the package is imported from ``src``)."""
    site = Path(sysconfig.get_paths()["purelib"])
    for so in (site / "ocp").glob("_pinbridge*.so"):
        shutil.copy2(so, src / "ocp" / so.name)


def _run(src: Path, out: Path, cases) -> dict[str, Path]:
    """Run every case with the sources in ``src``; the file each one wrote, by label."""
    written = {}
    for label, args, name in cases:
        target = out / label
        cmd = [sys.executable, "-m", "ocp", *args, "--out", str(target)]
        r = subprocess.run(cmd, cwd=ROOT, env=_env(src), capture_output=True, text=True)
        if r.returncode != 0:
            print(f"{label}: exit {r.returncode} with {src}: {r.stderr.strip()[-300:]}", file=sys.stderr)
            continue
        written[label] = target / name
    return written


#: Columns that measure the run, not the result (times, which worker, what was reused).
RUN_COLUMNS = {"time", "cpu", "worker", "warm", "reused", "build", "solve"}


def _columns(path: Path) -> dict[str, np.ndarray]:
    """The numeric result columns of a CSV file, by header name (text and run columns left out)."""
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    head, body = rows[0], rows[1:]
    out = {}
    for j, name in enumerate(head):
        if name in RUN_COLUMNS:
            continue
        try:
            out[name] = np.array([float(r[j]) if r[j] != "" else np.nan for r in body])
        except ValueError:
            continue
    return out


def compare(old: Path, new: Path, tol: float) -> list[str]:
    """The columns of ``new`` that differ from ``old`` by more than ``tol`` (relative), as lines."""
    a, b = _columns(old), _columns(new)
    bad = [f"{new.name}: column {c} is missing" for c in a if c not in b]
    bad += [f"{new.name}: column {c} is new" for c in b if c not in a]
    for c in sorted(set(a) & set(b)):
        x, y = a[c], b[c]
        if x.shape != y.shape:
            bad.append(f"{new.name}: column {c} has {y.size} rows, was {x.size}")
            continue
        scale = max(1.0, float(np.nanmax(np.abs(x))) if np.isfinite(x).any() else 1.0)
        same_nan = np.array_equal(np.isnan(x), np.isnan(y))
        err = float(np.nanmax(np.abs(x - y))) / scale if np.isfinite(x - y).any() else 0.0
        if not same_nan or err > tol:
            bad.append(f"{new.name}: column {c} differs by {err:.3g} relative")
    return bad


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev", help="the earlier revision (a commit, tag or branch)")
    ap.add_argument("--tol", type=float, default=1e-12, help="largest relative difference of a column")
    ap.add_argument("--keep", help="keep both runs' folders here (default: a temporary folder, removed)")
    ap.add_argument("--only", action="append", default=[], help="run only this case (repeatable)")
    args = ap.parse_args(argv)
    cases = [c for c in CASES if not args.only or c[0] in args.only]
    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="ocp-regression-"))
    tree = work / "old-sources"
    subprocess.run(["git", "worktree", "add", "--detach", str(tree), args.rev], cwd=ROOT, check=True,
                   capture_output=True)
    try:
        _with_bridge(tree)
        old = _run(tree, work / "old", cases)
        new = _run(ROOT, work / "new", cases)
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, capture_output=True)
    bad = [f"{label}: not written by both revisions" for label, _, _ in cases if label not in old or label not in new]
    for label in sorted(set(old) & set(new)):
        bad += [f"{label}: {line}" for line in compare(old[label], new[label], args.tol)]
    for line in bad:
        print(line)
    print(f"{len(bad)} differences in {len(cases)} cases" if bad else
          f"all {len(cases)} cases agree to {args.tol:g} relative")
    if not args.keep:
        shutil.rmtree(work, ignore_errors=True)
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The collocation's cross-field checks run at load only: ``ocp solve`` refuses with exit 2.

The collocation once repeated these checks when it built the NLP (exit 1, "unexpected
SpecError"); they now live in the spec layer alone.  Each case is one the collocation no
longer checks itself; the solve must stop at load, before anything is built or written.
"""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from collocation_setup import collocate
from test_hostile_specs import CASES, ROOT, _write

# the checks removed from ocp/methods/collocation/problem.py (bounds, effort) and the internal-force target
REMOVED = ["bound_unknown_contact", "bound_coord_not_in_space", "bound_unknown_phase", "free_phases_unknown",
           "effort_without_joint_space", "internal_force_no_grip"]


@pytest.mark.parametrize("name", REMOVED)
def test_solve_refuses_at_load_with_exit_2(name, tmp_path):
    case = next(c for c in CASES if c[0] == name)
    path = _write(case, tmp_path)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    p = subprocess.run([sys.executable, "-m", "ocp", "solve", str(path), "--method", "collocation", "--out", str(out),
                        "--no-plots"], capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path)
    text = p.stdout + p.stderr
    assert p.returncode == 2, text
    assert case[2] in text and "Traceback" not in text and "unexpected" not in text
    assert not out.exists() or not any(out.iterdir())  # refused before any file was written


@pytest.mark.parametrize("overrides, path", [
    (dict(mode="optimal", objective={"coordination": 1.0}, bounds=[{"contact": "arm9", "coord": "z", "upper": 0.0}]),
     "collocation.bounds[0].contact"),
    (dict(mode="optimal", objective={"coordination": 1.0}, free_phases=["nope"]), "collocation.free_phases[0]"),
    (dict(mode="optimal", objective={"internal_force": 1.0}, free_phases=["gripping", "lifting", "motion"]),
     "collocation.objective.internal_force"),
])
def test_python_overrides_pass_the_same_checks(overrides, path):
    from ocp.errors import SpecError
    from ocp.spec import load

    spec = load(ROOT / "models" / "book_linear.yaml")
    with pytest.raises(SpecError) as info:
        collocate(spec, intervals=10, **overrides)
    assert info.value.path == path

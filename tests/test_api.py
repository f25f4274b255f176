"""The public names of ``import ocp``: the few a script needs, and nothing heavy on import."""
from __future__ import annotations

import subprocess
import sys
from importlib import metadata
from pathlib import Path

import ocp
import numpy as np
from closed_forms import away_from_boundaries, book_undamped

MODELS = Path(__file__).resolve().parents[1] / "models"


def test_the_package_exports_load_solve_the_result_the_errors_and_its_version():
    assert set(ocp.__all__) == {"ModelError", "Nominal", "OcpError", "SolveError", "SpecError", "System",
                                "__version__", "load", "solve", "system_of"}
    assert ocp.__version__ == metadata.version("ocp-nominals")
    assert issubclass(ocp.SpecError, ocp.OcpError) and issubclass(ocp.SolveError, ocp.OcpError)
    from ocp.results.nominal import Nominal

    assert ocp.Nominal is Nominal
    system = ocp.system_of(MODELS / "book_linear.yaml")
    assert isinstance(system, ocp.System) and system.names == ("arm1", "arm2", "object")


def test_import_ocp_loads_no_method_no_casadi_and_no_figures():
    code = ("import sys, ocp; print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('casadi', 'matplotlib', 'scipy', 'pinocchio') or m.startswith(('ocp.methods', 'ocp.outputs'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_load_and_solve_from_the_package_give_the_book_example_closed_form():
    nom = ocp.solve(ocp.load(MODELS / "book_linear.yaml"), method="book", joints=False)
    mask = away_from_boundaries(nom.t, [1.0, 2.0], 1e-9)
    Y1, Y2, Y3, F1, F2 = book_undamped(nom.t)
    assert np.abs(nom["Y.arm1.z"] - Y1)[mask].max() < 1e-9
    assert np.abs(nom["F.arm1.z"] - F1)[mask].max() < 1e-6

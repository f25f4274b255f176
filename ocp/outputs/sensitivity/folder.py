"""A sensitivity run's result folder: the nominal's own files, ``sensitivity.csv`` and a summary section."""
from __future__ import annotations

import json
import os
from pathlib import Path

from ocp.results.nominal import write_files
from ocp.results.nominal.files import write_csv
from ocp.results.runfolder import write_json
from ocp.outputs.sensitivity import Sensitivity


def write_sensitivity_files(nominal, sens: Sensitivity, folder: str | os.PathLike, plots: bool = True) -> list[Path]:
    """Write the nominal (CSV, NPZ, ``summary.json``), ``sensitivity.csv`` (``t`` and every
    ``d(column)/d(parameter)``; units in ``summary.json`` → ``sensitivity.columns``) and, with
    ``plots``, the nominal's figures and one band figure per parameter, into ``folder`` (not sealed)."""
    folder = Path(folder)
    paths = write_files(nominal, folder)
    out = [write_csv(folder / "sensitivity.csv", sens.t, sens.table())]
    summary = json.loads(paths["summary"].read_text(encoding="utf-8"))
    summary["sensitivity"] = {**sens.summary(), "file": "sensitivity.csv"}
    write_json(paths["summary"], summary)
    if plots:
        from ocp.outputs.plots import write_figures
        from ocp.outputs.sensitivity.figures import write_band_figures

        out += write_figures(nominal, folder)
        out += write_band_figures(nominal, sens, folder)
    return [*paths.values(), *out]

"""What the commands share: the spec with the command line's options merged in, a solve
written into a run's private folder, and the lines that report it."""
from __future__ import annotations

import os
import sys
from pathlib import Path

from ocp.core import progress, interrupts as signals
from ocp.results import runfolder
from ocp.errors import ModelError, SolveError, SpecError
from ocp.core.names import printable


def _load(args):
    """The spec, with ``--memory-budget`` in force, ``--solver-option`` merged and checked, and
    the knobs sized by the spec (``--torque-points``, ``--samples``, ``--fps``) within the budget."""
    from ocp.spec.budget import check_run
    from ocp.spec import load, with_collocation

    if getattr(args, "memory_budget", None):
        os.environ["OCP_MEMORY_BUDGET_GB"] = args.memory_budget
    with progress.stage("loading the spec"):
        spec = load(args.spec)
    extra = dict(getattr(args, "solver_option", None) or ())
    if extra:
        try:
            spec = with_collocation(spec, solver_options=extra)
        except SpecError as err:
            given = " ".join(f"{k}={v}" for k, v in extra.items())
            raise SpecError("--solver-option", f"{given}: {err}") from None
    check_run(spec, torque_points=getattr(args, "torque_points", None),
              samples=getattr(args, "samples", None), fps=getattr(args, "fps", None))
    return spec


def _options(args) -> dict:
    opts = {}
    if getattr(args, "solver", None):
        opts["solver"] = args.solver
    if getattr(args, "verbose", False):
        opts["verbose"] = True
    return opts


def _options_for(method: str, options: dict) -> dict:
    """The command line's method options (``_options``) where the method takes options, else none
    (``--solver`` is the collocation's; the book ignores it)."""
    from ocp.methods import get

    return options if get(method).accepts_options else {}


def _spec_record(spec, copied: dict | None) -> dict:
    """What a head record says of its spec: name, hash and file (the copy in the run if any)."""
    return copied or {"name": spec.name, "hash": spec.hash,
                      "file": str(Path(spec._source).resolve()) if spec._source else ""}


def _solve_into(folder: Path, spec, method: str, joints: bool, plots: bool, options: dict,
                animation: bool = False):
    """Solve and write the result into ``folder`` (a private run folder, sealed here).

    The spec and the files it names are copied into ``folder/spec/`` first (:mod:`ocp.cli.runcopy`),
    so that the run is self-contained; its head record names the copy.
    Returns ``(nominal, None)`` on success, ``(None, error)`` when the method failed or ended
    other than "solved": then ``FAILED.json`` (and the partial result) is what ``folder`` holds.
    """
    from ocp.results import nominal as nominal_io
    from ocp.cli.runcopy import copy_spec
    from ocp.pipeline import solve

    folder.mkdir(parents=True, exist_ok=True)
    about = _spec_record(spec, copy_spec(spec, folder))
    try:
        nom = solve(spec, method=method, joints=joints, **_options_for(method, options))
    except (SolveError, ModelError) as err:
        signals.check_interrupted()  # a solver that swallowed Ctrl-C is no solver failure
        nominal_io.write_failure_files(folder, err, getattr(err, "partial", None), spec_info=about)
        runfolder.seal(folder, "FAILED.json")
        return None, err
    signals.check_interrupted()
    if not nom.meta.status.ok:
        err = SolveError(f"{method} ended {nom.meta.status.value!r}, not 'solved'",
                         partial=nom, status=nom.meta.status)
        nominal_io.write_failure_files(folder, err, nom, spec_info=about)
        runfolder.seal(folder, "FAILED.json")
        return nom, err
    with progress.stage("writing files"):
        nominal_io.write_files(nom, folder)
    if plots:
        with progress.stage("figures"):
            from ocp.outputs.plots import write_figures

            write_figures(nom, folder)
    if animation:
        with progress.stage("animation"):
            from ocp.outputs.animate import animate
            from ocp.pipeline import system_of

            animate(system_of(spec), folder, nominal=nom, simulation=False)
    runfolder.seal(folder, "summary.json", extra={"spec": about})
    return nom, None


#: How the last line orders a folder's files: its record, the tables, figures, pages, folders.
_ORDER = {".json": 1, ".md": 1, ".csv": 2, ".npz": 2, ".jsonl": 2, ".png": 3, ".html": 4, ".gif": 4, ".mp4": 4}


def _wrote(folder: Path, record: str = "summary.json", only=None, first=()) -> str:
    """The last line of a command: ``wrote DIR: <its main files>``, from the record's manifest.

    ``only``: the names to list, in their order (a command that added files to a folder);
    ``first``: names listed before the others (the file a reader opens first).  Subfolders are
    named with a slash.
    """
    import json

    try:
        listed = json.loads((folder / record).read_text()).get("manifest") or {}
    except (OSError, ValueError, AttributeError):
        listed = {}
    names = {n.split("/")[0] + "/" if "/" in n else n for n in listed} | ({record} if only is None else set())
    rank = {n: i for i, n in enumerate(first)}
    ordered = list(only) if only is not None else sorted(
        names, key=lambda n: (rank.get(n, len(rank)), n != record, n.endswith("/"), _ORDER.get(Path(n).suffix, 5), n))
    return printable(f"wrote {folder}: {', '.join(ordered)}")


def _print_solved(nom, method: str, spec, where: Path) -> None:
    from ocp.outputs.report import solve_lines

    print("\n".join(solve_lines(nom, method, spec.name, where)))


def _failed(err: SolveError | ModelError, method: str, spec, where: Path, nom=None) -> None:
    """Print a failure: the partial result's residuals and notes, then one line on stderr."""
    if nom is not None:
        _print_solved(nom, method, spec, where)
    status = getattr(err, "status", None)
    print(printable(f"ocp: {method} failed{f' ({status.value})' if status is not None else ''}: {err} "
                    f"(recorded in {where / 'FAILED.json'})"), file=sys.stderr)

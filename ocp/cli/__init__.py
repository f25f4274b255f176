"""``ocp solve / compare / simulate / animate / sensitivity / sweep / validate / reach / schema / plot / export``.

- ``solve``: the nominal of a spec (book or collocation) → CSV, NPZ, ``summary.json``, figures;
- ``compare``: both methods and their differences (``comparison.md``/``.json``, overlays), and
  whether each run is realizable (its forward simulation; ``--no-simulation`` skips it);
- ``simulate``: the arms and the object forward under a result folder's nominal torques (with
  ``--torque-points K`` the book's stabilized variant, ``--out DIR2`` its motion as a run of its own);
- ``animate``: a result folder in 3-D, an offline HTML page (optionally a GIF or MP4);
- ``sensitivity``: a nominal and its derivatives in spec parameters (``sensitivity.csv``,
  band figures, which uncertainty moves the torques most);
- ``sweep``: many nominals over a grid or a sample of spec parameters, on a process pool or
  Dask, one table (docs/sweep.md);
- ``validate``: load and check a spec, nothing solved (every arm must reach its start pose);
- ``reach``: the inverse kinematics of every arm along the task before solving (reachability,
  nearest joint limit, manipulability, a suggested ``q_guess``), a table on stdout;
- ``schema``: the JSON Schema of a spec file;
- ``plot``: redraw a result folder's figures from its files (``--book``: the book's Figs. 27–31);
- ``export``: a result folder's nominal for ROS 2, a rosbag2 (joint states, contact wrenches,
  TF) or one ``JointTrajectory`` YAML per arm (docs/ros2.md).

Every command that writes into a result folder (solve, compare, simulate, plot, and animate
without ``--out``) builds its result in a private folder beside the target and swaps it in
whole (:mod:`ocp.results.runfolder`): the folder holds one complete run, whose ``summary.json`` (``comparison.json`` for compare) lists every file with
its SHA-256, or a failed run (``FAILED.json``, with ``nominal.partial.csv`` when there is a
partial result), never a mix of two runs.

Progress and output: a long command shows what it is doing on stderr, only when stderr is a
terminal, as one updating line with the elapsed time (``--quiet``: none; ``--verbose``: a log
line per stage instead, see :mod:`ocp.cli.progress`), and its last line on stdout names the
folder and the files it wrote.  A mistyped flag is answered with the closest flag of its
subcommand.

Exit codes:

- 0: success;
- 1: a method failed or ended other than "solved" ("acceptable", infeasible, iteration limit,
  NaN): the status and the worst violations are printed and the run is recorded as a failure
  (``FAILED.json``); also an unexpected error or lack of memory (one line, which says whether
  the output folder was written before it);
- 2: a bad spec, bad arguments or an unusable output folder (an existing file, unwritable,
  a folder of other files, a result folder whose files don't match its manifest); arguments
  are checked before any spec is solved or any folder touched;
- 3: another run is writing the same output folder (it is named: pid, command, start time);
- 130 / 143: interrupted by SIGINT (Ctrl-C) / SIGTERM: nothing written, the folder as it was.
"""
from __future__ import annotations

import json
import os
import sys

from ocp.results import runfolder
from ocp.core import interrupts as signals
from ocp.errors import ModelError, OcpError, SolveError, SpecError
from ocp.core.names import printable
from ocp.cli.common import _load
from ocp.cli.export import _export
from ocp.cli.parser import _parser, check_arguments
from ocp.cli.progress import reporting
from ocp.cli.reach import _reach
from ocp.cli.runs import _animate, _compare, _plot, _simulate, _solve
from ocp.cli.studies import _sensitivity, _sweep

#: The commands that ``main`` hands the parsed arguments to (``schema`` and ``validate`` are
#: answered in :func:`_dispatch` itself).
COMMANDS = {"solve": _solve, "compare": _compare, "simulate": _simulate, "plot": _plot,
            "animate": _animate, "sweep": _sweep, "sensitivity": _sensitivity, "export": _export,
            "reach": _reach}


def _dispatch(args) -> int:
    if args.command == "schema":
        from ocp.spec import json_schema

        print(json.dumps(json_schema(), indent=2))
    elif args.command == "validate":
        spec = _load(args)
        if any(c.arm is not None for c in spec.contacts):  # no arms: no IK, nor the compiled bridge
            from ocp.outputs.reach import check_start
            from ocp.pipeline import system_of

            check_start(system_of(spec))  # the IK of every arm at its start pose (SpecError naming the arm)
        print(f"{printable(args.spec)}: valid ({spec.space}, {len(spec.contacts)} contacts, "
              f"{len(spec.phases)} phases, hash {spec.hash[:12]})")
        if spec.reference == "loaded":  # the poses are measured: say which unloaded state they give
            from ocp.pipeline import loaded_reference

            print(printable(f"  {loaded_reference(spec).describe()}"))
    else:
        return COMMANDS[args.command](args)
    return 0


def _targets(args) -> list[str]:
    """The paths a command may write: its output folder or file (and a video)."""
    paths = [getattr(args, "out", None), getattr(args, "video", None)]
    if args.command in ("simulate", "plot") or (args.command == "animate" and not args.out):
        given = getattr(args, "paths", None)  # [SPEC] DIR
        paths.append(given[-1] if given else getattr(args, "dir", None))
    return [p for p in paths if p]


def _state(path: str):
    """What tells a written path from an untouched one: its inode and modification time (a run
    folder is swapped in by a rename, a file replaced atomically, a sweep's journal grows)."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_dev, st.st_ino, st.st_mtime_ns


def _written(before: dict) -> str:
    """``'; nothing written'``, or which of the targets changed since ``before``."""
    changed = [p for p, st in before.items() if _state(p) != st]
    if not changed:
        return "; nothing written"
    return f"; {', '.join(printable(p) for p in changed)} written before it (see the run's summary.json or FAILED.json)"


def main(argv=None) -> int:
    """Run the ``ocp`` command line on ``argv``; the exit code (see the module docstring)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = _parser().parse_args(argv)  # a bad option exits 2 here, with one line naming it
    args.command_line = " ".join(["ocp", *argv])  # what a second run is told holds the folder
    before = {p: _state(p) for p in _targets(args)}
    try:
        with signals.interrupts():
            try:
                check_arguments(args)
                with reporting(args) as args.reporter:  # stages on stderr (ocp.cli.progress)
                    return _dispatch(args)
            except Exception:
                signals.check_interrupted()  # CasADi turns a signal into its own RuntimeError
                raise
    except signals.Interrupted as sig:
        if sig.written is not None:
            print(f"ocp: interrupted by {sig} after the run was complete; {printable(sig.written)} holds it",
                  file=sys.stderr)
        else:
            print(f"ocp: interrupted by {sig}; nothing written, the output folder is as it was",
                  file=sys.stderr)
        return sig.exit_code
    except BrokenPipeError:  # e.g. `ocp schema | head`
        sys.stderr.close()
        return 0
    except SpecError as err:
        what = "arguments" if str(err.path).startswith(("-", "<arguments>")) else "spec"
        print(f"ocp: invalid {what}: {printable(err)}", file=sys.stderr)
        return 2
    except runfolder.BusyError as err:
        print(f"ocp: {printable(err)}", file=sys.stderr)
        return runfolder.EXIT_BUSY
    except (SolveError, ModelError) as err:  # e.g. a simulation that diverged
        print(f"ocp: failed: {printable(err)}", file=sys.stderr)
        return 1
    except (OcpError, FileNotFoundError) as err:
        print(f"ocp: {printable(err)}", file=sys.stderr)
        return 2
    except MemoryError:
        print("ocp: out of memory (lower the problem size or raise --memory-budget)" + _written(before),
              file=sys.stderr)
        return 1
    except Exception as err:  # noqa: BLE001 (a bug: one line, not a traceback; what was written said)
        print(f"ocp: unexpected {type(err).__name__}: {printable(err)}" + _written(before), file=sys.stderr)
        return 1

"""``ocp solve / compare / simulate / animate / sensitivity / sweep / validate / schema / plot``.

- ``solve``: the nominal of a spec (book or collocation) → CSV, NPZ, ``summary.json``, figures;
- ``compare``: both methods and their differences (``comparison.md``/``.json``, overlays);
- ``simulate``: the arms and the object forward under a result folder's nominal torques;
- ``animate``: a result folder in 3-D, an offline HTML page (optionally a GIF or MP4);
- ``sensitivity``: a nominal and its derivatives in spec parameters (``sensitivity.csv``,
  band figures, which uncertainty moves the torques most);
- ``sweep``: many nominals over a grid or a sample of spec parameters, on a process pool or
  Dask, one table (docs/sweep.md);
- ``validate``: load and check a spec, nothing solved;
- ``schema``: the JSON Schema of a spec file;
- ``plot``: redraw a result folder's figures from its files.

Every command that writes into a result folder (solve, compare, simulate, plot, and animate
without ``--out``) builds its result in a private folder beside the target and swaps it in
whole (:mod:`ocp.runfolder`): the folder holds one complete run, whose ``summary.json`` (``comparison.json`` for compare) lists every file with
its SHA-256, or a failed run (``FAILED.json``, with ``nominal.partial.csv`` when there is a
partial result), never a mix of two runs.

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
from pathlib import Path

from . import runfolder, signals
from .cli_parser import _parser, check_arguments
from .errors import ModelError, OcpError, SolveError, SpecError
from .names import printable


def _load(args):
    """The spec, with ``--memory-budget`` in force, ``--solver-option`` merged and checked, and
    the knobs sized by the spec (``--torque-points``, ``--samples``, ``--fps``) within the budget."""
    from .budget import check_run
    from .spec import load, with_collocation

    if getattr(args, "memory_budget", None):
        os.environ["OCP_MEMORY_BUDGET_GB"] = args.memory_budget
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


def _spec_record(spec, copied: dict | None) -> dict:
    """What a head record says of its spec: name, hash and file (the copy in the run if any)."""
    return copied or {"name": spec.name, "hash": spec.hash,
                      "file": str(Path(spec._source).resolve()) if spec._source else ""}


def _solve_into(folder: Path, spec, method: str, joints: bool, plots: bool, options: dict,
                animation: bool = False):
    """Solve and write the result into ``folder`` (a private run folder, sealed here).

    The spec and the files it names are copied into ``folder/spec/`` first (:mod:`ocp.runcopy`),
    so that the run is self-contained; its head record names the copy.
    Returns ``(nominal, None)`` on success, ``(None, error)`` when the method failed or ended
    other than "solved": then ``FAILED.json`` (and the partial result) is what ``folder`` holds.
    """
    from . import nominal as nominal_io
    from .runcopy import copy_spec
    from .solve import solve

    folder.mkdir(parents=True, exist_ok=True)
    about = _spec_record(spec, copy_spec(spec, folder))
    try:
        nom = solve(spec, method=method, joints=joints, **(options if method == "collocation" else {}))
    except (SolveError, ModelError) as err:
        signals.check_interrupted()  # a solver that swallowed Ctrl-C is no solver failure
        nominal_io.write_failure_files(folder, err, getattr(err, "partial", None), spec=about)
        runfolder.seal(folder, "FAILED.json")
        return None, err
    signals.check_interrupted()
    if not nom.meta.status.ok:
        err = SolveError(f"{method} ended {nom.meta.status.value!r}, not 'solved'",
                         partial=nom, status=nom.meta.status)
        nominal_io.write_failure_files(folder, err, nom, spec=about)
        runfolder.seal(folder, "FAILED.json")
        return nom, err
    nominal_io.write_files(nom, folder)
    if plots:
        from .plots import write_figures

        write_figures(nom, folder)
    if animation:
        from .animate import animate

        animate(spec, folder, nominal=nom, simulation=False)
    runfolder.seal(folder, "summary.json", extra={"spec": about})
    return nom, None


def _print_solved(nom, method: str, spec, where: Path) -> None:
    from .report import solve_lines

    print("\n".join(solve_lines(nom, method, spec.name, where)))


def _failed(err: SolveError | ModelError, method: str, spec, where: Path, nom=None) -> None:
    """Print a failure: the partial result's residuals and notes, then one line on stderr."""
    if nom is not None:
        _print_solved(nom, method, spec, where)
    status = getattr(err, "status", None)
    print(printable(f"ocp: {method} failed{f' ({status.value})' if status is not None else ''}: {err} "
                    f"(recorded in {where / 'FAILED.json'})"), file=sys.stderr)


def _solve(args) -> int:
    spec = _load(args)
    with runfolder.Run(args.out, command=args.command_line) as run:
        nom, err = _solve_into(run.dir, spec, args.method, not args.no_joints, not args.no_plots,
                               _options(args), animation=args.animate)
        out = run.commit("FAILED.json" if err else "summary.json")
    if err:
        _failed(err, args.method, spec, out, nom)
        return 1
    _print_solved(nom, args.method, spec, out)
    return 0


def _compare(args) -> int:
    from . import compare as compare_mod
    from .nominal import write_failure_files
    from .plots import write_comparison_figures

    spec = _load(args)
    joints = not args.no_joints
    with runfolder.Run(args.out, command=args.command_line) as run:
        a, ea = _solve_into(run.dir / "book", spec, "book", joints, True, {})
        b, eb = _solve_into(run.dir / "collocation", spec, "collocation", joints, True, _options(args))
        if ea or eb:
            which = [f"{m}: {e}" for m, e in (("book", ea), ("collocation", eb)) if e]
            write_failure_files(run.dir, SolveError("; ".join(which),
                                                    status=getattr(ea or eb, "status", None)),
                                spec=_spec_record(spec, None))
            out = run.commit("FAILED.json")
        else:
            cmp_ = compare_mod.compare(a, b, boundary_exclusion=2 * (a.t[1] - a.t[0]),
                                       labels=("book", "collocation"), spec=spec)
            compare_mod.write(cmp_, run.dir)
            write_comparison_figures(a, b, run.dir)
            out = run.commit("comparison.json")
    for method, nom, err in (("book", a, ea), ("collocation", b, eb)):
        if err:
            _failed(err, method, spec, out / method, nom)
        else:
            _print_solved(nom, method, spec, out / method)
    if ea or eb:
        return 1
    print(cmp_.to_markdown())
    return 0


def _checked(folder):
    """The result folder ``folder`` checked whole (:func:`ocp.folder_reader.read_verified`):
    nothing it holds is read unless its manifest lists it, and it holds nothing else."""
    return runfolder.read_verified(folder, "summary.json")


def _dir_and_spec(args) -> None:
    """``[SPEC] DIR`` of ``args.paths`` into ``args.dir`` and ``args.spec`` (None: the run's copy)."""
    if len(args.paths) > 2:
        raise SpecError("<arguments>", f"expected [SPEC] DIR, got {len(args.paths)} paths")
    args.dir = args.paths[-1]
    args.spec = args.paths[0] if len(args.paths) == 2 else None


def _spec_of(args, checked):
    """The spec given on the command line, else the run's own copy (``spec/`` of the folder),
    else the file its summary names; its hash must be the nominal's."""
    if args.spec is None:
        about = checked.record.get("spec")
        copy = about.get("file") if isinstance(about, dict) else None
        if isinstance(copy, str) and checked.has(copy):
            args.spec = str(checked.path(copy))
        else:
            args.spec = checked.record.get("spec_file")
            if not args.spec or not isinstance(args.spec, str):
                raise SpecError("<arguments>", f"{args.dir}/summary.json names no spec file; give "
                                f"it: ocp {args.command} SPEC DIR")
    spec = _load(args)
    expected = checked.record.get("spec_hash")
    if not isinstance(expected, str) or not expected:
        raise SpecError("<file>", f"{args.dir}/summary.json records no spec hash, so the spec "
                        "cannot be checked against it; solve again")
    if expected != spec.hash:
        raise SpecError("<file>", f"{args.dir} was computed from another spec (hash "
                        f"{expected[:12]}, this one {spec.hash[:12]})")
    return spec


def _simulate(args) -> int:
    from . import simulate as sim_mod
    from .nominal import read
    from .plots import write_simulation_figure
    from .report import simulate_header, simulate_lines, simulation_mode, verdict

    _dir_and_spec(args)
    checked = _checked(args.dir)
    nom = read(args.dir, checked)
    spec = _spec_of(args, checked)
    print("\n".join(simulate_header(spec.name, nom, Path(args.dir), args.kp, args.kd, args.torque_points)))
    with runfolder.Run(args.dir, update=True, command=args.command_line) as run:
        sim = sim_mod.simulate(spec, nom, kp=args.kp, kd=args.kd, torque_points=args.torque_points)
        signals.check_interrupted()
        paths = sim_mod.write(sim, nom, run.dir, args.kp, args.kd, args.torque_points, args.tolerance)
        png = write_simulation_figure(nom, sim, run.dir,
                                      simulation_mode(args.kp, args.kd, args.torque_points))
        out = run.commit("summary.json")
    files = [out / p.name for p in (paths["csv"], paths["json"], png)]
    print("\n".join(simulate_lines(nom, sim.deviation, args.tolerance, files)))
    tracks, sentence = verdict(sim.deviation, args.tolerance)
    if not tracks:
        print(printable(f"ocp: the simulation {sentence}; its files are in {out}"), file=sys.stderr)
        return 1
    return 0


def _plot(args) -> int:
    from .nominal import read
    from .plots import write_figures

    nom = read(args.dir, _checked(args.dir))  # names a failed run or a file that does not match
    with runfolder.Run(args.dir, update=True, command=args.command_line) as run:
        names = [p.name for p in write_figures(nom, run.dir)]
        out = run.commit("summary.json")
    for name in names:
        print(printable(out / name))
    return 0


def _animate(args) -> int:
    from .animate import animate
    from .nominal import read

    _dir_and_spec(args)
    checked = _checked(args.dir)
    nom = read(args.dir, checked)  # names a failed run or a file that does not match the manifest
    spec = _spec_of(args, checked)
    options = dict(video=args.video, fps=args.fps, samples=args.samples,
                   simulation=not args.no_simulation, nominal=nom, checked=checked)
    if args.out:  # a file of its own: the result folder is only read
        written = animate(spec, args.dir, html=Path(args.out), **options)
    else:
        with runfolder.Run(args.dir, update=True, command=args.command_line) as run:
            written = animate(spec, run.dir, **options)
            out = run.commit("summary.json")
        written["html"] = out / written["html"].name
    for path in written.values():
        print(printable(path))
    return 0


def _sweep(args) -> int:
    from .sweep import parse_sample, parse_set, plan, sweep
    from .sweep.limits import check_scheduler, check_workers
    from .yamlio import load_file

    spec = _load(args)
    data = load_file(Path(args.spec))
    if args.solver_option:  # the same merge as --solver-option of solve, on the file's data
        col = data.setdefault("collocation", {}) or {}
        data["collocation"] = {**col, "solver_options": {**(col.get("solver_options") or {}),
                                                         **dict(args.solver_option)}}
    check_workers(args.workers)  # before anything is planned or the folder touched
    check_scheduler(args.scheduler)
    sample = parse_sample(args.sample)
    axes = [parse_set(text, box=sample is not None) for text in args.sets]
    variants = plan(spec, data, axes, args.method, sample, args.seed, _options(args))
    print(f"sweep: {len(variants)} variants of {spec.name}, each validated as it is run")
    try:
        res = sweep(spec, variants, args.out, method=args.method, options=_options(args),
                    workers=args.workers, scheduler=args.scheduler, dask_local=args.dask == "local",
                    keep_nominals=args.keep == "nominals", command=args.command_line,
                    report=lambda line: print(line, file=sys.stderr, flush=True),
                    definition={"set": list(args.sets), "sample": args.sample, "seed": args.seed})
    except signals.Interrupted as sig:  # the journal keeps what finished: say so, not "nothing written"
        print(f"ocp: interrupted by {sig}; {Path(args.out) / 'journal.jsonl'} keeps the finished "
              "variants, and a rerun into the same folder goes on from there", file=sys.stderr)
        return sig.exit_code
    print(f"{res.folder / 'sweep.csv'}: {len(res.rows)} variants, {res.solved} solved, {res.failed} "
          f"failed; {res.run} run ({res.skipped} already done) in {res.elapsed:.1f} s on {res.engine}")
    return 0 if res.failed == 0 else 1


def _sensitivity(args) -> int:
    from . import nominal as nominal_io
    from .sensitivity import sensitivities
    from .budget import check_run, joints_of
    from .parameters import parameters_of
    from .sensitivity.files import write_sensitivity_files
    from .trajectory import force_signals, pose_signals

    spec = _load(args)
    wrt = list(args.wrt) or list(spec.sensitivity.wrt)
    if not wrt:
        raise SpecError("--wrt", "expected at least one parameter path (--wrt object.mass), or sensitivity.wrt in the spec")
    delta = spec.sensitivity.delta if args.delta is None else args.delta
    twice = next((p for i, p in enumerate(args.wrt) if p in args.wrt[:i]), None)
    if twice is not None:
        raise SpecError("--wrt", f"expected each path once, got {twice!r} more than once")
    for path in args.wrt:
        try:
            parameters_of(spec, [path])
        except SpecError as err:
            raise SpecError(f"--wrt {path}", err.message) from None
    try:  # together: one leaf by two spellings, and a leaf that would make a pose jump
        theta = parameters_of(spec, wrt)
        pose_signals(spec, theta), force_signals(spec, theta)
    except SpecError as err:
        raise (SpecError(f"--wrt {err.path}", err.message) if args.wrt else
               SpecError("sensitivity.wrt", f"{err.path}: {err.message}")) from None
    check_run(spec, parameters=len(wrt), joints=0 if args.no_joints else joints_of(spec))
    with runfolder.Run(args.out, command=args.command_line) as run:
        from .runcopy import copy_spec

        about = _spec_record(spec, copy_spec(spec, run.dir))
        try:
            nom, sens = sensitivities(spec, wrt, method=args.method, delta=delta, joints=not args.no_joints,
                                      **(_options(args) if args.method == "collocation" else {}))
        except (SolveError, ModelError) as err:
            signals.check_interrupted()
            nominal_io.write_failure_files(run.dir, err, getattr(err, "partial", None), spec=about)
            out = run.commit("FAILED.json")
            _failed(err, args.method, spec, out, getattr(err, "partial", None))
            return 1
        signals.check_interrupted()
        write_sensitivity_files(nom, sens, run.dir, plots=not args.no_plots)
        runfolder.seal(run.dir, "summary.json", extra={"spec": about})
        out = run.commit("summary.json")
    _print_solved(nom, args.method, spec, out)
    print(f"sensitivities in {len(sens.parameters)} parameters ({sens.timings['total']:.3g} s): "
          f"{printable(out / 'sensitivity.csv')}")
    print("\n".join(printable(line) for line in sens.lines()))
    return 0


def _dispatch(args) -> int:
    if args.command == "schema":
        from .spec import json_schema

        print(json.dumps(json_schema(), indent=2))
    elif args.command == "validate":
        spec = _load(args)
        print(f"{printable(args.spec)}: valid ({spec.space}, {len(spec.contacts)} contacts, "
              f"{len(spec.phases)} phases, hash {spec.hash[:12]})")
    else:
        return {"solve": _solve, "compare": _compare, "simulate": _simulate, "plot": _plot,
                "animate": _animate, "sweep": _sweep, "sensitivity": _sensitivity}[args.command](args)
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

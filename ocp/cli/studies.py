"""``ocp sweep / sensitivity``: many nominals, and the derivatives of one."""
from __future__ import annotations

import sys
from pathlib import Path

from ocp.core import progress, interrupts as signals
from ocp.results import runfolder
from ocp.errors import ModelError, SolveError, SpecError
from ocp.core.names import printable
from ocp.cli.common import _failed, _load, _options, _options_for, _print_solved, _spec_record, _wrote


def _sweep(args) -> int:
    from ocp.core.yamlio import load_file
    from ocp.outputs.sweep import sweep
    from ocp.outputs.sweep.limits import check_scheduler, check_workers
    from ocp.pipeline import system_of
    from ocp.spec.axes import parse_sample, parse_set
    from ocp.cli.plan import plan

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
        res = sweep(variants, args.out, method=args.method, options=_options(args), system=system_of(spec),
                    workers=args.workers, scheduler=args.scheduler, dask_local=args.dask == "local",
                    keep_nominals=args.keep == "nominals", command=args.command_line,
                    report=args.reporter.show,  # on a terminal, one updating line (ocp.cli.progress)
                    definition={"set": list(args.sets), "sample": args.sample, "seed": args.seed})
    except signals.Interrupted as sig:  # the journal keeps what finished: say so, not "nothing written"
        print(f"ocp: interrupted by {sig}; {Path(args.out) / 'journal.jsonl'} keeps the finished "
              "variants, and a rerun into the same folder goes on from there", file=sys.stderr)
        return sig.exit_code
    print(f"{res.folder / 'sweep.csv'}: {len(res.rows)} variants, {res.solved} solved, {res.failed} "
          f"failed; {res.run} run ({res.skipped} already done) in {res.elapsed:.1f} s on {res.engine}")
    print(_wrote(res.folder, "sweep.json", first=("sweep.csv",)))
    return 0 if res.failed == 0 else 1


def _sensitivity(args) -> int:
    from ocp.results import nominal as nominal_io
    from ocp.cli.sensitivity import sensitivities
    from ocp.spec.budget import check_run, joints_of
    from ocp.spec.parameters import parameters_of
    from ocp.outputs.sensitivity.folder import write_sensitivity_files
    from ocp.spec.trajectory import force_signals, pose_signals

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
        from ocp.cli.runcopy import copy_spec

        about = _spec_record(spec, copy_spec(spec, run.dir))
        try:
            with progress.stage(f"sensitivities in {len(wrt)} parameters"):
                nom, sens = sensitivities(spec, wrt, method=args.method, delta=delta, joints=not args.no_joints,
                                          **_options_for(args.method, _options(args)))
        except (SolveError, ModelError) as err:
            signals.check_interrupted()
            nominal_io.write_failure_files(run.dir, err, getattr(err, "partial", None), spec_info=about)
            out = run.commit("FAILED.json")
            _failed(err, args.method, spec, out, getattr(err, "partial", None))
            return 1
        signals.check_interrupted()
        with progress.stage("writing files" + ("" if args.no_plots else " and figures")):
            write_sensitivity_files(nom, sens, run.dir, plots=not args.no_plots)
        runfolder.seal(run.dir, "summary.json", extra={"spec": about})
        out = run.commit("summary.json")
    _print_solved(nom, args.method, spec, out)
    print(f"sensitivities in {len(sens.parameters)} parameters ({sens.timings['total']:.3g} s): "
          f"{printable(out / 'sensitivity.csv')}")
    print("\n".join(printable(line) for line in sens.lines()))
    print(_wrote(out, first=("sensitivity.csv", "summary.json")))
    return 0

"""``ocp solve / compare / simulate / plot / animate``: the commands that write one run."""
from __future__ import annotations

import sys
from pathlib import Path

from ocp.core import progress, interrupts as signals
from ocp.results import runfolder
from ocp.errors import OcpError, SolveError, SpecError
from ocp.core.names import printable
from ocp import methods
from ocp.cli.common import _failed, _load, _options, _options_for, _print_solved, _solve_into, _spec_record, _wrote

#: ``ocp compare``'s two runs, each in the folder of its method's name: the registered methods,
#: the reference (the book) first
_COMPARED = methods.names()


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
    print(_wrote(out, first=("nominal.csv", "summary.json")))
    return 0


def _compare(args) -> int:
    from ocp.outputs import compare as compare_mod
    from ocp.results.nominal import write_failure_files
    from ocp.outputs.plots import write_comparison_figures

    spec = _load(args)
    joints = not args.no_joints
    first, second = _COMPARED
    with runfolder.Run(args.out, command=args.command_line) as run:
        a, ea = _solve_into(run.dir / first, spec, first, joints, True, _options_for(first, _options(args)))
        b, eb = _solve_into(run.dir / second, spec, second, joints, True, _options_for(second, _options(args)))
        if ea or eb:
            which = [f"{m}: {e}" for m, e in ((first, ea), (second, eb)) if e]
            write_failure_files(run.dir, SolveError("; ".join(which),
                                                    status=getattr(ea or eb, "status", None)),
                                spec_info=_spec_record(spec, None))
            out = run.commit("FAILED.json")
        else:
            from ocp.pipeline import system_of

            system = system_of(spec)
            realizable = None
            if not args.no_simulation:
                from ocp.outputs.realizability import realizability

                with progress.stage("forward simulations"):
                    realizable = tuple(realizability(system, n, kp=args.kp, kd=args.kd) for n in (a, b))
            cmp_ = compare_mod.compare(a, b, boundary_exclusion=2 * (a.t[1] - a.t[0]),
                                       labels=_COMPARED, system=system, realizable=realizable)
            compare_mod.write(cmp_, run.dir)
            with progress.stage("overlay figures"):
                write_comparison_figures(a, b, run.dir)
            out = run.commit("comparison.json")
    for method, nom, err in ((first, a, ea), (second, b, eb)):
        if err:
            _failed(err, method, spec, out / method, nom)
        else:
            _print_solved(nom, method, spec, out / method)
    if ea or eb:
        return 1
    print("\n".join(_largest_differences(cmp_) + _realizable_lines(cmp_)))
    print(_wrote(out, "comparison.json", first=("comparison.md",)))
    return 0


def _largest_differences(cmp_) -> list[str]:
    """A short table for the terminal: per quantity, the column that differs most (the whole
    comparison is comparison.md)."""
    a, b = cmp_.labels
    lines = [f"largest differences {b} − {a} per quantity (all columns and phases: comparison.md):"]
    for kind in dict.fromkeys(r.kind for r in cmp_.rows):
        rows = [r for r in cmp_.rows if r.kind == kind and r.overall.max_abs is not None]
        if rows:
            r = max(rows, key=lambda r: r.overall.max_abs)
            lines.append(f"  {kind:<4} {r.name:<28} max |Δ| {r.overall.max_abs:.3e} {r.unit} at t = "
                         f"{r.overall.t_at_max:.4g} s, RMS {r.overall.rms:.3e}")
    return [printable(line) for line in lines]


def _realizable_lines(cmp_) -> list[str]:
    """The row 'realizable' for the terminal (none with --no-simulation)."""
    from ocp.outputs.realizability import cell

    real = cmp_.info.get("realizability")
    if real is None:
        return []
    return [printable(f"realizable ({label}, forward simulation): {cell(r)}") for label, r in real.items()]


def _checked(folder):
    """The result folder ``folder`` checked whole (:func:`ocp.results.folder_reader.read_verified`):
    nothing it holds is read unless its manifest lists it, and it holds nothing else.  A path
    that is no run folder is refused saying what it is (missing, a compare or sweep folder)."""
    _what_folder(Path(folder))
    return runfolder.read_verified(folder, "summary.json")


def _what_folder(folder: Path) -> None:
    """Raise OcpError naming what ``folder`` is when it cannot be a result folder of one run."""
    if not folder.exists():
        raise OcpError(f"{printable(folder)} does not exist (expected a result folder written by `ocp solve`)")
    if not folder.is_dir():
        raise OcpError(f"{printable(folder)} is a file, not a result folder written by `ocp solve`")
    if (folder / "summary.json").exists() or (folder / "FAILED.json").exists():
        return
    if (folder / "comparison.json").exists():
        runs = [str(folder / m) for m in _COMPARED if (folder / m).is_dir()]
        raise OcpError(f"{printable(folder)} is a compare folder (`ocp compare`): its runs are "
                       f"{printable(' and '.join(runs) or 'missing')}; give one of them")
    if (folder / "sweep.json").exists() or (folder / "journal.jsonl").exists():
        kept = folder / "nominals"
        hint = (f"; the nominals it kept are the folders in {printable(kept)}" if kept.is_dir() else
                " (rerun it with --keep nominals to keep each variant's result folder)")
        raise OcpError(f"{printable(folder)} is a sweep folder (`ocp sweep`), not one run{hint}")
    raise OcpError(f"{printable(folder)} holds no summary.json: not a result folder written by `ocp solve`")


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
    from ocp.outputs import simulate as sim_mod
    from ocp.results.nominal import read
    from ocp.outputs.simulation_figure import write_simulation_figure
    from ocp.outputs.report import simulate_header, simulate_lines, simulation_mode
    from ocp.pipeline import system_of

    _dir_and_spec(args)
    if args.out is not None and (args.torque_points is None or args.engine != "pinocchio"):
        raise SpecError("--out", "the stabilized motion's folder needs --torque-points K (and the pinocchio engine)")
    checked = _checked(args.dir)
    nom = read(args.dir, checked)
    spec = _spec_of(args, checked)
    print("\n".join(simulate_header(spec.name, nom, Path(args.dir), args.kp, args.kd, args.torque_points)))
    if args.engine == "mujoco":
        return _simulate_mujoco(args, spec, nom)
    if args.torque_points is not None:
        from ocp.cli.stabilize import simulate_stabilized

        return simulate_stabilized(args, spec, nom, _simulated)
    with runfolder.Run(args.dir, update=True, command=args.command_line) as run:
        with progress.stage("simulation"):
            sim = sim_mod.simulate(system_of(spec), nom, kp=args.kp, kd=args.kd, torque_points=args.torque_points)
        signals.check_interrupted()
        paths = sim_mod.write(sim, nom, run.dir, args.kp, args.kd, args.torque_points, args.tolerance)
        with progress.stage("figures"):
            png = write_simulation_figure(nom, sim, run.dir,
                                          simulation_mode(args.kp, args.kd, args.torque_points),
                                          tolerance=args.tolerance)
        out = run.commit("summary.json")
    files = [out / p.name for p in (paths["csv"], paths["json"], png)]
    print("\n".join(simulate_lines(nom, sim.deviation, args.tolerance, files)))
    return _simulated(out, files, sim.deviation, args.tolerance, "simulation")


def _simulated(out, files, deviation, tolerance: float, what: str) -> int:
    """Name the files a simulation added, then its exit code: 1 when the motion strays from the
    nominal beyond ``tolerance`` (said on stderr), else 0."""
    from ocp.outputs.report import verdict

    print(_wrote(out, only=[f.name for f in files]) + " (summary.json updated)")
    tracks, sentence = verdict(deviation, tolerance)
    if not tracks:
        print(printable(f"ocp: the {what} {sentence}; its files are in {out}"), file=sys.stderr)
        return 1
    return 0


def _simulate_mujoco(args, spec, nom) -> int:
    """``ocp simulate --engine mujoco``: MuJoCo's run, compared with the nominal and Pinocchio's."""
    from ocp.outputs import simulate as sim_mod
    from ocp.outputs import simulate_mujoco as mj_mod
    from ocp.outputs.report import simulate_lines
    from ocp.pipeline import system_of

    mj_mod.import_mujoco()  # before any work: exit 2 saying how to install it
    opts = {"kp": args.kp, "kd": args.kd, "torque_points": args.torque_points}
    with runfolder.Run(args.dir, update=True, command=args.command_line) as run:
        with progress.stage("simulation (MuJoCo)"):
            system = system_of(spec)
            sim = mj_mod.simulate(system, nom, substeps=args.substeps, **opts)
        signals.check_interrupted()
        with progress.stage("simulation (Pinocchio, for comparison)"):
            reference = sim_mod.simulate(system, nom, **opts)
        signals.check_interrupted()
        with progress.stage("files and figure"):
            paths = mj_mod.write(sim, reference, nom, run.dir, args.kp, args.kd, args.torque_points,
                                 args.tolerance, args.substeps)
        out = run.commit("summary.json")
    files = [out / paths[k].name for k in ("csv", "json", "png")]
    lines = simulate_lines(nom, sim.deviation, args.tolerance, files)
    head = [f"  engine:  MuJoCo RK4, {args.substeps} step(s) per sample interval"]
    print("\n".join(head + lines[:-len(files)] + mj_mod.comparison_lines(sim, reference) + lines[-len(files):]))
    return _simulated(out, files, sim.deviation, args.tolerance, "MuJoCo simulation")


def _plot(args) -> int:
    from ocp.results.nominal import read
    from ocp.outputs.plots import write_figures

    checked = _checked(args.dir)
    nom = read(args.dir, checked)  # names a failed run or a file that does not match
    system = None
    if args.book:
        from ocp.outputs.book_figures import check_shape
        from ocp.pipeline import system_of

        args.spec = None
        system = system_of(_spec_of(args, checked))
        try:
            check_shape(system, nom)
        except OcpError as err:  # an argument that does not fit the run: exit 2, nothing written
            raise SpecError("--book", str(err).removeprefix("--book: ")) from None
    with runfolder.Run(args.dir, update=True, command=args.command_line) as run:
        with progress.stage("figures"):
            if system is not None:
                from ocp.outputs.book_figures import write_book_figures

                names = [p.name for p in write_book_figures(system, nom, run.dir)]
            else:
                names = [p.name for p in write_figures(nom, run.dir)]
        out = run.commit("summary.json")
    for name in names:
        print(printable(out / name))
    print(_wrote(out, only=names) + " (summary.json updated)")
    return 0


def _animate(args) -> int:
    from ocp.outputs.animate import animate
    from ocp.pipeline import system_of
    from ocp.results.nominal import read

    _dir_and_spec(args)
    checked = _checked(args.dir)
    nom = read(args.dir, checked)  # names a failed run or a file that does not match the manifest
    spec = _spec_of(args, checked)
    options = dict(video=args.video, fps=args.fps, samples=args.samples,
                   simulation=not args.no_simulation, nominal=nom, checked=checked)
    if args.out:  # a file of its own: the result folder is only read
        with progress.stage("animation"):
            written = animate(system_of(spec), args.dir, html=Path(args.out), **options)
        last = printable(f"wrote {', '.join(str(p) for p in written.values())}")
    else:
        with runfolder.Run(args.dir, update=True, command=args.command_line) as run:
            with progress.stage("animation"):
                written = animate(system_of(spec), run.dir, **options)
            out = run.commit("summary.json")
        written["html"] = out / written["html"].name
        inside = [Path(p).name for p in written.values() if Path(p).parent == out]
        outside = [printable(p) for p in written.values() if Path(p).parent != out]
        last = _wrote(out, only=inside) + " (summary.json updated)" + "".join(f"; wrote {p}" for p in outside)
    for path in written.values():
        print(printable(path))
    print(last)
    return 0

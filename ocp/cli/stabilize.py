"""``ocp simulate [SPEC] DIR --torque-points K [--out DIR2]``: the book's locally stabilized variant
(:mod:`ocp.outputs.stabilized`): its simulation added to ``DIR``, and with ``--out`` the stabilized
motion written as a result folder of its own (a nominal, method ``book-stabilized``)."""
from __future__ import annotations

import sys
from pathlib import Path

from ocp.core import interrupts as signals
from ocp.core import progress
from ocp.core.names import printable
from ocp.errors import SpecError
from ocp.results import runfolder


def _points_columns(result) -> tuple:
    """The torque points as one table: ``t``, ``phase`` (index) and per arm q, dq, ddq, tau."""
    import numpy as np

    t = np.concatenate([p.t for p in result.points])
    cols = {"phase": np.concatenate([np.full(p.t.size, i, float) for i, p in enumerate(result.points)])}
    for kind in ("q", "dq", "ddq", "tau"):
        for arm in result.points[0].q:
            names = result.nominal.names(f"{kind}.{arm}.")
            for j, name in enumerate(names):
                cols[name] = np.concatenate([getattr(p, kind)[arm][:, j] for p in result.points])
    return t, cols


def _write_folder(out, spec, result, args, source: Path) -> tuple[Path, bool]:
    """The stabilized motion as one run in ``out``: nominal files, figures, the torque points,
    the spec's copy; the head record says what it is and where it came from.  A motion that is
    not ``solved`` (its Newton's law, smoothness or containment check failed) is a failed run:
    ``FAILED.json`` and ``nominal.partial.csv``, as for ``ocp solve``.  Returns the folder and
    whether the motion was solved."""
    from ocp.cli.common import _spec_record
    from ocp.cli.runcopy import copy_spec
    from ocp.errors import SolveError
    from ocp.outputs.plots import write_figures
    from ocp.results.nominal import write_csv, write_failure_files, write_files

    nom = result.nominal
    record = {"method": nom.meta.method, "torque_points": args.torque_points, "kp": args.kp, "kd": args.kd,
              "source": str(source.resolve()), "source_method": result.source_method,
              "fit": "per phase: a not-a-knot cubic spline through the torque points; the joint "
                     "reference a cubic spline through their q, clamped to their dq at the phase's ends",
              "max_deviation": result.simulation.deviation}
    with runfolder.Run(out, command=args.command_line) as run:
        about = _spec_record(spec, copy_spec(spec, run.dir))
        write_csv(run.dir / "torque_points.csv", *_points_columns(result))
        if not nom.meta.status.ok:
            err = SolveError(f"{nom.meta.method} ended {nom.meta.status.value!r}, not 'solved': "
                             f"{'; '.join(nom.meta.messages[-2:])}", partial=nom, status=nom.meta.status)
            write_failure_files(run.dir, err, nom, spec_info=about)
            runfolder.seal(run.dir, "FAILED.json", extra={"stabilized": record})
            return run.commit("FAILED.json"), False
        write_files(nom, run.dir)
        with progress.stage("figures (stabilized)"):
            write_figures(nom, run.dir)
        runfolder.seal(run.dir, "summary.json", extra={"spec": about, "stabilized": record})
        return run.commit("summary.json"), True


def simulate_stabilized(args, spec, nom, report) -> int:
    """Run the stabilized variant, add the simulation to ``args.dir``, write ``args.out``."""
    from ocp.model.task import Task
    from ocp.outputs import simulate as sim_mod
    from ocp.outputs.report import simulate_lines, simulation_mode
    from ocp.outputs.simulation_figure import write_simulation_figure
    from ocp.outputs.stabilized import stabilized
    from ocp.pipeline import system_of

    if args.out is not None and Path(args.out).resolve() == Path(args.dir).resolve():
        raise SpecError("--out", f"{printable(args.out)} is the source run itself; give another folder")
    with progress.stage("stabilized variant (torque points, fit, simulation)"):
        result = stabilized(Task(system_of(spec)), nom, args.torque_points, args.kp, args.kd)
    signals.check_interrupted()
    sim = result.simulation
    with runfolder.Run(args.dir, update=True, command=args.command_line) as run:
        paths = sim_mod.write(sim, nom, run.dir, args.kp, args.kd, args.torque_points, args.tolerance,
                              extra={"torques": "book-stabilized"})
        with progress.stage("figures"):
            png = write_simulation_figure(nom, sim, run.dir, simulation_mode(args.kp, args.kd, args.torque_points),
                                          tolerance=args.tolerance)
        out = run.commit("summary.json")
    files = [out / p.name for p in (paths["csv"], paths["json"], png)]
    print("\n".join(simulate_lines(nom, sim.deviation, args.tolerance, files)))
    solved = True
    if args.out is not None:
        folder, solved = _write_folder(args.out, spec, result, args, out)
        files2 = "nominal.csv, summary.json, torque_points.csv" if solved else "FAILED.json, nominal.partial.csv, torque_points.csv"
        print(printable(f"wrote {folder}: the stabilized motion ({result.nominal.meta.method}, status "
                        f"{result.nominal.meta.status.value}): {files2}"))
    code = report(out, files, sim.deviation, args.tolerance, "simulation")
    if not solved:
        print(printable(f"ocp: the stabilized motion ended {result.nominal.meta.status.value!r}, not 'solved'; "
                        f"recorded in {folder / 'FAILED.json'}"), file=sys.stderr)
        return 1
    return code

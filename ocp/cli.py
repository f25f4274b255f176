"""``ocp solve / compare / validate / schema / plot``.

Exit codes: 0 success; 1 a method failed or ended other than "solved" (the status and the worst
violations are printed, ``FAILED.json`` is written); 2 a bad spec or bad arguments.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .errors import ModelError, OcpError, SolveError, SpecError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ocp", description="Nominals of multi-arm robots gripping an elastic object")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("solve", help="compute the nominal of a spec and write CSV/NPZ/JSON and plots")
    s.add_argument("spec")
    s.add_argument("--method", choices=("book", "collocation"), default="book")
    s.add_argument("--out", required=True, help="output folder")
    s.add_argument("--solver", choices=("ipopt", "fatrop", "proxqp", "newton"), help="collocation solver (overrides the spec)")
    s.add_argument("--no-plots", action="store_true")
    s.add_argument("--no-joints", action="store_true", help="skip inverse kinematics and torques")
    s.add_argument("--verbose", action="store_true", help="show solver progress")
    s.add_argument("--animate", action="store_true", help="also write OUT/animation.html (see `ocp animate`)")
    c = sub.add_parser("compare", help="solve with both methods and write a difference table and overlay plots")
    c.add_argument("spec")
    c.add_argument("--out", required=True)
    c.add_argument("--solver", choices=("ipopt", "fatrop", "proxqp", "newton"))
    c.add_argument("--no-joints", action="store_true")
    c.add_argument("--verbose", action="store_true")
    si = sub.add_parser("simulate", help="forward-simulate arms and object under the nominal torques of a result folder")
    si.add_argument("spec")
    si.add_argument("dir", help="a result folder written by `ocp solve` (with joints)")
    si.add_argument("--kp", type=float, default=0.0, help="joint PD stiffness of the local stabilization (0: open loop)")
    si.add_argument("--kd", type=float, default=0.0, help="joint PD damping of the local stabilization")
    si.add_argument("--torque-points", type=int, default=None,
                    help="apply torques joined linearly through K points per phase (2: the book's Step 6a) instead of the nominal ones")
    an = sub.add_parser("animate", help="3-D animation of a result folder: offline HTML, optionally a GIF/MP4")
    an.add_argument("spec", help="the spec the result was computed from")
    an.add_argument("dir", help="a result folder written by `ocp solve` (with joints); its simulation.csv is drawn too")
    an.add_argument("--out", help="HTML file (default DIR/animation.html)")
    an.add_argument("--video", help="also write FILE.gif (Pillow) or FILE.mp4 (ffmpeg), fixed camera")
    rate = an.add_mutually_exclusive_group()
    rate.add_argument("--fps", type=float, help="drawn samples per second of task time (default 30)")
    rate.add_argument("--samples", type=int, help="number of drawn samples, evenly spread")
    an.add_argument("--no-simulation", action="store_true", help="ignore DIR/simulation.csv")
    v = sub.add_parser("validate", help="check a spec file")
    v.add_argument("spec")
    sub.add_parser("schema", help="print the JSON Schema of a spec")
    pl = sub.add_parser("plot", help="(re)draw the figures of a result folder")
    pl.add_argument("dir")
    return p


def _options(args) -> dict:
    opts = {}
    if getattr(args, "solver", None):
        opts["solver"] = args.solver
    if getattr(args, "verbose", False):
        opts["verbose"] = True
    return opts


def _run(spec_path, method, out: Path, joints: bool, plots: bool, options: dict):
    from . import nominal as nominal_io
    from .solve import solve
    from .spec import load

    spec = load(spec_path)
    try:
        nom = solve(spec, method=method, joints=joints, **(options if method == "collocation" else {}))
    except (SolveError, ModelError) as err:
        nominal_io.write_failure(out, err, getattr(err, "partial", None))
        raise
    except Exception as err:  # a library bug or a numerical back-end failure: still record it
        nominal_io.write_failure(out, err, None)
        raise SolveError(f"{method}: unexpected {type(err).__name__}: {err}") from err
    nominal_io.write(nom, out)
    if plots:
        from .plots import write_figures

        write_figures(nom, out)
    status = nom.meta.status
    print(f"{method}: {spec.name}: {status.value}; {len(nom.t)} samples; wrote {out}")
    for k, v in nom.meta.residuals.items():
        print(f"  residual {k}: {v:.3g}")
    for msg in nom.meta.messages:
        print(f"  note: {msg}")
    if not status.ok:
        print(f"ocp: {method} ended {status.value!r}, not 'solved' (see the notes above and {out / 'summary.json'})", file=sys.stderr)
    return nom


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "schema":
            from .spec import json_schema

            print(json.dumps(json_schema(), indent=2))
        elif args.command == "validate":
            from .spec import load

            spec = load(args.spec)
            print(f"{args.spec}: valid ({spec.space}, {len(spec.contacts)} contacts, {len(spec.phases)} phases, hash {spec.hash[:12]})")
        elif args.command == "plot":
            from .nominal import read
            from .plots import write_figures

            for p in write_figures(read(args.dir), args.dir):
                print(p)
        elif args.command == "simulate":
            from . import simulate as sim_mod
            from .nominal import read
            from .plots import write_simulation_figure
            from .spec import load

            spec, nom = load(args.spec), read(args.dir)
            if nom.meta.spec_hash and nom.meta.spec_hash != spec.hash:
                raise SpecError("<file>", f"{args.dir} was computed from another spec (hash {nom.meta.spec_hash[:12]}, this one {spec.hash[:12]})")
            sim = sim_mod.simulate(spec, nom, kp=args.kp, kd=args.kd, torque_points=args.torque_points)
            sim_mod.write(sim, spec, args.dir, args.kp, args.kd)
            write_simulation_figure(nom, sim, args.dir)
            for k, v in sim.deviation.items():
                print(f"  max |{k} − nominal|: {v:.3g}")
        elif args.command == "solve":
            nom = _run(args.spec, args.method, Path(args.out), not args.no_joints, not args.no_plots, _options(args))
            if args.animate:
                from .animate import animate

                print(animate(args.spec, args.out, nominal=nom, simulation=False)["html"])
            return 0 if nom.meta.status.ok else 1
        elif args.command == "animate":
            from .animate import animate

            for path in animate(args.spec, args.dir, html=args.out, video=args.video, fps=args.fps,
                                samples=args.samples, simulation=not args.no_simulation).values():
                print(path)
        elif args.command == "compare":
            from .compare import compare, write
            from .plots import write_comparison_figures

            out = Path(args.out)
            a = _run(args.spec, "book", out / "book", not args.no_joints, True, {})
            b = _run(args.spec, "collocation", out / "collocation", not args.no_joints, True, _options(args))
            dt = a.t[1] - a.t[0]
            cmp_ = compare(a, b, boundary_exclusion=2 * dt, labels=("book", "collocation"))
            write(cmp_, out)
            write_comparison_figures(a, b, out)
            print(cmp_.to_markdown())
            return 0 if (a.meta.status.ok and b.meta.status.ok) else 1
    except BrokenPipeError:  # e.g. `ocp schema | head`
        sys.stderr.close()
        return 0
    except SpecError as err:
        print(f"ocp: invalid spec: {err}", file=sys.stderr)
        return 2
    except (SolveError, ModelError) as err:
        status = getattr(err, "status", None)
        print(f"ocp: failed{f' ({status.value})' if status is not None else ''}: {err}", file=sys.stderr)
        return 1
    except (OcpError, FileNotFoundError) as err:
        print(f"ocp: {err}", file=sys.stderr)
        return 2
    return 0

"""Benchmark of ``ocp sweep`` (not a test): the problem built once per structure, the pool's throughput.

Usage::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/sweep.py [--variants 64] [--repeats 3]

Measures, in this one run, on the book example (the default collocation settings: the adaptive
mesh, Newton on the linear feasibility problem) swept over the object mass with the collocation:

- a cold ``ocp solve --method collocation --no-plots`` of one variant in a fresh process (the
  median of the repeats): what a shell loop over ``ocp solve`` pays per variant;
- the per-variant time inside a one-worker sweep after the first variant (the ``time`` and
  ``cpu`` columns of the rows re-solved on the worker's build: parse, parameters, re-solve,
  the variant's numeric model, the independent residual checks, the joints, the figures of
  merit); CPU times too, since they suffer less from other work on the same cores;
- in this process, on a fixed mesh of N = 8000 intervals (the sweeps above use the default,
  adaptive mesh): warm re-solves (new mass, the start from the nearest solved mass, Newton
  with the cached solver: setting the values, the start and the solve) against one sparse LU
  (scipy ``splu``) of the problem's Jacobian at each solution, timed right after it, the target
  being ≤ 3×;
- the wall time and throughput (variants/s) of the whole sweep with one worker and with two,
  on the same variants (each run into its own folder with a fresh pool, so nothing is carried
  over), and their ratio; also in the steady state (after every worker's first variant: no
  process start, no imports, no build), from the progress reports' times; the whole-sweep ratio
  carries the costs no second worker shares (process start, imports and the build happen in
  both workers at once; the table and the figures at the end in the sweep process);
- the sweep process's own CPU time (journal, envelope, table, figures) and how busy the workers
  were (the rows' times over workers × wall), which show whether the parent holds them back;
- the machine's load average, and what it leaves for a second process (two processes of a
  pure-Python CPU loop against one, right after the sweeps), since other work on the same cores
  spoils the ratios.

Prints a Markdown table, writes ``benchmarks/sweep.json`` and the section "Sweeps" of
``benchmarks/RESULTS.md`` (the rest of that file is left as it is).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ocp.spec import load, parse  # noqa: E402
from ocp.cli.plan import plan  # noqa: E402
from ocp.outputs.sweep import parse_set, sweep  # noqa: E402
from ocp.outputs.sweep.paths import set_leaf  # noqa: E402
from ocp.core.yamlio import load_file  # noqa: E402

import results_md  # noqa: E402  (benchmarks/, beside this script)

SPEC = ROOT / "models" / "book_linear.yaml"
HERE = Path(__file__).resolve().parent
SECTION = results_md.SWEEP
LU_INTERVALS = 8000  # mesh of the warm re-solves timed against one sparse LU


def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def cold_solve(tmp: Path, method: str, repeats: int) -> tuple[float, float]:
    times, cpus = [], []
    for k in range(repeats):
        tic, cpu = time.perf_counter(), _children_cpu()
        subprocess.run([sys.executable, "-m", "ocp", "solve", str(SPEC), "--method", method,
                        "--no-plots", "--out", str(tmp / f"cold{k}")], check=True,
                       capture_output=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
        times.append(time.perf_counter() - tic)
        cpus.append(_children_cpu() - cpu)
    return statistics.median(times), statistics.median(cpus)


def run_sweep(tmp: Path, name: str, n: int, workers: int, method: str):
    """One sweep of the same ``n`` masses into its own folder (a fresh pool: nothing carried over)."""
    spec, data = load(SPEC), load_file(SPEC)
    axes = [parse_set(f"object.mass=20:40:{n}")]
    variants = plan(spec, data, axes, method)
    stamps = []
    tic, cpu = time.perf_counter(), time.process_time()
    res = sweep(variants, tmp / name, method=method, workers=workers,
                report=lambda line: stamps.append(time.perf_counter()) if " done, " in line else None)
    wall = time.perf_counter() - tic
    later = [(r["time"], r["cpu"]) for r in res.rows if r.get("reused")]
    # steady state: from the moment every worker finished its first variant to the last one
    steady = (len(stamps) - workers) / (stamps[-1] - stamps[workers - 1])
    # the parent's own CPU (journal, envelope, table, figures) and how busy the workers were
    busy = sum(float(r["time"]) for r in res.rows) / (workers * wall)
    return wall, res, later, steady, {"parent_cpu_s": time.process_time() - cpu, "workers_busy": busy}


def resolve_against_lu(masses) -> dict:
    """Warm re-solves on one build, each followed by one sparse LU of the Jacobian at its solution
    (this process; interleaved, so that both see the same load of the machine)."""
    from scipy.sparse import csc_matrix
    from scipy.sparse.linalg import splu

    from ocp.methods.collocation.derivatives import IntervalDerivatives
    from ocp.methods.collocation.reuse import build_run, set_start
    from ocp.methods.collocation.solvers import solve_nlp
    from ocp.model.task import Task
    from ocp.outputs.sweep.reuse import nearest
    from ocp.pipeline import system_of
    from ocp.spec.parameters import parameters_of

    # the case: the linear feasibility problem on a fixed mesh of N = 8000 intervals
    data = {**load_file(SPEC), "collocation": {"intervals": LU_INTERVALS}}
    spec = parse(data, SPEC.parent, str(SPEC))
    built, first = build_run(Task(system_of(spec, parameters_of(spec, ["object.mass"]))), spec.collocation,
                             Task(system_of(spec)))
    tr, o = built.first.tr, built.first.opts
    D = IntervalDerivatives(tr, rows="equality", hessian_rows=None)
    points, solutions = [np.array([spec.object.mass])], [first.w]
    times, lus, iters, worst, shape = [], [], [], 0.0, None
    for m in masses:
        variant = parse(set_leaf(data, "object.mass", float(m)), spec.base_dir, spec._source)
        tic = time.perf_counter()
        built.set_values([m])
        set_start(tr, solutions[nearest(points, np.array([m]), [20.0])])
        res = solve_nlp(tr, o.chosen_solver, o.mode == "feasibility", o.tol, o.max_iter, o.verbose,
                        o.solver_options, o.optimality_tol, o.derivatives, o.hessian)
        times.append(time.perf_counter() - tic)
        J = csc_matrix(D.jac_g(res.x, tr.parameter_values())[1].sparse())
        tic = time.perf_counter()
        splu(J)
        lus.append(time.perf_counter() - tic)
        shape = (int(J.shape[0]), int(J.nnz))
        iters.append(res.iterations)
        worst = max(worst, float(np.nanmax(built.variant_run(Task(system_of(variant)), res, {}).violation())))
        points.append(np.array([m]))
        solutions.append(res.x)
    ratios = [a / b for a, b in zip(times, lus)]
    return {"N": tr.N, "unknowns": shape[0], "nonzeros": shape[1], "solver": o.chosen_solver,
            "resolve_s": statistics.median(times), "resolves": len(times), "iterations": sorted(set(iters)),
            "max_violation": worst, "lu_s": statistics.median(lus), "resolve_over_lu": statistics.median(ratios),
            "resolve_s_all": times, "lu_s_all": lus}


def _spin(n: int) -> float:
    tic = time.perf_counter()
    x = 0
    for k in range(n):
        x += k * k % 7
    return time.perf_counter() - tic


def machine_scaling(n: int = 20_000_000) -> float:
    """Throughput of two processes of a pure-Python CPU loop over one's (2.0 on two idle cores): what
    the machine leaves for a second worker while this benchmark runs."""
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(1) as one:
        t1 = one.apply(_spin, (n,))
    with ctx.Pool(2) as two:
        tic = time.perf_counter()
        two.map(_spin, [n, n])
        t2 = time.perf_counter() - tic
    return 2 * t1 / t2


def write_section(text: str) -> None:
    """Replace (or append) the sweep section of RESULTS.md."""
    results_md.write_section(SECTION, text)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", type=int, default=64)
    ap.add_argument("--method", default="collocation", choices=("book", "collocation"))
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    load0 = os.getloadavg()
    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cold, cold_cpu = cold_solve(tmp, args.method, args.repeats)
        floor = resolve_against_lu(np.linspace(21.0, 39.0, 2 * args.repeats + 1)) \
            if args.method == "collocation" else None
        wall1, res1, later1, steady1, side1 = run_sweep(tmp, "one", args.variants, 1, args.method)
        # two workers last: the machine is shared, so its ratio is the most fragile number
        wall2, res2, _, steady2, side2 = run_sweep(tmp, "two", args.variants, 2, args.method)
        spare = machine_scaling()
    load1 = os.getloadavg()
    per_variant = statistics.median(w for w, _ in later1) if later1 else float("nan")
    per_variant_cpu = statistics.median(c for _, c in later1) if later1 else float("nan")
    out = {
        "started": started, "method": args.method, "variants": args.variants, "cold_solve_s": cold,
        "cold_solve_cpu_s": cold_cpu, "per_variant_reused_s": per_variant,
        "per_variant_over_cold": per_variant / cold, "per_variant_reused_cpu_s": per_variant_cpu,
        "per_variant_over_cold_cpu": per_variant_cpu / cold_cpu, "reused_rows": len(later1),
        "resolve_vs_lu": floor,
        "one_worker": {"wall_s": wall1, "throughput": args.variants / wall1, "steady": steady1,
                       "solved": res1.solved, **side1},
        "two_workers": {"wall_s": wall2, "throughput": args.variants / wall2, "steady": steady2,
                        "solved": res2.solved, **side2},
        "two_over_one": wall1 / wall2, "two_over_one_steady": steady2 / steady1,
        "machine_two_over_one": spare,
        "load_average_before": list(load0), "load_average_after": list(load1),
        "threads": {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")},
        "cores": os.cpu_count(),
    }
    rows = [
        ("cold `ocp solve` of one variant (fresh process, `--no-plots`, median of "
         f"{args.repeats})", f"{cold:.2f} s wall, {cold_cpu:.2f} s CPU", ""),
        (f"per variant after the first, one worker (median of {len(later1)} re-solved rows)",
         f"{per_variant:.2f} s wall ({per_variant / cold:.2f}× cold), {per_variant_cpu:.2f} s CPU "
         f"({per_variant_cpu / cold_cpu:.2f}× cold)", "≤ 0.2× cold"),
    ]
    if floor:
        rows.append((f"warm re-solve at N = {floor['N']} ({floor['solver']}, {floor['unknowns']} unknowns, "
                     f"median of {floor['resolves']}; {'/'.join(map(str, floor['iterations']))} iteration(s), "
                     f"max violation {floor['max_violation']:.1e})",
                     f"{floor['resolve_s'] * 1e3:.0f} ms; one splu of its Jacobian right after each "
                     f"({floor['nonzeros']} nonzeros) {floor['lu_s'] * 1e3:.0f} ms; ratio (median) "
                     f"{floor['resolve_over_lu']:.2f}×", "≤ 3× the LU"))
    rows += [
        (f"one worker: {args.variants} variants", f"{wall1:.1f} s, {args.variants / wall1:.2f} variants/s "
         f"(steady {steady1:.2f})", ""),
        (f"two workers: {args.variants} variants", f"{wall2:.1f} s, {args.variants / wall2:.2f} variants/s "
         f"(steady {steady2:.2f})", ""),
        ("two workers / one worker throughput", f"{wall1 / wall2:.2f}× (whole sweep, each worker builds once), "
         f"{steady2 / steady1:.2f}× (steady state)", "≥ 1.7×"),
        ("the sweep process itself (journal, envelope, table, figures): CPU; workers busy (their rows' "
         "time / workers × wall)", f"one worker {side1['parent_cpu_s']:.2f} s, {side1['workers_busy']:.0%} busy; "
         f"two {side2['parent_cpu_s']:.2f} s, {side2['workers_busy']:.0%} busy", ""),
        ("the machine itself: two processes of a CPU loop / one, right after", f"{spare:.2f}×", ""),
        ("1-minute load average before / after", f"{load0[0]:.1f} / {load1[0]:.1f} on {os.cpu_count()} cores", ""),
    ]
    table = "| book example over the object mass, collocation | measured | target |\n|---|---|---|\n" + \
        "".join(f"| {a} | {b} | {c} |\n" for a, b, c in rows)
    print(table)
    (HERE / "sweep.json").write_text(json.dumps(out, indent=2) + "\n")
    if args.method == "collocation":
        write_section(f"{SECTION}\n\nWritten by `benchmarks/sweep.py` on {started} (threads pinned: "
                      f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}, OPENBLAS_NUM_THREADS="
                      f"{os.environ.get('OPENBLAS_NUM_THREADS')}); numbers in `benchmarks/sweep.json`.  All in one "
                      f"run on a shared machine.\n\n{table}\n"
                      "How to read the worker ratio: the *steady state* (from every worker's first variant "
                      "to the last) is the pool's throughput; the *whole sweep* also carries what a second "
                      "worker cannot share: both workers start, import and build at once, and the sweep "
                      "process draws the figures after the last variant (the same seconds in both runs).  "
                      "The CPU-loop control shows what the machine's two cores give two processes at all "
                      "while the benchmark runs (its row above, measured right after the sweeps); on a virtual "
                      "machine it can stay below 2 even when nothing else runs, and a whole-sweep ratio near it "
                      "is then as much as the machine gives.\n")


if __name__ == "__main__":
    main()

"""Benchmark of ``ocp sweep`` (not a test): per-variant cost and the throughput of the pool.

Usage::

    python benchmarks/sweep.py [--variants 12] [--method book] [--repeats 3]

Measures, in this one run, on the book example swept over the object mass:

- a cold ``ocp solve`` of one variant in a fresh process (``--no-plots``; the median of the
  repeats): what a shell loop over ``ocp solve`` pays per variant;
- the per-variant time inside a one-worker sweep after the worker's first variant (the
  ``time`` and ``cpu`` columns of the rows whose worker was warm: parse, solve, joints,
  figures of merit); CPU times as well as wall times, since CPU time suffers less from other
  work on the same cores;
- the wall time and throughput (variants/s) of the whole sweep with one worker and with two,
  and their ratio; also in the steady state (after every worker's first variant: no process
  start, no imports, no table and figures), from the progress reports' times;
- the machine's load average, since other work on the same cores spoils the ratio.

Pin threads for stable numbers: ``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1``.  Prints a
Markdown table and writes ``benchmarks/sweep.json``.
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ocp.spec import load  # noqa: E402
from ocp.sweep import parse_set, plan, sweep  # noqa: E402
from ocp.yamlio import load_file  # noqa: E402

SPEC = ROOT / "models" / "book_linear.yaml"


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


def run_sweep(tmp: Path, name: str, n: int, workers: int, method: str, offset: float):
    spec, data = load(SPEC), load_file(SPEC)
    # distinct masses per run, so no run can reuse another's journal
    axes = [parse_set(f"object.mass={20 + offset}:{40 + offset}:{n}")]
    variants = plan(spec, data, axes, method)
    stamps = []
    tic = time.perf_counter()
    res = sweep(spec, variants, tmp / name, method=method, workers=workers,
                report=lambda line: stamps.append(time.perf_counter()) if " done, " in line else None)
    wall = time.perf_counter() - tic
    warm = [(r["time"], r["cpu"]) for r in res.rows if r.get("warm")]
    # steady state: from the moment every worker finished its first variant to the last one
    steady = (len(stamps) - workers) / (stamps[-1] - stamps[workers - 1])
    return wall, res, warm, steady


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", type=int, default=12)
    ap.add_argument("--method", default="book", choices=("book", "collocation"))
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cold, cold_cpu = cold_solve(tmp, args.method, args.repeats)
        load0 = os.getloadavg()[0]
        wall1, res1, warm1, steady1 = run_sweep(tmp, "one", args.variants, 1, args.method, 0.0)
        wall2, res2, _, steady2 = run_sweep(tmp, "two", args.variants, 2, args.method, 0.5)
        load1 = os.getloadavg()[0]
    per_variant = statistics.median(w for w, _ in warm1)
    per_variant_cpu = statistics.median(c for _, c in warm1)
    out = {
        "method": args.method, "variants": args.variants, "cold_solve_s": cold,
        "per_variant_warm_s": per_variant, "per_variant_over_cold": per_variant / cold,
        "cold_solve_cpu_s": cold_cpu, "per_variant_warm_cpu_s": per_variant_cpu,
        "per_variant_over_cold_cpu": per_variant_cpu / cold_cpu,
        "one_worker": {"wall_s": wall1, "throughput": args.variants / wall1, "steady": steady1,
                       "solved": res1.solved},
        "two_workers": {"wall_s": wall2, "throughput": args.variants / wall2, "steady": steady2,
                        "solved": res2.solved},
        "two_over_one": wall1 / wall2, "two_over_one_steady": steady2 / steady1,
        "load_average_1min": [load0, load1],
        "threads": {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")},
        "cores": os.cpu_count(),
    }
    print(f"| {args.method}, book example over the object mass | value |\n|---|---|")
    print(f"| cold `ocp solve` (fresh process, median of {args.repeats}) | {cold:.2f} s wall, "
          f"{cold_cpu:.2f} s CPU |")
    print(f"| per variant in a sweep, warm worker (median of {len(warm1)}) | {per_variant:.2f} s wall "
          f"({per_variant / cold:.2f}× cold), {per_variant_cpu:.2f} s CPU ({per_variant_cpu / cold_cpu:.2f}× cold) |")
    print(f"| one worker: {args.variants} variants | {wall1:.1f} s, {args.variants / wall1:.2f} variants/s |")
    print(f"| two workers: {args.variants} variants | {wall2:.1f} s, {args.variants / wall2:.2f} variants/s |")
    print(f"| two workers / one worker throughput | {wall1 / wall2:.2f}× (whole sweep), "
          f"{steady2 / steady1:.2f}× (steady state: {steady1:.2f} vs {steady2:.2f} variants/s) |")
    print(f"| 1-minute load average before / after | {load0:.1f} / {load1:.1f} on {os.cpu_count()} cores |")
    (Path(__file__).resolve().parent / "sweep.json").write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()

"""Benchmark: the adaptive collocation mesh against fixed uniform meshes, same run, same accuracy.

The damped book example (models/book_linear_damped.yaml), collocation with default settings
(``mesh: adaptive``) and with fixed uniform meshes of N intervals (``intervals: N``), N from a
sweep up to one per output step (8000, the fixed mesh's default).  Each is timed end to end
(``solve_collocation``: build, solves, sampling the nominal; the minimum of ``--repeats``, the
machine being shared; wall and CPU time, the CPU time being the less sensitive to other load) and checked against the independent reference of
``benchmarks/reference.py`` (scipy Radau, rtol 1e-12) on the whole output grid: positions Y1, Y3
(m), velocities (m/s) and the leader force F_c1 (N).  "At the same accuracy" is the smallest
swept N that meets the requirement the adaptive run meets: the output-grid Newton residual
within ``mesh_tol`` of the force scale and, where measured, the positions within 1e-9 m.  The planar example (models/planar_two_arm.yaml, 3000
output steps, costlier solves) is compared the same way on the residual alone.

Usage::

    python benchmarks/mesh.py [--repeats 3] [--out benchmarks/mesh.json]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import numpy as np  # noqa: E402

import reference  # noqa: E402
from ocp.methods.collocation import solve_collocation  # noqa: E402
from ocp.model.task import Task  # noqa: E402
from ocp.pipeline import system_of  # noqa: E402
from ocp.spec import load, with_collocation  # noqa: E402

POSITION_TOL = 1e-9  # m: the accuracy asked of the book example on the output grid
SWEEP = {"book_linear_damped": (400, 600, 800, 1000, 1200, 1600, 2000, 3000, 4000, 8000),
         "planar_two_arm": (100, 200, 300, 400, 600, 800, 1200, 1600, 3000)}


def _relative(nom) -> float:
    last = nom.meta.mesh["history"][-1]
    return float(last["output_residual"] / last["force_scale"])


def _errors(nom) -> dict:
    if nom.meta.spec_name != "book_linear_damped":
        return {"residual_relative": _relative(nom)}
    t = nom.t
    ref = reference.damped(t)
    y2, v2 = reference.object_z(t), reference.object_z(t, 1)
    v1 = v2 + (ref["F1"] - reference.CP * (ref["Y1"] - y2 + reference.S1)) / reference.DP
    v3 = v2 + (ref["F2"] - reference.CK * (ref["Y3"] - y2 - reference.S3)) / reference.DK
    return {"pos": float(max(np.abs(nom["Y.arm1.z"] - ref["Y1"]).max(), np.abs(nom["Y.arm2.z"] - ref["Y3"]).max())),
            "vel": float(max(np.abs(nom["dY.arm1.z"] - v1).max(), np.abs(nom["dY.arm2.z"] - v3).max())),
            "force": float(np.abs(nom["F.arm1.z"] - ref["F1"]).max()),
            "residual_relative": _relative(nom)}


def collocate(spec, **overrides):
    """``solve_collocation`` on the spec's system (built here, inside the timed call as before)."""
    opts = with_collocation(spec, **overrides).collocation if overrides else spec.collocation
    return solve_collocation(Task(system_of(spec)), opts)


def measure(spec, repeats: int, **overrides) -> dict:
    times, cpu, nom = [], [], None
    for _ in range(repeats):
        tic, tic_cpu = time.perf_counter(), time.process_time()
        nom = collocate(spec, **overrides)
        times.append(time.perf_counter() - tic)
        cpu.append(time.process_time() - tic_cpu)
    mesh = nom.meta.mesh
    return {"overrides": overrides, "seconds": min(times), "seconds_median": statistics.median(times),
            "cpu_seconds": min(cpu), "status": nom.meta.status.value,
            "intervals": len(mesh["edges"]) - 1, "solves": len(mesh["history"]),
            "history": [{"intervals": sum(h["intervals"].values()), "worst_residual": h["worst_residual"],
                         "seconds": h["seconds"]} for h in mesh["history"]], **_errors(nom)}


def compare(name: str, repeats: int) -> dict:
    spec = load(ROOT / "models" / f"{name}.yaml")
    collocate(spec, intervals=50)  # warm-up: imports, CasADi's first compilation
    adaptive = measure(spec, repeats)
    print(f"{name}: adaptive {adaptive['seconds']:.3f} s, N = {adaptive['intervals']}, {adaptive}", flush=True)
    fixed = []
    for n in SWEEP[name]:
        fixed.append(measure(spec, repeats, intervals=n))
        print(f"  fixed N = {n}: {fixed[-1]['seconds']:.3f} s, {fixed[-1]}", flush=True)

    def as_good(f):  # the same requirement the adaptive run meets: mesh_tol, and 1e-9 m where measured
        return f["residual_relative"] <= spec.collocation.mesh_tol and f.get("pos", 0.0) <= POSITION_TOL

    same = next((f for f in fixed if as_good(f)), None)
    return {"spec": f"models/{name}.yaml", "output_steps": int(round((spec.t_end - spec.t_start) / spec.dt)),
            "adaptive": adaptive, "fixed": fixed, "same_accuracy": same["intervals"] if same else None,
            "ratio_same_accuracy": same["seconds"] / adaptive["seconds"] if same else None,
            "ratio_same_accuracy_cpu": same["cpu_seconds"] / adaptive["cpu_seconds"] if same else None,
            "ratio_default_fixed": fixed[-1]["seconds"] / adaptive["seconds"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "mesh.json"))
    a = ap.parse_args()
    out = {"repeats": a.repeats, "threads": os.environ["OMP_NUM_THREADS"], "load": os.getloadavg(),
           "cases": [compare(name, a.repeats) for name in SWEEP]}
    Path(a.out).write_text(json.dumps(out, indent=2))
    for c in out["cases"]:
        print(f"{c['spec']}: fixed at the same accuracy N = {c['same_accuracy']}, time fixed/adaptive "
              f"{c['ratio_same_accuracy']} (CPU time {c['ratio_same_accuracy_cpu']}); one per output step "
              f"(N = {c['output_steps']}) {c['ratio_default_fixed']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

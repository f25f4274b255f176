"""Benchmark: per-sample QP load distribution against the collocation's optimal mode, same spec.

The spec is models/two_panda_ur5.yaml with ``forces: distributed`` in its transport phase and the
UR5's shoulder pan effort limit lowered to 90 % of what the coordinated forces need in the
transport phase (the gripping phase, whose forces are prescribed, needs less), so the torque
limit binds and the load must move to the Pandas, on a ``dt`` grid (default 0.02 s).
Compared, in the same units (:mod:`ocp.distribution.measures`, N²·s), for each nominal:

- ``objective``: its squeeze deviation, read from its own columns;
- ``qp_on_own_motion``: the per-sample QP's optimum on its own node and arm motion (one problem:
  a nominal within the limits on that motion cannot be below it);
- ``rate_consistency``: the largest |ẍ − d ẋ/dt| of its nodes and joints (m/s², rad/s²), and
  ``torque_excess``: the largest |τ| over the effort limits (N·m).

The methods:

- ``distribution``: ``ocp.pipeline.solve(spec, method="book")``: book on the coordinated reading,
  the arms' IK, one proxsuite QP per output sample, book again with the chosen forces;
- ``collocation``: the optimal mode with ``joint_space: true`` (torque limits as path
  constraints), objective ``internal_force`` (the same deviation, W = 1) plus a small
  ``posture`` term (the Pandas' redundancy), ipopt, the joints a second-order state (q, q̇; q̈
  the rate of q̇: the torques those of a motion the arms make); ``forces_on_their_motion``: its follower
  forces prescribed to the book (nodes, IK and torques of the motion those forces give).

The collocation runs on a fixed mesh of one interval per output step (the samples the per-sample
QP sees), not the adaptive default: on this problem the adaptive mesh goes from 32 intervals
(9 030 unknowns, 111 IPOPT iterations in 196 s) to about 330 after its first solve (94 150
unknowns), where an IPOPT iteration took about 18 s on one core (measured at dt = 0.02 s with
MUMPS choosing its own ordering; QAMD, the optimal mode's default since, takes IPOPT's time 3.4x
down at 32 intervals: ``benchmarks/mumps_order.py``).  So the comparison runs on a ``dt`` grid
coarser than the showcase's own 0.004 s, and the QP distribution is also run alone on the
showcase's own grid (``--own-dt``).

Usage::

    python benchmarks/distribution.py [--dt 0.02] [--own-dt 0.004] [--parts compare,own]
                                      [--out benchmarks/distribution.json]
"""
from __future__ import annotations

import argparse
import copy
import json
import os
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ocp.arms import load_arm  # noqa: E402
from ocp.distribution import follower_forces  # noqa: E402
from ocp.distribution.measures import on_own_motion, rate_consistency, squeeze_deviation  # noqa: E402
from ocp.methods.book import solve_book  # noqa: E402
from ocp.model.task import Task  # noqa: E402
from ocp.pipeline import checked, solve, system_of  # noqa: E402
from ocp.spec import parse  # noqa: E402

MODELS = ROOT / "models"


def case_spec(dt: float, factor: float = 0.9, joint: str = "shoulder_pan_joint"):
    """The showcase, transport distributed, the UR5's ``joint`` limited to ``factor`` of what the
    coordinated forces need in the transport phase (the pan joint: the squeeze's moment about the
    UR5's vertical base axis; the gripping phase, whose forces are prescribed, needs less)."""
    data = yaml.safe_load((MODELS / "two_panda_ur5.yaml").read_text())
    data["dt"] = dt
    data["phases"][1]["forces"] = "distributed"
    data["distribution"] = {"min_squeeze": 10.0}
    free = solve(parse(copy.deepcopy(data), MODELS), method="book")
    spec0 = parse(copy.deepcopy(data), MODELS)
    ur5 = load_arm("ur5", spec0.contacts[0].arm, MODELS)
    tau = np.abs(free.columns[f"tau.ur5.{joint}"])
    moving = free.t > spec0.phase_times()[1][0]
    effort = ur5.effort_limit.copy()
    j = ur5.joint_names.index(joint)
    effort[j] = factor * float(tau[moving].max())
    if effort[j] <= tau[~moving].max():
        raise ValueError(f"ur5.{joint}: the gripping phase needs more than {factor} of the transport's torque")
    data["contacts"][0]["arm"]["limits"] = {"effort": effort.tolist()}
    return parse(data, MODELS), joint, float(effort[j])


def torque_excess(spec, nominal) -> float:
    """Largest |τ| over the effort limits (N·m), every arm, every sample (0 inside)."""
    worst = 0.0
    for c in spec.contacts:
        arm = load_arm(c.name, c.arm, spec.base_dir)
        tau = np.column_stack([nominal.columns[f"tau.{c.name}.{j}"] for j in arm.joint_names])
        worst = max(worst, float(np.max(np.abs(tau) - arm.effort_limit)))
    return max(worst, 0.0)


def measures(spec, nominal) -> dict:
    """The nominal's squeeze deviation and the QP's optimum on its motion (N²·s), its worst rate
    consistency (m/s², rad/s²) and torque excess (N·m)."""
    rates = rate_consistency(spec, nominal)
    return {"objective": squeeze_deviation(spec, nominal),
            "qp_on_own_motion": {k: d.deviation for k, d in on_own_motion(spec, nominal).items()},
            "rate_consistency": max(rates.values()), "rate_consistency_where": max(rates, key=rates.get),
            "torque_excess": torque_excess(spec, nominal)}


def _dump(out: dict, path: str) -> None:
    Path(path).write_text(json.dumps(out, indent=2))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dt", type=float, default=0.02)
    ap.add_argument("--own-dt", type=float, default=0.004, help="the showcase's own output grid")
    ap.add_argument("--parts", default="compare,own", help="compare: both methods on --dt; own: the QP "
                    "distribution alone on --own-dt")
    ap.add_argument("--out", default=str(Path(__file__).with_name("distribution.json")))
    args = ap.parse_args()
    parts = set(args.parts.split(","))
    out: dict = {}
    if "compare" in parts:
        compare(args.dt, out, args.out)
    if "own" in parts:
        out["distribution_own_grid"] = own_grid(args.own_dt)
        _dump(out, args.out)
    print(json.dumps(out, indent=2))
    return 0


def samples(spec, dt: float) -> int:
    return int(round((spec.t_end - spec.t_start) / dt)) + 1


def compare(dt: float, out: dict, path: str) -> None:
    """Both methods on the case at ``dt`` into ``out``, written to ``path`` after each."""
    spec, joint, limit = case_spec(dt)
    out.update({"dt": dt, "samples": samples(spec, dt), "limited_joint": f"ur5.{joint}",
                "effort_limit": limit, "threads": os.environ.get("OMP_NUM_THREADS", "")})
    out["distribution"] = distributed(spec)
    out["collocation"] = {"seconds": float("nan"), "status": "not run yet"}
    _dump(out, path)

    opts = {"mode": "optimal", "joint_space": True, "intervals": out["samples"] - 1,
            "objective": {"internal_force": 1.0, "posture": 1e-3}}
    tic = time.perf_counter()
    try:
        col = solve(spec, method="collocation", **opts)
        out["collocation"] = {"seconds": time.perf_counter() - tic, "status": col.meta.status.value,
                              "intervals": opts["intervals"], "iterations": col.meta.iterations,
                              "equilibrium_relative": col.meta.residuals.get("equilibrium_relative"),
                              **measures(spec, col)}
        moving = col.t >= spec.phase_times()[1][0] - 1e-12
        given = SimpleNamespace(t=col.t[moving], forces={f: col.block("F", f)[moving] for f in spec.followers})
        system = system_of(spec)
        task = Task(system, forces={1: follower_forces(system, 1, given)})
        out["collocation"]["forces_on_their_motion"] = measures(spec, checked(task, solve_book(task), "book"))
    except Exception as err:  # noqa: BLE001 (a benchmark records the failure)
        out["collocation"] = {"seconds": time.perf_counter() - tic, "status": f"failed: {err}"[:300]}
    _dump(out, path)


def distributed(spec) -> dict:
    """``ocp.pipeline.solve(spec, method="book")`` timed, its status, distribution note and measures."""
    tic = time.perf_counter()
    dist = solve(spec, method="book")
    wall = time.perf_counter() - tic
    note = next(m for m in dist.meta.messages if "forces distributed by" in m)
    return {"seconds": wall, "status": dist.meta.status.value, "note": note, **measures(spec, dist)}


def own_grid(dt: float) -> dict:
    """The QP distribution alone on the showcase's own output grid (the pan limit set alike)."""
    spec, _joint, limit = case_spec(dt)
    return {"dt": dt, "samples": samples(spec, dt), "effort_limit": limit, **distributed(spec)}


if __name__ == "__main__":
    raise SystemExit(main())

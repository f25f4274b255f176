"""``ocp reach SPEC``: can every arm follow its contact along the task? (:mod:`ocp.outputs.reach`).

One row per arm: whether the inverse kinematics converged at every checked sample (else where
it first failed), the joint nearest to a position limit, the smallest manipulability and the
``q_guess`` to paste into the spec; ``--verbose`` adds a row per joint.  Nothing is written.
Exit 0 when every arm is reachable, 1 when one is not.
"""
from __future__ import annotations

import numpy as np

from ocp.core.names import printable
from ocp.cli.common import _load


def _table(header: list[str], rows: list[list[str]]) -> str:
    """Left-aligned columns, two spaces apart, under a header and a rule."""
    widths = [max(len(r[k]) for r in [header, *rows]) for k in range(len(header))]
    line = lambda r: "  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip()  # noqa: E731
    return "\n".join([line(header), line(["-" * w for w in widths]), *map(line, rows)])


def _every(k: int) -> str:
    """``every sample``, ``every 2nd``, ``every 13th`` … sample."""
    if k == 1:
        return "every"
    suffix = "th" if k % 100 in (11, 12, 13) else {1: "st", 2: "nd", 3: "rd"}.get(k % 10, "th")
    return f"every {k}{suffix}"


def _arm_row(a) -> list[str]:
    if a.failure is None:
        status = "yes"
    else:
        t, phase, residual, _ = a.failure
        why = (f"out of reach by {residual:.3g} m/rad" if residual > 1e-6 else
               f"reachable (residual {residual:.2g} m/rad) but stopped by a limit or a singularity")
        status = f"no: t = {t:.4g} s ({phase}), {why} (below)"
    j = a.nearest_joint
    nearest = "-" if not len(a.t) else "no finite limits" if j is None else (
        f"{a.joint_names[j]}: {a.limit_distance[j]:.4g} (q = {a.limit_q[j]:.4g}, t = {a.limit_time[j]:.4g} s)")
    if len(a.manipulability):
        k = int(np.argmin(a.manipulability))
        manip = f"{a.manipulability[k]:.4g} (t = {a.t[k]:.4g} s)"
    else:
        manip = "-"
    guess = "-" if a.q_guess is None else "[" + ", ".join(repr(v) for v in a.q_guess) + "]"
    return [a.name, status, nearest, manip, guess]


def _joint_rows(a) -> list[list[str]]:
    rows = []
    for j, joint in enumerate(a.joint_names):
        d = a.limit_distance[j]
        rows.append([a.name, joint, "m" if a.prismatic[j] else "rad", f"{a.lower[j]:.4g}", f"{a.upper[j]:.4g}",
                     f"{d:.4g}" if np.isfinite(d) else "-",
                     f"{a.limit_q[j]:.4g}" if len(a.t) else "-",
                     f"{a.limit_time[j]:.4g}" if len(a.t) else "-",
                     "-" if a.q_guess is None else repr(a.q_guess[j])])
    return rows


def _reach(args) -> int:
    """Print the reach table of ``args.spec`` (and the per-joint table with ``--verbose``)."""
    from ocp.outputs.reach import MAX_SAMPLES, reach
    from ocp.pipeline import solve, system_of

    spec = _load(args)
    where = printable(args.spec)
    if not any(c.arm is not None for c in spec.contacts):
        print(f"ocp reach: {where} has no arm (no contacts[i].arm); nothing checked, nothing written")
        return 0
    # the node motion a solve hands the inverse kinematics: the book's, without joints
    nominal = solve(spec, method="book", joints=False)
    rep = reach(system_of(spec), nominal, stride=args.stride, max_samples=MAX_SAMPLES)
    print(f"{spec.name}: inverse kinematics (ocp.arms, as a solve runs it) on {_every(rep.stride)} of the "
          f"{rep.total} samples and the last ({rep.samples} per arm, at most {rep.gap:.4g} s apart), along "
          "the contact nodes of the book method's solve without joints (the prescribed motion plus the "
          "elastic displacements)")
    print("limit distance: min(q - lower, upper - q) in rad (revolute) or m (prismatic); manipulability: "
          "sqrt(det(J J^T)) of the node frame Jacobian's task rows; q_guess: the IK at t = "
          f"{rep.arms[0].t[0] if len(rep.arms[0].t) else 0:.4g} s, rounded\n")
    print(_table(["arm", "reachable", "nearest limit", "min manipulability", "suggested q_guess"],
                 [_arm_row(a) for a in rep.arms]))
    if args.verbose:
        print()
        print(_table(["arm", "joint", "unit", "lower", "upper", "min distance", "q there", "t (s)", "q_guess"],
                     [row for a in rep.arms for row in _joint_rows(a)]))
    for a in rep.arms:
        if a.failure is not None:
            print(f"\n{a.path}: {printable(a.failure[3])}")
    ok = sum(a.reachable for a in rep.arms)
    verdict = "every arm reachable" if ok == len(rep.arms) else f"{len(rep.arms) - ok} arm(s) NOT reachable"
    print(f"\nocp reach: checked {len(rep.arms)} arm(s) of {where} on {rep.samples} samples each: "
          f"{verdict}; nothing written")
    return 0 if ok == len(rep.arms) else 1

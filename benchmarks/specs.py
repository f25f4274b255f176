"""Specs for the benchmarks: the shipped ones, and line/planar systems with m contacts.

The m-arm specs extend the shipped book example (line) and planar example: the leader and the
object are unchanged; every extra follower k gets its own connection (spring and damper) to the
object and its own prescribed force profile, so the problem stays a square feasibility system
that both methods solve.  They are built as dicts and validated by ``ocp.spec.parse``.
"""
from __future__ import annotations

import copy
import math
from pathlib import Path

import yaml

MODELS = Path(__file__).resolve().parent.parent / "models"


def load(name: str):
    from ocp.spec import load as _load

    return _load(MODELS / f"{name}.yaml")


def on_mesh(name: str, N: int):
    """The shipped spec ``name`` with its output step set to T/N, so the output grid is the mesh of N
    equal intervals (the joint-space spatial case: q and Y compared at the mesh points)."""
    from ocp.spec import parse

    d = _raw(name)
    T = float(d["phases"][-1]["t_end"]) - float(d.get("t_start", 0.0))
    d["dt"] = T / N
    return parse(d, base_dir=MODELS, source=f"benchmarks/specs.py:on_mesh({name!r}, {N})")


def tabled(name: str, folder: Path | None = None):
    """The shipped spec ``name`` with every analytic pose profile of its phases replaced by a
    ``table`` profile through samples of it (every 1 ms, a CSV in ``folder``, default a temporary
    one): the same motion to the spline's error (about 1e-9 m on the book example), known only as
    numbers."""
    import tempfile

    import numpy as np

    from ocp.spec import parse
    from ocp.spec.trajectory import pose_signals

    folder = Path(tempfile.mkdtemp(prefix="ocp-table-")) if folder is None else Path(folder)
    d = _raw(name)
    spec = parse(copy.deepcopy(d), base_dir=MODELS)
    for i, (ph, sig, (t0, t1)) in enumerate(zip(d["phases"], pose_signals(spec), spec.phase_times())):
        given = ph.get("trajectory") or {}
        keys = [c for c, v in given.items() if isinstance(v, dict) and v.get("kind") not in (None, "hold")]
        if not keys:
            continue
        t = np.linspace(t0, t1, int(round((t1 - t0) / 0.001)) + 1)
        vals = sig.evaluate(t)
        cols = {c: vals[:, spec.coords.index(c)] for c in keys}
        path = folder / f"{name}_phase{i}.csv"
        path.write_text("t," + ",".join(keys) + "\n" + "\n".join(
            f"{a:.12g}," + ",".join(f"{cols[c][q]:.17g}" for c in keys) for q, a in enumerate(t)) + "\n")
        for c in keys:
            given[c] = {"kind": "table", "file": str(path), "column": c}
    for c in d["contacts"]:
        if "arm" in c and "urdf" in c["arm"]:
            c["arm"]["urdf"] = str(MODELS / c["arm"]["urdf"])
    return parse(d, base_dir=folder, source=f"benchmarks/specs.py:tabled({name!r})")


def _raw(name: str) -> dict:
    return yaml.safe_load((MODELS / f"{name}.yaml").read_text())


def line_m(m: int, damping: bool = True) -> dict:
    """The book example with ``m`` contacts: followers arm2..arm_m stacked above the object.

    Follower k (k ≥ 2) sits 0.05·(k−1) m above the object MC, with c = 10e3 N/m, d = 1000 N·s/m,
    and the book's arm2 force profile scaled by 1/(m−1), so the leader's load is the book's.
    """
    if m < 2:
        raise ValueError(f"expected m >= 2 contacts, got {m}")
    d = _raw("book_linear_damped" if damping else "book_linear")
    d["name"] = f"line_{m}arm{'_damped' if damping else ''}"
    d["description"] = f"book example with {m} contacts (benchmarks/specs.py)"
    leader = d["contacts"][0]
    leader.pop("arm", None)
    d["contacts"] = [leader]
    d["elastic"]["connections"] = d["elastic"]["connections"][:1]
    y0 = d["object"]["pose"][0]
    scale = 1.0 / (m - 1)
    for k in range(2, m + 1):
        off = 0.05 * (k - 1)
        d["contacts"].append({"name": f"arm{k}", "pose": [y0 + off]})
        d["elastic"]["connections"].append({"contact": f"arm{k}", "stiffness": 10.0e3, "damping": 1000.0, "offset": off})
    for ph in d["phases"]:
        f = ph["forces"]["arm2"]["z"]
        ph["forces"] = {f"arm{k}": {"z": _scaled(f, scale)} for k in range(2, m + 1)}
    return d


def _scaled(profile, s: float):
    if isinstance(profile, (int, float)):
        return profile * s
    p = copy.deepcopy(profile)
    for key in ("base", "end", "offset", "amplitude", "start"):
        if key in p:
            p[key] = p[key] * s
    return p


def planar_m(m: int) -> dict:
    """The planar example with ``m`` contacts: followers on a circle of radius 0.15 m.

    arm1 (the leader) stays at angle π (offset (−0.15, 0)); the followers are spread over the
    other angles.  Follower k pushes towards the object MC with the shipped arm2's squeeze (−10 →
    −60 N, object frame, along its own offset) and carries weight/(m) of the object.
    """
    if m < 2:
        raise ValueError(f"expected m >= 2 contacts, got {m}")
    d = _raw("planar_two_arm")
    d["name"] = f"planar_{m}arm"
    d["description"] = f"planar example with {m} contacts (benchmarks/specs.py)"
    conn1 = d["elastic"]["connections"][0]
    conn2 = d["elastic"]["connections"][1]
    d["contacts"] = [{"name": "arm1"}]
    d["elastic"]["connections"] = [conn1]
    share = 10.0 * 9.81 / m
    forces = {"gripping": {}, "transport": {}}
    for k in range(2, m + 1):
        a = 2 * math.pi * (k - 1) / m  # arm1 at angle π ↔ offset (−0.15, 0); followers around
        ox, oz = 0.15 * math.cos(a), 0.15 * math.sin(a)
        ux, uz = -math.cos(a), -math.sin(a)  # inwards
        d["contacts"].append({"name": f"arm{k}"})
        d["elastic"]["connections"].append({**conn2, "contact": f"arm{k}", "offset": [ox, oz]})
        grip_x = {"kind": "smoothstep", "start": 10.0 * ux, "end": 60.0 * ux}
        grip_z = {"kind": "smoothstep", "start": 10.0 * uz + share, "end": 60.0 * uz + share}
        forces["gripping"][f"arm{k}"] = {"frame": "object", "x": grip_x, "z": grip_z, "ry": 0.0}
        forces["transport"][f"arm{k}"] = {"frame": "object", "x": 60.0 * ux, "z": 60.0 * uz + share, "ry": 0.0}
    for ph in d["phases"]:
        ph["forces"] = forces[ph["name"]]
    return d


# The planar example held by two planar 3R arms, as in tests/methods/collocation/test_joint_space.py: arm1's base at the
# origin, arm2's at x = 1 m turned half a turn about z (its tool offset too).
PLANAR_ARMS = {
    "arm1": {"urdf": "urdf/planar_3r.urdf", "frame": "contact", "q_guess": [-1.9, 2.0, -0.1]},
    "arm2": {"urdf": "urdf/planar_3r.urdf", "frame": "contact", "base": {"xyz": [1.0, 0.0, 0.0], "rpy": [0.0, 0.0, math.pi]},
             "tool_offset": {"rpy": [0.0, 0.0, math.pi]}, "q_guess": [-1.9, 2.0, -0.1]},
}


def planar_joint(m: int = 2) -> dict:
    """The planar example with two 3R arms (joint-space collocation); ``m`` must be 2."""
    if m != 2:
        raise ValueError(f"the joint-space planar example has 2 arms, got m = {m}")
    d = _raw("planar_two_arm")
    d["name"] = "planar_two_arm_3r"
    d["contacts"] = [{"name": nm, "arm": copy.deepcopy(arm)} for nm, arm in PLANAR_ARMS.items()]
    return d


def generated(kind: str, m: int, N: int | None = None):
    """A validated Spec: ``kind`` is 'line' (damped book example), 'planar' or 'planar_joint'; with ``N``
    its output step is T/N (the output grid is the mesh of N equal intervals, like :func:`on_mesh`)."""
    from ocp.spec import parse

    data = {"line": line_m, "planar": planar_m, "planar_joint": planar_joint}[kind](m)
    if N:
        data["dt"] = (float(data["phases"][-1]["t_end"]) - float(data.get("t_start", 0.0))) / N
    return parse(data, MODELS, f"benchmarks/specs.py:{kind}_m({m})" + (f" on a mesh of {N}" if N else ""))


def write_all(folder: Path, ms=(2, 3, 4)) -> list[Path]:
    """Write the generated specs as YAML (for users who want to rerun one by hand)."""
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for kind, fn in (("line", line_m), ("planar", planar_m)):
        for m in ms:
            p = folder / f"{kind}_{m}arm.yaml"
            p.write_text("# generated by benchmarks/specs.py: do not edit\n" + yaml.safe_dump(fn(m), sort_keys=False))
            out.append(p)
    return out

"""A size budget checked at load: refuse a spec whose solve would not fit in memory.

``dt: 1.0e-9`` or ``collocation.intervals: 1000000000`` are valid numbers, but the first asks
for 4·10⁹ output samples and the second for a 10⁹-interval NLP: left alone they allocate
until the operating system kills the process.  The estimate below is computed from the spec
alone, in microseconds, and a spec over the budget is refused with the estimate and the way to
raise the budget.

The budget is ``OCP_MEMORY_BUDGET_GB`` from the environment (the command line's
``--memory-budget`` sets it), else :data:`DEFAULT_BUDGET_GB`, and never more than
:data:`MAX_FRACTION` of the physical memory.  A spec cannot raise its own budget.

Calibration (peak RSS above the interpreter with the package imported, ~71 MB; one thread,
IPOPT + MUMPS, Radau degree 3, ``resource.getrusage`` on a 2-core, 24 GiB x86-64; "points" are
intervals × (degree + 1), u the unknowns per point counted as in :func:`estimate`):

=====================================================  =======  ================  ========
run                                                    samples  points × u        RSS−base
=====================================================  =======  ================  ========
book method, book_linear, dt = 5e-4                    8 001    —                 29 MB
book method, book_linear, dt = 5e-5                    80 001   —                 88 MB
book method, spatial_three_arm (three UR5)             1 501    —                 45 MB
collocation, book_linear, N = 2 000                    8 001    8 000 × 10        66 MB
collocation, book_linear, N = 8 000                    8 001    32 000 × 10       184 MB
collocation, book_linear, N = 32 000                   80 001   128 000 × 10      646 MB
collocation, planar_two_arm, N = 3 000                 3 001    12 000 × 30       338 MB
collocation, spatial_three_arm, N = 300                301      1 200 × 84        531 MB
collocation, spatial_three_arm, N = 600                601      2 400 × 84        864 MB
collocation, spatial_three_arm, N = 1 500 (its dt)     1 501    6 000 × 84        1 949 MB
collocation, planar_two_arm, joint space, N = 300      301      1 200 × (30 + 6)  294 MB
collocation, spatial_three_arm, joint space, N = 30    31       120 × (84 + 18)   923 MB
collocation, spatial_three_arm, joint space, N = 60    61       240 × (84 + 18)   1 034 MB
=====================================================  =======  ================  ========

So an output value (one sample of one column) costs ~55 B (about seven float64 copies: the
method's arrays, the nominal, CSV/NPZ buffers); a node/force unknown at a collocation point
~0.45 kB in line, ~0.9 kB in planar and ~3.3 kB in spatial (the SX graph of the rotations,
the Jacobian and Hessian nonzeros, MUMPS fill; spatial N = 300 → 600 adds 333 MB); a joint unknown ~27 kB per point (the arm's
symbolic RNEA and Jacobian) and ~42 MB per joint once (the arms' CasADi functions and their
derivatives).  The constants below are these slopes × 1.5 to 2.5, so that an allowed run is
not killed for memory (the estimates of the runs above are 1.9 to 3.9 times their peaks: 3.9 GB
for the spatial N = 1 500 run, 2.1 GB for the joint-space N = 60 one).
"""
from __future__ import annotations

import math
import os

from .checks_collocation import max_mesh_intervals
from .errors import SpecError
from .spec_model import Spec

DEFAULT_BUDGET_GB = 8.0
MAX_FRACTION = 0.5
ENV = "OCP_MEMORY_BUDGET_GB"

_BASE = 150e6            # interpreter, CasADi, Pinocchio, plotting
_PER_OUTPUT_VALUE = 110.0
_PER_UNKNOWN = {"line": 1.0e3, "planar": 2.0e3, "spatial": 7e3}  # node/force unknown per collocation point
_PER_JOINT_POINT = 60e3   # joint unknown per collocation point (joint_space)
_PER_JOINT = 70e6         # symbolic arm functions, per joint (joint_space)
_PER_JOINT_IK = 10e6      # numeric IK/torque functions, per joint (every method)


def physical_memory() -> float | None:
    """Bytes of physical memory, or None where the platform does not say."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return None


def budget_bytes() -> float:
    """The memory budget in bytes (environment, else the default; capped by physical memory)."""
    raw = os.environ.get(ENV)
    if raw is None or raw.strip() == "":
        gb = DEFAULT_BUDGET_GB
    else:
        try:
            gb = float(raw)
        except ValueError:
            gb = math.nan
        if not math.isfinite(gb) or gb <= 0:
            raise SpecError(ENV, f"expected a positive number of GB in the environment variable {ENV}, got {raw!r}")
    phys = physical_memory()
    cap = MAX_FRACTION * phys if phys else math.inf
    return min(gb * 1e9, cap)


def estimate(spec: Spec, joints: int = 0) -> dict:
    """Sizes a solve of ``spec`` needs: output samples and columns, collocation points and bytes.

    Parameters
    ----------
    spec : Spec
    joints : int
        Joints of all arms together (from their URDFs).

    Returns
    -------
    dict
        ``samples``, ``columns``, ``intervals``, ``points``, ``unknowns`` (per point),
        ``joints``, ``output_bytes``, ``collocation_bytes`` and ``bytes`` (the larger method's
        total, B).
    """
    n, m = spec.n, len(spec.contacts)
    T = spec.t_end - spec.t_start
    samples = math.floor(T / spec.dt + 0.5) + 1
    columns = 1 + 3 * n * (m + 1) + n * m + 4 * joints
    opts = spec.collocation
    # the adaptive mesh may grow to its budget (by default one per output step, as the fixed mesh)
    if opts.mesh_kind == "adaptive":
        intervals = max_mesh_intervals(spec)
    else:
        intervals = opts.intervals or max(1, math.floor(T / spec.dt + 0.5))
    points = intervals * (opts.degree + 1)
    unknowns = 2 * n * (m + 1) + 2 * n * m  # positions and rates of every node, forces and their Stage-1 copy
    output = float(samples) * columns * _PER_OUTPUT_VALUE
    colloc = float(points) * unknowns * _PER_UNKNOWN[spec.space]
    if opts.joint_space:
        colloc += float(points) * joints * _PER_JOINT_POINT + joints * _PER_JOINT
    common = _BASE + joints * _PER_JOINT_IK
    return {"samples": samples, "columns": columns, "intervals": intervals, "points": points, "unknowns": unknowns,
            "joints": joints, "output_bytes": output, "collocation_bytes": colloc,
            "bytes": common + output + colloc}


def check_budget(spec: Spec, joints: int = 0) -> None:
    """Refuse a spec whose estimate exceeds the budget (SpecError naming the entry that sets the size).

    Both methods read every spec, so the collocation estimate counts too: its default mesh is
    one interval per output step.
    """
    est, limit = estimate(spec, joints), budget_bytes()
    if est["bytes"] <= limit:
        return
    gb, lim = est["bytes"] / 1e9, limit / 1e9
    how = (f"raise the budget with the environment variable {ENV} (GB; the command line's --memory-budget), "
           f"at most {MAX_FRACTION:g} × the physical memory")
    if est["output_bytes"] >= est["collocation_bytes"]:
        raise SpecError("dt", f"expected a problem that fits the memory budget of {lim:.3g} GB: dt = {spec.dt:g} s gives "
                              f"{est['samples']:,} output samples × {est['columns']} columns, about {gb:.3g} GB; "
                              f"use a larger dt or {how}")
    fixed = spec.collocation.intervals or spec.collocation.mesh_max_intervals
    where = ("collocation.intervals" if spec.collocation.intervals else "collocation.mesh_max_intervals") if fixed else "dt"
    raise SpecError(where, f"expected a problem that fits the memory budget of {lim:.3g} GB: {est['samples']:,} output "
                           f"samples, and the collocation mesh has "
                           f"{est['intervals']:,} intervals × {spec.collocation.degree + 1} points × "
                           f"{est['unknowns'] + (est['joints'] if spec.collocation.joint_space else 0)} unknowns, about "
                           f"{gb:.3g} GB; " + (f"use a smaller {where}" if fixed else
                                                 "use a larger dt or set collocation.mesh_max_intervals (the default is one per dt)")
                           + f", or {how}")

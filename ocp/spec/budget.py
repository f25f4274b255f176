"""A size budget checked at load: refuse a spec whose solve would not fit in memory.

``dt: 1.0e-9`` or ``collocation.intervals: 1000000000`` are valid numbers, but the first asks
for 4·10⁹ output samples and the second for a 10⁹-interval NLP: left alone they allocate
until the operating system kills the process.  The estimate below is computed from the spec
alone, before anything is built, and a spec over the budget is refused with the estimate and the
way to raise the budget.

The budget is ``OCP_MEMORY_BUDGET_GB`` from the environment (the command line's
``--memory-budget`` sets it), else :data:`DEFAULT_BUDGET_GB`, and never more than
:data:`MAX_FRACTION` of the physical memory.  A spec cannot raise its own budget.

The estimate is linear in what the spec asks for: bytes per output value (one sample of one
column: the method's arrays, the nominal, the CSV/NPZ buffers), per node/force unknown at a
collocation point (by space: the SX graph of the rotations, the Jacobian and Hessian nonzeros,
MUMPS fill), per joint unknown at a point (the arm's symbolic RNEA and Jacobian) and per joint
once (the arms' CasADi functions and their derivatives).  Each constant below is a slope of
peak RSS calibrated on the examples, times 1.5 to 2.5, so that an allowed run is not killed for
memory; the calibration runs, their peaks, the slopes and how far the estimates exceed the
peaks are in benchmarks/RESULTS.md, "Measurements behind the code's choices".

The collocation also evaluates its polynomials on the whole output grid, at every refinement of
the adaptive mesh, whatever the mesh's own size: that part has its own slopes, bytes per output
value and seconds per sample and refinement, calibrated the same way.

Knobs of the command line are estimated too (:func:`check_run`), before any work:

- ``ocp sensitivity``: each parameter adds a derivative of every column at every sample
  (calibrated on book_linear from 2 to 14 parameters, both methods);
- ``ocp simulate --torque-points K``: per phase K instants and their grid rows (16 B each);
- ``ocp animate --samples``/``--fps``: per drawn sample, every arm's link points, every node's
  and tool's 4×4 frame and every force, as numbers in memory and as JSON text.
"""
from __future__ import annotations

import math
import os

from ocp.spec.checks_collocation import max_mesh_intervals
from ocp.errors import SpecError
from ocp.spec.model import Spec

DEFAULT_BUDGET_GB = 8.0
MAX_FRACTION = 0.5
ENV = "OCP_MEMORY_BUDGET_GB"

# Bytes and seconds per unit of work: the calibrated slopes with their margin (module docstring;
# the calibration: benchmarks/RESULTS.md, "Measurements behind the code's choices").
_BASE = 150e6            # interpreter, CasADi, Pinocchio, plotting
_PER_OUTPUT_VALUE = 110.0
_PER_GRID_VALUE = 250.0   # collocation: its polynomials on the output grid (adaptive refinements)
_GRID_SECONDS = 4e-6      # collocation: per output sample and mesh refinement, s
_PER_SENSITIVITY_VALUE = 150.0  # per parameter, output sample and column
_SENSITIVITY_SECONDS = 50e-6    # per parameter and output sample, s
_PER_TORQUE_POINT = 64.0  # per instant and phase: the instant, its row, their sort
_PER_DRAWN_NUMBER = 120.0  # per number of a drawn sample: arrays, JSON text, the page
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
        ``joints``, ``output_bytes``, ``collocation_bytes`` (its part on the output grid
        ``grid_bytes`` included), ``grid_seconds`` (a rough time of that part) and ``bytes``
        (the total, B).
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
    grid = float(samples) * columns * _PER_GRID_VALUE
    colloc += grid
    if opts.joint_space:
        colloc += float(points) * joints * _PER_JOINT_POINT + joints * _PER_JOINT
    common = _BASE + joints * _PER_JOINT_IK
    refinements = opts.mesh_max_iterations if opts.mesh_kind == "adaptive" else 1
    return {"samples": samples, "columns": columns, "intervals": intervals, "points": points, "unknowns": unknowns,
            "joints": joints, "output_bytes": output, "collocation_bytes": colloc, "grid_bytes": grid,
            "grid_seconds": float(samples) * refinements * _GRID_SECONDS, "bytes": common + output + colloc}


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
    if est["grid_bytes"] >= est["collocation_bytes"] - est["grid_bytes"]:
        what = ("the book method's arrays and the collocation's polynomials on that grid at each of up to "
                f"{spec.collocation.mesh_max_iterations} mesh refinements" if spec.collocation.mesh_kind == "adaptive"
                else "the book method's arrays and the collocation's polynomials on that grid")
        raise SpecError("dt", f"expected a problem that fits the memory budget of {lim:.3g} GB: dt = {spec.dt:g} s gives "
                              f"{est['samples']:,} output samples × {est['columns']} columns ({what}), about {gb:.3g} GB "
                              f"and {est['grid_seconds']:.2g} s, whatever the collocation mesh; use a larger dt or {how}")
    fixed = spec.collocation.intervals or spec.collocation.mesh_max_intervals
    where = ("collocation.intervals" if spec.collocation.intervals else "collocation.mesh_max_intervals") if fixed else "dt"
    raise SpecError(where, f"expected a problem that fits the memory budget of {lim:.3g} GB: {est['samples']:,} output "
                           f"samples, and the collocation mesh has "
                           f"{est['intervals']:,} intervals × {spec.collocation.degree + 1} points × "
                           f"{est['unknowns'] + (est['joints'] if spec.collocation.joint_space else 0)} unknowns, about "
                           f"{gb:.3g} GB; " + (f"use a smaller {where}" if fixed else
                                                 "use a larger dt or set collocation.mesh_max_intervals (the default is one per dt)")
                           + f", or {how}")


def _refuse(flag: str, what: str, need: float, seconds: float | None = None) -> None:
    """SpecError naming ``flag`` when ``need`` bytes exceed the budget (the estimate and the limit said)."""
    limit = budget_bytes()
    if need <= limit:
        return
    took = f" and {seconds:.2g} s" if seconds is not None else ""
    raise SpecError(flag, f"expected a run that fits the memory budget of {limit / 1e9:.3g} GB: {what}, "
                          f"about {need / 1e9:.3g} GB{took}; ask for less, or raise the budget with "
                          f"--memory-budget (the environment variable {ENV}, GB)")


def check_run(spec: Spec, *, parameters: int = 0, joints: int = 0, torque_points: int | None = None,
              samples: int | None = None, fps: float | None = None) -> None:
    """Refuse a command-line knob whose run would not fit the budget, before any work.

    Parameters
    ----------
    spec : Spec
        The loaded spec (its output grid sizes every estimate).
    parameters : int
        ``ocp sensitivity``: the number of parameters differentiated in (``--wrt``).
    joints : int
        Joints of all arms together (their q, dq, ddq and tau are columns).
    torque_points : int, optional
        ``ocp simulate --torque-points``: refused above the output samples (more instants than
        the grid has give the same torques), and by the budget.
    samples, fps : optional
        ``ocp animate --samples`` / ``--fps``: the drawn samples (at most the grid's).

    Raises
    ------
    SpecError
        Naming the flag, the estimate and the limit.
    """
    est = estimate(spec, joints)
    rows = est["samples"]
    if parameters:
        per = float(rows) * est["columns"] * _PER_SENSITIVITY_VALUE
        _refuse("--wrt", f"{parameters:,} parameters × {rows:,} output samples × {est['columns']} columns of "
                         "derivatives", est["bytes"] + parameters * per, parameters * rows * _SENSITIVITY_SECONDS)
    if torque_points is not None:
        if torque_points > rows:
            raise SpecError("--torque-points", f"expected at most {rows:,} points per phase (the output grid's "
                                               f"samples: more give the same torques), got {torque_points:,}")
        _refuse("--torque-points", f"{torque_points:,} points × {len(spec.phases)} phases",
                _BASE + float(torque_points) * len(spec.phases) * _PER_TORQUE_POINT + est["output_bytes"])
    if samples is not None or fps is not None:
        drawn = samples if samples is not None else min(rows, math.floor((spec.t_end - spec.t_start) * fps + 0.5) + 1)
        flag = "--samples" if samples is not None else "--fps"
        if drawn > rows:
            raise SpecError(flag, f"expected at most {rows:,} samples (the output grid's), got {drawn:,}")
        m = len(spec.contacts)
        per = 2 * (16 * (m + 1) + 3 * m + 3 * (joints + m) + 2)  # nominal and simulation: frames, forces, links
        _refuse(flag, f"{drawn:,} drawn samples × {per} numbers", _BASE + est["output_bytes"]
                + float(drawn) * per * _PER_DRAWN_NUMBER)


def joints_of(spec: Spec) -> int:
    """Joints of all arms of ``spec`` together, from their URDFs (the columns q, dq, ddq, tau)."""
    from ocp.arms import load_arm

    return sum(load_arm(c.name, c.arm, spec.base_dir, gravity=spec.gravity, yaml_path=f"contacts[{i}].arm").nq
               for i, c in enumerate(spec.contacts) if c.arm is not None)

"""What a worker process keeps between the collocation variants of one structure.

The first collocation variant of a structure (:func:`ocp.outputs.sweep.plan.structure_hash`, the
method's settings, the swept paths, the spec's folder) builds the problem with the swept leaves
as NLP parameters (:func:`ocp.methods.collocation.reuse.build_run`); each later one sets its values,
starts from the solution of the **nearest** variant this worker has solved (normalized distance
in the swept values, :func:`nearest`) and re-solves (:meth:`ocp.methods.collocation.reuse.Built.resolve`).
Its nominal is checked as ``ocp solve`` checks one (:func:`ocp.methods.collocation.method.nominal_of`
with a numeric model of the variant, then :func:`ocp.pipeline.checked`).

Reuse never decides a variant's outcome:

- swept leaves that are not parameters (a time step, a phase's duration, a mesh option: a
  :class:`~ocp.errors.SpecError` of :func:`ocp.spec.parameters.parameters_of`), ``forces:
  distributed`` phases, or a build that cannot be made: every variant of that structure takes
  the plain :func:`ocp.pipeline.solve` (its own build);
- a re-solve that does not end ``solved`` with a nominal that passes the checks (the solver's
  status, Newton's law, the joints) is solved again the plain way, whose outcome is the row's;
  when that one solves, the build is dropped and the structure is solved plain from then on in
  this worker;
- only a solved variant's solution is kept as a starting point: a failed one leaves no trace.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field

import numpy as np

from ocp.core import caches
from ocp.errors import OcpError, SolveError

KEPT_BUILDS = 2  # structures per worker (a long-lived Dask worker serves many sweeps)
KEPT_STARTS = 64  # solved variants per structure kept as starting points (the most recent) ...
KEPT_BYTES = 256 * 2**20  # ... as long as their solutions take at most this much memory

_PLAIN = None  # an entry of _BUILDS: this structure is solved the plain way


@dataclass
class _Entry:
    built: object  # ocp.methods.collocation.reuse.Built
    points: list = field(default_factory=list)  # swept values of the solved variants
    solutions: list = field(default_factory=list)  # their NLP solutions

    def add(self, point: np.ndarray, w: np.ndarray) -> None:
        self.points.append(np.asarray(point, float))
        self.solutions.append(np.array(w, float))
        keep = min(KEPT_STARTS, max(1, KEPT_BYTES // max(1, self.solutions[-1].nbytes)))
        del self.points[:-keep], self.solutions[:-keep]


# per worker process: (structure, settings, paths, folder) -> _Entry, or _PLAIN
_BUILDS = caches.cache("sweep.builds", KEPT_BUILDS)


def nearest(points, point, scales) -> int | None:
    """Index of the point of ``points`` nearest to ``point`` (None when there is none).

    The distance is Euclidean in the values divided by ``scales`` (each swept leaf's span over
    the sweep, in its own unit), so that a mass in kg and a stiffness in N/m weigh alike.  A
    tie goes to the earliest point.
    """
    if not len(points):
        return None
    s = np.asarray(scales, float)
    d = (np.asarray(points, float) - np.asarray(point, float)[None, :]) / s[None, :]
    return int(np.argmin(np.einsum("ij,ij->i", d, d)))


def scales_of(values: np.ndarray) -> list[float]:
    """Per swept leaf (columns of ``values``, one row per variant): its span, or 1 where it has none."""
    v = np.atleast_2d(np.asarray(values, float))
    span = v.max(axis=0) - v.min(axis=0) if v.size else np.zeros(v.shape[1])
    return [float(x) if x > 0 and np.isfinite(x) else 1.0 for x in span]


def _plain(variant, options: dict):
    nom = variant.solve("collocation", **options)
    require_solved(nom)
    t = nom.meta.timings
    return nom, {"reused": False, "build": t.get("build", 0.0) + t.get("solver_setup", 0.0), "solve": t.get("solve")}


def require_solved(nom, method: str = "collocation") -> None:
    """Raise SolveError unless ``nom`` solved; the message carries the nominal's first message (why)."""
    if not nom.meta.status.ok:
        why = f": {nom.meta.messages[0]}" if nom.meta.messages else ""
        raise SolveError(f"{method} ended {nom.meta.status.value!r}, not 'solved'{why}", status=nom.meta.status)


def mesh_accurate(opts, nom) -> bool:
    """Whether a nominal re-solved on another variant's mesh meets that mesh's promise.

    A fixed mesh promises nothing beyond the checks every nominal passes.  An adaptive mesh
    (``collocation.mesh: adaptive``, where the options have it) was refined until Newton's law
    on the output grid was within ``mesh_tol`` of the force scale for the variant it was built
    for; on another variant's numbers that has to hold again (the output-grid residuals
    recomputed for this variant, against its force scale), or the variant gets its own solve.
    """
    if getattr(opts, "mesh_kind", "fixed") != "adaptive":
        return True
    worst = max((v for k, v in nom.meta.residuals.items() if k.startswith("output.")), default=float("inf"))
    return bool(worst <= opts.mesh_tol * nom.meta.scales["force_scale"])


def _checked(r, reused: bool, note: str):
    from ocp.methods.collocation.method import nominal_of
    from ocp.results.acceptance import checked

    nom = checked(r.dae.task, nominal_of(r), "collocation", (note,) if note else ())
    require_solved(nom)
    if reused and not mesh_accurate(r.opts, nom):  # the first variant's run checked its own mesh
        raise SolveError("collocation: the reused mesh misses its accuracy on this variant", status=nom.meta.status)
    return nom


def _build(variant, paths: list, options: dict):
    """The build of a structure from its first variant (:func:`ocp.methods.collocation.reuse.build_run`)
    with the leaves ``paths`` as parameters, and that variant's run."""
    from ocp.methods.collocation.reuse import build_run

    tic = time.perf_counter()
    parametric = variant.task(paths)  # SpecError: a leaf that changes the structure
    opts = variant.options("collocation", options)
    numeric = variant.task()
    t_systems = time.perf_counter() - tic
    built, r = build_run(parametric, opts, numeric)
    r.timings["build"] = r.timings.get("build", 0.0) + t_systems  # the systems are part of this variant's build
    return built, r


def _key(task: dict) -> tuple:
    return (task["structure"], json.dumps(task.get("options") or {}, sort_keys=True, default=str),
            tuple(task.get("paths") or ()), task["base_dir"])


def _remember(key: tuple, entry) -> None:
    _BUILDS.put(key, entry)


def solve_variant(variant, task: dict):
    """The checked collocation nominal of one variant, on this worker's build of its structure.

    Parameters
    ----------
    variant : ocp.pipeline.WorkerVariant
        The variant, validated.
    task : dict
        As :func:`ocp.outputs.sweep.engines.run_variant` gets it; here ``options`` (the collocation
        settings), ``structure``, ``base_dir``, ``paths`` (the swept leaves), ``values`` (this
        variant's, one per path) and ``scales`` (each leaf's span over the sweep).

    Returns
    -------
    (Nominal, dict)
        The nominal, and ``reused`` (whether the solve used an earlier variant's build),
        ``build`` (s: model, transcription and solver set-up this variant paid), ``solve``
        (s: the NLP solve) and, when solved on the build, ``task``: the variant's numeric
        task its nominal was checked with.

    Raises
    ------
    OcpError
        The variant's outcome when it is not solved (from the plain solve).
    """
    options = dict(task.get("options") or {})
    paths = list(task.get("paths") or ())
    key = _key(task)
    if not paths or variant.distributed:
        return _plain(variant, options)
    entry = _BUILDS.get(key, False)
    if entry is _PLAIN:
        return _plain(variant, options)
    point = np.array([float(v) for v in task["values"]])
    if entry is False:
        try:
            built, r = _build(variant, paths, options)
        except (OcpError, RuntimeError):  # not parameters (SpecError), or no build (a model or CasADi error)
            _remember(key, _PLAIN)
            return _plain(variant, options)
        entry = _Entry(built)
        _remember(key, entry)
        reused, note = False, ""
        timings = {"build": r.timings.get("build", 0.0) + r.timings.get("solver_setup", 0.0)}
    else:
        i = nearest(entry.points, point, task.get("scales") or np.ones(point.size))
        tic = time.perf_counter()
        numeric = variant.task()  # the variant's numeric system, its nominal checked with
        t_system = time.perf_counter() - tic
        r = entry.built.resolve(numeric, point, None if i is None else entry.solutions[i])
        r.timings["variant_model"] += t_system
        reused = True
        start = "the build's own starting guess" if i is None else "the solution of the nearest solved variant (" + ", ".join(
            f"{p}={v:.6g}" for p, v in zip(paths, entry.points[i])) + ")"
        note = (f"re-solved on the build of an earlier variant of the same structure (parameters: "
                f"{', '.join(paths)}), started from {start}")
        timings = {"build": sum(r.timings.get(k, 0.0) for k in ("parameters", "solver_setup", "variant_model"))}
    timings["solve"] = r.timings.get("solve")
    try:
        nom = _checked(r, reused, note)
    except OcpError:
        nom, plain = _plain(variant, options)  # when it raises, that is the variant's outcome; the build stays
        _remember(key, _PLAIN)  # the build failed where the variant's own solved: no more reuse
        return nom, plain
    entry.add(point, r.w)
    return nom, {"reused": reused, **timings, "task": r.dae.task}

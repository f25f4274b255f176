"""The collocation method: options → transcription → solver → checked Nominal (see the package docstring)."""
from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from ocp.core import progress
from ocp.errors import SolveError
from ocp.model.system import System
from ocp.model.task import Task
from ocp.results.nominal import Meta, Nominal, Phase, Status
from ocp.spec.solvers import SOLVERS, auto_solver
from ocp.spec.options import CollocationSpec
from ocp.methods.collocation import mesh
from ocp.methods.collocation.optimal import nlp_choices
from ocp.methods.collocation.problem import ElasticDAE
from ocp.methods.collocation.rates import output_trajectories
from ocp.methods.collocation.result import Trajectories, residual_report
from ocp.methods.collocation.solvers import SolverResult, solve_nlp
from ocp.methods.collocation.transcription import Transcription

__all__ = ["solve_collocation", "run", "CollocationRun", "mesh_intervals"]


def _redundant(dae) -> bool:
    """Some arm in the NLP has more joints than closure rows (its posture term is the objective)."""
    L = dae.L
    return bool(L.n_q) and any(s.redundant for s in L.joints.slots)


def solver_path(opts: CollocationSpec) -> str:
    """What solves the NLP, in words (the nominal's messages carry it to summary.json)."""
    solver = opts.chosen_solver
    info = SOLVERS[solver]
    how = info.path.format(hessian=opts.hessian)
    derivs = "CasADi's derivatives of the whole NLP" if opts.derivatives == "casadi" or not info.interval_derivatives \
        else "interval derivatives"
    return f"{solver} ({how}; {derivs}){' chosen by solver: auto' if opts.solver_is_auto else ''}"


def mesh_intervals(system: System, opts: CollocationSpec) -> list[int]:
    """Intervals per phase of a fixed mesh: ``opts.intervals`` (default: one per output step) split by duration."""
    T = system.t_end - system.t_start
    total = opts.intervals or int(round(T / system.dt))
    return [max(1, int(round(total * (t1 - t0) / T))) for t0, t1 in system.phase_times()]


def _output_taus(system: System, intervals: list[int], opts: CollocationSpec) -> np.ndarray:
    """Unit times of the output samples inside a mesh interval, where bounds are enforced too
    (only when every phase's interval is the same whole number of output steps)."""
    limits = opts.joint_space and (opts.limits.position or opts.limits.velocity or opts.limits.torque)
    if not opts.bounds and not limits:
        return np.zeros(0)
    ratios = {round((t1 - t0) / n / system.dt, 9) for (t0, t1), n in zip(system.phase_times(), intervals)}
    if len(ratios) != 1 or abs(next(iter(ratios)) - round(next(iter(ratios)))) > 1e-9:
        return np.zeros(0)
    r = int(round(next(iter(ratios))))
    return np.arange(1, r) / r


@dataclass
class CollocationRun:
    """Everything one collocation solve produced (its system: ``dae.system``)."""

    opts: CollocationSpec
    dae: ElasticDAE
    tr: Transcription
    result: SolverResult
    timings: dict = field(default_factory=dict)
    mesh: dict = field(default_factory=dict)  # kind, tol, accurate, edges, history (see Meta.mesh)

    @property
    def system(self) -> System:
        return self.dae.system

    @property
    def w(self) -> np.ndarray:
        return self.result.x

    def objective(self, w: np.ndarray | None = None) -> float:
        """The NLP objective at ``w`` (default: the solution)."""
        f = self.tr.fn("f", self.tr.f)
        return float(f(self.w if w is None else w))

    def violation(self, w: np.ndarray | None = None) -> np.ndarray:
        """Constraint violation per row (0 inside the bounds), in the rows' physical units."""
        g = np.asarray(self.tr.fn("g", self.tr.g)(self.w if w is None else w)).ravel()
        lb, ub = self.tr.constraints.lb, self.tr.constraints.ub
        return np.where(np.isnan(g), np.nan, np.maximum(np.maximum(lb - g, g - ub), 0.0))

    def trajectories(self, t) -> Trajectories:
        return Trajectories(self.dae, self.tr, self.w, t)

    def at_collocation(self) -> Trajectories:
        tr = self.tr
        i = np.repeat(np.arange(tr.N), tr.d)
        tau = np.tile(tr.coef.tau[1:], tr.N)
        return Trajectories(self.dae, tr, self.w, tr.t_colloc.ravel(), interval=i, tau=tau)

    def variables_from(self, other: "CollocationRun") -> np.ndarray:
        """This run's variables filled from another run's polynomials on the same mesh (by label);
        free forces this run has and ``other`` lacks are taken from ``other``'s contact forces."""
        tr, L = self.tr, self.dae.L
        times = [tr.t_mesh, tr.t_colloc.ravel()]
        intervals = [None, np.repeat(np.arange(tr.N), tr.d)]
        taus = [None, np.tile(tr.coef.tau[1:], tr.N)]
        vals = []
        for t, i, tau in zip(times, intervals, taus):
            src = other.tr.sample(other.w, t) if i is None else other.tr.sample_at(other.w, i, tau)
            out = np.zeros((L.n_p, t.size))
            for k, lab in enumerate(L.p_labels):
                if lab in other.dae.L.p_labels:
                    out[k] = src[other.dae.L.p_labels.index(lab)]
            if L.n_f and not other.dae.L.n_f:
                traj = Trajectories(other.dae, other.tr, other.w, t) if i is None else \
                    Trajectories(other.dae, other.tr, other.w, t, interval=i, tau=tau)
                out[L.sF] = traj.Fs.T
            vals.append(out)
        n, d = L.n_p, tr.d
        colloc = vals[1].reshape(n, tr.N, d).transpose(0, 2, 1).reshape(n * d, tr.N, order="F")
        return tr.variables.pack({"mesh": vals[0], "colloc": colloc})


def _warm_start(tr: Transcription, w: np.ndarray):
    """The guess of the next mesh: the previous solution's polynomials at the new times."""
    return lambda t: tr.sample(w, t)


def run(task: Task, options: CollocationSpec, guess: Nominal | None = None) -> CollocationRun:
    """Transcribe and solve; never raises on a solver failure (see :func:`solve_collocation`).

    With ``mesh: adaptive`` the mesh starts from the phases and is refined until Newton's law
    on the output grid is within ``mesh_tol`` or the budget (``mesh_max_iterations``,
    ``mesh_max_intervals``) is spent: :attr:`CollocationRun.mesh` holds the history and ``accurate``.
    When ``task.system`` was built with parameters (``task.system.theta``), the NLP takes them
    as its ``theta`` instead of numbers, for sensitivities and re-solves.  ``guess``: a nominal of
    the system with joints to start from (:func:`ocp.methods.collocation.guess.from_nominal`).
    """
    opts = options
    tic = time.perf_counter()
    dae = ElasticDAE(task, opts, guess)
    system = dae.system
    if opts.solver_is_auto and SOLVERS[opts.chosen_solver].square_only and _redundant(dae):
        # redundant arms: the feasibility problem minimizes their posture (not square): ipopt
        opts = opts.model_copy(update={"solver": auto_solver(opts.mode, opts.solver_options, square=False)})
        dae = ElasticDAE(dae.task, opts, guess)
    adaptive = opts.mesh_kind == "adaptive"
    edges = mesh.initial_edges(dae.task) if adaptive else mesh.uniform_edges(system, mesh_intervals(system, opts))
    problem = dae.problem([e.size - 1 for e in edges], edges)
    t_out = system.t
    budget = mesh.max_mesh_intervals(dae.task, opts)
    timings = {"build": time.perf_counter() - tic, "solver_setup": 0.0, "solve": 0.0, "mesh": 0.0}
    history, stop, functions = [], "tolerance", None
    for _ in progress.steps("mesh round", itertools.count(), total=opts.mesh_max_iterations if adaptive else 1,
                            label=lambda _: f"{mesh.total_intervals(edges)} intervals", bound=adaptive):
        tic = time.perf_counter()
        counts = [e.size - 1 for e in edges]
        # bounds at the output samples inside an interval: on a uniform fixed mesh only
        taus = np.zeros(0) if adaptive else _output_taus(system, counts, opts)
        tr = Transcription(problem, opts.scheme, opts.degree, taus, functions)
        functions = tr.functions  # the phases' interval Functions and derivatives: made once, whatever the mesh
        timings["build"] += time.perf_counter() - tic
        res = solve_nlp(tr, opts.chosen_solver, opts.mode == "feasibility", opts.tol, opts.max_iter, opts.verbose,
                        opts.solver_options, opts.optimality_tol, opts.derivatives, opts.hessian)
        timings["solver_setup"] += res.timings.get("setup", 0.0)
        timings["solve"] += res.timings.get("solve", 0.0)
        for k in [k for k in res.timings if k.startswith("solve_")]:  # its split (solvers.common.time_split)
            timings[k] = timings.get(k, 0.0) + res.timings[k]
        if not np.all(np.isfinite(res.x)):
            stop = "solver"
            break
        tic_m = time.perf_counter()
        progress.note("mesh errors")
        errs = mesh.interval_errors(dae, tr, res.x, t_out)
        timings["mesh"] += time.perf_counter() - tic_m
        history.append({"intervals": dict(zip((ph.name for ph in system.phases), counts)),
                        "worst_residual": errs.worst, "output_residual": errs.output, "force_scale": errs.scale,
                        "seconds": time.perf_counter() - tic})
        if not adaptive or errs.output <= opts.mesh_tol * errs.scale:
            break
        if res.status not in (Status.SOLVED, Status.ACCEPTABLE):
            stop = "solver"
            break
        if len(history) >= opts.mesh_max_iterations:
            stop = "mesh_max_iterations"
            break
        new = mesh.refine(tr, errs, opts.mesh_tol, mesh.residual_order(dae, opts.degree))
        if mesh.total_intervals(new) > budget:
            stop = "mesh_max_intervals"
            break
        edges = new
        problem = replace(problem, phases=tuple(replace(ph, edges=e) for ph, e in zip(problem.phases, edges)),
                          guess=_warm_start(tr, res.x))
    coarse = (not adaptive and history and _has_states(dae, opts)
              and errs.output > FIXED_MESH_LIMIT * errs.scale)
    info = {"kind": opts.mesh_kind, "tol": opts.mesh_tol, "stop": stop if adaptive else "fixed",
            "accurate": (stop == "tolerance") if adaptive else not coarse,
            "intervals": dict(zip((ph.name for ph in system.phases), (e.size - 1 for e in edges))),
            "edges": tr.t_mesh, "history": history}
    if opts.mode == "optimal":
        info["nlp"] = nlp_choices(dae)
    if coarse:
        name, worst, where = mesh.worst_phase(tr, errs)
        info["message"] = (f"mesh: the fixed mesh is too coarse: between the collocation points Newton's law is off by "
                           f"{errs.output / errs.scale:.3g} of the force scale {errs.scale:.4g} N on the output grid, "
                           f"above {FIXED_MESH_LIMIT:g} (worst in phase {name!r} near t = {where:.6g} s, {worst:.3g} N "
                           f"or N·m); raise collocation.intervals or use collocation.mesh: adaptive")
    if adaptive and stop != "tolerance" and stop != "solver" and history:
        name, worst, where = mesh.worst_phase(tr, errs)
        limit = {"mesh_max_iterations": f"mesh_max_iterations = {opts.mesh_max_iterations} solves",
                 "mesh_max_intervals": f"mesh_max_intervals = {budget} intervals"}[stop]
        grid_part = f" and by {errs.output / errs.scale:.3g} of the force scale on the output grid"
        info["message"] = (f"mesh: phase {name!r} needs more mesh: Newton's law is off by {worst:.3g} N (or N·m) near "
                           f"t = {where:.6g} s ({worst / errs.scale:.3g} of the force scale {errs.scale:.4g} N){grid_part}, "
                           f"above mesh_tol = {opts.mesh_tol:g}, when the budget ran out ({limit}, {tr.N} intervals "
                           f"now); raise collocation.{stop} or mesh_tol")
    return CollocationRun(opts, dae, tr, res, timings, info)


# A fixed mesh's nominal is refused above this residual of the polynomials on the output grid (relative
# to the force scale), the limit ocp.pipeline.checked applies to a nominal's Newton's law.
FIXED_MESH_LIMIT = 1e-6


def _has_states(dae, opts) -> bool:
    """Whether the output takes node values from the polynomials that the rows do not re-solve
    (:mod:`.rates`): nodes of order 1 or 2.  Without them every node column solves Newton's law
    sample by sample, whatever the mesh; free forces and joints are then the polynomials the
    optimizer chose (a coarser mesh resolves them more coarsely, the joints' closure is checked
    apart), not an error of the nominal's equations."""
    return bool(np.any(dae.L.order >= 1))


def mesh_summary(r: CollocationRun) -> str:
    """The mesh in words (the nominal's messages carry it to summary.json)."""
    m, n = r.mesh, r.tr.N
    per_phase = ", ".join(f"{k} {v}" for k, v in m.get("intervals", {}).items())
    hist = m.get("history", [])
    out = f"mesh: {m.get('kind', 'fixed')}, {n} intervals ({per_phase})"
    if hist:
        out += (f", output-grid residual {hist[-1]['output_residual']:.3g} N (or N·m), "
                f"{hist[-1]['output_residual'] / hist[-1]['force_scale']:.3g} of the force scale")
    if m.get("kind") == "adaptive":
        out += f" after {len(hist)} solve{'s' if len(hist) != 1 else ''} (mesh_tol {m['tol']:g})"
    return out


def _nominal(r: CollocationRun, status: Status, residuals: dict, messages: list[str]) -> Nominal | None:
    from ocp.results.columns import node_columns

    system, model = r.system, r.dae.model
    t = system.t
    traj = output_trajectories(r.dae, r.tr, r.w, t)  # rates where the rows give them exactly
    cols, units = node_columns(system, traj.Y, traj.nu, traj.dnu, traj.Fc)
    joints = r.dae.L.joints
    if joints is not None and np.all(np.isfinite(traj.q)):
        def force_of(nm):
            return traj.Fc[:, model.slice(nm)]

        jc, ju, jres = joints.columns(traj.q, traj.dq, traj.ddq, force_of)
        jres.update(joints.closure_residual(traj.q, lambda nm: traj.Y[:, model.slice(nm)]))
        cols, units = {**cols, **jc}, {**units, **ju}
        residuals = {**residuals, **{k: v for k, v in jres.items() if np.isfinite(v)}}
    phases = tuple(Phase(ph.name, ph.t0, ph.t1) for ph in system.phases)
    meta = Meta(method="collocation", status=status, spec_name=system.name, spec_hash=system.hash,
                iterations=r.result.iterations, timings=r.timings, residuals=residuals, messages=tuple(messages),
                mesh=r.mesh)
    try:
        return Nominal(t=t, columns=cols, units=units, phases=phases, space=system.space.name,
                       nodes=(*system.contacts, system.object), contacts=system.contacts, meta=meta)
    except ValueError:  # non-finite samples: no partial nominal to hand back
        return None


def _worst_inequalities(r: CollocationRun, viol: np.ndarray, count: int = 3) -> list[tuple[str, float]]:
    """The most violated inequality rows (bounds, joint limits) at the returned point, named; where the
    solver left them satisfied, the ones the equations alone would break (feasibility mode: the
    equations fix the solution, so their Newton solution tells which limit makes it infeasible)."""
    C = r.tr.constraints
    ineq = C.lb != C.ub
    v = np.where(ineq, np.nan_to_num(viol, nan=np.inf), 0.0)
    if np.any(v > r.opts.tol):
        return [(n, x) for n, x in C.worst(v, count) if x > r.opts.tol]
    if r.opts.mode != "feasibility" or not np.any(ineq):
        return []
    try:
        g = r.tr.fn("g", r.tr.g, ca.jacobian(r.tr.g, r.tr.w))
        x = r.w if np.all(np.isfinite(r.w)) else r.tr.variables.init
        eq = np.flatnonzero(~ineq)
        from scipy.sparse import csc_matrix
        from scipy.sparse.linalg import spsolve

        if eq.size != x.size:
            return []
        for _ in range(20):  # Newton on the equations alone (square in feasibility mode)
            gv, J = g(x)
            gv = np.asarray(gv).ravel()
            if np.max(np.abs(gv[eq])) < r.opts.tol:
                break
            Js = csc_matrix(J.sparse() if hasattr(J, "sparse") else np.asarray(J))[eq]
            x = x + spsolve(Js, -gv[eq])
        gv = np.asarray(g(x)[0]).ravel()
        if not np.max(np.abs(gv[eq])) < 1e3 * r.opts.tol:  # Newton did not converge: no diagnosis
            return []
        v = np.where(ineq, np.maximum(np.maximum(C.lb - gv, gv - C.ub), 0.0), 0.0)
    except Exception:  # noqa: BLE001 (a diagnostic only: never mask the solver's failure)
        return []
    return [(n + " (at the equations' solution)", x) for n, x in C.worst(v, count) if x > r.opts.tol]


def solve_collocation(task: Task, options: CollocationSpec, guess: Nominal | None = None) -> Nominal:
    """The collocation nominal of ``task`` on its system's output grid.

    Parameters
    ----------
    task : Task
        The task of a system (:func:`ocp.pipeline.system_of`), with the follower forces of its
        ``distributed`` phases when load distribution chose them.
    options : CollocationSpec
        The validated options (the spec's ``collocation:`` with any overrides applied by
        :func:`ocp.spec.with_collocation`, as the pipeline resolves them).
    guess : Nominal, optional
        A nominal of the system with joints to start from (the book's, ``guess: book``; :func:`run`).

    Returns
    -------
    Nominal
        ``meta.status`` is SOLVED, ACCEPTABLE, or INACCURATE (solved, but the adaptive mesh's
        budget ran out before ``mesh_tol``: the first message names the phase that needs more
        mesh); ``meta.mesh`` the mesh and its history; ``meta.residuals`` holds the NLP's worst
        violation and Newton's law recomputed independently at the collocation points and on the
        output grid (N, N·m), ``meta.timings`` build / solver set-up / solve (s).

    Raises
    ------
    SolveError
        Infeasible, iteration limit, NaN or failure; ``partial`` is the sampled nominal when it
        is finite, ``status`` the Status, and the message names the worst constraints.
    """
    return nominal_of(run(task, options, guess))


def nominal_of(r: CollocationRun) -> Nominal:
    """The checked nominal of a run (see :func:`solve_collocation`, which is ``nominal_of(run(...))``)."""
    system = r.system
    status = r.result.status
    if status is Status.SOLVED and not r.mesh.get("accurate", True):
        status = Status.INACCURATE
    tic = time.perf_counter()
    viol = r.violation()
    if not np.all(np.isfinite(viol)) and status in (Status.SOLVED, Status.ACCEPTABLE):
        status = Status.NAN
    worst_nlp = r.tr.constraints.worst(viol)
    residuals = {"nlp.max_violation": float(np.nanmax(viol)) if np.any(np.isfinite(viol)) else 0.0}
    messages = [r.result.message, f"solver path: {solver_path(r.opts)}", mesh_summary(r),
                "worst NLP rows: " + "; ".join(f"{n} = {v:.3g}" for n, v in worst_nlp)]
    if "message" in r.mesh:
        messages.insert(0, r.mesh["message"])
    worst_phys = []
    if np.all(np.isfinite(r.w)):
        tc = r.at_collocation()
        k_of = np.repeat(np.arange(r.tr.N), r.tr.d)
        j_of = np.tile(np.arange(1, r.tr.d + 1), r.tr.N)

        def label(s):
            return f"phase={system.phases[r.tr.phase_of[k_of[s]]].name}, k={r.tr.local_k[k_of[s]]}, j={j_of[s]}"

        rc, worst_phys = residual_report(r.dae, r.tr, tc, "collocation", label)
        ro, _ = residual_report(r.dae, r.tr, r.trajectories(system.t), "output")
        residuals.update(rc)
        residuals.update(ro)
        residuals = {k: v for k, v in residuals.items() if np.isfinite(v)}
        messages.append("worst Newton residuals at collocation points: "
                        + "; ".join(f"{n} = {v:.3g}" for n, v in worst_phys))
        if any(not np.isfinite(v) for _, v in worst_phys) and status.ok:
            status = Status.NAN
    if r.opts.mode == "optimal":
        messages.append(f"objective = {r.objective():.12g}")
        c = r.mesh.get("nlp", {})  # optimal.nlp_choices
        messages.append(f"optimal mode: guess {c['guess']}, regularization {c['regularization']:g}, end {c['end']}")
    r.timings["residuals"] = time.perf_counter() - tic
    nominal = _nominal(r, status, residuals, messages) if np.all(np.isfinite(r.w)) else None
    if status not in (Status.SOLVED, Status.ACCEPTABLE, Status.INACCURATE):
        def fmt(rows):
            return ", ".join(f"{n} ({v:.3g})" for n, v in rows)

        # the limits that make it infeasible first: the solver may have moved the violation elsewhere
        ineq = _worst_inequalities(r, viol)
        limits = f"violated inequalities: {fmt(ineq)}; " if ineq else ""
        phys = f"; worst Newton residuals: {fmt(worst_phys)}" if worst_phys else ""
        raise SolveError(f"collocation ({r.opts.chosen_solver}, {r.opts.mode}): {status.value}: {r.result.message}; "
                         f"{limits}worst constraints: {fmt(worst_nlp)}{phys}", partial=nominal, status=status)
    if nominal is None:
        raise SolveError("collocation: the sampled nominal is not finite", partial=None, status=Status.NAN)
    return nominal

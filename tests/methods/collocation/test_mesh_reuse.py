"""The adaptive mesh reuses its phases' interval Functions and derivatives from mesh to mesh: the
last solve must be the one a fresh build on the final mesh gives, from the same start, and
nothing mesh-independent may be made again per mesh."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
from collocation_setup import collocation_run, task_of
from conftest import shipped_spec

from ocp.methods.collocation.problem import ElasticDAE
from ocp.methods.collocation.solvers import solve_nlp
from ocp.methods.collocation.transcription import Transcription


def _fresh_solve(r, spec):
    """A new system, DAE, transcription and solver on ``r``'s final mesh, started where ``r``'s last solve started."""
    opts = r.opts
    dae = ElasticDAE(task_of(spec), opts)
    edges = [ph.mesh_edges for ph in r.tr.problem.phases]
    problem = replace(dae.problem([e.size - 1 for e in edges], edges), guess=r.tr.problem.guess)
    tr = Transcription(problem, opts.scheme, opts.degree)
    res = solve_nlp(tr, opts.chosen_solver, opts.mode == "feasibility", opts.tol, opts.max_iter, False,
                    opts.solver_options, opts.optimality_tol, opts.derivatives, opts.hessian)
    return tr, res


def test_reuse_across_mesh_iterations_gives_the_fresh_build_on_the_final_mesh():
    """planar_two_arm (nonlinear, Newton): two meshes at least; the final solution equals a fresh
    build's on the same mesh from the same start to rounding, and the shared Functions are as many
    as one mesh makes (none per mesh)."""
    spec = shipped_spec("planar_two_arm")
    r = collocation_run(spec)
    assert len(r.mesh["history"]) >= 2 and r.mesh["accurate"]
    tr, res = _fresh_solve(r, spec)
    assert tr.functions is not r.tr.functions
    assert np.array_equal(tr.t_mesh, r.tr.t_mesh)
    assert np.array_equal(tr.variables.init, r.tr.variables.init)  # the same start
    assert res.status == r.result.status and res.iterations == r.result.iterations
    scale = max(1.0, float(np.max(np.abs(r.w))))
    assert np.max(np.abs(res.x - r.w)) <= 1e-11 * scale
    assert len(r.tr.functions) == len(tr.functions) > 0


def test_fn_is_made_once_per_output_set_until_new_parameters():
    r = collocation_run(shipped_spec("book_linear_damped"), intervals=40)
    tr = r.tr
    g = tr.fn("g", tr.g)
    assert tr.fn("g", tr.g) is g and tr.fn("f", tr.f) is not g
    v0 = np.asarray(g(r.w)).ravel()
    par = tr.parameter_values().copy()
    tr.set_parameters(par + 1e-3)  # shifted signals: the rows move, so must the Function's values
    g2 = tr.fn("g", tr.g)
    assert g2 is not g and np.max(np.abs(np.asarray(g2(r.w)).ravel() - v0)) > 1e-6
    tr.set_parameters(par)
    assert np.allclose(np.asarray(tr.fn("g", tr.g)(r.w)).ravel(), v0, rtol=0, atol=1e-12)

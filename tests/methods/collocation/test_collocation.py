"""Collocation method: closed forms, an independent integrator, convergence order, a known-answer
OCP, optimal mode, solver agreement, status/NaN handling.  Nothing is compared with saved output."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from closed_forms import CK, CP, DK, DP, G, M, MODELS, S1, S3, book_follower_force, book_object, planar, septic
from collocation_setup import collocate, collocation_run
from conftest import book_leader_data, shipped_spec, spec_data
from scipy.integrate import solve_ivp

from ocp.methods.collocation.blocks import Blocks
from ocp.methods.collocation.coefficients import Coefficients
from ocp.methods.collocation.solvers import ipopt_status, unified_status
from ocp.methods.collocation.transcription import DAEProblem, PhaseDAE, Transcription
from ocp.errors import SolveError
from ocp.results.nominal import Status
from ocp.spec import parse

m, cp, ck, dp, dk, s1, s3, g = M, CP, CK, DP, DK, S1, S3, G
book_force = book_follower_force


def away(nom, k=2):
    return ~nom.boundary_mask(k * (nom.t[1] - nom.t[0]))


# ------------------------------------------------------------------------ building blocks

def test_coefficients_interpolate_and_integrate_polynomials():
    for scheme in ("radau", "legendre"):
        for d in (1, 2, 3, 4, 5):
            c = Coefficients(scheme, d)
            poly = np.polynomial.Polynomial(np.arange(1.0, d + 2))  # degree d: reproduced exactly
            vals = poly(c.tau)
            for r in range(4):
                assert np.allclose(c.derivative[r] @ vals, poly.deriv(r)(c.tau[1:]) if r else poly(c.tau[1:]), atol=1e-9)
            assert np.isclose(c.end @ vals, poly(1.0))
            exact = 2 * d - 2 if scheme == "radau" else 2 * d - 1  # quadrature exactness
            q = np.polynomial.Polynomial(np.ones(exact + 1))
            assert np.isclose(c.weights @ q(c.tau[1:]), q.integ()(1.0), rtol=1e-12)
            assert c.includes_end == (scheme == "radau")


def test_blocks_pack_unpack_by_name_in_any_layout():
    B = Blocks("variables")
    B.add("mesh", (2, 4), lb=[-1, -2], init=np.arange(8.0).reshape(2, 4), describe=lambda r, c: f"mesh[c={c}, r={r}]")
    B.add("colloc", (3, 3), init=100 + np.arange(9.0).reshape(3, 3))
    B.arrange([("mesh", 0), ("colloc", 0), ("mesh", 1), ("colloc", 1), ("mesh", 2), ("colloc", 2), ("mesh", 3)])
    v = B.init
    assert v[:5].tolist() == [0.0, 4.0, 100.0, 103.0, 106.0]  # stage 0: mesh column 0, then colloc column 0
    back = B.unpack(v)
    assert np.array_equal(back["mesh"], np.arange(8.0).reshape(2, 4))
    assert np.array_equal(B.unpack(B.pack({"colloc": np.ones((3, 3))}))["colloc"], np.ones((3, 3)))
    assert B.lb[B.blocks["mesh"].index[1, 2]] == -2
    for r in range(2):
        for c in range(4):
            assert B.describe(int(B.blocks["mesh"].index[r, c])) == f"mesh[c={c}, r={r}]"
    assert B.describe(int(B.blocks["colloc"].index[2, 0])) == "colloc[row=2, col=0]"
    w, views = B.symbols()
    g = B.assemble({"mesh": views["mesh"] * 2, "colloc": views["colloc"] + 1})
    assert np.allclose(np.asarray(ca.Function("g", [w], [g])(v)).ravel(), np.where(np.arange(B.size) >= 0, 0, 0)
                       + B.pack({"mesh": back["mesh"] * 2, "colloc": back["colloc"] + 1}))
    with pytest.raises(ValueError, match="not fully placed"):
        B.arrange([("mesh", slice(None))])


def test_known_answer_minimum_energy_double_integrator():
    """min ∫ u², x'' = u, x(0)=v(0)=0, x(1)=1, v(1)=0: u = 6 − 12t, J = 12 (analytic)."""
    t, p, d1, d2, d3 = ca.SX.sym("t"), *(ca.SX.sym(n, 2) for n in ("p", "dp", "ddp", "dddp"))
    path = ca.Function("path", [t, p, d1, d2, d3], [d1[0] - p[1], ca.SX(0, 1), d1[1] ** 2])
    tt = ca.SX.sym("t")
    pb = DAEProblem(("x", "v"), (PhaseDAE("move", 0.0, 1.0, 10, path, (("kinematics", "x"),)),),
                    ca.Function("i", [tt, p], [p]), (("initial", "x"), ("initial", "v")),
                    ca.Function("f", [tt, p], [p - ca.DM([1, 0])]), (("final", "x"), ("final", "v")))
    tr = Transcription(pb, "radau", 3)
    for solver, opts in (("ipopt", {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}),
                         ("fatrop", {"structure_detection": "manual", **tr.structure, "fatrop": {"print_level": 0},
                                     "print_time": False})):
        S = ca.nlpsol("s", solver, tr.nlp, opts)
        r = S(**tr.bounds)
        x = np.asarray(r["x"]).ravel()
        assert float(r["f"]) == pytest.approx(12.0, rel=1e-9)
        ts = np.linspace(0, 1, 23)
        assert np.allclose(tr.sample(x, ts)[0], 3 * ts**2 - 2 * ts**3, atol=1e-10)
        assert np.allclose(tr.sample(x, ts, 1)[1], 6 - 12 * ts, atol=1e-8)  # u = v'


# ------------------------------------------------------------------------ feasibility vs closed forms

@pytest.mark.parametrize("intervals", [pytest.param(8000, marks=pytest.mark.slow, id="N=8000"), pytest.param(800, id="N=800")])
def test_book_undamped_closed_form(intervals):
    """N = 8000 intervals over 4 s (the book's 0.0005 s, one per output step: the fixed mesh's
    default), and a coarse mesh (the default adaptive mesh: tests/methods/collocation/test_mesh.py)."""
    nom = collocate(shipped_spec("book_linear"), intervals=intervals)
    assert nom.meta.status is Status.SOLVED and nom.t.size == 8001
    t = nom.t
    Y2, _, ddY2 = book_object(t)
    F2 = book_force(t)
    F1 = m * (ddY2 + g) - F2
    ok = away(nom)
    assert np.abs(nom["Y.object.z"] - Y2).max() < 1e-12
    assert np.abs(nom["F.arm2.z"] - F2)[ok].max() < 1e-4
    assert np.abs(nom["F.arm1.z"] - F1)[ok].max() < 1e-4
    assert np.abs(nom["Y.arm1.z"] - (Y2 - s1 + F1 / cp))[ok].max() < 1e-7
    assert np.abs(nom["Y.arm2.z"] - (Y2 + s3 + F2 / ck))[ok].max() < 1e-7
    assert nom["Y.arm1.z"][0] == pytest.approx(0.16426, abs=1e-5)  # the sanity values of docs/examples.md
    assert nom.meta.residuals["collocation.object_mc"] < 1e-8
    assert set(nom.meta.timings) >= {"build", "solver_setup", "solve"}


@pytest.mark.parametrize("overrides", [pytest.param({"intervals": 8000}, marks=pytest.mark.slow, id="radau-N=8000"),
                                       pytest.param({"intervals": 1600}, id="radau-N=1600"),
                                       pytest.param({"scheme": "legendre", "intervals": 2000}, id="legendre")])
@pytest.mark.heavy
def test_book_damped_against_scipy_radau(overrides):
    """The damped book problem at the book's own step, N = 8000 over 4 s, one interval per output
    step (where IPOPT's default MUMPS permuting/scaling fails); a coarse mesh; and the Legendre
    (Gauss) scheme.  The default adaptive mesh: tests/methods/collocation/test_mesh.py."""
    nom = collocate(shipped_spec("book_linear_damped"), **overrides)
    assert nom.meta.status is Status.SOLVED and nom.t.size == 8001

    def rhs(t, y):
        Y2, dY2, ddY2 = (a[0] for a in book_object(np.array([t])))
        F2 = book_force(np.array([t]))[0]
        Y1, Y3 = y
        dY1 = dY2 + (m * (ddY2 + g) - F2 - cp * (Y1 - Y2 + s1)) / dp
        dY3 = dY2 + (F2 - ck * (Y3 - Y2 - s3)) / dk
        return [dY1, dY3]

    F20 = book_force(np.array([0.0]))[0]
    y = [0.2 - s1 + (m * g - F20) / cp, 0.2 + s3 + F20 / ck]  # equilibrium at rest at t = 0
    t, Y1, Y3 = nom.t, np.zeros(nom.t.size), np.zeros(nom.t.size)
    for a, b in ((0.0, 1.0), (1.0, 2.0), (2.0, 4.0)):  # piecewise: the inputs' rates jump at the boundaries
        sel = (t >= a) & (t <= b)
        sol = solve_ivp(rhs, (a, b), y, method="Radau", rtol=1e-12, atol=1e-14, t_eval=t[sel])
        Y1[sel], Y3[sel] = sol.y
        y = sol.y[:, -1]
    ok = away(nom)
    assert np.abs(nom["Y.arm1.z"] - Y1)[ok].max() < 1e-7
    assert np.abs(nom["Y.arm2.z"] - Y3)[ok].max() < 1e-7
    Y2, dY2, ddY2 = book_object(t)
    F1 = m * (ddY2 + g) - book_force(t)
    assert np.abs(nom["F.arm1.z"] - F1)[ok].max() < 1e-4


def test_planar_closed_form():
    nom = collocate(shipped_spec("planar_two_arm"))
    assert nom.meta.status is Status.SOLVED
    ok = away(nom)
    sel = np.flatnonzero(ok)[::25]
    ref = planar(nom.t[sel])
    for c_i, name in enumerate(("x", "z", "ry")):
        for arm in ("arm1", "arm2"):
            pose, force = ref[arm]
            assert np.abs(nom[f"Y.{arm}.{name}"][sel] - pose[:, c_i]).max() < 1e-7
            assert np.abs(nom[f"F.{arm}.{name}"][sel] - force[:, c_i]).max() < 1e-4


def test_leader_conditions_against_scipy():
    """Leader held, follower force ramps: the massive object is a second-order state."""
    spec = parse(book_leader_data(), MODELS)
    nom = collocate(spec, intervals=250)

    def F2(t):
        return -20.0 - 80.0 * septic(t)

    def rhs(t, y):  # m Ÿ2 = c_p (Y1 − Y2 + s1) + F2 − m g, leader fixed at Y1 = 0.15
        return [y[1], (cp * (0.15 - y[0] + s1) + F2(t) - m * g) / m]

    y0 = 0.15 + s1 - (m * g - F2(0.0)) / cp
    sol = solve_ivp(rhs, (0, 1), [y0, 0.0], method="Radau", rtol=1e-12, atol=1e-14, t_eval=nom.t)
    assert np.abs(nom["Y.object.z"] - sol.y[0]).max() < 1e-7
    assert np.abs(nom["Y.arm2.z"] - (sol.y[0] + s3 + F2(nom.t) / ck)).max() < 1e-7
    assert np.abs(nom["F.arm1.z"] - cp * (0.15 - sol.y[0] + s1)).max() < 1e-4


# ------------------------------------------------------------------------ convergence order

def _soft_spec():
    """Line, damped, object held, follower force A sin(ωt): two first-order ODEs with closed forms."""
    data = spec_data("book_linear_damped")
    for c in data["elastic"]["connections"]:
        c.update(stiffness=100.0, damping=100.0)
    data.update(name="soft", dt=0.01)
    data["phases"] = [{"name": "hold", "kind": "gripping", "t_end": 2.0, "trajectory": {"z": 0.2},
                       "forces": {"arm2": {"z": {"kind": "sine", "offset": -50.0, "amplitude": 20.0, "period": 2.0}}}}]
    return parse(data, MODELS)


def _soft_exact(t):
    a, w, F0, A = 1.0, np.pi, -50.0, 20.0  # a = c/d

    def lin(alpha, beta):  # d y' + c y = alpha + beta sin(ωt), y(0) = alpha/c; here c = d = 100
        yp = lambda s: alpha / 100 + beta / 100 * (a * np.sin(w * s) - w * np.cos(w * s)) / (a**2 + w**2)  # noqa: E731
        return yp(t) + (alpha / 100 - yp(0.0)) * np.exp(-a * t)

    return lin(m * g - F0 + 100 * (0.2 - s1), -A), lin(F0 + 100 * (0.2 + s3), A)


@pytest.mark.parametrize("d, n", [(2, 8), (3, 4), (4, 3)])
def test_radau_convergence_order_at_mesh_points(d, n):
    spec = _soft_spec()
    errs = []
    for N in (n, 2 * n):
        r = collocation_run(spec, intervals=N, degree=d)
        tm = r.tr.t_mesh
        traj = r.trajectories(tm)
        Y1, Y3 = _soft_exact(tm)
        i1, i3 = r.dae.model.slice("arm1").start, r.dae.model.slice("arm2").start
        errs.append(max(np.abs(traj.Y[:, i1] - Y1).max(), np.abs(traj.Y[:, i3] - Y3).max()))
    assert errs[1] > 1e-14, "error at round-off level: the ratio would mean nothing"
    assert errs[0] / errs[1] >= 0.7 * 2 ** (2 * d - 1), errs


# ------------------------------------------------------------------------ optimal mode, solvers

PLANAR_BOUNDS = [  # the squeeze stays compressive and limited; the prescribed-force nominal keeps them all
    {"contact": "arm2", "coord": "x", "frame": "object", "lower": -65.0, "upper": -10.0, "phases": ["transport"]},
    {"contact": "arm1", "coord": "x", "frame": "object", "lower": 10.0, "phases": ["transport"]},
    {"contact": "arm2", "coord": "z", "frame": "world", "upper": 69.0, "phases": ["transport"]},
]
PLANAR_OBJECTIVE = {"coordination": 1e6, "force_rate": 1e-2}


def _object_frame(nom, contact):
    th = nom["Y.object.ry"]
    fx, fz = nom[f"F.{contact}.x"], nom[f"F.{contact}.z"]
    return np.cos(th) * fx - np.sin(th) * fz  # R0ᵀ f, x component


@pytest.fixture(scope="module")
def planar_runs():
    spec = shipped_spec("planar_two_arm")
    feas = collocation_run(spec, intervals=300)
    opt = {s: collocation_run(spec, intervals=300, mode="optimal", objective=PLANAR_OBJECTIVE, bounds=PLANAR_BOUNDS, solver=s,
                  optimality_tol=1e-9) for s in ("ipopt", "fatrop")}
    return spec, feas, opt


@pytest.mark.heavy
def test_optimal_planar_keeps_bounds_and_beats_prescribed_forces(planar_runs):
    spec, feas, opt = planar_runs
    r = opt["ipopt"]
    assert r.result.status is Status.SOLVED
    w_feas = r.variables_from(feas)  # the prescribed-force nominal as a point of the optimal NLP
    assert np.nanmax(r.violation(w_feas)) < 1e-8, "the prescribed-force nominal must be feasible here"
    assert r.objective() < 0.9 * r.objective(w_feas)
    # bounds hold at collocation points, interval starts and (h = 10 output steps) every output sample
    nom = collocate(spec, intervals=300, mode="optimal", objective=PLANAR_OBJECTIVE, bounds=PLANAR_BOUNDS)
    tr_ = nom.t >= 1.0
    assert -65.0 - 1e-6 <= _object_frame(nom, "arm2")[tr_].min() and _object_frame(nom, "arm2")[tr_].max() <= -10.0 + 1e-6
    assert _object_frame(nom, "arm1")[tr_].min() >= 10.0 - 1e-6
    assert nom["F.arm2.z"][tr_].max() <= 69.0 + 1e-6
    g = np.asarray(r.tr.fn("g", r.tr.g)(r.w)).ravel()
    lb, ub = r.tr.constraints.lb, r.tr.constraints.ub
    rows = np.flatnonzero(lb < ub)
    active = [r.tr.constraints.describe(int(i)) for i in rows if min(g[i] - lb[i], ub[i] - g[i]) < 1e-6]
    assert active and all(a.startswith("force_bound[phase=transport") for a in active)  # bounds do bind
    assert nom.meta.residuals["collocation.object_mc"] < 1e-8


@pytest.mark.heavy
def test_ipopt_and_fatrop_agree_on_optimal_planar(planar_runs):
    spec, _, opt = planar_runs
    assert opt["fatrop"].result.status is Status.SOLVED
    t = np.linspace(0.0, 3.0, 301)
    a, b = opt["ipopt"].trajectories(t), opt["fatrop"].trajectories(t)
    assert np.abs(a.Y - b.Y).max() < 1e-6
    assert np.abs(a.Fc - b.Fc).max() < 1e-6 * np.abs(a.Fc).max()


def test_solvers_agree_on_book_feasibility():
    spec = shipped_spec("book_linear")
    noms = {s: collocate(spec, intervals=400, solver=s) for s in ("ipopt", "fatrop", "proxqp", "newton")}
    ref = noms["ipopt"]
    for s, nom in noms.items():
        assert nom.meta.status is Status.SOLVED, s
        for c in ("Y.arm1.z", "Y.arm2.z", "F.arm1.z"):
            assert np.abs(nom[c] - ref[c]).max() < 1e-6, (s, c)


def test_planar_feasibility_fatrop_and_newton_agree_with_ipopt():
    spec = shipped_spec("planar_two_arm")
    noms = {s: collocate(spec, intervals=150, solver=s) for s in ("ipopt", "fatrop", "newton")}
    for s in ("fatrop", "newton"):
        for c in noms["ipopt"].names("Y.") + noms["ipopt"].names("F."):
            assert np.abs(noms[s][c] - noms["ipopt"][c]).max() < 1e-6, (s, c)


# ------------------------------------------------------------------------ status, failures, NaN

def test_status_mapping_keeps_outcomes_apart():
    assert ipopt_status("Solve_Succeeded") is Status.SOLVED
    assert ipopt_status("Solved_To_Acceptable_Level") is Status.ACCEPTABLE and not Status.ACCEPTABLE.ok
    assert ipopt_status("Infeasible_Problem_Detected") is Status.INFEASIBLE
    assert ipopt_status("Maximum_Iterations_Exceeded") is Status.ITERATION_LIMIT
    assert ipopt_status("Invalid_Number_Detected") is Status.NAN
    assert ipopt_status("Restoration_Failed") is Status.FAILED
    assert unified_status({"success": True}) is Status.SOLVED
    assert unified_status({"success": False, "unified_return_status": "SOLVER_RET_LIMITED"}) is Status.ITERATION_LIMIT


def test_iteration_limit_raises_with_named_constraints():
    spec = shipped_spec("planar_two_arm")
    with pytest.raises(SolveError, match=r"iteration_limit.*(object_mc|contact_arm2)\[phase=") as err:
        collocate(spec, intervals=50, mode="optimal", objective=PLANAR_OBJECTIVE, bounds=PLANAR_BOUNDS, max_iter=2)
    assert err.value.status is Status.ITERATION_LIMIT
    assert err.value.partial is not None and not err.value.partial.meta.status.ok


def _book_variant(phases, **changes):
    data = spec_data("book_linear")
    data.update(dt=0.01, phases=phases, **changes)
    return data


@pytest.mark.parametrize("solver", ["ipopt", "newton", "fatrop"])
def test_a_spec_that_makes_nan_never_reports_success(solver):
    hold = [{"name": "g", "kind": "gripping", "t_end": 0.1, "trajectory": {"z": 0.2}, "forces": {"arm2": {"z": -20.0}}}]
    data = _book_variant(hold, gravity=1e300)
    data["object"]["mass"] = 1e300  # m g overflows: inf enters Newton's law of the object
    with pytest.raises(SolveError, match=r"nan.*initial_object_mc\[t=0, coord=z\]") as err:
        collocate(parse(data, MODELS), solver=solver)
    assert err.value.status is Status.NAN and err.value.partial is None


def test_newton_stalling_on_a_huge_residual_is_a_failure():
    hold = [{"name": "g", "kind": "gripping", "t_end": 0.1, "trajectory": {"z": 0.2}, "forces": {"arm2": {"z": -1e300}}}]
    data = _book_variant(hold)
    for c in data["elastic"]["connections"]:
        c["stiffness"] = 1e300  # round-off of K·y is ~1e284 N: no answer can meet the tolerance
    with pytest.raises(SolveError) as err:
        collocate(parse(data, MODELS), solver="newton")
    assert not err.value.status.ok and err.value.status is not Status.ACCEPTABLE

"""The adaptive collocation mesh: accuracy against an independent integration, where it refines,
its budget, its record, the output rates from the rows, and the non-uniform transcription.

References: the damped book example's two first-order ODEs written out here from the numbers of
docs/examples.md (and of a variant with other masses, springs, dampers and periods), integrated
by scipy's Radau at rtol 1e-12; the leader force's closed form F_c1 = m (Ÿ2 + g) − F_c2."""
from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest
import yaml
from collocation_setup import collocate, collocation_run, dae_of, task_of
from conftest import MODELS, shipped_spec, spec_data
from scipy.integrate import solve_ivp

from ocp.spec.checks_collocation import initial_intervals
from ocp.methods.collocation.mesh import IntervalErrors, refine, residual_order
from ocp.methods.collocation.mesh import initial_intervals as task_intervals
from ocp.methods.collocation.mesh import max_mesh_intervals as task_budget
from ocp.methods.collocation.transcription import DAEProblem, PhaseDAE, Transcription
from ocp.errors import SpecError
from ocp.results.nominal import Status
from ocp.pipeline import solve
from ocp.spec import parse

G = 9.81
BOOK = dict(m=25.0, cp=20e3, ck=10e3, dp=500.0, dk=1000.0, s1=0.05, s3=0.05, T1=1.0, T2=2.0, T3=4.0,
            y2s=0.2, y2d=0.3, ay=0.02, py=1.0, f0=-20.0, fs=-100.0, af=10.0, pf=0.5)
VARIANT = dict(BOOK, m=32.0, cp=26e3, ck=7.5e3, dp=350.0, dk=1400.0, y2d=0.33, ay=0.035, py=0.8, fs=-90.0, af=14.0, pf=0.4)


def _variant_data(p=VARIANT) -> dict:
    data = spec_data("book_linear_damped")
    data["name"] = "book_damped_variant"
    data["object"]["mass"] = p["m"]
    for c, k, d in zip(data["elastic"]["connections"], (p["cp"], p["ck"]), (p["dp"], p["dk"])):
        c["stiffness"], c["damping"] = k, d
    grip, lift, motion = data["phases"]
    grip["forces"]["arm2"]["z"]["end"] = p["fs"]
    lift["trajectory"]["z"]["end"] = p["y2d"]
    lift["forces"]["arm2"]["z"] = p["fs"]
    motion["trajectory"]["z"].update(offset=p["y2d"], amplitude=p["ay"], period=p["py"])
    motion["forces"]["arm2"]["z"].update(offset=p["fs"], amplitude=p["af"], period=p["pf"])
    return data


def _inputs(t: float, p: dict):
    """(Y2, Ẏ2, Ÿ2, F_c2, F_c1) at one time; a phase boundary belongs to the phase that ends there."""
    if t <= p["T1"]:
        c = math.log(p["fs"] / p["f0"] - 1.0) / p["T1"]
        y, v, a, f2 = p["y2s"], 0.0, 0.0, p["f0"] * (1.0 + math.exp(c * t))
    elif t <= p["T2"]:
        h = p["T2"] - p["T1"]
        u = (t - p["T1"]) / h
        d = p["y2d"] - p["y2s"]
        y = p["y2s"] + d * u**4 * (35 - 84 * u + 70 * u**2 - 20 * u**3)
        v = d * (140 * u**3 - 420 * u**4 + 420 * u**5 - 140 * u**6) / h
        a = d * (420 * u**2 - 1680 * u**3 + 2100 * u**4 - 840 * u**5) / h**2
        f2 = p["fs"]
    else:
        w = 2 * math.pi / p["py"]
        s = t - p["T2"]
        y, v, a = p["y2d"] + p["ay"] * math.sin(w * s), p["ay"] * w * math.cos(w * s), -p["ay"] * w * w * math.sin(w * s)
        f2 = p["fs"] + p["af"] * math.sin(2 * math.pi * s / p["pf"])
    return y, v, a, f2, p["m"] * (a + G) - f2


def reference(t: np.ndarray, p: dict) -> dict:
    """Y1, Y3 (m), their velocities (m/s) and F_c1 (N) of the damped example from a static start."""
    def rhs(s, x):
        y2, v2, _, f2, f1 = _inputs(s, p)
        return [v2 + (f1 - p["cp"] * (x[0] - y2 + p["s1"])) / p["dp"], v2 + (f2 - p["ck"] * (x[1] - y2 - p["s3"])) / p["dk"]]

    y2, _, _, f2, f1 = _inputs(0.0, p)
    x = [y2 - p["s1"] + f1 / p["cp"], y2 + p["s3"] + f2 / p["ck"]]
    out = {k: np.full(t.size, np.nan) for k in ("Y1", "Y3")}
    for a, b in ((0.0, p["T1"]), (p["T1"], p["T2"]), (p["T2"], p["T3"])):
        sol = solve_ivp(rhs, (a, b), x, method="Radau", rtol=1e-12, atol=1e-14, dense_output=True,
                        first_step=1e-6, t_eval=None)
        sel = (t >= a) & (t <= b)
        out["Y1"][sel], out["Y3"][sel] = sol.sol(t[sel])
        x = sol.y[:, -1]
    rates = np.array([rhs(s, [y1, y3]) for s, y1, y3 in zip(t, out["Y1"], out["Y3"])])
    out["dY1"], out["dY3"] = rates[:, 0], rates[:, 1]
    out["F1"] = np.array([_inputs(s, p)[4] for s in t])
    return out


LOW_DAMPING = dict(BOOK, dp=50.0, dk=100.0)  # time constants d/c of 2.5 and 10 ms


@pytest.mark.parametrize("which", ["book", "variant", "low_damping"])
def test_damped_book_reaches_1e9_m_with_default_settings(which):
    """Default settings: the adaptive mesh, with a third of the 8000 output steps at most,
    within 1e-9 m of the integration on the whole grid; velocities and the leader's force, taken
    from the rows, as accurate (the first sample too)."""
    p = {"book": BOOK, "variant": VARIANT, "low_damping": LOW_DAMPING}[which]
    spec = shipped_spec("book_linear_damped") if which == "book" else parse(_variant_data(p), MODELS)
    nom = collocate(spec)
    assert nom.meta.status is Status.SOLVED
    mesh = nom.meta.mesh
    assert mesh["kind"] == "adaptive" and mesh["accurate"] and mesh["stop"] == "tolerance"
    N = len(mesh["edges"]) - 1
    assert N <= nom.t.size // 3 and N == sum(mesh["intervals"].values()) and nom.t.size == 8001
    ref = reference(nom.t, p)
    pos = max(np.abs(nom["Y.arm1.z"] - ref["Y1"]).max(), np.abs(nom["Y.arm2.z"] - ref["Y3"]).max())
    assert pos < 1e-9
    vel = max(np.abs(nom["dY.arm1.z"] - ref["dY1"]).max(), np.abs(nom["dY.arm2.z"] - ref["dY3"]).max())
    # a row-given velocity carries the position error times c/d (the polynomial's derivative more)
    assert vel < 2 * max(p["cp"] / p["dp"], p["ck"] / p["dk"]) * pos + 1e-12
    assert np.abs(nom["F.arm1.z"] - ref["F1"]).max() < 1e-8
    assert abs(nom["dY.arm1.z"][0]) < 1e-12 and abs(nom["F.arm1.z"][0] - ref["F1"][0]) < 1e-10  # static start
    last = mesh["history"][-1]
    assert last["output_residual"] <= 2e-8 * last["force_scale"]
    assert [sum(h["intervals"].values()) for h in mesh["history"]][0] == sum(initial_intervals(spec))


def test_output_rates_from_rows_beat_the_polynomial_derivatives():
    """The same mesh, the rates from the rows vs the polynomials' derivatives (fixed N = 400): the
    leader's force and the velocities are far closer to the integration, the first sample most."""
    from ocp.methods.collocation.result import Trajectories

    spec = shipped_spec("book_linear_damped")
    nom = collocate(spec, intervals=400)
    r = collocation_run(spec, intervals=400)
    poly = Trajectories(r.dae, r.tr, r.w, nom.t)
    ref = reference(nom.t, BOOK)
    e_poly = np.abs(poly.Fc[:, 0] - ref["F1"])
    e_rows = np.abs(nom["F.arm1.z"] - ref["F1"])
    assert e_rows.max() < 1e-3 * e_poly.max()
    assert e_rows[0] < 1e-10 < e_poly[0]
    v_poly = np.abs(poly.dY[:, 0] - ref["dY1"]).max()
    assert np.abs(nom["dY.arm1.z"] - ref["dY1"]).max() < 0.1 * v_poly


def _sharp_data() -> dict:
    """The damped example with a 0.1 s smoothstep of the object inside a long hold."""
    data = spec_data("book_linear_damped")
    grip = data["phases"][0]
    hold = {"kind": "motion", "forces": {"arm2": {"z": -100.0}}}
    data["phases"] = [grip, {**hold, "name": "hold", "t_end": 2.9, "trajectory": {"z": 0.2}},
                      {**hold, "name": "step", "t_end": 3.0, "trajectory": {"z": {"kind": "smoothstep", "start": 0.2, "end": 0.3}}},
                      {**hold, "name": "rest", "t_end": 4.0, "trajectory": {"z": 0.3}}]
    return data


def test_refinement_concentrates_intervals_at_a_sharp_feature():
    nom = collocate(parse(_sharp_data(), MODELS))
    assert nom.meta.status is Status.SOLVED
    edges = np.asarray(nom.meta.mesh["edges"])
    mid, h = 0.5 * (edges[1:] + edges[:-1]), np.diff(edges)
    step = (mid > 2.9) & (mid < 3.0)
    hold = (mid > 1.5) & (mid < 2.8)  # away from the grip's transient
    assert step.sum() >= 0.25 * h.size  # a quarter of the intervals in 2.5 % of the time
    assert np.median(1 / h[step]) > 20 * np.median(1 / h[hold])
    per_second = {ph.name: nom.meta.mesh["intervals"][ph.name] / (ph.t_end - ph.t_start) for ph in nom.phases}
    assert per_second["step"] > 50 * per_second["hold"]


def test_refine_splits_by_the_residual_order_and_keeps_the_rest():
    """Pure function: intervals above tol·scale/2 split into ceil(1.2 (e/limit)^(1/3)) parts (2..64)."""
    t_mesh = np.array([0.0, 1.0, 2.0, 3.0, 5.0])
    tr = SimpleNamespace(t_mesh=t_mesh, phase_of=np.array([0, 0, 1, 1]),
                         problem=SimpleNamespace(phases=(SimpleNamespace(t0=0.0, t1=2.0), SimpleNamespace(t0=2.0, t1=5.0))))
    errs = IntervalErrors(np.array([0.5, 0.5 * 20, 27.0 * 10, np.inf]), 0.0, 0.0, scale=10.0)
    a, b = refine(tr, errs, tol=2.0)  # limit = tol/2 · scale = 10 N
    assert np.allclose(a, [0.0, 1.0, 2.0])  # 0.5 < 10 kept; exactly at the limit kept
    n3 = math.ceil(1.2 * 27 ** (1 / 3))  # 4 parts
    assert np.allclose(b, np.r_[np.linspace(2, 3, n3 + 1), np.linspace(3, 5, 65)[1:]])


def test_refine_splits_the_first_interval_at_order_two():
    """The horizon's first interval (its start sample is no collocation point) at exponent 2, the next at 3."""
    t_mesh = np.array([0.0, 1.0, 2.0])
    tr = SimpleNamespace(t_mesh=t_mesh, phase_of=np.array([0, 0]),
                         problem=SimpleNamespace(phases=(SimpleNamespace(t0=0.0, t1=2.0),)))
    (a,) = refine(tr, IntervalErrors(np.array([400.0, 400.0]), 0.0, 0.0, scale=10.0), tol=2.0)  # 40 × the limit
    n0, n1 = math.ceil(1.2 * 40 ** 0.5), math.ceil(1.2 * 40 ** (1 / 3))  # 8 and 5 parts
    assert np.allclose(a, np.r_[np.linspace(0, 1, n0 + 1), np.linspace(1, 2, n1 + 1)[1:]])


def test_split_exponent_follows_the_model():
    """Rates in Newton's law (the damped book's first-order arm nodes): d = 3; positions only
    (the undamped examples' massless nodes): d + 1 = 4; measured from the first mesh 3.0 and 3.3–3.9."""
    def order(name):
        spec = shipped_spec(name)
        return residual_order(dae_of(spec), spec.collocation.degree)

    assert order("book_linear_damped") == 3.0
    assert order("book_linear") == order("planar_two_arm") == 4.0


def test_inaccurate_when_the_budget_runs_out():
    nom = collocate(shipped_spec("book_linear_damped"), mesh_max_intervals=300)
    assert nom.meta.status is Status.INACCURATE and not nom.meta.status.ok
    assert nom.meta.mesh["stop"] == "mesh_max_intervals" and not nom.meta.mesh["accurate"]
    assert len(nom.meta.mesh["edges"]) - 1 <= 300
    assert "needs more mesh" in nom.meta.messages[0] and "mesh_max_intervals" in nom.meta.messages[0]


def test_budget_exhaustion_via_cli_is_inaccurate_exit_1(tmp_path):
    data = spec_data("book_linear_damped")
    data["collocation"] = {"mesh_max_iterations": 1}  # the default mesh needs 2 solves
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data))
    (tmp_path / "urdf").symlink_to(MODELS / "urdf")
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "ocp", "solve", str(path), "--method", "collocation", "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 1, r.stderr
    assert "inaccurate" in r.stderr
    found = re.search(r"phase '(\w+)' needs more mesh: Newton's law is off by [0-9.e+-]+ N \(or N·m\) near t = ([0-9.]+) s",
                      r.stdout)
    spans = {"gripping": (0.0, 1.0), "lifting": (1.0, 2.0), "motion": (2.0, 4.0)}
    assert found and spans[found[1]][0] <= float(found[2]) <= spans[found[1]][1]  # the phase of the worst interval
    assert not (out / "summary.json").exists() and (out / "nominal.partial.csv").is_file()
    failed = json.loads((out / "FAILED.json").read_text())
    assert failed["status"] == "inaccurate"
    mesh = failed["partial_meta"]["mesh"]
    assert len(mesh["history"]) == 1 and mesh["stop"] == "mesh_max_iterations"
    assert mesh["history"][-1]["worst_residual"] > 2e-8 * mesh["history"][-1]["force_scale"]
    header = (out / "nominal.partial.csv").read_text().split("\n", 1)[0]
    assert ",tau.arm1." in header  # the whole nominal, joints included


def test_summary_records_the_mesh_and_draws_it(tmp_path):
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "ocp", "solve", str(MODELS / "book_linear.yaml"), "--method", "collocation",
                        "--out", str(out), "--no-joints"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    mesh = summary["mesh"]
    assert mesh["kind"] == "adaptive" and mesh["tol"] == 2e-8 and len(mesh["history"]) >= 2
    assert len(mesh["edges"]) - 1 == sum(mesh["intervals"].values()) == sum(mesh["history"][-1]["intervals"].values())
    assert all(h["seconds"] > 0 and h["worst_residual"] >= h["output_residual"] for h in mesh["history"])
    assert mesh["history"][-1]["output_residual"] <= 2e-8 * mesh["history"][-1]["force_scale"]
    assert "mesh.png" in summary["manifest"]
    from ocp.results.nominal import read

    assert dict(read(out).meta.mesh) == mesh


# ---------------------------------------------------------------- every shipped example, default settings

@pytest.mark.parametrize("name", ["book_linear", "book_linear_damped", "planar_two_arm",
                                  pytest.param("spatial_three_arm", marks=pytest.mark.slow),
                                  pytest.param("two_panda_ur5", marks=pytest.mark.slow)])
@pytest.mark.heavy
def test_every_shipped_example_solves_with_default_collocation(name):
    nom = solve(MODELS / f"{name}.yaml", method="collocation", joints=name != "two_panda_ur5")
    assert nom.meta.status is Status.SOLVED and nom.meta.mesh["kind"] == "adaptive"
    assert nom.meta.residuals["equilibrium_relative"] <= 1e-6
    assert len(nom.meta.mesh["edges"]) - 1 < nom.t.size - 1  # fewer intervals than output steps


def test_two_panda_ur5_fast_twin_without_joints():
    """The slow case's collocation part (its joints take the time): default mesh, accurate."""
    nom = collocate(shipped_spec("two_panda_ur5"))
    assert nom.meta.status is Status.SOLVED and nom.meta.mesh["accurate"]


# ---------------------------------------------------------------- spec

def test_spec_rules_of_the_mesh_keys():
    spec = shipped_spec("book_linear_damped")
    assert spec.collocation.mesh_kind == "adaptive" and initial_intervals(spec) == [16, 16, 128]  # 32 × 2 s / 0.5 s
    assert task_intervals(task_of(spec)) == [16, 16, 128]  # the same rule on the system's phases
    # the budget: one interval per output step (4 s / 0.5 ms), above the floor min(64 × 160, 512)
    assert task_budget(task_of(spec), spec.collocation) == 8000
    assert task_budget(task_of(spec), spec.collocation.model_copy(update={"mesh_max_intervals": 300})) == 300
    data = spec_data("book_linear_damped")
    data["collocation"] = {"mesh": "adaptive", "intervals": 100}
    with pytest.raises(SpecError, match=r"^collocation\.intervals: the adaptive mesh chooses its own intervals"):
        parse(data, MODELS)
    data["collocation"] = {"mesh_max_intervals": 100}
    with pytest.raises(SpecError, match=r"^collocation\.mesh_max_intervals: expected room for the adaptive mesh's "
                                        r"start of 160 intervals"):
        parse(data, MODELS)
    for bad in ({"mesh_tol": 0.0}, {"mesh": "coarse"}, {"mesh_max_iterations": 0}):
        data["collocation"] = bad
        with pytest.raises(SpecError, match=rf"^collocation\.{next(iter(bad))}"):
            parse(data, MODELS)
    data["collocation"] = {"mesh_max_intervals": 10**9}  # the size budget counts the adaptive mesh's budget
    with pytest.raises(SpecError, match=r"^collocation\.mesh_max_intervals: expected a problem that fits the memory "
                                        r"budget .* 1,000,000,000 intervals"):
        parse(data, MODELS)
    data["collocation"] = {"intervals": 100}
    assert parse(data, MODELS).collocation.mesh_kind == "fixed"
    coarse = spec_data("book_linear_damped")
    coarse["dt"] = 0.04  # 100 output steps, a start of 160: the default budget still has room
    assert parse(coarse, MODELS).collocation.mesh_kind == "adaptive"


def test_fixed_mesh_keeps_its_intervals():
    nom = collocate(shipped_spec("book_linear_damped"), intervals=200)
    mesh = nom.meta.mesh
    assert mesh["kind"] == "fixed" and len(mesh["history"]) == 1 and len(mesh["edges"]) == 201
    assert np.allclose(np.diff(mesh["edges"]), 4.0 / 200)


# ---------------------------------------------------------------- non-uniform transcription

def test_non_uniform_mesh_reproduces_the_known_answer():
    """min ∫ u², x'' = u, x(0)=v(0)=0, x(1)=1, v(1)=0 on a graded mesh: x = 3t² − 2t³ exactly
    (cubic polynomials), u = 6 − 12t, J = 12."""
    t, p, d1, d2, d3 = ca.SX.sym("t"), *(ca.SX.sym(n, 2) for n in ("p", "dp", "ddp", "dddp"))
    path = ca.Function("path", [t, p, d1, d2, d3], [d1[0] - p[1], ca.SX(0, 1), d1[1] ** 2])
    tt = ca.SX.sym("t")
    edges = np.r_[0.0, np.cumsum(np.geomspace(1.0, 8.0, 7))] / np.sum(np.geomspace(1.0, 8.0, 7))
    phase = PhaseDAE("move", 0.0, 1.0, 0, path, (("kinematics", "x"),), edges=edges)
    assert phase.intervals == 7
    pb = DAEProblem(("x", "v"), (phase,), ca.Function("i", [tt, p], [p]), (("initial", "x"), ("initial", "v")),
                    ca.Function("f", [tt, p], [p - ca.DM([1, 0])]), (("final", "x"), ("final", "v")))
    tr = Transcription(pb, "radau", 3)
    assert np.allclose(tr.t_mesh, edges) and np.allclose(tr.h, np.diff(edges))
    S = ca.nlpsol("s", "ipopt", tr.nlp, {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False})
    x = np.asarray(S(**tr.bounds)["x"]).ravel()
    ts = np.linspace(0, 1, 37)
    assert np.allclose(tr.sample(x, ts)[0], 3 * ts**2 - 2 * ts**3, atol=1e-9)
    assert np.allclose(tr.sample(x, ts, 1)[1], 6 - 12 * ts, atol=1e-7)
    assert float(ca.Function("f", [tr.w], [tr.f])(x)) == pytest.approx(12.0, rel=1e-8)


def test_phase_edges_are_checked():
    s = ca.SX.sym("t")
    path = ca.Function("p", [s], [s])
    for bad in ([0.0, 0.5, 0.4, 1.0], [0.1, 1.0], [0.0]):
        with pytest.raises(ValueError, match="expected increasing mesh edges from 0.0 to 1.0 s"):
            PhaseDAE("a", 0.0, 1.0, 0, path, (), edges=np.array(bad))


def test_a_fixed_mesh_too_coarse_for_the_states_is_inaccurate_and_says_why():
    """The output re-solves the rows for the algebraic unknowns, so only the states' polynomials
    (the damped nodes' positions here) carry the mesh's error: a fixed mesh whose polynomials miss
    Newton's law on the output grid by more than 1e-6 of the force scale ends 'inaccurate'; the
    undamped example (no states) on the same mesh is the book's nominal to rounding."""
    for name, damping in (("book_linear_damped", True), ("book_linear", False)):
        data = spec_data(name)
        data["dt"] = 0.01
        spec = parse(data, MODELS)
        nom = collocate(spec, intervals=3)
        if damping:
            assert nom.meta.status is Status.INACCURATE
            assert "the fixed mesh is too coarse" in nom.meta.messages[0]
            assert "raise collocation.intervals" in nom.meta.messages[0]
        else:
            assert nom.meta.status is Status.SOLVED
            book = solve(spec, method="book", joints=False)
            for c in ("Y.arm1.z", "dY.arm1.z", "ddY.arm1.z", "F.arm1.z"):
                assert np.abs(nom[c] - book[c]).max() <= 1e-9 * np.abs(book[c]).max(), c

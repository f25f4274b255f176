"""Collocation sweeps built once per structure (ocp.outputs.sweep.reuse, ocp.methods.collocation.reuse).

The reference of every variant is a single ``solve`` of that variant alone (its own model,
transcription and solver, started from its own guess), which shares with the re-solve only the
equations: the re-solve runs on the first variant's parametric build, from another variant's
solution.
"""
from __future__ import annotations

import numpy as np
import pytest

from collocation_setup import collocation_run, options_of, task_of
from conftest import MODELS
from ocp.results.nominal import read
from ocp.pipeline import solve
from ocp.spec import parse
from ocp.cli.plan import plan
from ocp.outputs.sweep import parse_set, sweep
from ocp.outputs.sweep.reuse import nearest, scales_of
from ocp.outputs.sweep.table import read_table
from ocp.core.yamlio import load_file

# several seconds a test (or a module fixture that is): `make test-fast` leaves them out
pytestmark = pytest.mark.heavy

ARM_MASS = 12.5  # kg, the slider of models/urdf/prismatic_1dof.urdf


def _data(coarse: bool = False) -> dict:
    data = load_file(MODELS / "book_linear.yaml")
    if coarse:
        data["dt"] = 0.01
        data["collocation"] = {"intervals": 400}
    return data


def _plan(data: dict, text: str):
    spec = parse(data, MODELS, str(MODELS / "book_linear.yaml"))
    return spec, plan(spec, data, [parse_set(text)], "collocation")


def _markov(d: int, r: int) -> float:
    """Markov's bound T_d^(r)(1): max |p^(r)| <= T_d^(r)(1) (2/h)^r max |p| for a degree-d polynomial on [0, h]."""
    return float(np.prod([(d * d - k * k) / (2 * k + 1) for k in range(r)]))


def assert_same_nominal(a, b, h: float, degree: int = 3, rel: float = 1e-13):
    """Every column of ``a`` equals ``b``'s: positions and forces to ``rel`` of their scale; the rates
    within what a position difference of that size can make of a polynomial's derivatives on
    intervals of ``h`` s (Markov's inequality, a factor 4 for the interpolation between samples);
    the torques of the sliders, τ = m (q̈ + g) ∓ F, within m times the acceleration bound plus the
    force's."""
    assert a.names() == b.names()
    scale = {"Y": max(np.abs(b[n]).max() for n in b.names("Y.")), "F": max(np.abs(b[n]).max() for n in b.names("F."))}
    dpos = rel * scale["Y"]
    bound = {"Y": dpos, "q": dpos, "F": rel * scale["F"]}
    for r, (y, q) in enumerate((("dY", "dq"), ("ddY", "ddq")), start=1):
        bound[y] = bound[q] = 4 * dpos * _markov(degree, r) * (2 / h) ** r
    bound["tau"] = ARM_MASS * bound["ddq"] + bound["F"]
    for name in b.names():
        family = name.split(".")[0]
        diff = np.max(np.abs(a[name] - b[name]))
        assert diff <= bound[family], f"{name}: differs by {diff:.3g}, bound {bound[family]:.3g}"


def test_mass_sweep_reuses_one_build_and_reproduces_single_solves(tmp_path):
    # one worker: the first variant builds, the others re-solve on its build from the nearest solved one
    masses = [20.0, 40.0, 25.0, 35.0]
    data = _data()
    # a fixed mesh (one interval per output step): an adaptive one may refine a single solve of a variant
    # differently from the build it is re-solved on, and then the two agree only to the mesh's accuracy
    data["collocation"] = {"intervals": 8000}
    spec, vs = _plan(data, "object.mass=" + ",".join(map(repr, masses)))
    res = sweep(vs, tmp_path / "sw", method="collocation", workers=1, keep_nominals=True)
    assert (res.solved, res.failed) == (4, 0)
    rows = read_table(tmp_path / "sw")
    assert [r["reused"] for r in rows] == ["False", "True", "True", "True"]
    assert len({r["worker"] for r in rows}) == 1
    assert float(rows[0]["build"]) > 10 * max(float(r["build"]) for r in rows[1:])  # the later ones build nothing
    starts = {40.0: 20.0, 25.0: 20.0, 35.0: 40.0}  # the nearest solved mass when each one ran
    for v, row in zip(vs, rows):
        single = solve(parse(v.data, MODELS), method="collocation")
        kept = read(tmp_path / "sw" / "nominals" / v.key)
        assert_same_nominal(kept, single, h=4.0 / 8000)
        assert float(row["residual"]) < 1e-12
        np.testing.assert_allclose(float(row["max_F.arm1"]), np.abs(single["F.arm1.z"]).max(), rtol=1e-13)
        m = v.params["object.mass"]
        notes = [s for s in kept.meta.messages if s.startswith("re-solved on the build")]
        assert notes == ([] if m not in starts else [
            f"re-solved on the build of an earlier variant of the same structure (parameters: object.mass), "
            f"started from the solution of the nearest solved variant (object.mass={starts[m]:.6g})"])


def test_a_leaf_that_is_not_a_parameter_gets_its_own_build(tmp_path):
    # the output step decides the grid (the structure): each variant is a plain solve
    spec, vs = _plan(_data(coarse=True), "dt=0.01,0.02")
    res = sweep(vs, tmp_path / "sw", method="collocation", workers=1, keep_nominals=True)
    assert res.solved == 2
    rows = read_table(tmp_path / "sw")
    assert [r["reused"] for r in rows] == ["False", "False"]
    for v in vs:
        single = solve(parse(v.data, MODELS), method="collocation")
        kept = read(tmp_path / "sw" / "nominals" / v.key)
        for name in single.names():  # the same computation: equal to the last bit but for the file round trip
            np.testing.assert_allclose(kept[name], single[name], rtol=1e-12, atol=1e-12, err_msg=name)


def test_a_failed_variant_does_not_poison_the_build(tmp_path):
    # a sine of 0.4 m at 1 s drives the sliders past their 2 m/s velocity limit: the IK fails
    # after the NLP solved; the next variant starts from the solved 0.02 m, not from the nearer 0.4 m
    spec, vs = _plan(_data(coarse=True), "phases[2].trajectory.z.amplitude=0.02,0.4,0.3")
    res = sweep(vs, tmp_path / "sw", method="collocation", workers=1, keep_nominals=True)
    assert (res.solved, res.failed) == (2, 1)
    rows = read_table(tmp_path / "sw")
    assert [r["status"] for r in rows] == ["solved", "failed", "solved"]
    with pytest.raises(Exception) as plain:
        solve(parse(vs[1].data, MODELS), method="collocation")
    assert rows[1]["message"] == str(plain.value)  # the plain solve's outcome and message
    assert rows[2]["reused"] == "True"
    kept = read(tmp_path / "sw" / "nominals" / vs[2].key)
    assert any(s.endswith("(phases[2].trajectory.z.amplitude=0.02)") for s in kept.meta.messages)
    assert_same_nominal(kept, solve(parse(vs[2].data, MODELS), method="collocation"), h=4.0 / 400)


def test_the_warm_start_is_the_nearest_in_normalized_values():
    points = [np.array([20.0, 1.0e4]), np.array([40.0, 1.1e4])]
    x = np.array([21.0, 1.09e4])
    # per unit of each leaf's span (20 kg, 1000 N/m) the first is nearer; in raw numbers the stiffness
    # would decide alone and pick the second
    assert nearest(points, x, [20.0, 1.0e3]) == 0
    assert nearest(points, x, [1.0, 1.0]) == 1
    assert nearest([], x, [1.0, 1.0]) is None
    assert nearest([np.array([1.0]), np.array([3.0])], np.array([2.0]), [1.0]) == 0  # a tie: the earliest
    assert scales_of([[20.0, 5.0], [40.0, 5.0], [30.0, 5.0]]) == [20.0, 1.0]  # no span: unit scale


@pytest.mark.parametrize("solver", ["newton", "ipopt"])
def test_a_cached_solver_follows_new_parameters_and_pays_no_setup(solver):
    from ocp.methods.collocation.reuse import build_run
    from ocp.outputs.sweep.paths import set_leaf
    from ocp.spec.parameters import parameters_of

    data = _data(coarse=True)
    spec = parse(data, MODELS)
    theta = parameters_of(spec, ["object.mass", "elastic.connections[1].stiffness"])
    built, first = build_run(task_of(spec, theta), options_of(spec, solver=solver), task_of(spec))
    assert first.result.timings["setup"] > 0
    variant = parse(set_leaf(set_leaf(data, "object.mass", 31.0), "elastic.connections[1].stiffness", 1.4e4), MODELS)
    again = built.resolve(task_of(variant), [31.0, 1.4e4], first.w)
    alone = collocation_run(variant, solver=solver)  # its own model, transcription and solver
    assert again.result.status.ok and alone.result.status.ok
    assert again.result.timings["setup"] < 0.05 * first.result.timings["setup"]
    np.testing.assert_allclose(again.w, alone.w, rtol=0, atol=1e-9 * np.abs(alone.w).max())
    assert np.nanmax(again.violation()) < 1e-8  # the variant's rows at its own numbers


def test_a_reused_adaptive_mesh_must_meet_its_tolerance_again():
    from types import SimpleNamespace

    from ocp.outputs.sweep.reuse import mesh_accurate

    def nominal(worst):
        return SimpleNamespace(meta=SimpleNamespace(residuals={"output.object_mc": worst, "output.contact_arm2": 0.0,
                                                               "collocation.object_mc": 1.0},
                                                    scales={"force_scale": 500.0}))

    adaptive = SimpleNamespace(mesh_kind="adaptive", mesh_tol=1e-7)
    assert mesh_accurate(adaptive, nominal(4.9e-5))  # within 1e-7 of 500 N on the output grid
    assert not mesh_accurate(adaptive, nominal(5.1e-5))  # the collocation points' residual does not count
    assert mesh_accurate(SimpleNamespace(), nominal(1.0))  # a fixed mesh promises nothing more


def test_interned_model_functions_give_the_variants_own_numbers():
    """A variant's model keeps what it shares with earlier ones to the bit, and only that."""
    from ocp.methods.collocation.reuse import interned
    from conftest import model_of
    from ocp.core.maps import mapped
    from ocp.outputs.sweep.paths import set_leaf

    a, b = (model_of(parse(set_leaf(_data(), "object.mass", m), MODELS)) for m in (20.0, 30.0))
    own = dict(b.functions)  # b's Functions as built from its numbers
    a, b = interned(a), interned(b)
    assert b.twist is a.twist and b.twist_dot is a.twist_dot  # kinematics: no mass in them
    assert b.residual is not a.residual and b.inertial is not a.inertial  # the mass enters these
    rng = np.random.default_rng(5)
    for name, fn in own.items():
        args = [rng.standard_normal((fn.size1_in(k), 7)) for k in range(fn.n_in())]
        np.testing.assert_array_equal(np.asarray(mapped(b.functions[name], 7)(*args)),
                                      np.asarray(fn.map(7)(*args)), err_msg=name)
    # a mass-free Function's maps outlive the variant that made them
    assert mapped(a.twist, 8001) is mapped(b.twist, 8001)


def test_signal_values_are_shared_only_by_equal_signals():
    from ocp.core.profiles import Signal, Sine, Smoothstep

    t = np.linspace(0.0, 2.0, 101)
    one = Signal([Smoothstep(kind="smoothstep", start=0.2, end=0.3)], 1.0, 2.0)
    again = Signal([Smoothstep(kind="smoothstep", start=0.2, end=0.3)], 1.0, 2.0)  # equal profiles, new objects
    other = Signal([Smoothstep(kind="smoothstep", start=0.2, end=0.31)], 1.0, 2.0)
    for order in range(3):
        fresh = np.asarray(one._numeric.map(t.size)(t[None, :])[order]).ravel()  # no cache involved
        np.testing.assert_array_equal(one.evaluate(t, order)[:, 0], fresh)
        np.testing.assert_array_equal(again.evaluate(t, order)[:, 0], fresh)
    assert np.max(np.abs(other.evaluate(t)[:, 0] - one.evaluate(t)[:, 0])) > 1e-3  # not taken from the cache
    out = one.evaluate(t, 1)
    out[:] = 0.0  # a caller's array is its own
    assert np.max(np.abs(one.evaluate(t, 1))) > 0
    sine = Signal([Sine(kind="sine", offset=0.3, amplitude=0.02, period=1.0)], 2.0, 4.0)
    np.testing.assert_allclose(sine.evaluate(t + 2.0, 1)[:, 0], 0.02 * 2 * np.pi * np.cos(2 * np.pi * t), atol=1e-12)

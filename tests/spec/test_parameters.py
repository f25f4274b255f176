"""Spec leaves as CasADi parameters: the registry, the parametric model, signals and task.

The references are independent of the parametric code: the numeric model, signals and task
rebuilt from a spec whose leaf was changed (central differences over full rebuilds), and the
numeric Functions themselves at the spec's values.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from closed_forms import MODELS
from conftest import matrix_data, shipped_spec
from conftest import model_of
from ocp.pipeline import system_of
from ocp.errors import SpecError
from ocp.spec.parameters import parameters_of
from ocp.spec import parse
from ocp.outputs.sweep.paths import get_leaf, set_leaf
from ocp.model.task import Task
from ocp.spec.trajectory import force_signals, pose_signals

FUNCTIONS = ("potential", "elastic", "damping", "inertial", "residual")


def _data(spec) -> dict:
    return spec.model_dump(mode="json", warnings=False)


def _massive_planar_data() -> dict:
    data = _data(shipped_spec("planar_two_arm"))
    data["contacts"][1].update(mass=0.4, inertia=0.003)
    return data


def _massive_spatial_data() -> dict:
    data = _data(shipped_spec("spatial_three_arm"))
    data["contacts"][2].update(mass=0.3, inertia=[[2e-3, 1e-4, 0.0], [1e-4, 3e-3, 0.0], [0.0, 0.0, 4e-3]])
    return data


def _variant(data: dict, path: str, value: float):
    """The spec with one leaf set (both entries of a symmetric matrix's off-diagonal entry; a
    contact pose given next to a changed offset follows it, here by being derived)."""
    tokens = path.replace("]", "").replace("[", ".").split(".")
    leaf = data
    for tok in tokens:
        leaf = leaf[int(tok)] if tok.isdigit() else leaf[tok]
    if isinstance(leaf, dict):  # a bare number of the YAML: a hold
        path = path + ".value"
    out = set_leaf(data, path, value)
    if len(tokens) >= 2 and tokens[-1].isdigit() and tokens[-2].isdigit() and tokens[-1] != tokens[-2]:
        mirror = path[: path.rindex("[", 0, path.rindex("["))] + f"[{tokens[-1]}][{tokens[-2]}]"
        out = set_leaf(out, mirror, value)
    if path.startswith("elastic.connections") and (".offset" in path or ".angle" in path):
        k = int(path.split("connections[")[1].split("]")[0])
        contact = out["elastic"]["connections"][k]["contact"]
        for c in out["contacts"]:
            if c["name"] == contact:
                c["pose"] = None
    if path.startswith(("elastic.K", "elastic.D")):
        # one entry of K moves the rigid motions out of its null space, which a spec refuses at
        # load; the derivative is still that of the model's formula, so the reference model is
        # the validated spec with only that matrix replaced
        spec = parse(data, MODELS)
        key = tokens[1]
        elastic = spec.elastic.model_copy(update={key: out["elastic"][key]})
        return spec.model_copy(update={"elastic": elastic})
    return parse(out, MODELS)


CASES = {
    "line": (lambda: _data(shipped_spec("book_linear")),
             ["object.mass", "elastic.connections[0].stiffness", "elastic.connections[1].damping",
              "elastic.connections[1].offset", "gravity"]),
    "planar": (_massive_planar_data,
               ["object.mass", "object.inertia", "contacts[1].mass", "contacts[1].inertia",
                "elastic.connections[0].stiffness[2]", "elastic.connections[1].damping[0]",
                "elastic.connections[0].offset[1]", "elastic.connections[1].angle", "gravity"]),
    "spatial": (_massive_spatial_data,
                ["object.mass", "object.inertia[1]", "contacts[2].inertia[0][1]", "contacts[2].mass",
                 "elastic.connections[1].stiffness[3]", "elastic.connections[0].damping[4]",
                 "elastic.connections[2].offset[0]", "elastic.connections[0].angle[2]",
                 "elastic.connections[1].angle[0]"]),
    "matrix": (lambda: matrix_data("planar_two_arm"), ["elastic.K[0][0]", "elastic.K[1][5]", "elastic.D[2][2]",
                                                        "elastic.D[0][6]", "object.mass"]),
}


def _point(model, seed: int):
    """A random state near the unloaded one: (Y, nu, dnu, Fc, P, Ps, dP)."""
    rng = np.random.default_rng(seed)
    m, n = model.size, model.n
    Y = model.Yu + 0.03 * rng.standard_normal(m)
    P0 = model.Yu[-n:]  # the object is the last node
    return {"Y": Y, "nu": rng.standard_normal(m), "dnu": rng.standard_normal(m),
            "Fc": 10 * rng.standard_normal(m - n), "P": P0 + 0.05 * rng.standard_normal(n),
            "Ps": P0 + 0.02 * rng.standard_normal(n), "dP": rng.standard_normal(n)}


def _call(model, name: str, point: dict, theta=None):
    f = model.functions[name] if theta is None else model.parametric[name]
    args = [point[k] for k in f.name_in() if k != "theta"]
    out = f(*args) if theta is None else f(*args, theta)
    return out if isinstance(out, ca.SX) else np.asarray(out, dtype=float).ravel()


@pytest.mark.parametrize("case", sorted(CASES))
def test_parametric_functions_at_the_spec_values_are_the_numeric_ones(case):
    make, paths = CASES[case]
    spec = parse(make(), MODELS)
    theta = parameters_of(spec, paths)
    model = model_of(spec, theta)
    np.testing.assert_array_equal(theta.values, [get_leaf(_data(spec), p) for p in paths])
    for seed in range(3):
        point = _point(model, seed)
        for name in FUNCTIONS:
            ref = _call(model, name, point)
            got = _call(model, name, point, theta.values)
            np.testing.assert_allclose(got, ref, rtol=1e-14, atol=1e-14 * max(1.0, np.abs(ref).max()), err_msg=name)
    G = np.asarray(ca.Function("G", [theta.symbol], [model.parametric_G])(theta.values)).ravel()
    Yu = np.asarray(ca.Function("Yu", [theta.symbol], [model.parametric_Yu])(theta.values)).ravel()
    np.testing.assert_allclose(G, model.G, rtol=1e-15, atol=0)
    np.testing.assert_allclose(Yu, model.Yu, rtol=0, atol=1e-15)


def _step(value: float, scale: float = 1.0) -> float:
    """Central-difference step: relative to the leaf, or to its scale (a matrix's largest entry)."""
    return 1e-5 * max(abs(value), scale)


@pytest.mark.parametrize("case", sorted(CASES))
def test_parametric_jacobians_equal_differences_of_rebuilt_models(case):
    """∂f/∂θ_j of every Function (and of G and Yu) = central differences of the numeric
    models built from specs with leaf j moved by ±h."""
    make, paths = CASES[case]
    data = make()
    spec = parse(data, MODELS)
    theta = parameters_of(spec, paths)
    model = model_of(spec, theta)
    point = _point(model, 7)
    th = theta.symbol
    jac = {}
    for name in FUNCTIONS:
        expr = _call(model, name, point, th)
        jac[name] = np.asarray(ca.Function("J", [th], [ca.jacobian(expr, th)])(theta.values))
    jac["G"] = np.asarray(ca.Function("J", [th], [ca.jacobian(model.parametric_G, th)])(theta.values))
    jac["Yu"] = np.asarray(ca.Function("J", [th], [ca.jacobian(model.parametric_Yu, th)])(theta.values))
    for j, path in enumerate(paths):
        scale = np.abs(data["elastic"][path[8]]).max() if path.startswith(("elastic.K", "elastic.D")) else 1.0
        v, h = theta.values[j], _step(theta.values[j], scale)
        hi, lo = model_of(_variant(data, path, v + h)), model_of(_variant(data, path, v - h))
        for name in jac:
            if name == "G":
                f_hi, f_lo = hi.G, lo.G
            elif name == "Yu":
                f_hi, f_lo = hi.Yu, lo.Yu
            else:
                f_hi, f_lo = _call(hi, name, point), _call(lo, name, point)
            fd = (f_hi - f_lo) / (2 * h)
            scale = max(np.abs(fd).max(), np.abs(jac[name][:, j]).max(), 1e-300)
            np.testing.assert_allclose(jac[name][:, j], fd, rtol=0, atol=1e-7 * scale + 1e-12,
                                       err_msg=f"{name} wrt {path}")


SIGNAL_CASES = {
    "book_linear": ["phases[2].trajectory.z.amplitude", "phases[2].trajectory.z.period",
                    "phases[0].forces.arm2.z.base", "phases[0].forces.arm2.z.end", "phases[2].forces.arm2.z.offset",
                    "phases[2].forces.arm2.z.phase", "phases[1].forces.arm2.z"],
    "planar_two_arm": ["phases[1].trajectory.ry.end", "phases[1].trajectory.x.end", "phases[0].forces.arm2.x.start",
                       "phases[0].forces.arm2.z"],
    # ry is omitted in the transport phase: it holds the gripping phase's end, a parameter
    "spatial_three_arm": ["phases[0].trajectory.ry", "phases[1].trajectory.rx.end", "phases[0].forces.arm3.y.end"],
}


def _signal_values(spec, theta=None, at=None, t_count: int = 7):
    """Stacked values (orders 0-2) of every pose and force signal on a few times per phase
    (with ``theta``: the parametric signals at the values ``at``)."""
    out = []
    poses, forces = pose_signals(spec, theta), force_signals(spec, theta)
    for i, (t0, t1) in enumerate(spec.phase_times()):
        t = np.linspace(t0, t1, t_count)
        sigs = [poses[i]] + ([] if isinstance(forces[i], str) else [f.signal for f in forces[i].values()])
        for sig in sigs:
            for order in range(3):
                if theta is None:
                    out.append(sig.evaluate(t, order).ravel())
                else:
                    out.append(np.vstack([np.asarray(sig.parametric(tk, order, at)).ravel() for tk in t]).ravel())
    return np.concatenate(out)


@pytest.mark.parametrize("name", sorted(SIGNAL_CASES))
def test_parametric_signals_match_rebuilt_signals(name):
    spec = shipped_spec(name)
    data = _data(spec)
    paths = SIGNAL_CASES[name]
    theta = parameters_of(spec, paths)
    assert {p.kind for p in theta.items} == {"signal"}
    ref = _signal_values(spec)
    np.testing.assert_allclose(_signal_values(spec, theta, theta.values), ref, rtol=1e-14, atol=1e-14 * np.abs(ref).max())
    # d/dθ of the symbolic signals (times as numbers, θ a symbol) against central differences
    sym = _signal_values_sym(spec, theta)
    J = np.asarray(ca.Function("J", [theta.symbol], [ca.jacobian(sym, theta.symbol)])(theta.values))
    for j, path in enumerate(paths):
        v, h = theta.values[j], _step(theta.values[j])
        fd = (_signal_values(_variant(data, path, v + h)) - _signal_values(_variant(data, path, v - h))) / (2 * h)
        assert np.abs(fd).max() > 0, path  # the leaf moves something
        np.testing.assert_allclose(J[:, j], fd, rtol=0, atol=1e-7 * np.abs(fd).max(), err_msg=path)


def _signal_values_sym(spec, theta):
    out = []
    poses, forces = pose_signals(spec, theta), force_signals(spec, theta)
    for i, (t0, t1) in enumerate(spec.phase_times()):
        sigs = [poses[i]] + ([] if isinstance(forces[i], str) else [f.signal for f in forces[i].values()])
        for sig in sigs:
            for order in range(3):
                out.append(ca.vertcat(*[ca.vec(sig.parametric(tk, order)) for tk in np.linspace(t0, t1, 7)]))
    return ca.vertcat(*out)


def test_task_with_parameters_equals_the_numeric_task_and_differentiates():
    """balance, reference and the coordinated Stage-1 force in θ: the numeric task's values at
    θ = v, and central differences of tasks rebuilt with the leaf moved."""
    data = _massive_spatial_data()
    spec = parse(data, MODELS)
    paths = ["object.mass", "contacts[2].mass", "gravity", "phases[0].trajectory.ry",
             "phases[1].trajectory.rz.end", "elastic.connections[2].stiffness[1]"]
    theta = parameters_of(spec, paths)
    task = Task(system_of(spec, theta))
    th = theta.symbol
    rng = np.random.default_rng(3)
    m = task.model
    Y_end = m.Yu + 0.01 * rng.standard_normal(m.size)
    F_end = 5 * rng.standard_normal(spec.n * 2)  # both followers' end-of-gripping forces
    t = ca.SX.sym("t")
    Y, dY, ddY = (ca.DM(m.Yu + 0.01 * rng.standard_normal(m.size)) for _ in range(3))
    Fs = ca.DM(np.linspace(-3.0, 3.0, spec.n * 2))

    def pieces(task, theta=None):
        i, tk = 1, 1.7  # the coordinated transport phase
        if theta is None:
            P, Ps, dP = task.reference(i, tk)
            R = task.balance(Y, dY, ddY, Fs, P, Ps, dP)
            Fco = task.coordinated_forces(i, t, Y_end, F_end)
        else:
            P, Ps, dP = task.reference_parametric(i, tk, theta)
            R = task.balance(Y, dY, ddY, Fs, P, Ps, dP, theta=theta)
            Fco = task.coordinated_forces(i, t, Y_end, F_end, theta=theta)
        Fco = ca.substitute(Fco, t, ca.DM(tk))
        return ca.vertcat(ca.vec(P), ca.vec(Ps), ca.vec(dP), R, Fco)

    def num(x):
        return np.asarray(ca.evalf(ca.SX(x))).ravel()

    ref = num(pieces(Task(system_of(spec))))
    np.testing.assert_allclose(num(ca.substitute(pieces(task, th), th, ca.DM(theta.values))), ref,
                               rtol=1e-13, atol=1e-13 * np.abs(ref).max())
    expr = pieces(task, th)
    J = np.asarray(ca.Function("J", [th], [ca.jacobian(expr, th)])(theta.values))
    for j, path in enumerate(paths):
        v, h = theta.values[j], _step(theta.values[j])
        fd = (num(pieces(Task(system_of(_variant(data, path, v + h))))) -
              num(pieces(Task(system_of(_variant(data, path, v - h)))))) / (2 * h)
        np.testing.assert_allclose(J[:, j], fd, rtol=0, atol=1e-7 * np.abs(fd).max(), err_msg=path)


def test_units_and_kinds():
    theta = parameters_of(parse(_massive_spatial_data(), MODELS), [
        "object.mass", "contacts[2].inertia[0][1]", "elastic.connections[0].stiffness[4]",
        "elastic.connections[0].damping[0]", "elastic.connections[1].offset[2]", "elastic.connections[1].angle[0]",
        "gravity", "phases[1].trajectory.rz.end", "phases[0].forces.arm2.y.start", "phases[0].forces.arm2.z"])
    assert theta.units == ("kg", "kg*m^2", "N*m/rad", "N*s/m", "m", "rad", "m/s^2", "rad", "N", "N")
    assert [p.kind for p in theta.items] == ["model"] * 7 + ["signal"] * 3
    assert len(theta) == 10 and theta.symbol.shape == (10, 1)
    book = parameters_of(shipped_spec("book_linear"), ["phases[2].trajectory.z.period", "phases[2].trajectory.z.phase"])
    assert book.units == ("s", "rad")


@pytest.mark.parametrize("path, fragment", [
    ("name", "numeric leaf"),
    ("dt", "differentiable leaf"),
    ("phases[0].t_end", "structure"),
    ("contacts[0].mass", "massless"),
    ("object.inertia", "numeric leaf"),
    ("elastic.connections[0].angle", "orientation"),
    ("elastic.connections[5].stiffness", "entries"),
    ("elastic.connections[0].offset[0]", "not a list"),
    ("elastic.connections[0].contact", "numeric leaf"),
    ("phases[1].trajectory.z.value", "not in the spec"),
    ("phases[2].trajectory.z", "one number of the sine"),
    ("phases[2].trajectory.x", "coordinate"),
    ("phases[0].forces.arm1.z", "not in the spec"),
    ("object.pose[0]", "differentiable leaf"),
    ("collocation.tol", "differentiable leaf"),
])
def test_unsupported_leaves_are_spec_errors_naming_the_path(path, fragment):
    with pytest.raises(SpecError) as err:
        parameters_of(shipped_spec("book_linear"), [path])
    assert err.value.path == path and fragment in str(err.value)


def test_more_refusals():
    planar = shipped_spec("planar_two_arm")
    with pytest.raises(SpecError, match="scalar"):  # a planar scalar stiffness would mix units
        parameters_of(parse({**_data(planar), "elastic": {**_data(planar)["elastic"], "connections": [
            {**c, "damping": 0.0} for c in _data(planar)["elastic"]["connections"]]}}, MODELS),
            ["elastic.connections[0].damping"])
    with pytest.raises(SpecError, match="once"):
        parameters_of(parse(matrix_data("planar_two_arm"), MODELS), ["elastic.K[1][5]", "elastic.K[5][1]"])
    with pytest.raises(SpecError, match="once"):
        parameters_of(shipped_spec("book_linear"), ["phases[0].trajectory.z", "phases[0].trajectory.z.value"])
    data = matrix_data("planar_two_arm")
    data["damping"] = True
    assert data["elastic"]["D"][0][1] == 0.0
    with pytest.raises(SpecError, match="nonzero damping"):
        parameters_of(parse(data, MODELS), ["elastic.D[0][1]"])


@pytest.mark.parametrize("name, path, coord", [
    ("book_linear", "phases[0].trajectory.z", "z"),  # the lifting phase starts at 0.2 explicitly
    ("book_linear", "phases[2].trajectory.z.phase", "z"),
    ("planar_two_arm", "phases[1].trajectory.ry.start", "ry"),
])
def test_a_leaf_that_makes_the_pose_jump_is_refused(name, path, coord):
    """The spec's load check keeps the pose continuous at phase boundaries; a parameter that
    moves one side of a boundary alone would leave the specs that check admits."""
    spec = shipped_spec(name)
    theta = parameters_of(spec, [path])
    with pytest.raises(SpecError, match=f"makes {coord} jump") as err:
        pose_signals(spec, theta)
    assert err.value.path == path

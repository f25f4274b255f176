"""Tests of ocp.results.nominal on the book example's closed form (docs/examples.md, 'Book example', no damping).

``book_nominal`` is the shared analytic factory; test_plots.py and test_compare.py import it.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from numpy.polynomial import Polynomial

from ocp.results.nominal import COORDS, Meta, Nominal, Phase, Status, atomic_path, read, write, write_failure

M, CP, CK, S1, S3, G = 25.0, 20e3, 10e3, 0.05, 0.05, 9.81
M_ARM = 12.5
PHASES = (Phase("gripping", 0.0, 1.0), Phase("lifting", 1.0, 2.0), Phase("motion", 2.0, 4.0))
SIGMA = Polynomial([0, 0, 0, 0, 35, -84, 70, -20])
C_F = math.log(-100.0 / -20.0 - 1.0) / 1.0


def object_z(t: np.ndarray, order: int) -> np.ndarray:
    """d^order/dt^order of Y2(t) (m/s^order), left-continuous at the phase boundaries."""
    w = 2 * math.pi / 1.0
    grip, lift = t <= 1.0, (t > 1.0) & (t <= 2.0)
    move = t > 2.0
    out = np.zeros_like(t)
    out[grip] = 0.2 if order == 0 else 0.0
    sigma_k = SIGMA.deriv(order) if order else SIGMA        # tau = (t - 1) / 1 s
    out[lift] = (0.2 if order == 0 else 0.0) + 0.1 * sigma_k(t[lift] - 1.0)
    phase = w * (t[move] - 2.0) + order * math.pi / 2   # d^k sin(x) = sin(x + k pi/2)
    out[move] = (0.3 if order == 0 else 0.0) + 0.02 * w**order * np.sin(phase)
    return out


def follower_force(t: np.ndarray, order: int) -> np.ndarray:
    """d^order/dt^order of F2(t) (N/s^order): eq. (268), then constant, then sinusoid."""
    w = 2 * math.pi / 0.5
    grip, lift, move = t <= 1.0, (t > 1.0) & (t <= 2.0), t > 2.0
    out = np.zeros_like(t)
    out[grip] = -20.0 * ((1.0 if order == 0 else 0.0) + C_F**order * np.exp(C_F * t[grip]))
    out[lift] = -100.0 if order == 0 else 0.0
    out[move] = (-100.0 if order == 0 else 0.0) + 10.0 * w**order * np.sin(
        w * (t[move] - 2.0) + order * math.pi / 2)
    return out


def book_columns(t: np.ndarray) -> tuple[dict, dict]:
    """Closed-form columns and units of the undamped book example on grid ``t`` (s)."""
    y2 = [object_z(t, k) for k in range(5)]
    f2 = [follower_force(t, k) for k in range(3)]
    f1 = [M * (y2[k + 2] + (G if k == 0 else 0.0)) - f2[k] for k in range(3)]
    y1 = [y2[k] - (S1 if k == 0 else 0.0) + f1[k] / CP for k in range(3)]
    y3 = [y2[k] + (S3 if k == 0 else 0.0) + f2[k] / CK for k in range(3)]
    cols, units = {}, {}
    for kind, unit, k in (("Y", "m", 0), ("dY", "m/s", 1), ("ddY", "m/s^2", 2)):
        for node, y in (("arm1", y1), ("arm2", y3), ("object", y2)):
            cols[f"{kind}.{node}.z"], units[f"{kind}.{node}.z"] = y[k], unit
    for contact, f in (("arm1", f1), ("arm2", f2)):
        cols[f"F.{contact}.z"], units[f"F.{contact}.z"] = f[0], "N"
    # 1-DOF prismatic arms: q_i = contact z, m_i (ddq + g) = tau_i - F_ci  (262)-(263).
    for arm, y, f in (("arm1", y1, f1), ("arm2", y3, f2)):
        for kind, unit, k in (("q", "m", 0), ("dq", "m/s", 1), ("ddq", "m/s^2", 2)):
            cols[f"{kind}.{arm}.slide"], units[f"{kind}.{arm}.slide"] = y[k], unit
        cols[f"tau.{arm}.slide"], units[f"tau.{arm}.slide"] = M_ARM * (y[2] + G) + f[0], "N"
    return cols, units


def book_nominal(n: int = 8001, method: str = "book", perturb=None, t=None,
                 phases=PHASES) -> Nominal:
    """The undamped book example on ``n`` uniform samples of [0, 4] s (or on grid ``t``).

    ``perturb`` maps column names to functions of t added to those columns.
    """
    t = np.linspace(0.0, 4.0, n) if t is None else np.asarray(t, dtype=float)
    cols, units = book_columns(t)
    for name, fn in (perturb or {}).items():
        cols[name] = cols[name] + fn(t)
    meta = Meta(method=method, status=Status.SOLVED, spec_name="book_linear",
                spec_hash="sha256:" + "0" * 64, iterations=1,
                timings={"setup": 0.125, "solve": 0.1 + 0.2}, residuals={"object_mc": 1.5e-12},
                messages=("damping neglected",))
    return Nominal(t=t, columns=cols, units=units, phases=phases, space="line",
                   nodes=("arm1", "arm2", "object"), contacts=("arm1", "arm2"), meta=meta)


@pytest.fixture(scope="module")
def nom() -> Nominal:
    return book_nominal()


# ---------------------------------------------------------------- the fixture itself

def test_fixture_matches_design_sanity_values(nom):
    # docs/examples.md, 'Book example': at t = 0 and t = 1.5 s.
    at = lambda name, tq: float(nom.sample(name, tq))  # noqa: E731
    assert at("F.arm2.z", 0.0) == pytest.approx(-40.0, abs=1e-12)
    assert at("F.arm1.z", 0.0) == pytest.approx(285.25, abs=1e-9)
    assert at("Y.arm1.z", 0.0) == pytest.approx(0.16426, abs=1e-5)
    assert at("Y.arm2.z", 0.0) == pytest.approx(0.246, abs=1e-12)
    assert at("tau.arm1.slide", 0.0) == pytest.approx(407.9, abs=0.05)
    assert at("tau.arm2.slide", 0.0) == pytest.approx(82.6, abs=0.05)
    assert at("Y.arm1.z", 1.5) == pytest.approx(0.21726, abs=1e-5)
    assert at("Y.arm2.z", 1.5) == pytest.approx(0.29, abs=1e-12)


def test_fixture_derivatives_match_finite_differences(nom):
    t = nom.t
    for node in nom.nodes:
        for lo, hi in (("Y", "dY"), ("dY", "ddY")):
            fd = np.gradient(nom[f"{lo}.{node}.z"], t)
            inside = ~nom.boundary_mask(0.002)
            inside[[0, -1]] = False
            scale = max(1.0, np.abs(nom[f"{hi}.{node}.z"]).max())
            np.testing.assert_allclose(fd[inside], nom[f"{hi}.{node}.z"][inside],
                                       atol=1e-4 * scale)


# ---------------------------------------------------------------- object and helpers

def test_helpers(nom):
    assert nom.coords == COORDS["line"] == ("z",)
    assert nom.names("Y.") == ("Y.arm1.z", "Y.arm2.z", "Y.object.z")
    assert nom.names("tau.") == ("tau.arm1.slide", "tau.arm2.slide")
    assert nom.block("F", "arm2").shape == (nom.t.size, 1)
    np.testing.assert_array_equal(nom.block("Y", "object")[:, 0], object_z(nom.t, 0))
    with pytest.raises(ValueError, match="expected a node in"):
        nom.block("F", "object")
    with pytest.raises(KeyError, match="no column 'Y.arm3.z'"):
        nom["Y.arm3.z"]
    with pytest.raises(ValueError):
        nom["Y.arm1.z"][0] = 1.0        # read-only
    tq = np.array([0.25, 1.5, 3.3])
    np.testing.assert_allclose(nom.sample("Y.object.z", tq), object_z(tq, 0), atol=1e-8)
    with pytest.raises(ValueError, match="no extrapolation"):
        nom.sample("Y.object.z", [4.5])


def test_phase_masks(nom):
    grip = nom.phase_mask("gripping")
    assert grip.sum() == 2001 and nom.t[grip].max() == 1.0
    trimmed = nom.phase_mask("lifting", exclude_boundaries_dt=0.01 + 0.00025)
    # 20 samples plus the boundary sample itself disappear at each end of [1, 2].
    assert nom.phase_mask("lifting").sum() - trimmed.sum() == 42
    assert nom.boundaries() == (1.0, 2.0)
    with pytest.raises(KeyError, match="phases are"):
        nom.phase_mask("hover")


def test_with_columns_and_meta(nom):
    extra = nom.with_columns({"Fe.object.z": np.zeros(nom.t.size)}, {"Fe.object.z": "N"})
    assert extra.names()[-1] == "Fe.object.z" and "Fe.object.z" not in nom.columns
    with pytest.raises(ValueError, match="already present"):
        nom.with_columns({"Y.arm1.z": nom.t}, {"Y.arm1.z": "m"})
    other = nom.with_meta(status="acceptable", iterations=7)
    assert other.meta.status is Status.ACCEPTABLE and not other.meta.status.ok
    assert nom.meta.status.ok and other.meta.iterations == 7 and nom.meta.iterations == 1


def _kwargs(nom, **changes):
    base = dict(t=nom.t, columns=dict(nom.columns), units=dict(nom.units), phases=nom.phases,
                space=nom.space, nodes=nom.nodes, contacts=nom.contacts, meta=nom.meta)
    return {**base, **changes}


def test_nan_rejected_with_column_and_time(nom):
    cols = dict(nom.columns)
    bad = cols["F.arm2.z"].copy()
    bad[[2400, 2500]] = np.nan
    cols["F.arm2.z"] = bad
    with pytest.raises(ValueError, match=r"'F.arm2.z'.*t = 1.2 s.*2 bad samples"):
        Nominal(**_kwargs(nom, columns=cols))


@pytest.mark.parametrize("change, message", [
    (dict(t=np.r_[0.0, 0.0, np.linspace(0.1, 4.0, 7999)]), "strictly increasing"),
    (dict(phases=(Phase("late", 3.0, 5.0),)), "not inside the grid"),
    (dict(space="curved"), "space: expected one of"),
    (dict(nodes=("object", "arm1", "arm2")), "contacts .* followed by the object"),
    (dict(units={}), "has no unit"),
])
def test_validation(nom, change, message):
    with pytest.raises(ValueError, match=message):
        Nominal(**_kwargs(nom, **change))


def test_contract_checks(nom):
    cols, units = dict(nom.columns), dict(nom.units)
    units["F.arm1.z"] = "N*m"
    with pytest.raises(ValueError, match="expected unit 'N', got 'N\\*m'"):
        Nominal(**_kwargs(nom, units=units))
    del cols["ddY.object.z"], units["ddY.object.z"]
    with pytest.raises(ValueError, match="missing columns.*ddY.object.z"):
        Nominal(**_kwargs(nom, columns=cols, units=dict(units, **{"F.arm1.z": "N"})))
    with pytest.raises(ValueError, match="shape"):
        Nominal(**_kwargs(nom, columns={**nom.columns, "Y.arm1.z": nom.t[:-1]}))
    with pytest.raises(ValueError, match="t_end > t_start"):
        Phase("back", 2.0, 1.0)
    with pytest.raises(ValueError, match="residuals"):
        Meta(method="book", status="solved", residuals={"x": float("nan")})


def test_versions_recorded(nom):
    v = nom.meta.versions
    assert {"python", "numpy", "scipy", "casadi", "ocp"} <= set(v)
    assert v["numpy"] == np.__version__


# ---------------------------------------------------------------- files

def test_round_trip_is_exact(nom, tmp_path):
    paths = write(nom, tmp_path / "run")
    assert {p.name for p in paths.values()} == {"nominal.csv", "nominal.npz", "summary.json"}
    back = read(tmp_path / "run")
    assert back.equals(nom)
    assert list(back.columns) == list(nom.columns)
    for name in nom.columns:
        assert np.array_equal(back[name], nom[name]), name
    assert back.meta.timings["solve"] == 0.1 + 0.2         # exact float, not rounded
    assert back.meta.status is Status.SOLVED and back.phases == PHASES


def test_csv_header_and_values(nom, tmp_path):
    write(nom, tmp_path)
    lines = (tmp_path / "nominal.csv").read_text().splitlines()
    assert lines[0] == ",".join(["t", *nom.columns])
    assert len(lines) == nom.t.size + 1
    table = np.loadtxt(tmp_path / "nominal.csv", delimiter=",", skiprows=1)
    # t is written as the grid (rounded to 1e-12 s, shortest repr); the NPZ keeps it exact
    assert np.abs(table[:, 0] - nom.t).max() <= 1e-12
    times = [ln.split(",", 1)[0] for ln in lines[1:]]
    assert times[:4] == ["0.0", "0.0005", "0.001", "0.0015"] and times[-1] == "4.0"
    assert max(len(s) for s in times) <= len("3.9995")       # no float noise anywhere
    for j, name in enumerate(nom.columns, start=1):
        assert np.array_equal(table[:, j], nom[name]), name


def test_summary_contents(nom, tmp_path):
    write(nom, tmp_path)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["method"] == "book" and s["status"] == "solved" and s["spec_name"] == "book_linear"
    assert s["N"] == 8001 and s["dt"] == pytest.approx(0.0005, rel=1e-12)
    assert s["phases"][1] == {"name": "lifting", "t_start": 1.0, "t_end": 2.0}
    assert {"name": "tau.arm1.slide", "unit": "N"} in s["columns"]
    assert s["residuals"] == {"object_mc": 1.5e-12} and s["messages"] == ["damping neglected"]


def test_failure_then_success(nom, tmp_path):
    write(nom, tmp_path)
    partial = {"t": nom.t[:10], "Y.object.z": np.r_[nom["Y.object.z"][:9], np.nan]}
    write_failure(tmp_path, RuntimeError("IPOPT: restoration failed"), partial)
    names = {p.name for p in tmp_path.iterdir()}
    assert names == {"FAILED.json", "nominal.partial.csv"}   # nothing looks complete
    rec = json.loads((tmp_path / "FAILED.json").read_text())
    assert rec["error_type"] == "RuntimeError" and rec["status"] == "failed"
    assert "restoration failed" in rec["message"]
    assert (tmp_path / "nominal.partial.csv").read_text().splitlines()[-1].endswith(",nan")
    with pytest.raises(FileNotFoundError, match="restoration failed"):
        read(tmp_path)
    write(nom, tmp_path)
    assert {p.name for p in tmp_path.iterdir()} == {"nominal.csv", "nominal.npz", "summary.json"}
    assert read(tmp_path).equals(nom)


def test_failure_with_partial_nominal_keeps_status(nom, tmp_path):
    partial = nom.with_meta(status=Status.ITERATION_LIMIT)
    write_failure(tmp_path / "new" / "dir", ValueError("did not converge"), partial)
    rec = json.loads((tmp_path / "new" / "dir" / "FAILED.json").read_text())
    assert rec["status"] == "iteration_limit" and rec["partial_meta"]["iterations"] == 1


def test_atomic_path_leaves_target_untouched_on_error(tmp_path):
    target = tmp_path / "x.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("crash mid-write")
    assert target.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["x.txt"]


def test_npz_needs_no_pickle(nom, tmp_path):
    write(nom, tmp_path)
    with np.load(tmp_path / "nominal.npz", allow_pickle=False) as data:
        assert all(data[k].dtype != object for k in data.files)

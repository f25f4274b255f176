"""Tests of ocp.outputs.compare: known perturbations of the analytic book nominal, in closed form."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ocp.outputs.compare import compare, write
from ocp.results.nominal import Phase
from test_nominal import PHASES, book_nominal

EPS = 1e-3        # m
RAMP = 0.1        # N/s


@pytest.fixture(scope="module")
def pair():
    a = book_nominal()
    b = book_nominal(method="collocation", perturb={
        "Y.object.z": lambda t: EPS * np.sin(2 * np.pi * t),
        "F.arm2.z": lambda t: RAMP * t})
    return a, b


def test_sine_perturbation_per_phase(pair):
    cmp = compare(*pair)
    row = cmp.row("Y.object.z")
    # Samples k/2000 s: a full period of sin^2 sums to 1000 per second, endpoints are zeros.
    expected = {"gripping": (1.0, math.sqrt(1000 / 2001)), "lifting": (1.0, math.sqrt(1000 / 2001)),
                "motion": (1.0, math.sqrt(2000 / 4001))}
    for phase, (mx, rms) in expected.items():
        assert row.phases[phase].max_abs == pytest.approx(EPS * mx, rel=1e-9)
        assert row.phases[phase].rms == pytest.approx(EPS * rms, rel=1e-9)
    assert row.overall.rms == pytest.approx(EPS * math.sqrt(4000 / 8001), rel=1e-9)
    assert min(abs(row.overall.t_at_max - tm) for tm in (0.25, 1.25, 2.25, 3.25)) < 1e-12
    assert row.unit == "m" and row.kind == "Y" and not cmp.interpolated


def test_ramp_perturbation_per_phase(pair):
    row = compare(*pair).row("F.arm2.z")
    # RMS of RAMP*t over t_k = k/2000: sum k^2 = n(n+1)(2n+1)/6.
    def rms(k0, k1):
        k = np.arange(k0, k1 + 1, dtype=float)
        return RAMP * math.sqrt(np.sum((k / 2000) ** 2) / k.size)
    n = 2000
    assert rms(0, n) == pytest.approx(RAMP * math.sqrt(n * (n + 1) * (2 * n + 1) / 6 / n**2 / (n + 1)))
    for phase, (k0, k1) in {"gripping": (0, 2000), "lifting": (2000, 4000),
                            "motion": (4000, 8000)}.items():
        assert row.phases[phase].max_abs == pytest.approx(RAMP * k1 / 2000, rel=1e-9)
        assert row.phases[phase].rms == pytest.approx(rms(k0, k1), rel=1e-9)
    assert row.unit == "N"


def test_unperturbed_columns_are_zero(pair):
    cmp = compare(*pair)
    assert len(cmp.rows) == len(pair[0].columns) and not cmp.only_a and not cmp.only_b
    for name in ("Y.arm1.z", "ddY.object.z", "tau.arm2.slide", "q.arm1.slide"):
        assert cmp.row(name).overall.max_abs == 0.0 and cmp.row(name).overall.rms == 0.0


def test_boundary_exclusion_masks_a_bump():
    a = book_nominal()
    bump = lambda t: np.where(np.abs(t - 2.0) < 0.005, EPS, 0.0)  # noqa: E731
    b = book_nominal(perturb={"F.arm1.z": bump})
    plain = compare(a, b).row("F.arm1.z")
    assert plain.phases["lifting"].max_abs == plain.phases["motion"].max_abs == pytest.approx(EPS)
    assert plain.phases["gripping"].max_abs == 0.0
    dt = 4.0 / 8000
    masked = compare(a, b, boundary_exclusion=0.01 + dt / 4)
    assert masked.row("F.arm1.z").overall.max_abs == 0.0
    # 21 samples on each side of t = 1 and t = 2 (boundary sample counted in both phases).
    assert dict(masked.excluded) == {"all": 82, "gripping": 21, "lifting": 42, "motion": 21}
    assert np.allclose(masked.windows, [(1 - 0.010125, 1 + 0.010125), (2 - 0.010125, 2 + 0.010125)],
                       rtol=0, atol=1e-15)
    assert masked.row("F.arm1.z").phases["lifting"].n == 2001 - 42


def test_interpolation_onto_a_grid():
    a = book_nominal()
    tb = np.linspace(0.0, 4.0, 6001)
    h = tb[1] - tb[0]
    b = book_nominal(t=tb, method="collocation")
    # Linear interpolation of a C2 piece errs by at most h^2/8 max|f''|; dY jumps at t = 2 s,
    # so keep one interval of b away from the boundaries.
    cmp = compare(a, b, boundary_exclusion=2 * h)
    assert cmp.interpolated
    bound = h**2 / 8 * np.abs(a["ddY.object.z"]).max()
    assert 0 < cmp.row("Y.object.z").overall.max_abs <= bound
    bp = book_nominal(t=tb, perturb={"Y.object.z": lambda t: EPS * np.sin(2 * np.pi * t)})
    row = compare(a, bp, boundary_exclusion=2 * h).row("Y.object.z")
    assert row.phases["gripping"].max_abs == pytest.approx(EPS, abs=bound + EPS * (2 * np.pi * h) ** 2)


def test_shorter_candidate_and_label_defaults():
    a = book_nominal()
    b = book_nominal(t=np.linspace(0.0, 3.0, 6001), phases=PHASES[:2] + (Phase("motion", 2, 3),))
    cmp = compare(a, b)
    assert cmp.labels == ("book (a)", "book (b)")
    assert cmp.excluded["all"] == 2000 and cmp.excluded["motion"] == 2000
    assert any("outside" in n for n in cmp.info["notes"])
    assert cmp.row("Y.arm2.z").phases["motion"].n == 2001


def test_unit_clash_and_extra_columns():
    a = book_nominal()
    b = a.with_columns({"Fe.object.z": np.zeros(a.t.size)}, {"Fe.object.z": "N"})
    cmp = compare(a, b)
    assert cmp.only_b == ("Fe.object.z",) and cmp.only_a == ()
    c = a.with_columns({"Fe.object.z": np.zeros(a.t.size)}, {"Fe.object.z": "N*m"})
    with pytest.raises(ValueError, match="units differ.*Fe.object.z"):
        compare(c, b)
    with pytest.raises(ValueError, match="boundary_exclusion"):
        compare(a, b, boundary_exclusion=-1.0)


def test_markdown_json_and_files(pair, tmp_path):
    cmp = compare(*pair, boundary_exclusion=0.001)
    md = cmp.to_markdown()
    assert md.startswith("# Comparison: collocation − book")
    order = [md.index(f"## {k}:") for k in ("Y", "dY", "ddY", "F", "q", "dq", "ddq", "tau")]
    assert order == sorted(order)
    line = next(ln for ln in md.splitlines() if ln.startswith("| `Y.object.z`"))
    assert f"{cmp.row('Y.object.z').overall.max_abs:.3e}" in line and "| m |" in line
    assert "±0.001 s" in md
    paths = write(cmp, tmp_path / "cmp")
    data = json.loads(paths["json"].read_text())
    assert data == json.loads(cmp.to_json())
    got = next(r for r in data["rows"] if r["name"] == "F.arm2.z")
    assert got["phases"]["motion"]["max_abs"] == cmp.row("F.arm2.z").phases["motion"].max_abs
    assert paths["markdown"].read_text() == md
    assert sorted(p.name for p in (tmp_path / "cmp").iterdir()) == ["comparison.json",
                                                                      "comparison.md"]


@pytest.mark.slow  # its fast twin: tests/cli/test_cli.py asserts the row in every compare
def test_the_realizability_row_is_the_forward_simulations_verdict():
    """``ocp compare``'s row "realizable": per run, the largest deviation of the simulation of
    ocp.outputs.simulate (called here on its own) against the tolerance; a run the simulation
    cannot take (no torques) says why instead."""
    from closed_forms import MODELS
    from ocp.outputs.realizability import realizability
    from ocp.outputs.simulate import simulate
    from ocp.pipeline import solve, system_of
    from ocp.spec import load

    spec = load(MODELS / "planar_two_arm.yaml")
    system, nom = system_of(spec), solve(spec, method="book")
    bare = solve(spec, method="book", joints=False)
    ok = realizability(system, nom, kp=2000.0, kd=100.0)
    want = max(simulate(system, nom, kp=2000.0, kd=100.0).deviation.values())
    assert ok["simulated"] and ok["follows_nominal"] and ok["max_deviation"] == pytest.approx(want, rel=1e-12)
    assert want < 1e-6
    strict = realizability(system, nom, kp=2000.0, kd=100.0, tolerance=want / 2)
    assert not strict["follows_nominal"] and "strays" in strict["verdict"]
    none = realizability(system, bare)
    assert not none["simulated"] and "no torques" in none["verdict"]
    cmp_ = compare(nom, nom, labels=("book", "again"), realizable=(ok, none))
    row = next(line for line in cmp_.to_markdown().splitlines() if line.startswith("| realizable"))
    assert f"pass: {want:.3g}" in row and "<= 0.001, kp 2000, kd 100" in row and "not simulated" in row
    assert json.loads(cmp_.to_json())["info"]["realizability"]["book"]["follows_nominal"] is True

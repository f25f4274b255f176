"""The collocation output's rates from the rows (ocp.methods.collocation.rates) against independent references.

Without damping and with massless contacts every unknown is algebraic: the nodes' positions
follow from the prescribed motion and forces alone (docs/examples.md), so their velocities and
accelerations, taken by implicit differentiation of the rows, must be the book method's (Newton
solves and its own implicit differentiation) on any mesh, however coarse: the polynomials carry
no information the output uses.
"""
from __future__ import annotations

import numpy as np
import pytest

from collocation_setup import collocation_run
from conftest import MODELS, spec_data
from ocp.methods.collocation.rates import output_trajectories
from ocp.pipeline import solve
from ocp.spec import parse
from ocp.spec.trajectory import grid


@pytest.mark.parametrize("name, dt", [("book_linear", 0.01), ("planar_two_arm", 0.02)])
def test_algebraic_nodes_take_the_books_rates_on_a_coarse_mesh(name, dt):
    data = spec_data(name)
    data["dt"] = dt
    spec = parse(data, MODELS)
    book = solve(spec, method="book")
    coll = solve(spec, method="collocation", intervals=12)  # a few intervals per phase
    kinds = set()
    for c, ref in book.columns.items():
        scale = max(float(np.abs(ref).max()), 1e-9)
        assert np.abs(coll[c] - ref).max() <= 1e-10 * scale, c
        kinds.add(c.split(".")[0])
    assert {"Y", "dY", "ddY", "F", "ddq", "tau"} <= kinds


def test_every_equation_row_holds_at_every_output_sample():
    """Damped example (order-1 nodes) on a coarse mesh: the output's Newton residual, recomputed
    numerically from its columns, vanishes at every sample, phase starts (interval starts, where a
    polynomial's rates are worst) included; the raw polynomials miss by far more there."""
    data = spec_data("book_linear_damped")
    data["dt"] = 0.01
    spec = parse(data, MODELS)
    r = collocation_run(spec, intervals=40)
    t, _ = grid(spec)
    out = output_trajectories(r.dae, r.tr, r.w, t)
    raw = r.trajectories(t)
    rows = r.dae.L.eq_rows
    scale = float(np.abs(out.Fc).max())
    assert np.abs(out.R[:, rows]).max() < 1e-12 * scale
    assert np.abs(raw.R[:, rows]).max() > 1e-6 * scale
    starts = np.searchsorted(t, [t0 for t0, _ in spec.phase_times()])
    assert np.all(np.abs(out.R[starts][:, rows]) < 1e-12 * scale)

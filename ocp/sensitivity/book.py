"""The book nominal's node-column sensitivities (see :mod:`ocp.book.sensitivity`)."""
from __future__ import annotations

from ..parameters import Parameters
from ..spec import Spec


def book_node_sensitivities(spec: Spec, theta: Parameters):
    """(nominal, ∂columns/∂θ as (M, k) arrays, units) of the book method."""
    from ..book import solve_book
    from ..book.sensitivity import book_sensitivities

    nominal = solve_book(spec)
    columns = book_sensitivities(spec, theta)
    return nominal, columns, {c: nominal.units[c] for c in columns}

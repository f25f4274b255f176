"""The book nominal's node-column sensitivities (see :mod:`ocp.book.sensitivity`)."""
from __future__ import annotations

from ..parameters import Parameters
from ..spec import Spec


def book_node_sensitivities(spec: Spec, theta: Parameters):
    """(nominal, ∂columns/∂θ as (M, k) arrays, units) of the book method."""
    from ..book import solve_book
    from ..book.sensitivity import book_sensitivities
    from ..elastic import build
    from ..solve import checked

    model = build(spec)
    nominal = checked(spec, model, solve_book(spec, model=model), "book", joints=False)  # as ocp solve checks it
    columns = book_sensitivities(spec, theta)
    return nominal, columns, {c: nominal.units[c] for c in columns}

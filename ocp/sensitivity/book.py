"""The book nominal's node-column sensitivities (see :mod:`ocp.book.sensitivity`)."""
from __future__ import annotations

from ..parameters import Parameters
from ..spec import Spec


def book_node_sensitivities(spec: Spec, theta: Parameters):
    """(nominal, ∂columns/∂θ as (M, k) arrays, units) of the book method."""
    from ..book import nominal_of_arrays
    from ..book.sensitivity import book_sensitivities
    from ..solve import checked

    # one book solve: its arrays make the nominal (the model in theta has the spec's numeric Functions)
    columns, arrays, model = book_sensitivities(spec, theta, return_arrays=True)
    nominal = checked(spec, model, nominal_of_arrays(spec, model, arrays), "book", joints=False)  # as ocp solve
    return nominal, columns, {c: nominal.units[c] for c in columns}

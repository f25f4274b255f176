"""The methods, as plug-ins: one registered object per method, and the one place their names are
compared.

Every caller (:func:`ocp.pipeline.solve`, :func:`ocp.outputs.sensitivity.sensitivities`, the sweep, the
command line) asks :func:`get` for a :class:`Method` and calls it, instead of comparing a
method's name with a string: a new method is one more object in ``_REGISTRY``, and the
command line's ``--method`` choices are :func:`names`.

A method's options are keyword arguments of ``solve`` (``solve(spec, "collocation",
intervals=10)``); :meth:`Method.check` refuses the ones it does not take, by name, before any
work is done (the book takes none), and :meth:`Method.options` gives them validated against
the spec.  Module level imports nothing heavy: the command line's parser reads :func:`names`.
"""
from __future__ import annotations

import difflib
from typing import Protocol, runtime_checkable

from ocp.errors import SpecError

__all__ = ["Book", "Collocation", "Method", "get", "names"]


@runtime_checkable
class Method(Protocol):
    """What a method is to the pipeline.

    Attributes
    ----------
    name : str
        The name of ``--method`` and of ``Meta.method``.
    option_names : frozenset of str
        The keyword options :meth:`solve` takes (empty: none).
    reuses_builds : bool
        The sweep builds one problem per structure and re-solves it per variant
        (:func:`ocp.outputs.sweep.reuse.solve_variant`) rather than solving each variant on its own.
    """

    name: str
    option_names: frozenset
    reuses_builds: bool

    @property
    def accepts_options(self) -> bool: ...

    def check(self, options: dict) -> None: ...

    def options(self, spec, **overrides): ...

    def distributes(self, spec, options: dict) -> bool: ...

    def solve(self, spec, model=None, **options): ...

    def sensitivities(self, spec, theta, **options): ...


class _Base:
    """The option check every method shares (a method names what it takes in ``option_names``)."""

    name = ""
    option_names: frozenset = frozenset()
    reuses_builds = False

    @property
    def accepts_options(self) -> bool:
        """Whether :meth:`solve` takes any keyword option (the command line passes its own only then)."""
        return bool(self.option_names)

    def check(self, options: dict) -> None:
        """Refuse an option this method does not take, naming it and the method.

        Raises
        ------
        SpecError
            ``path`` is the option; the message names the method and what it takes.
        """
        for key in options:
            if key in self.option_names:
                continue
            if not self.option_names:
                takers = [m.name for m in _REGISTRY.values() if key in m.option_names]
                where = f" ({' and '.join(map(repr, takers))} takes it)" if takers else ""
                raise SpecError(key, f"the {self.name!r} method takes no options, got {key!r}{where}")
            close = difflib.get_close_matches(key, sorted(self.option_names), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise SpecError(key, f"the {self.name!r} method takes no option {key!r}{hint} "
                                 f"(it takes {', '.join(sorted(self.option_names))})")

    def distributes(self, spec, options: dict) -> bool:
        """Whether ``forces: distributed`` phases are prescribed (:mod:`ocp.distribution`) before it runs."""
        return True


class Book(_Base):
    """The textbook's stepwise algorithms (:mod:`ocp.methods.book`): no options, no NLP."""

    name = "book"

    def options(self, spec, **overrides) -> dict:
        """The book's options: none (``overrides`` must be empty)."""
        self.check(overrides)
        return {}

    def solve(self, spec, model=None, **options):
        """The book nominal (:func:`ocp.methods.book.solve_book`), without joints."""
        self.check(options)
        from ocp.methods.book import solve_book

        return solve_book(spec, model=model)

    def sensitivities(self, spec, theta, **options):
        """(nominal, ∂columns/∂θ, units): the book's own steps differentiated
        (:func:`ocp.methods.book.sensitivity.book_node_sensitivities`)."""
        self.check(options)
        from ocp.methods.book.sensitivity import book_node_sensitivities

        return book_node_sensitivities(spec, theta)


class Collocation(_Base):
    """CasADi direct collocation (:mod:`ocp.methods.collocation`): its options are the fields of the
    spec's ``collocation:`` mapping (:class:`ocp.spec.options.CollocationSpec`)."""

    name = "collocation"
    reuses_builds = True

    @property
    def option_names(self) -> frozenset:
        from ocp.spec.options import CollocationSpec

        return frozenset(CollocationSpec.model_fields)

    def options(self, spec, **overrides):
        """The spec's collocation options with ``overrides`` applied and validated with the spec
        (:func:`ocp.spec.with_collocation`)."""
        self.check(overrides)
        from ocp.spec import with_collocation

        return with_collocation(spec, **overrides).collocation if overrides else spec.collocation

    def distributes(self, spec, options: dict) -> bool:
        """Not in optimal mode: the follower forces of motion phases are the NLP's own unknowns there."""
        return options.get("mode", spec.collocation.mode) != "optimal"

    def solve(self, spec, model=None, **options):
        """The collocation nominal (:func:`ocp.methods.collocation.solve_collocation`), without joints."""
        self.check(options)
        from ocp.methods.collocation import solve_collocation
        from ocp.model.elastic import build
        from ocp.model.system import assemble
        from ocp.model.task import Task

        system = assemble(spec, model if model is not None else build(spec))
        return solve_collocation(Task(system), self.options(spec, **options))

    def sensitivities(self, spec, theta, **options):
        """(nominal, ∂columns/∂θ, units): the implicit-function theorem on the solved NLP
        (:func:`ocp.methods.collocation.sensitivity.collocation_sensitivities`)."""
        self.check(options)
        from ocp.methods.collocation.sensitivity import collocation_sensitivities
        from ocp.model.elastic import build
        from ocp.model.system import assemble
        from ocp.model.task import Task

        return collocation_sensitivities(Task(assemble(spec, build(spec, theta))), self.options(spec, **options))


_REGISTRY: dict[str, Method] = {m.name: m for m in (Book(), Collocation())}


def names() -> tuple[str, ...]:
    """The registered methods' names, in registration order (the book, the reference, first)."""
    return tuple(_REGISTRY)


def get(name: str) -> Method:
    """The method registered as ``name``.

    Raises
    ------
    SpecError
        No such method (``path`` "method"): the message names it, the known names and the
        nearest one.
    """
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        close = difflib.get_close_matches(str(name), names(), n=1, cutoff=0.5)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise SpecError("method", f"unknown method {name!r}{hint} (known: {', '.join(names())})") from None

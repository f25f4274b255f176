"""The methods, as plug-ins: one registered object per method, and the one place their names are
compared.

Every caller (:func:`ocp.pipeline.solve`, :func:`ocp.pipeline.node_sensitivities`, the sweep, the
command line) asks :func:`get` for a :class:`Method` and calls it, instead of comparing a
method's name with a string: a new method is one more object in ``_REGISTRY``, and the
command line's ``--method`` choices are :func:`names`.

A method solves a :class:`~ocp.model.task.Task` (the system built once, the load distribution's
forces in it) with its options, and knows nothing of the spec.  Its options are keyword
arguments of ``solve`` (``solve(spec, "collocation", intervals=10)``); :meth:`Method.check`
refuses the ones it does not take, by name, before any work is done (the book takes none), and
``options_section`` names the spec's section that holds them, which :mod:`ocp.pipeline` alone
resolves (validated with the spec) into the ``options`` the method is handed.  Module level
imports nothing heavy: the command line's parser reads :func:`names`.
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
    options_section : str or None
        The spec's section holding the method's options (``"collocation"``), None when it takes
        none: :mod:`ocp.pipeline` resolves ``options`` from it.
    reuses_builds : bool
        The sweep builds one problem per structure and re-solves it per variant
        (:func:`ocp.outputs.sweep.reuse.solve_variant`) rather than solving each variant on its own.
    """

    name: str
    option_names: frozenset
    options_section: str | None
    reuses_builds: bool

    @property
    def accepts_options(self) -> bool: ...

    def check(self, overrides: dict) -> None: ...

    def distributes(self, options) -> bool: ...

    def starts_from_book(self, options) -> bool: ...

    def solve(self, task, options): ...

    def sensitivities(self, task, options): ...


class _Base:
    """The option check every method shares (a method names what it takes in ``option_names``)."""

    name = ""
    option_names: frozenset = frozenset()
    options_section: str | None = None
    reuses_builds = False

    @property
    def accepts_options(self) -> bool:
        """Whether :meth:`solve` takes any keyword option (the command line passes its own only then)."""
        return bool(self.option_names)

    def check(self, overrides: dict) -> None:
        """Refuse an option this method does not take, naming it and the method.

        Raises
        ------
        SpecError
            ``path`` is the option; the message names the method and what it takes.
        """
        for key in overrides:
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

    def distributes(self, options) -> bool:
        """Whether ``forces: distributed`` phases get their forces from :mod:`ocp.distribution`
        (a force schedule in the task) before the method runs."""
        return True

    def starts_from_book(self, options) -> bool:
        """Whether :meth:`solve` takes the book nominal of the same task (with joints) as its
        ``guess`` (the pipeline computes it, the methods importing nothing of each other)."""
        return False


class Book(_Base):
    """The textbook's stepwise algorithms (:mod:`ocp.methods.book`): no options, no NLP."""

    name = "book"

    def solve(self, task, options=None):
        """The book nominal of ``task`` (:func:`ocp.methods.book.solve_book`), without joints."""
        from ocp.methods.book import solve_book

        return solve_book(task)

    def sensitivities(self, task, options=None):
        """(nominal, ∂columns/∂θ, units) of a task whose system has parameters: the book's own
        steps differentiated (:func:`ocp.methods.book.sensitivity.book_node_sensitivities`)."""
        from ocp.methods.book.sensitivity import book_node_sensitivities

        return book_node_sensitivities(task)


class Collocation(_Base):
    """CasADi direct collocation (:mod:`ocp.methods.collocation`): its options are the fields of the
    spec's ``collocation:`` mapping (:class:`ocp.spec.options.CollocationSpec`)."""

    name = "collocation"
    options_section = "collocation"
    reuses_builds = True

    @property
    def option_names(self) -> frozenset:
        from ocp.spec.options import CollocationSpec

        return frozenset(CollocationSpec.model_fields)

    def distributes(self, options) -> bool:
        """Not in optimal mode: the follower forces of motion phases are the NLP's own unknowns there."""
        return options.mode != "optimal"

    def starts_from_book(self, options) -> bool:
        """In optimal mode with joint_space unless ``guess: equilibrium``: the NLP starts from the
        book nominal (:func:`ocp.methods.collocation.guess.from_nominal`)."""
        return options.mode == "optimal" and options.joint_space and options.guess != "equilibrium"

    def solve(self, task, options, guess=None):
        """The collocation nominal (:func:`ocp.methods.collocation.solve_collocation`), without joints;
        ``guess``: a nominal of the task to start from (:meth:`starts_from_book`)."""
        from ocp.methods.collocation import solve_collocation

        return solve_collocation(task, options, guess)

    def sensitivities(self, task, options):
        """(nominal, ∂columns/∂θ, units): the implicit-function theorem on the solved NLP
        (:func:`ocp.methods.collocation.sensitivity.collocation_sensitivities`)."""
        from ocp.methods.collocation.sensitivity import collocation_sensitivities

        return collocation_sensitivities(task, options)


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

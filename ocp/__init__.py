"""Nominals of multi-arm robots gripping one object through elastic interconnections.

The public names: :func:`load` a spec (YAML file or mapping) into a validated
:class:`~ocp.spec.Spec`, :func:`solve` it by a method of :mod:`ocp.methods` into a
:class:`~ocp.results.nominal.Nominal`, :func:`system_of` for the
:class:`~ocp.model.system.System` a method sees, and the errors every layer raises.  The packages are the
layers of docs/architecture.md, lowest first: ``core``, ``arms``, ``spec``, ``model``,
``results``, ``methods``, ``distribution``, ``pipeline``, ``outputs``, ``cli``.

Importing ``ocp`` loads no method and no figure code: the names below are read on first use.
"""
from __future__ import annotations

import os
import pkgutil
from importlib import metadata as _metadata

# A source checkout on sys.path (running from the repository's root) keeps the compiled bridge
# ``ocp._pinbridge`` of the installed copy importable: the package spans both folders.
__path__ = pkgutil.extend_path(__path__, __name__)

from ocp.errors import ModelError, OcpError, SolveError, SpecError  # noqa: E402

try:
    __version__ = _metadata.version("ocp-nominals")
except _metadata.PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["ModelError", "Nominal", "OcpError", "SolveError", "SpecError", "System", "__version__", "load", "solve",
           "system_of"]


def load(path):
    """A validated spec from a YAML file (:func:`ocp.spec.load`; :func:`ocp.spec.parse` takes a mapping)."""
    from ocp.spec import load as _load

    return _load(path)


def solve(spec, method: str = "book", joints: bool = True, **options):
    """The nominal of a spec by a registered method (:func:`ocp.pipeline.solve`)."""
    from ocp.pipeline import solve as _solve

    return _solve(spec, method=method, joints=joints, **options)


def system_of(spec):
    """The :class:`~ocp.model.system.System` of a spec or a YAML file, built once
    (:func:`ocp.pipeline.system_of`)."""
    from ocp.pipeline import system_of as _system_of

    return _system_of(load(spec) if isinstance(spec, (str, os.PathLike)) else spec)


def __getattr__(name: str):
    # the result and system types, without importing CasADi at ``import ocp``
    if name == "Nominal":
        from ocp.results.nominal import Nominal

        return Nominal
    if name == "System":
        from ocp.model.system import System

        return System
    raise AttributeError(f"module 'ocp' has no attribute {name!r}")

"""The project's error hierarchy.

Every user-facing failure is one of these.  ``SpecError`` names the YAML path of the offending
entry, ``ModelError`` names the model part (arm, node, time), ``SolveError`` carries the partial
result so that nothing computed is lost.
"""
from __future__ import annotations


class OcpError(Exception):
    """Base class of all errors raised by this package."""


class SpecError(OcpError, ValueError):
    """A spec (YAML) is invalid.  ``path`` is the dotted YAML path, e.g. ``phases[1].t_end``."""

    def __init__(self, path: str, message: str):
        self.path = path
        self.message = message
        super().__init__(f"{path}: {message}" if path else message)


class ModelError(OcpError):
    """The model cannot do what is asked (singular leader block, target out of reach, ...)."""


class SolveError(OcpError):
    """A method failed.  ``partial`` holds whatever was computed (may be None)."""

    def __init__(self, message: str, partial=None, status=None):
        self.partial = partial
        self.status = status
        super().__init__(message)

"""The spec's value types: the base of every spec model and its field types (numbers, names,
matrices, profiles), each refusing what strict YAML reading lets through (see :mod:`ocp.spec.model`)."""
from __future__ import annotations

from typing import Annotated, Literal, Optional, Union

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field

from ocp.core.names import check_name, check_spec_name
from ocp.core.profiles import Profile, _coerce
from ocp.core.yamlio import NUMBER

Space = Literal["line", "planar", "spatial"]
# the coordinate tables are the Space's (ocp.core.space, the bottom layer)


def _number(value):
    """Before strict validation: a boolean is not a number; a number written as a string by a
    YAML 1.1 reader (PyYAML reads ``20.0e3`` as a string) is read as YAML 1.2 reads it."""
    if isinstance(value, bool):
        raise ValueError("expected a number, got a boolean")
    if isinstance(value, str) and NUMBER.fullmatch(value.strip()):
        return float(value)
    return value


#: A finite real number (int or float; not a boolean, not a string such as ``yes`` or ``1:30``).
Scalar = Annotated[float, BeforeValidator(_number), Field(allow_inf_nan=False)]
Triple = Annotated[list[Scalar], Field(min_length=3, max_length=3)]
#: A node, contact, arm or phase name (see :mod:`ocp.core.names`).
Name = Annotated[str, AfterValidator(check_name)]
#: The spec's own name: free text of printable characters (see :func:`ocp.core.names.check_spec_name`).
SpecName = Annotated[str, AfterValidator(check_spec_name)]
#: Largest integer a field handed to a solver's C ``int`` may hold (IPOPT's and fatrop's ``Index``).
INT32_MAX = 2**31 - 1
Matrixish = Union[Scalar, list[Scalar], list[list[Scalar]]]
ProfileField = Annotated[Optional[Profile], BeforeValidator(_coerce)]


class Strict(BaseModel):
    """Base of every spec model: unknown keys refused, frozen, no inf/NaN."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

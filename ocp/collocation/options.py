"""The ``collocation:`` section of a spec (options of the collocation method)."""
from __future__ import annotations

from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field


class CollocationSpec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    scheme: Literal["radau", "legendre"] = "radau"
    degree: int = Field(3, ge=1, le=9)
    intervals: Optional[int] = Field(None, gt=0, description="mesh intervals over the whole horizon; default: one per output step")
    mode: Literal["feasibility", "optimal"] = "feasibility"
    solver: Literal["ipopt", "fatrop", "proxqp"] = "ipopt"
    tol: float = Field(1e-10, gt=0)
    max_iter: int = Field(500, gt=0)

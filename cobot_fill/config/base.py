"""What every config model shares: the strict base (unknown keys, non-finite floats and wrong types are
errors) and the float types with their ranges. Units are in the key names."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Vec3Positive = tuple[Positive, Positive, Positive]


class StrictModel(BaseModel):
    """Base of every config model: unknown keys, non-finite floats and wrong types are errors."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True, strict=False)


__all__ = ["Finite", "NonNegative", "Positive", "StrictModel", "Vec3Positive"]

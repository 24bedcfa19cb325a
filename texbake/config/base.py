"""The base of every config node, and value types shared by several nodes."""

import math
from typing import Annotated

from pydantic import AfterValidator, BaseModel, ConfigDict, Field


class StrictModel(BaseModel):
    """A config node: immutable, unknown keys rejected, attribute docstrings as key docs.

    Numbers must be finite: NaN and infinity are refused everywhere (`.nan`, `.inf` in YAML).
    """

    model_config = ConfigDict(extra="forbid", frozen=True, use_attribute_docstrings=True, allow_inf_nan=False)


def _nonzero(v: tuple[float, float, float]) -> tuple[float, float, float]:
    if math.hypot(*v) < 1e-12:
        raise ValueError("a direction must not be the zero vector")
    return v


Direction = Annotated[tuple[float, float, float], AfterValidator(_nonzero)]
"""A 3D direction (any length but zero)."""

Seed = Annotated[int, Field(ge=0, lt=2**63)]
"""A random seed: a whole number from 0 to 2^63 - 1."""

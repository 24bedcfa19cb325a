"""The base of every config node, and value types shared by several nodes."""

import dataclasses
import math
from typing import Annotated, Any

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


def plain_record(model: type[BaseModel], module: str, leave_out: tuple[str, ...] = ()) -> type:
    """The frozen dataclass an engine reads in place of config model `model`: its name, its fields in order
    (less `leave_out`), no pydantic; `module` names where it stands for the model."""
    fields = [(name, Any) for name in model.model_fields if name not in leave_out]
    made = dataclasses.make_dataclass(model.__name__, fields, frozen=True)
    made.__doc__, made.__module__ = model.__doc__, module
    return made

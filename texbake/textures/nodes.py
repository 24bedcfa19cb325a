"""Texture nodes as the engine evaluates them: frozen records made from the config's node models.

The config validates a node (texbake.config.textures); `record` turns it, and every node, transform
and parameter nested in it, into plain frozen dataclasses with the same field names, so the graph
never touches a pydantic model. Lists become tuples.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

from pydantic import BaseModel


@functools.cache
def record_type(model: type) -> type:
    """The frozen dataclass that stands for config model `model` (same name, same fields, in order)."""
    fields = [(name, Any) for name in model.model_fields]  # type: ignore[attr-defined]  # a config model
    made = dataclasses.make_dataclass(model.__name__, fields, frozen=True)
    made.__doc__ = model.__doc__
    made.__module__ = __name__
    return made


def record(value: Any) -> Any:
    """`value` with every config model in it (nodes, transforms, turbulence) made a record."""
    if isinstance(value, BaseModel):
        kind = type(value)
        return record_type(kind)(**{name: record(getattr(value, name)) for name in kind.model_fields})
    if isinstance(value, (list, tuple)):
        return tuple(record(v) for v in value)
    if isinstance(value, dict):
        return {k: record(v) for k, v in value.items()}
    return value

"""Texture nodes as the engine evaluates them: frozen records made from the config's node models.

The config validates a node (texbake.config.textures); `record` turns it, and every node, transform
and parameter nested in it, into plain frozen dataclasses with the same field names, so the graph
never touches a pydantic model. Lists become tuples.
"""

from __future__ import annotations

import functools
from typing import Any

from pydantic import BaseModel

from texbake.config.base import plain_record


@functools.cache
def record_type(model: type) -> type:
    """The frozen dataclass that stands for config model `model` (same name, same fields, in order)."""
    return plain_record(model, __name__)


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

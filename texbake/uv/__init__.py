"""UV layouts: the mesh's own UVs, or a new xatlas unwrap (run out of process)."""

from texbake.uv.layout import UVLayout, existing_layout
from texbake.uv.unwrap import unwrap

__all__ = ["UVLayout", "existing_layout", "unwrap"]

"""Texture evaluation: image and procedural node graphs on arrays of samples.

`evaluate_texture(spec, uv=..., position=..., normal=...)` evaluates the same
mapping a YAML `textures:` node holds (nested nodes inline) and returns (N, C).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from texbake.textures.nodes import record


def __getattr__(name: str) -> Any:
    """`Samples` and `evaluate` from the graph module, imported when first asked for (it imports numba)."""
    if name in ("Samples", "evaluate"):
        from texbake.textures import graph

        return getattr(graph, name)
    raise AttributeError(f"module 'texbake.textures' has no attribute {name!r}")


def parse_node(spec: Mapping[str, Any]) -> Any:
    """Validate a texture node mapping into its typed model (ConfigError when invalid)."""
    from pydantic import TypeAdapter, ValidationError

    from texbake.config.textures import TextureNode
    from texbake.errors import ConfigError

    try:
        return TypeAdapter(TextureNode).validate_python(dict(spec))
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        where = ".".join(str(p) for p in err["loc"])
        raise ConfigError(f"texture {where}: {err['msg']}") from None


def evaluate_texture(
    spec: Mapping[str, Any],
    uv: np.ndarray | None = None,
    position: np.ndarray | None = None,
    normal: np.ndarray | None = None,
    *,
    duv: np.ndarray | None = None,
    dposition: np.ndarray | None = None,
    textures: Mapping[str, Mapping[str, Any]] | None = None,
    base_dir: str | Path = ".",
) -> np.ndarray:
    """Evaluate a texture node at N samples.

    Parameters
    ----------
    spec : mapping
        A texture node as in YAML, e.g. ``{"type": "perlin", "coords": "position"}``.
    uv : (N, 2) float, optional
    position, normal : (N, 3) float, optional
    duv : (N, 4) float, optional
        UV footprint per sample (du/dx, dv/dx, du/dy, dv/dy); drives mipmaps and band-limiting.
    dposition : (N, 6) float, optional
        Position footprint per sample (dP/dx, dP/dy).
    textures : mapping, optional
        Named nodes that string values in `spec` refer to.
    base_dir : path
        Folder relative image paths are resolved against.

    Returns
    -------
    (N, C) float64, scene-linear; C = 1 for scalar nodes, 3 for colors.
    """
    from texbake.textures.graph import Samples, evaluate

    node = record(parse_node(spec))
    named = {k: record(parse_node(v)) for k, v in (textures or {}).items()}
    samples = Samples(
        uv=uv, position=position, normal=normal, duv=duv, dposition=dposition, base_dir=Path(base_dir), named=named
    )
    return evaluate(node, samples)


__all__ = ["Samples", "evaluate", "evaluate_texture", "parse_node"]

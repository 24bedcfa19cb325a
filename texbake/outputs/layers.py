"""Multi-layer EXRs (`bake.layers`): several maps of a mesh as named layers of one file.

Each layer is its map finished again for a float file: color in the working space (or the map's own
declared space), unit vectors raw in [-1, 1] (what Nuke's and Houdini's `N` holds), data as baked, padded
as the map is. Channels are `name.R/G/B/A` for color and data, `name.X/Y/Z` for vectors and positions,
`name.Y` for one channel.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from texbake.bake.maps import BakeContext, MapKind
from texbake.domains import Domain
from texbake.io.atomic import OutputSet
from texbake.io.images import channel_names, write_layers
from texbake.outputs.encode import Coverage
from texbake.outputs.maps import StoredMap, finish_map
from texbake.summary import OutputInfo


@dataclass(frozen=True)
class Layer:
    """One finished layer: its name, its channels' names and what it stores."""

    name: str
    channels: tuple[str, ...]
    stored: StoredMap
    map_type: str


def finish_layer(
    image: np.ndarray,
    valid: np.ndarray | None,
    coverage: Coverage,
    kind: MapKind,
    spec: Any,
    layer: Any,
    final: Path,
    ctx: BakeContext,
    metadata: dict[str, str],
) -> Layer:
    """A map's main output (baked values on the Surface's grid, (factor H, factor W, C)) finished as layer
    `layer` (a LayerMap) of the EXR `final`: float storage of `layer.pixel_type`, unit vectors raw."""
    update: dict[str, Any] = {"pixel_type": layer.pixel_type, "encoding": None, "output": str(final)}
    fields = type(spec).model_fields
    if "float_encoding" in fields:
        update["float_encoding"] = "raw"
    if "coverage_alpha" in fields:
        update["coverage_alpha"] = False  # a layer holds the map's own channels
    own = spec.model_copy(update=update)
    stored = finish_map(image, valid, coverage, kind, own, "output", final, ctx, metadata)
    vectors = stored.domain.is_vector or (stored.domain == Domain.SIGNED and stored.stored.shape[2] == 3)
    channels = ("X", "Y", "Z")[: stored.stored.shape[2]] if vectors else channel_names(stored.stored.shape[2])
    return Layer(layer.name or spec.layer_name(), channels, stored, spec.type)


def write_layer_file(
    final: Path, layers: list[Layer], compression: str, metadata: dict[str, str], outputs: OutputSet
) -> OutputInfo:
    """Write the layers into one EXR of the output set; `texbake:layers` says, per layer, its map type,
    value domain, color space and channels."""
    described = [
        {
            "name": layer.name,
            "map": layer.map_type,
            "domain": layer.stored.domain.value,
            "colorspace": layer.stored.info.colorspace,
            "channels": [f"{layer.name}.{c}" for c in layer.channels],
        }
        for layer in layers
    ]
    attributes = {**metadata, "texbake:layers": json.dumps(described, sort_keys=True)}
    write_layers(
        outputs.path(final),
        [(layer.name, layer.channels, layer.stored.stored, layer.stored.info.pixel_type) for layer in layers],
        compression=compression,
        metadata=attributes,
    )
    height, width = layers[0].stored.stored.shape[:2]
    channels = sum(len(layer.channels) for layer in layers)
    return OutputInfo(
        str(final),
        "layers",
        width,
        height,
        channels,
        "/".join(sorted({layer.stored.info.pixel_type for layer in layers})),
        None,
    )

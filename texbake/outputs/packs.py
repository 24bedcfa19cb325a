"""Channel packing: channels of baked maps, texture nodes and constants in one data image (`bake.pack`).

Conventions: a map's channel is taken as its file stores it (already filled and padded, with its own
background beyond the margin; AO in [0, 1]); a texture node's as linear values averaged over the texel's
supersamples and padded by the job's margin like a data map; the packed image is data (`Raw`: never
color-converted).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from texbake.bake.maps import BakeContext, evaluate_surface
from texbake.bake.surface import Surface
from texbake.config.schema import MapChannel, PackSpec, TextureChannel
from texbake.domains import default_pixel_type
from texbake.errors import JobError
from texbake.io.color import DATA
from texbake.outputs.containers import GPU_FORMATS, format_of, settings_of
from texbake.outputs.encode import Coverage, finish, margin_texels, resolve
from texbake.outputs.maps import StoredMap
from texbake.summary import OutputInfo

# Value of a preset role nobody gave: occlusion falls back to the job's `ao` map (see `_default`).
_ROLE_DEFAULTS = {"occlusion": 1.0, "roughness": 1.0, "smoothness": 1.0, "metallic": 0.0, "detail": 1.0}


def _default(role: str, maps: dict[str, StoredMap]) -> Any:
    """What a preset role holds when the pack does not say: the `ao` map for occlusion, else a constant."""
    if role == "occlusion" and "ao" in maps:
        return "ao"
    return _ROLE_DEFAULTS.get(role, 0.0)


def _channel(
    source: Any,
    maps: dict[str, StoredMap],
    surface: Surface,
    coverage: Coverage,
    ctx: BakeContext,
    shape: tuple[int, int],
) -> np.ndarray:
    """One (H, W) channel from a constant, a map's stored channel or a texture node's."""
    if isinstance(source, (int, float)):
        return np.full(shape, float(source), np.float32)
    if isinstance(source, str):
        source = MapChannel(map=source)
    value: np.ndarray
    if isinstance(source, MapChannel):
        stored = maps[source.map].stored
        if source.channel >= stored.shape[2]:
            raise JobError(
                f"bake.pack: map '{source.map}' has {stored.shape[2]} channel(s), not channel {source.channel}"
            )
        value = stored[..., source.channel]
    else:
        assert isinstance(source, TextureChannel)
        texels = evaluate_surface(ctx.job.textures[source.texture], surface, ctx)
        if source.channel >= texels.shape[1]:
            raise JobError(
                f"bake.pack: texture '{source.texture}' has {texels.shape[1]} channel(s), not channel {source.channel}"
            )
        image, _ = resolve(surface.to_image(texels[:, source.channel : source.channel + 1]), coverage, None)
        value = finish(
            np.array(image, np.float32),
            coverage.texels,
            coverage,
            0.0,
            margin_texels(ctx.job.bake),
            fill=ctx.job.bake.fill,
        )[..., 0]
    return (1.0 - value) if source.invert else value


def finish_pack(
    pack: PackSpec,
    maps: dict[str, StoredMap],
    surface: Surface,
    coverage: Coverage,
    ctx: BakeContext,
    final: Path,
    metadata: dict[str, str],
) -> StoredMap:
    """The packed image of one mesh, ready to write.

    Parameters
    ----------
    maps : dict
        The mesh's finished maps by type (the first of each type).
    """
    shape = coverage.texels.shape
    planes = []
    for role, source in pack.channels():
        value = _channel(_default(role, maps) if source is None else source, maps, surface, coverage, ctx, shape)
        planes.append(1.0 - value if role == "smoothness" else value)  # unity_mask: smoothness = 1 - roughness
    # Map channels come padded (with their own background), texture channels are padded above.
    stored = np.ascontiguousarray(np.stack(planes, axis=-1), dtype=np.float32)
    pixel_type = pack.pixel_type or default_pixel_type(str(final))
    height, width = shape
    info = OutputInfo(str(final), f"pack:{pack.preset or 'channels'}", width, height, stored.shape[2], pixel_type, DATA)
    compression = pack.compression if final.suffix.lower() == ".exr" else None
    texture = settings_of(pack.encoding) if pack.encoding or format_of(final) in GPU_FORMATS else None
    attributes = {**metadata, "texbake:map": "pack", "texbake:pack": ",".join(role for role, _ in pack.channels())}
    return StoredMap(info, stored, stored, compression, attributes, texture, "data", ctx.job.color.config)

"""Keys every map type shares, and the table of map types' config models.

A map type is one module (texbake/bake/kinds/): its model, a subclass of `MapOutput` with a
`type: Literal["name"]` field, declares its keys, value domain and channels; its baker registers the
model here (texbake.bake.maps.map_type). `texbake.config.schema.job_model` makes the union of
`bake.maps` from this table, so this layer never imports the map types themselves.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, ClassVar, Literal, Union, get_args

from pydantic import Discriminator, Field, Tag

from texbake.config.base import StrictModel
from texbake.config.inputs import MeshPath
from texbake.domains import Domain

PixelType = Literal["uint8", "uint16", "half", "float"]
ExrCompression = Literal["none", "rle", "zips", "zip", "piz", "pxr24", "b44", "b44a", "dwaa", "dwab"]


class TextureEncoding(StrictModel):
    """How a map becomes an engine-ready texture file (MIP levels, tiles, GPU codec); the same options as
    `texbake texture convert`. A map written to .tx, .dds or .ktx2 gets them by default."""

    mips: bool = True
    """Write the whole MIP chain, filtered by the map's rule (color in linear light, normals renormalized,
    IDs point-sampled)."""

    codec: Literal["etc1s", "uastc", "bc1", "bc3", "bc4", "bc5", "bc6h", "bc7"] | None = None
    """GPU codec of .dds / .ktx2 files; default: bc7 (DDS) or uastc (KTX2) for color, bc5 for DDS
    normals, bc4 for one channel, bc6h for HDR color."""

    quality: Literal["fast", "basic", "slow"] = "basic"
    """Encoder effort."""

    filter: Literal["box", "triangle", "gaussian", "catmull-rom", "mitchell", "lanczos3", "blackman-harris"] = (
        "lanczos3"
    )
    """Filter of the MIP levels (OIIO's)."""

    wrap: Literal["clamp", "repeat", "mirror", "black"] = "clamp"
    """What the filters see beyond the edges (repeat for tiling textures)."""

    tile: int = Field(default=64, ge=8, le=1024)
    """Tile size of .tx / .exr / .tif textures."""

    alpha_cutoff: float | None = Field(default=None, gt=0, lt=1)
    """Keep the alpha-test coverage at this cutoff in every level."""

    zstd: int | None = Field(default=18, ge=1, le=22)
    """Zstandard level of UASTC KTX2 files; null: none."""


class MapOutput(StrictModel):
    """Keys every map shares: where and how its image is written."""

    if TYPE_CHECKING:  # each map type's model declares it as `type: Literal[name]`
        type: str

    output: str
    """Output image path (.png, .exr, .tif, or the textures .tx, .dds, .ktx2); placeholders: {mesh}, {type},
    {width}, {height}, {config}, {frame}, {material} (the texture set: bake.texture_sets); a UDIM tile:
    <UDIM>, %(UDIM)d, {udim} or <UVTILE> (each tile of the mesh's own UVs is baked as its own image)."""

    encoding: TextureEncoding | None = None
    """Write the main output as an engine-ready texture (MIP-mapped, GPU-compressed); default for .tx,
    .dds and .ktx2 outputs."""

    pixel_type: PixelType | None = None
    """Stored pixel type; default: uint8 for PNG/TIFF, half for EXR."""

    compression: ExrCompression = "zip"
    """EXR compression."""

    def texture_names(self) -> dict[str, str]:
        """Keys of this map that name a node under `textures:`, and the names."""
        return {}

    def source_need(self) -> str | None:
        """What the map lacks without a `source` mesh ("a 'source' mesh"), or None if it needs none."""
        return None

    def declared_colorspace(self) -> str | None:
        """The color space the map's file is written in, if the config names one."""
        return None

    def domain(self) -> Domain:
        """The value domain of the main output (texbake.domains): how any file stores it."""
        return Domain.UNIT

    def channels(self) -> int:
        """Channels of the main output."""
        return 1

    def self_describing(self) -> bool:
        """Signed maps: their integer remap is fixed by the config (or not needed to read the map), so a
        file that keeps no scale/offset attributes still decodes."""
        return True

    def layer_name(self) -> str:
        """Its layer's name in a multi-layer EXR (`bake.layers`); Houdini's and Nuke's where they have one."""
        return self.type


class OffsetCage(StrictModel):
    """A cage made from the low mesh itself: every vertex pushed `offset` along the area-weighted mean
    normal of all faces at its position (xNormal's and Marmoset's averaged cage), so rays stay continuous
    across hard edges and UV seams, where rays along split normals leave gaps in the high mesh."""

    offset: float = Field(gt=0)
    """How far out the cage lies, mesh units (rays start there and reach `back` beyond the low surface)."""


def _cage_kind(value: object) -> str:
    return "mapping" if isinstance(value, (dict, OffsetCage)) else "file"


CageSpec = Annotated[
    Union[Annotated[MeshPath, Tag("file")], Annotated[OffsetCage, Tag("mapping")]],  # noqa: UP007 - tagged members
    Discriminator(_cage_kind),
]
"""A cage: a mesh file's path, or `{offset: d}` (errors name only the form that was written)."""


class Transfer(StrictModel):
    """Keys of maps whose values can come from a high-poly mesh (default: the mesh's `source`, `cage`, ...).

    Each texel casts a ray toward the high mesh (from the cage, or from `front` outside along the
    normal); the first hit is its match. Where the ray meets nothing, the closest high point is
    used instead and the texel is marked in `ray_miss`.
    """

    source: MeshPath | None = None
    """High-poly mesh the values come from, relative to the config; default: the mesh's `source`."""

    cage: CageSpec | None = None
    """Cage: a mesh file (the low mesh with vertices pushed outward: same vertex and face count) or
    `{offset: d}`, the low mesh pushed out along averaged normals. Rays start on it and run toward the low
    surface, then `back` beyond; `front` is not used. (Blender's cage extrusion is this offset; its max
    ray distance, measured from the cage, is offset + back.)"""

    front: float | None = Field(default=None, gt=0)
    """How far outside the low surface rays start (a uniform cage offset); default: the mesh's, else
    1/50 of the low mesh's diagonal."""

    back: float | None = Field(default=None, gt=0)
    """How far inside the low surface hits still count; default: the mesh's, else the same as `front`."""

    ray_miss: str | None = None
    """Also write a mask here: 1 where the ray met nothing (and `misses` decided the texel's value)."""

    misses: Literal["nearest", "fill"] = "nearest"
    """What a texel whose ray met nothing gets: `nearest`, the values of the closest high point (xNormal's
    and Marmoset's way), or `fill`, those of the nearest texels whose rays hit, spread as the margin is
    (Blender leaves misses to its margin fill)."""

    extra_outputs: ClassVar[tuple[str, ...]] = ("ray_miss",)
    """Keys naming extra output images beside `output`."""

    def takes_source(self) -> bool:
        """True if the map's values can come from a `source` mesh."""
        return True


MAP_MODELS: dict[str, type[MapOutput]] = {}
"""Every map type's config model by its `type:` name, in the order they registered."""


def register_model(name: str, model: type[MapOutput]) -> None:
    """Make `model` the config of map type `name` (its `type` field must be `Literal[name]`)."""
    if get_args(model.model_fields["type"].annotation) != (name,):
        raise TypeError(f"{model.__name__}.type must be Literal[{name!r}] to register as map type {name!r}")
    MAP_MODELS[name] = model

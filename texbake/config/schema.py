"""The typed config schema, version 1.

Every YAML key is a field here, and every field's docstring is its schema
description (`texbake schema` prints them as JSON Schema; docs/config.md is
generated from them). Unknown keys are errors. Polymorphic nodes (`textures`,
`maps`) carry a `type:` key that selects the model.

Conventions stated once:
- Paths are relative to the config file's folder.
- Colors in the config are scene-linear (Linear Rec.709), as all texbake math.
- UV (0, 0) is the bottom-left of a texture; image rows are stored top first.
"""

from __future__ import annotations

import json
from typing import Annotated, Any, ClassVar, Literal, Union

import numpy as np
from pydantic import BeforeValidator, Field, model_validator

from texbake.config.base import Seed, StrictModel
from texbake.config.envmaps import EnvmapStep, ProbeSpec
from texbake.config.impostors import ImpostorSpec
from texbake.config.inputs import ImagePath, MeshPath, OcioPath
from texbake.config.lights import Light
from texbake.config.projections import CylindricalSpec, PlanarSpec, ProjectiveSpec, SphericalSpec
from texbake.config.textures import TextureNode, Value
from texbake.domains import Domain
from texbake.rotation import euler_xyz

# Hard limits that stop a typo from asking for 100 GB before any work starts.
MAX_RESOLUTION = 16384
MAX_MARGIN = 1024


def _square(value: object) -> object:
    """Accept `1024` as shorthand for `[1024, 1024]`."""
    if isinstance(value, int) and not isinstance(value, bool):
        return (value, value)
    return value


Side = Annotated[int, Field(ge=1, le=MAX_RESOLUTION, strict=True)]
Resolution = Annotated[tuple[Side, Side], BeforeValidator(_square)]


# Meshes ---------------------------------------------------------------------


class Placement(StrictModel):
    """Where a mesh sits in the world: scaled, then rotated about X, Y, then Z, then translated; or a matrix.

    Rays, lights and world-space maps see the placed mesh; object-space maps and the output mesh keep
    the file's coordinates.
    """

    translate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Offset, in world units."""

    rotate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Degrees about the X, Y and Z axes, applied in that order."""

    scale: float | tuple[float, float, float] = 1.0
    """Uniform, or per axis; not 0."""

    matrix: tuple[tuple[float, float, float, float], ...] | None = None
    """4 x 4 world-from-object matrix (rows; column vectors, last row 0 0 0 1), instead of the keys above."""

    @model_validator(mode="after")
    def _valid(self) -> Placement:
        if self.matrix is not None:
            if self.translate != (0.0, 0.0, 0.0) or self.rotate != (0.0, 0.0, 0.0) or self.scale != 1.0:
                raise ValueError("give 'matrix' or translate/rotate/scale, not both")
            if len(self.matrix) != 4:
                raise ValueError("matrix must have 4 rows of 4 numbers")
            if tuple(self.matrix[3]) != (0.0, 0.0, 0.0, 1.0):
                raise ValueError("matrix's last row must be [0, 0, 0, 1] (affine)")
        scale = (self.scale,) * 3 if isinstance(self.scale, (int, float)) else self.scale
        if any(s == 0 for s in scale):
            raise ValueError("scale must not be 0")
        if abs(np.linalg.det(self.world_from_object()[:3, :3])) < 1e-12:
            raise ValueError("the placement matrix is singular")
        return self

    def world_from_object(self) -> np.ndarray:
        """(4, 4) float64 matrix."""
        if self.matrix is not None:
            m = np.array(self.matrix, dtype=np.float64)
        else:
            scale = (self.scale,) * 3 if isinstance(self.scale, (int, float)) else self.scale
            m = np.eye(4)
            m[:3, :3] = euler_xyz(self.rotate) @ np.diag([float(x) for x in scale])
            m[:3, 3] = self.translate
        return m


class DisplaceSpec(StrictModel):
    """Displacement mapping: the mesh subdivided and moved along its normals by a height, P' = P + scale h N."""

    texture: str
    """Name of the height node under `textures:` (its first channel), read at the subdivided vertices'
    UVs, positions and normals."""

    scale: float
    """Mesh units per unit of height."""

    subdivide: int = Field(default=3, ge=0, le=8)
    """Times each triangle is split into four before it moves."""


class MeshSpec(StrictModel):
    """One mesh of the job: a file, or a built-in primitive."""

    name: str | None = Field(default=None, pattern=r"^[A-Za-z0-9_.\-]+$")
    """Name used for `{mesh}` in output paths; default: the file stem or the primitive's name."""

    path: MeshPath | None = None
    """Mesh file (OBJ, PLY, STL, OFF, glTF, GLB), relative to the config file."""

    primitive: Literal["box", "sphere", "torus", "plane", "cylinder"] | None = None
    """A built-in unit-sized primitive instead of a file."""

    transform: Placement | None = None
    """Where the mesh sits in the world (default: as in its file)."""

    shadow_only: bool = False
    """Only occludes rays of the other meshes' bakes (a ground plane, a neighbour); gets no maps."""

    albedo: Value = 0.8
    """Diffuse reflectance seen by light-map bounces and `radiosity`: a number, a color or a texture."""

    emission: Value | None = None
    """Emitted radiance (both sides), W/(m^2 sr): a color or a texture; found by light-map rays."""

    emission_strength: float = Field(default=1.0, ge=0)
    """Multiplies `emission`."""

    source: MeshPath | None = None
    """High-poly mesh for every map of this mesh that can transfer (normal, height, ao, albedo without
    `texture`, curvature, cavity); a map's own `source` wins."""

    displace: DisplaceSpec | None = None
    """Displace this mesh by a height texture and use the result as its `source`: its normal, height, AO
    (and other transfer) maps bake the displaced detail onto the mesh as it is. The displaced mesh is
    made once per content (kept in the cache); `texbake displace` writes it to a file."""

    cage: MeshPath | None = None
    """Cage mesh for those maps (see the maps' `cage`)."""

    front: float | None = Field(default=None, gt=0)
    """Transfer ray start distance for those maps (see the maps' `front`)."""

    back: float | None = Field(default=None, gt=0)
    """Transfer ray reach inside for those maps (see the maps' `back`)."""

    pair_by_name: bool = True
    """Multi-part transfer: texels of a part named `X_low` only see the high part `X_high`."""

    @model_validator(mode="after")
    def _one_source(self) -> MeshSpec:
        if (self.path is None) == (self.primitive is None):
            raise ValueError("give exactly one of 'path' or 'primitive'")
        if self.name is not None and set(self.name) == {"."}:
            raise ValueError(f"name {self.name!r} is not a name (it would point at a folder in output paths)")
        if self.displace is not None and self.source is not None:
            raise ValueError("give 'displace' or 'source', not both: the displaced mesh is the source")
        return self

    @property
    def label(self) -> str:
        """The mesh's name for `{mesh}`."""
        if self.name:
            return self.name
        if self.path is not None:
            stem = self.path.replace("\\", "/").rsplit("/", 1)[-1]
            return stem.rsplit(".", 1)[0] if "." in stem else stem
        assert self.primitive is not None
        return self.primitive


# UV layout ------------------------------------------------------------------


class ChartOptions(StrictModel):
    """xatlas chart options (how the mesh is cut into charts); xatlas's defaults."""

    max_chart_area: float = Field(default=0.0, ge=0)
    """Largest chart area in mesh units squared; 0: no limit."""

    max_boundary_length: float = Field(default=0.0, ge=0)
    """Longest chart boundary; 0: no limit."""

    normal_deviation_weight: float = 2.0
    """Cost of faces whose normal deviates from the chart's."""

    roundness_weight: float = 0.01
    """Cost of non-round charts."""

    straightness_weight: float = 6.0
    """Cost of jagged chart boundaries."""

    normal_seam_weight: float = 4.0
    """Cost of crossing a normal seam (split normals); above 1000 normal seams are hard chart borders."""

    texture_seam_weight: float = 0.5
    """Cost of crossing an existing UV seam."""

    max_cost: float = Field(default=2.0, gt=0)
    """A chart stops growing when adding a face costs more than this."""

    max_iterations: int = Field(default=1, ge=1)
    """Rounds of chart growing and merging; more gives better charts, slower."""


class PackOptions(StrictModel):
    """xatlas pack options (how charts are placed)."""

    texels_per_unit: float = Field(default=0.0, ge=0)
    """Texel density; 0: chosen so the charts fill the target resolution."""

    bilinear: bool = True
    """Leave room for bilinear filtering around charts."""

    block_align: bool = False
    """Align charts to 4x4 blocks (block-compressed formats)."""

    brute_force: bool = False
    """Try every placement: tighter packing, much slower."""

    rotate_charts: bool = True
    """Rotate charts for a tighter fit."""

    rotate_charts_to_axis: bool = True
    """First rotate each chart to its bounding box's axis."""

    max_chart_size: int = Field(default=0, ge=0)
    """Largest chart in texels (bigger ones are scaled down); 0: no limit."""


class UVSpec(StrictModel):
    """How each mesh gets the UV layout it is baked into."""

    mode: Literal["existing", "unwrap", "planar", "cylindrical", "spherical", "projective", "box"] = "unwrap"
    """`existing`: the mesh's UVs; `unwrap`: xatlas; the others: projections (box: six planar ones, packed)."""

    padding: int = Field(default=4, ge=0, le=256)
    """Texels kept free between charts when unwrapping or packing, at the bake resolution."""

    timeout: float = Field(default=600.0, gt=0)
    """Seconds the unwrapper may run on one mesh before it is stopped and the fallback used."""

    preset: Literal["texture", "lightmap"] | None = None
    """xatlas presets: `texture` (xatlas defaults), `lightmap` (bigger charts: normal_seam_weight 1 and
    max_cost 4, since normal seams matter little for light; block-aligned and bilinear-padded packing);
    the `charts`/`pack` keys you set override them one by one."""

    charts: ChartOptions | None = None
    """xatlas chart options."""

    pack: PackOptions | None = None
    """xatlas pack options."""

    planar: PlanarSpec = PlanarSpec()
    """Parameters of `mode: planar`."""

    cylindrical: CylindricalSpec = CylindricalSpec()
    """Parameters of `mode: cylindrical`."""

    spherical: SphericalSpec = SphericalSpec()
    """Parameters of `mode: spherical`."""

    projective: ProjectiveSpec = ProjectiveSpec()
    """Parameters of `mode: projective`."""


# Maps -----------------------------------------------------------------------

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

    output: str
    """Output image path (.png, .exr, .tif, or the textures .tx, .dds, .ktx2); placeholders: {mesh}, {type},
    {width}, {height}, {config}."""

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


class Transfer(StrictModel):
    """Keys of maps whose values can come from a high-poly mesh (default: the mesh's `source`, `cage`, ...).

    Each texel casts a ray toward the high mesh (from the cage, or from `front` outside along the
    normal); the first hit is its match. Where the ray meets nothing, the closest high point is
    used instead and the texel is marked in `ray_miss`.
    """

    source: MeshPath | None = None
    """High-poly mesh the values come from, relative to the config; default: the mesh's `source`."""

    cage: MeshPath | None = None
    """Cage mesh: the low mesh with vertices pushed outward (same vertex and face count). Rays start on
    it and run toward the low surface, then `back` beyond; `front` is not used."""

    front: float | None = Field(default=None, gt=0)
    """How far outside the low surface rays start (a uniform cage offset); default: the mesh's, else
    1/50 of the low mesh's diagonal."""

    back: float | None = Field(default=None, gt=0)
    """How far inside the low surface hits still count; default: the mesh's, else the same as `front`."""

    ray_miss: str | None = None
    """Also write a mask here: 1 where the ray met nothing and the closest high point was used."""

    extra_outputs: ClassVar[tuple[str, ...]] = ("ray_miss",)
    """Keys naming extra output images beside `output`."""

    def takes_source(self) -> bool:
        """True if the map's values can come from a `source` mesh."""
        return True


class AlbedoMap(MapOutput, Transfer):
    """Base color: a texture evaluated at every texel (a color map)."""

    type: Literal["albedo"]
    """Map type."""

    texture: str | None = None
    """Name of a node under `textures:`; without it the base color is transferred from `source`."""

    source_texture: ImagePath | None = None
    """Transfer: the high mesh's base-color image (sampled at its own UVs), when its file does not name one.
    Without it: the texture its material names, else its vertex colors."""

    colorspace: str | None = None
    """OCIO color space written to the file; default: sRGB for integer pixel types, linear for float."""

    opacity: str | None = None
    """Name of a node under `textures:` whose value (its first channel) is the alpha: the map is written
    as RGBA with straight alpha (a fence's cut-out, the edge of a leaf or a cloud)."""

    alpha_mode: Literal["mask", "blend"] = "mask"
    """How the output mesh's material uses the alpha: `mask` (alpha test at `alpha_cutoff`; MIP levels
    keep the share of texels that pass) or `blend` (transparency)."""

    alpha_cutoff: float = Field(default=0.5, gt=0, lt=1)
    """Alpha-test cutoff of `mask`."""

    material: Literal["base_color", "emissive", "none"] = "base_color"
    """The output mesh material's slot this map fills: base color, emission, or none."""

    def texture_names(self) -> dict[str, str]:
        names = {"texture": self.texture} if self.texture is not None else {}
        return names | ({"opacity": self.opacity} if self.opacity is not None else {})

    def source_need(self) -> str | None:
        return "'texture' or a 'source' mesh" if self.texture is None else None

    def takes_source(self) -> bool:
        return self.texture is None  # with a texture it evaluates that

    def declared_colorspace(self) -> str | None:
        return self.colorspace

    def domain(self) -> Domain:
        return Domain.COLOR

    def channels(self) -> int:
        return 3 if self.opacity is None else 4

    @model_validator(mode="after")
    def _one_source(self) -> AlbedoMap:
        if self.texture is not None and self.source is not None:
            raise ValueError("give 'texture' or 'source', not both")
        return self


class PositionMap(MapOutput):
    """Surface position (a data map). Integer files hold it normalized to the mesh's bounding box."""

    type: Literal["position"]
    """Map type."""

    space: Literal["object", "world"] = "object"
    """`object`: the file's coordinates; `world`: after the mesh's `transform`."""

    def domain(self) -> Domain:
        return Domain.SIGNED

    def channels(self) -> int:
        return 3

    def self_describing(self) -> bool:
        return False  # the mesh's bounds decode it: `texbake:scale` / `texbake:offset`


class NormalMap(MapOutput, Transfer):
    """Surface normal (a data map), encoded n * 0.5 + 0.5 in integer files, raw in float files.

    With `bump`, the normal is perturbed by a height texture (Blinn 1978):
    n' = n + (B_u (n x P_v) - B_v (n x P_u)) / |P_u x P_v|.
    """

    type: Literal["normal"]
    """Map type."""

    space: Literal["object", "world", "tangent"] = "object"
    """`object`: in the file's coordinates; `world`: after the mesh's `transform`; `tangent`: in each texel's tangent frame (MikkTSpace tangents, as Blender, Unity, Unreal and glTF viewers decode)."""

    bump: Value | None = None
    """Height texture (its first channel, in mesh units per unit of `strength`) that perturbs the normal."""

    strength: float = 1.0
    """Multiplies the height's slopes."""

    normal_convention: Literal["opengl", "directx"] | None = None
    """Tangent-space green channel: OpenGL (+Y, bitangent up) or DirectX (-Y); default: the job's target's
    (DirectX for unreal, OpenGL for the others; docs/targets.md)."""

    float_encoding: Literal["unorm", "raw"] | None = None
    """How float files (EXR, half/float TX) store the normal: `unorm` n * 0.5 + 0.5 as Blender, Substance
    and Marmoset write it, or `raw` n; default: the engine target's (texbake.targets). Integer and GPU
    files always hold n * 0.5 + 0.5."""

    coverage_alpha: bool = True
    """Float EXR files get a fourth channel, A: the share of each texel the mesh's charts cover (1 inside,
    fractions on chart edges, 0 in the margin and background; straight, the normal is not multiplied by
    it), the mask a compositor or another tool's dilation reads. `false` writes RGB only."""

    def domain(self) -> Domain:
        return Domain.TANGENT_VECTOR if self.space == "tangent" else Domain.VECTOR

    def channels(self) -> int:
        return 3


class HeightMap(MapOutput, Transfer):
    """Height (a data map): signed distance from the low surface to a high-poly mesh along the normal."""

    type: Literal["height"]
    """Map type."""

    range: float | None = Field(default=None, gt=0)
    """Heights from -range to +range (mesh units) map to 0..1 in integer and GPU files, 0.5 at the low
    surface (Substance's max frontal/rear distance); default: the map's own largest |height|, recorded
    in the file's `texbake:scale` / `texbake:offset` (so .dds/.ktx2 need `range`). Float files hold
    heights as they are."""

    def domain(self) -> Domain:
        return Domain.SIGNED

    def self_describing(self) -> bool:
        return self.range is not None

    def source_need(self) -> str | None:
        return "a 'source' mesh"


class AOMap(MapOutput, Transfer):
    """Ambient occlusion (a data map, one channel): the cosine-weighted share of the hemisphere that is open."""

    type: Literal["ao"]
    """Map type."""

    target: Literal["texture", "vertices"] = "texture"
    """`vertices`: bake into the mesh's vertex colors instead of a texture (each vertex the area-weighted
    mean of samples over the faces around it, the same at every copy of a position), written with the
    mesh to `output`: `.ply` (8-bit sRGB vertex colors) or `.glb` (COLOR_0, linear 8-bit)."""

    samples: int = Field(default=64, ge=1, le=65536)
    """Rays per texel."""

    max_distance: float | None = Field(default=None, gt=0)
    """Occluders farther than this do not count; default: the scene's bounding-box diagonal."""

    falloff: Literal["none", "linear", "smooth"] = "none"
    """How much an occluder at distance t counts: fully (none), 1 - t/max (linear), or a smoothstep of it."""

    sampler: Literal["sobol", "random"] = "sobol"
    """Hemisphere sample pattern: scrambled Sobol' (low discrepancy) or independent random points."""

    seed: Seed = 0
    """Seed of the sample pattern and of each texel's rotation of it."""

    bent_normal: str | None = None
    """Also write the bent normal (mean open direction, object space) to this path; placeholders as in `output`."""

    extra_outputs: ClassVar[tuple[str, ...]] = ("ray_miss", "bent_normal")


class LightmapMap(MapOutput):
    """Light map: irradiance from the job's lights, path-traced with bounces (linear HDR; EXR by default)."""

    type: Literal["lightmap"]
    """Map type."""

    target: Literal["texture", "vertices"] = "texture"
    """`vertices`: bake into the mesh's vertex colors instead of a texture (each vertex the area-weighted
    mean of samples over the faces around it, the same at every copy of a position), written with the
    mesh to `output`: `.ply` (8-bit sRGB vertex colors) or `.glb` (COLOR_0, linear 8-bit)."""

    samples: int = Field(default=64, ge=1, le=65536)
    """Paths per texel. Their starts are spread over the texel (stratified, as Cycles' baker jitters its
    samples), except where a wall standing on the surface hides part of it: the texel is the mean over
    the part of it that can be seen."""

    bounces: int = Field(default=2, ge=0, le=64)
    """Indirect bounces between surfaces (0: direct light only)."""

    russian_roulette: int = Field(default=3, ge=1)
    """Bounce from which paths are randomly ended, with probability 1 - sqrt(throughput) (Cycles' rule;
    the survivors are weighted up)."""

    output_quantity: Literal["irradiance", "radiosity", "directional", "sh_l1"] = "irradiance"
    """irradiance E (W/m^2), radiosity: the mesh's albedo times E, directional: E with the dominant
    direction map (`direction`, which it requires), or sh_l1: L1 spherical harmonics, the band-0 term E0
    in `output` and the band-1 terms in `sh_l1x`, `sh_l1y`, `sh_l1z` (which it requires), so that a
    surface of any unit normal n (world space; a normal-mapped one) receives E0 + n.x L1x + n.y L1y +
    n.z L1z (RGB each), as the SH light maps of Bakery and Godot store it."""

    composite: str | None = None
    """Name of a base texture the light map is multiplied with (as engines do), instead of the raw quantity."""

    exposure: float = 0.0
    """Stops: values are multiplied by 2^exposure before they are stored."""

    preview: str | None = None
    """Also write a display preview here (radiosity times 2^exposure, sRGB-encoded in PNG); placeholders as in `output`."""

    direction: str | None = None
    """Directional light map (as Unity's directional mode): also write the light's dominant incoming
    direction here, RGBA: the world-space unit vector (xyz * 0.5 + 0.5 in integer files, raw in float
    ones) and in A its directionality, |sum of E_i w_i| / sum of E_i (1: all light from one direction,
    0: evenly from all sides), so normal maps still shade under baked light. Placeholders as in `output`."""

    sh_l1x: str | None = None
    """SH L1 light map: also write its band-1 terms along world x here (RGB; EXR, as the values are signed
    HDR). E0 = pi Y00 L00 and L1x = (2 pi / 3) Y1 L11 of the incoming radiance L (Ramamoorthi and
    Hanrahan 2001), estimated from the paths' first directions; `denoise` leaves them as traced.
    Placeholders as in `output`."""

    sh_l1y: str | None = None
    """SH L1 band-1 terms along world y (see `sh_l1x`)."""

    sh_l1z: str | None = None
    """SH L1 band-1 terms along world z (see `sh_l1x`)."""

    extra_outputs: ClassVar[tuple[str, ...]] = ("preview", "direction", "sh_l1x", "sh_l1y", "sh_l1z")

    def domain(self) -> Domain:
        return Domain.HDR

    def channels(self) -> int:
        return 3

    def texture_names(self) -> dict[str, str]:
        return {"composite": self.composite} if self.composite is not None else {}

    @property
    def sh(self) -> bool:
        """Whether SH L1 terms are written."""
        return bool(self.sh_l1x or self.sh_l1y or self.sh_l1z)

    leak_threshold: float = Field(default=0.5, gt=0, le=1)
    """A texel whose first rays hit back faces more often than this sits inside geometry: it is invalid
    and filled from its valid neighbours."""

    @model_validator(mode="after")
    def _directional(self) -> LightmapMap:
        if self.output_quantity == "directional" and not self.direction:
            raise ValueError("output_quantity: directional needs `direction:`, the path of the direction map")
        terms = {"sh_l1x": self.sh_l1x, "sh_l1y": self.sh_l1y, "sh_l1z": self.sh_l1z}
        if self.output_quantity == "sh_l1" and not all(terms.values()):
            lacking = ", ".join(k for k, v in terms.items() if not v)
            raise ValueError(f"output_quantity: sh_l1 needs {lacking}, the paths of its band-1 terms")
        for key, path in terms.items():
            if path and not path.lower().endswith(".exr"):
                raise ValueError(f"{key} holds signed HDR values: write it as .exr, not {path!r}")
        if self.output_quantity == "sh_l1" and self.composite is not None:
            raise ValueError("composite multiplies one irradiance; sh_l1 writes terms, not an irradiance")
        return self

    denoise: bool = False
    """Denoise with Intel Open Image Denoise (PyPI pyoidn) when installed, guided by albedo and normal."""

    seed: Seed = 0
    """Seed of the paths' random numbers."""

    # What is made of the traced light and where it goes: entries differing in these alone share one
    # trace of the mesh. Every other setting, a new one too, is part of the trace's key.
    PRESENTATION: ClassVar[frozenset[str]] = frozenset(
        {"type", "output", "encoding", "pixel_type", "compression", "output_quantity", "composite", "exposure",
         "preview", "denoise", "direction", "sh_l1x", "sh_l1y", "sh_l1z"}
    )  # fmt: skip

    def transport_key(self) -> str:
        """The settings the light transport depends on (a JSON string): the trace is shared under it."""
        settings = self.model_dump(mode="json", exclude=set(self.PRESENTATION))
        return json.dumps({**settings, "directions": bool(self.direction), "sh": self.sh}, sort_keys=True)


class UVMaskMap(MapOutput):
    """1 where a texel's face is mapped by the layout (a projector: facing it, inside its frustum), else 0."""

    type: Literal["uv_mask"]
    """Map type."""


class IDMap(MapOutput):
    """Distinct flat colors per mesh or per UV chart (a color map, for masking in texturing tools)."""

    type: Literal["id"]
    """Map type."""

    by: Literal["mesh", "chart", "material", "part"] = "mesh"
    """What gets its own color: each mesh of the job, UV chart, material (OBJ `usemtl`, glTF material),
    or part (OBJ object or group, glTF node)."""

    def domain(self) -> Domain:
        return Domain.ID

    def channels(self) -> int:
        return 3


class WireframeMap(MapOutput):
    """The layout's triangle edges as lines (a data map: 1 on an edge, 0 inside)."""

    type: Literal["wireframe"]
    """Map type."""

    width: float = Field(default=1.0, gt=0)
    """Line width in texels (anti-aliased over one texel)."""


class ThicknessMap(MapOutput):
    """Thickness (a data map): mean distance along rays cast into the surface, over max_distance."""

    type: Literal["thickness"]
    """Map type."""

    samples: int = Field(default=32, ge=1, le=4096)
    """Rays per texel, cosine-weighted around the inward normal."""

    max_distance: float | None = Field(default=None, gt=0)
    """Distance that maps to 1 (and what a ray that escapes counts as); default: the scene diagonal / 4."""

    seed: Seed = 0
    """Seed of the sample pattern."""


class ProximityMap(MapOutput):
    """Proximity (a data map, one channel): how near other surfaces are, seen from the surface.

    1 - t_min / max_distance, where t_min is the nearest hit of cosine-weighted rays over the outer
    hemisphere (clamped to [0, 1]; 0 where nothing is within reach). Under a parallel plane at
    distance d it is 1 - d / max_distance.
    """

    type: Literal["proximity"]
    """Map type."""

    samples: int = Field(default=32, ge=1, le=4096)
    """Rays per texel."""

    max_distance: float | None = Field(default=None, gt=0)
    """Distance that maps to 0; default: the scene diagonal / 4."""

    seed: Seed = 0
    """Seed of the sample pattern."""


class CurvatureMap(MapOutput, Transfer):
    """Mean curvature from the mesh (a data map): convex > 0, concave < 0, in 1 / mesh units; with `source`,
    the high mesh's at the matched points.

    Float files hold the curvature; integer files 0.5 + 0.5 * clamp(curvature * scale), so 0.5 is flat.
    """

    type: Literal["curvature"]
    """Map type."""

    scale: float | None = Field(default=None, gt=0)
    """Length that maps curvature 1/scale to white in integer files; default: 1/20 of the mesh's diagonal."""

    def domain(self) -> Domain:
        return Domain.SIGNED


class WorldNormalMap(NormalMap):
    """World-space normal (a data map): `normal` with `space: world`."""

    type: Literal["world_normal"]  # type: ignore[assignment]  # narrows the parent's literal
    """Map type."""

    space: Literal["world"] = "world"
    """Always world."""


class CavityMap(MapOutput, Transfer):
    """Cavity (a data map, one channel): 1 on open surface, darker in creases and pits up to `radius` wide.

    Per vertex, d is how far it lies below the area-weighted mean of the surface within `radius`,
    along its normal; the map is 1 - clamp(contrast * d / radius, 0, 1). Convex and flat surface
    stay 1. Inside a sphere of radius R, d = radius^2 / (4 R). With `source`, from the high mesh.
    """

    type: Literal["cavity"]
    """Map type."""

    radius: float | None = Field(default=None, gt=0)
    """Scale of the cavities, in mesh units; default: 1/100 of the mesh's diagonal."""

    contrast: float = Field(default=4.0, gt=0)
    """Multiplies the depth before it is clamped."""


MapSpec = Annotated[
    Union[
        AlbedoMap,
        PositionMap,
        NormalMap,
        WorldNormalMap,
        AOMap,
        LightmapMap,
        UVMaskMap,
        IDMap,
        WireframeMap,
        ThicknessMap,
        ProximityMap,
        CurvatureMap,
        CavityMap,
        HeightMap,
    ],
    Field(discriminator="type"),
]


class MapChannel(StrictModel):
    """One channel of a map this job bakes, as its file stores it."""

    map: str
    """The map's type (`ao`, `height`, `curvature`, ...): the first map of that type in `bake.maps`."""

    channel: int = Field(default=0, ge=0, le=3)
    """Which of its channels."""

    invert: bool = False
    """Store 1 - value (roughness from a smoothness, or the reverse)."""


class TextureChannel(StrictModel):
    """One channel of a texture node evaluated at every texel (linear values, like a data map)."""

    texture: str
    """Name of a node under `textures:`."""

    channel: int = Field(default=0, ge=0, le=3)
    """Which of its channels."""

    invert: bool = False
    """Store 1 - value."""


ChannelSource = Annotated[Union[float, str, MapChannel, TextureChannel], Field(union_mode="left_to_right")]
"""A packed channel's value: a constant, a map type baked by the job (`ao`), `{map: ..., channel: ...}` or
`{texture: ..., channel: ...}`."""

PACK_PRESETS = {
    "gltf_orm": {"r": "occlusion", "g": "roughness", "b": "metallic"},
    "unreal_orm": {"r": "occlusion", "g": "roughness", "b": "metallic"},
    "unity_mask": {"r": "metallic", "g": "occlusion", "b": "detail", "a": "smoothness"},
}
"""Channel roles of each packing preset."""


class PackSpec(StrictModel):
    """Channels of several maps, textures and constants packed into one data image (ORM, mask maps).

    A preset names what each channel holds; its roles take `occlusion` (default: the job's `ao` map, else
    1), `roughness` (default 1), `metallic` (default 0) and `detail` (default 1); `unity_mask` stores
    smoothness = 1 - roughness in A. `r`, `g`, `b`, `a` set channels directly (and override a preset's).
    The glTF presets also fill the output mesh's metallicRoughness and occlusion textures.
    """

    output: str
    """Output image path (.png, .exr, .tif, .tx, .dds, .ktx2); placeholders as in maps' `output`."""

    preset: Literal["gltf_orm", "unity_mask", "unreal_orm"] | None = None
    """gltf_orm / unreal_orm: R occlusion, G roughness, B metallic; unity_mask: R metallic, G occlusion,
    B detail mask, A smoothness."""

    r: ChannelSource | None = None
    """Red channel."""
    g: ChannelSource | None = None
    """Green channel."""
    b: ChannelSource | None = None
    """Blue channel."""
    a: ChannelSource | None = None
    """Alpha channel."""

    occlusion: ChannelSource | None = None
    """A preset's occlusion role."""
    roughness: ChannelSource | None = None
    """A preset's roughness role (unity_mask stores 1 - roughness)."""
    metallic: ChannelSource | None = None
    """A preset's metallic role."""
    detail: ChannelSource | None = None
    """unity_mask's detail-mask role."""

    pixel_type: PixelType | None = None
    """Stored pixel type; default: uint8 for PNG/TIFF, half for EXR."""

    compression: ExrCompression = "zip"
    """EXR compression."""

    encoding: TextureEncoding | None = None
    """Engine-texture options, as on maps."""

    @model_validator(mode="after")
    def _some_channel(self) -> PackSpec:
        if self.preset is None and all(getattr(self, c) is None for c in "rgba"):
            raise ValueError("name a preset or at least one of r, g, b, a")
        return self

    def channels(self) -> list[tuple[str, Any]]:
        """(role or channel letter, source or None for the role's default) of every stored channel, R first."""
        roles = PACK_PRESETS.get(self.preset or "", {})
        given = [c for c in "rgba" if getattr(self, c) is not None or c in roles]
        count = "rgba".index(given[-1]) + 1
        out: list[tuple[str, Any]] = []
        for c in "rgba"[:count]:
            if getattr(self, c) is not None:
                out.append((c, getattr(self, c)))
            elif c in roles:
                role = roles[c]
                out.append((role, getattr(self, "roughness" if role == "smoothness" else role, None)))
            else:
                out.append((c, 0.0))
        return out

    def sources(self) -> list[Any]:
        """Every source the pack names (for reference checks)."""
        keys = ("r", "g", "b", "a", "occlusion", "roughness", "metallic", "detail")
        return [getattr(self, k) for k in keys if getattr(self, k) is not None]


class QALimits(StrictModel):
    """Shares above which the QA report's figures become warnings."""

    ray_miss: float = Field(default=0.05, ge=0, le=1)
    """Transfer maps: share of texels whose ray met no high mesh (the closest point is used instead)."""

    overlap: float = Field(default=0.0, ge=0, le=1)
    """Share of the covered texels that more than one triangle covers (0: any overlap is a warning)."""

    stretch: float = Field(default=2.0, ge=1)
    """The layout's area-weighted L2 stretch (Sander et al. 2001; 1 is none)."""

    density_spread: float = Field(default=4.0, ge=1)
    """The layout's texel-density spread: p95 / p5 of texels per unit length over the surface."""

    nan: float = Field(default=0.0, ge=0, le=1)
    """Share of a map's texels whose baked value was not a finite number (replaced by 0)."""


class BakeSpec(StrictModel):
    """What is baked, at what size, and where it is written."""

    qa: QALimits = QALimits()
    """Limits of the QA report (each mesh's `qa` in `--json`)."""

    resolution: Resolution = (1024, 1024)
    """Map size in texels: `N` for N x N, or `[width, height]`."""

    margin: Annotated[int, Field(ge=0, le=MAX_MARGIN)] | Literal["auto"] = 8
    """Edge padding: texels filled outward from every chart (see `margin_mode`). `auto`: enough that
    charts do not bleed into each other down to MIP level `margin_mips` - 1, 2^(margin_mips - 1) texels,
    plus the denoiser's window for denoised light maps."""

    margin_mode: Literal["auto", "extend", "adjacent_faces"] = "auto"
    """How the margin is filled. `extend`: the nearest chart texel, copied outward. `adjacent_faces`: the
    surface continued across the UV seam (as Blender's baker does): each margin texel reads the baked map
    where its point, carried past the chart's edge onto the neighbouring face in 3D, lies in that face's
    chart, so both sides of a seam filter to the same values; mesh borders are extended. `auto`:
    adjacent_faces for normal, AO and light maps, extend for the others."""

    margin_mips: int = Field(default=5, ge=1, le=12)
    """With `margin: auto`: the MIP levels (level 0 included) in which charts must not bleed."""

    frame: float | None = None
    """The frame lights with `animate:` keys are evaluated at; `{frame}` in output paths (`texbake bake
    --frames 1-24` bakes one job per frame: a numbered sequence of light maps)."""

    fill: Literal["background", "pull_push"] = "background"
    """Texels beyond the margin: the map's background value, or `pull_push`: a smooth fill from the charts
    (means of a pyramid of valid texels pushed back down), so that no MIP level averages in the background."""

    supersample: int = Field(default=1, ge=1, le=8)
    """Samples per texel along each axis (anti-aliasing): the bake runs at this many times the
    resolution and is averaged down, weighted by coverage."""

    maps: list[MapSpec] = []
    """The maps to bake for every mesh."""

    envmaps: list[EnvmapStep] = []
    """Environment map files converted to other projections and filtered (irradiance, GGX, SH9)."""

    probes: list[ProbeSpec] = []
    """Environment probes ray-traced from points of the scene."""

    pack: list[PackSpec] = []
    """Channel-packed images (ORM, Unity mask maps) of each mesh, from its maps, textures and constants."""

    impostors: list[ImpostorSpec] = []
    """Impostors and billboards: atlases of views of the meshes from many directions."""

    mesh_output: str | None = "{mesh}_baked"
    """Path stem of the output mesh with its bake UVs, beside the first map; null writes none."""

    mesh_formats: list[Literal["obj", "glb"]] = ["obj", "glb"]
    """Formats of the output mesh: OBJ + MTL referencing the albedo, normal and emission maps, GLB with them
    embedded."""

    obj_normal_map: Literal["map_Bump", "norm"] = "map_Bump"
    """The MTL statement naming the tangent-space normal map: `map_Bump -bm 1` (what Blender's, Maya's and
    3ds Max's importers read as a normal map, and Blender's exporter writes) or `norm` (the PBR extension
    three.js's MTLLoader reads; it takes map_Bump as a height bump)."""

    glb_basisu: bool = False
    """Also embed the maps written as Basis Universal KTX2 (etc1s, uastc) in the GLB, through
    KHR_texture_basisu, with the PNGs kept as the fallback. The Khronos glTF-Validator (2.0.0-dev.3.10)
    does not know the extension and warns about the image/ktx2 images."""

    second_uv_set: bool = False
    """Keep the mesh's own UVs as the output GLB's TEXCOORD_0 and write the bake layout as TEXCOORD_1
    (light-map UVs, as engines expect); the albedo then uses the second set. OBJ holds one set: the bake's."""

    @model_validator(mode="after")
    def _something_to_bake(self) -> BakeSpec:
        if not (self.maps or self.pack or self.envmaps or self.probes or self.impostors):
            raise ValueError("nothing to bake: list maps, pack, envmaps, probes or impostors")
        return self


class ColorSpec(StrictModel):
    """Color management (OpenColorIO)."""

    config: OcioPath | None = None
    """OCIO config file; default: `$OCIO` if set, else OCIO's built-in config."""

    working_space: str = "lin_rec709"
    """Scene-linear space all texbake math happens in."""


class Job(StrictModel):
    """A texbake job: meshes in, textures and maps out."""

    version: Literal[1]
    """Config format version."""

    meshes: list[MeshSpec] = Field(min_length=1)
    """Meshes to bake; each gets its own set of maps."""

    uv: UVSpec = UVSpec()
    """UV layout of every mesh."""

    textures: dict[str, TextureNode] = {}
    """Named texture nodes (graphs) that maps and other nodes refer to."""

    lights: list[Light] = []
    """Lights of the scene, for light maps."""

    bake: BakeSpec
    """Bake settings and maps."""

    color: ColorSpec = ColorSpec()
    """Color management."""

    nonfinite: Literal["refuse", "repair", "keep"] = "refuse"
    """Input images holding NaN or Inf texels: `refuse` them (naming how many and where), `repair` each
    from the mean of its finite 3 x 3 neighbours (maketx's --fixnan box3; reported as a warning), or
    `keep` them as they are (outputs may then hold them too). `--fixnan` on the command line is `repair`."""

    target: Literal["gltf", "filament", "unity", "unreal", "godot"] = "gltf"
    """Engine the outputs are for: sets every convention that differs between consumers (float normal
    encoding, ...); the table with each value's source is docs/targets.md."""

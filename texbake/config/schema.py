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

from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import BeforeValidator, Field, model_validator

from texbake.config.base import StrictModel
from texbake.config.envmaps import EnvmapStep, ProbeSpec
from texbake.config.impostors import ImpostorSpec
from texbake.config.inputs import MeshPath, OcioPath
from texbake.config.lights import LIGHT_MODELS, Animated
from texbake.config.maps import MAP_MODELS, CageSpec, ExrCompression, MapOutput, PixelType, TextureEncoding
from texbake.config.projections import CylindricalSpec, PlanarSpec, ProjectiveSpec, SphericalSpec
from texbake.config.textures import TextureNode, Value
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

    cage: CageSpec | None = None
    """Cage for those maps: a mesh file or `{offset: d}` (see the maps' `cage`)."""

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

    tiles: int = Field(default=1, ge=1, le=100)
    """`unwrap` and `box`: spread the charts over this many UDIM tiles (1001, 1002, ..., rows of ten) at one
    texel density, for assets too dense for one map; the outputs then name their tile (`<UDIM>`)."""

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
# Each map type's model is in its own module (texbake/bake/kinds/); the keys they share are in
# texbake.config.maps, and `job_model` makes the union of `bake.maps` from the registered types.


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


class LayerMap(StrictModel):
    """One map as a layer of a multi-layer EXR."""

    map: str | int
    """A map of `bake.maps`: its type (the first map of that type) or its index."""

    name: str | None = Field(default=None, pattern=r"^[A-Za-z][A-Za-z0-9_]*$")
    """The layer's name; default: the map's (`N` for normals, `P` for positions, as Houdini and Nuke
    name them; the type's for the others)."""

    pixel_type: Literal["half", "float"] = "half"
    """The layer's stored pixel type."""


def _layer_map(value: object) -> object:
    """A bare map type or index is `{map: ...}`."""
    return {"map": value} if isinstance(value, (str, int)) else value


class LayerSpec(StrictModel):
    """Several maps of a mesh as named layers of one EXR (`albedo.R/G/B`, `N.X/Y/Z`, `ao.Y`, `P.X/Y/Z`): a
    single-part file whose channels Nuke, Houdini and OIIO group by their prefix. Color layers are
    scene-linear (the working space), unit vectors raw in [-1, 1], data as baked; every layer padded
    as its map is."""

    output: str
    """Output EXR path; placeholders as in maps' `output`."""

    maps: list[Annotated[LayerMap, BeforeValidator(_layer_map)]] = Field(min_length=1)
    """The maps it holds, in order: a map type, an index into `bake.maps`, or `{map, name, pixel_type}`."""

    compression: ExrCompression = "zip"
    """EXR compression."""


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

    tile_resolution: dict[Annotated[int, Field(ge=1001, le=1999)], Resolution] = {}
    """Per UDIM tile (its number), a map size other than `resolution`: the hero tiles larger, the hidden
    ones smaller (`{1011: 512}`)."""

    set_resolution: dict[str, Resolution] = {}
    """Per texture set (its material's name, bake.texture_sets), a map size other than `resolution`
    (`{bronze: 512}`); a tile's own (tile_resolution) comes first."""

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

    maps: list[MapOutput] = []
    """The maps to bake for every mesh."""

    envmaps: list[EnvmapStep] = []
    """Environment map files converted to other projections and filtered (irradiance, GGX, SH9)."""

    probes: list[ProbeSpec] = []
    """Environment probes ray-traced from points of the scene."""

    pack: list[PackSpec] = []
    """Channel-packed images (ORM, Unity mask maps) of each mesh, from its maps, textures and constants."""

    impostors: list[ImpostorSpec] = []
    """Impostors and billboards: atlases of views of the meshes from many directions."""

    layers: list[LayerSpec] = []
    """Multi-layer EXRs: several maps of each mesh as named layers of one file."""

    texture_sets: Literal["auto", "material", "atlas"] = "auto"
    """Texture sets of a mesh with several materials (OBJ `usemtl`, glTF primitives' materials), as
    Substance Painter's: `auto` bakes one set of maps per material where the materials' faces have their
    own UV space (the mesh's own UVs, the materials over one another in [0, 1]^2), else one atlas;
    `material` one set per material always (an unwrap then lays out each material's faces on their own,
    in their own square); `atlas` one set for all. Per-material outputs name the set with `{material}` (the material's
    name, with characters other than letters, digits, `.`, `-` and `_` as `_`); the output mesh then has a
    material per set, each with its own maps."""

    mesh_output: str | None = "{mesh}_baked"
    """Path stem of the output mesh with its bake UVs, beside the first map; null writes none."""

    mesh_formats: list[Literal["obj", "glb", "usd", "usdc", "usdz", "mtlx"]] = ["obj", "glb"]
    """Formats of the output mesh: OBJ + MTL referencing the albedo, normal and emission maps, GLB with them
    embedded, USD (`usd`: a .usda text stage, `usdc`: binary, `usdz`: a package holding its PNG/JPEG/EXR
    maps) with a UsdPreviewSurface reading the map files (base color and opacity, normal, emission,
    occlusion, and roughness/metallic from packs), `mtlx` (the material as a MaterialX document: a
    gltf_pbr surface reading the same maps). USD needs the `usd` extra (Pixar's usd-core), MaterialX the
    `mtlx` extra."""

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

    lights: list[Animated] = []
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


_ASSEMBLED: dict[str, tuple[type, ...]] = {}
"""The variant models `Job` was last built with, by the field they fill."""


def job_model() -> type[Job]:
    """`Job`, with `bake.maps` the union of every registered map type (texbake.config.maps.MAP_MODELS) and
    `lights` of every light type (texbake.config.lights.LIGHT_MODELS).

    The variant packages are imported first (texbake.registry.load_variants); the models are rebuilt
    whenever a table has changed since, so a type registered later (a plugin's) is accepted too.
    """
    from texbake.registry import load_variants

    load_variants()
    changed = False
    for owner, key, table in ((BakeSpec, "maps", MAP_MODELS), (Job, "lights", LIGHT_MODELS)):
        models = tuple(table.values())
        if models == _ASSEMBLED.get(key):
            continue
        if not models:
            raise RuntimeError(f"no {key} types are registered (texbake.registry.load_variants imported none)")
        union = Annotated[Union[models], Field(discriminator="type")]  # type: ignore[valid-type]  # noqa: UP007 - built at run time
        owner.model_fields[key].annotation = list[union]
        _ASSEMBLED[key] = models
        changed = True
    if changed:
        BakeSpec.model_rebuild(force=True)
        Job.model_rebuild(force=True)
    return Job

"""Texture node schema: every `textures:` node type and its parameters.

A node is a mapping with a `type`. Parameters typed `Value` take a number, a
color list, the name of another node under `textures:`, or an inline node, so
textures compose into graphs (a mix factor, a ramp input, checker colors).

Every node reads texture coordinates chosen by `coords` (`uv`, `position`,
`normal`) and maps them by `transform`: `coords * scale`, then rotated, then
`+ offset`. Colors are scene-linear; scalar nodes give one channel.
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field

from texbake.config.base import Direction, Seed, StrictModel
from texbake.config.envmaps import EnvSourceSpec
from texbake.config.inputs import ImagePath
from texbake.config.projections import CylindricalSpec, PlanarSpec, ProjectiveSpec, SphericalSpec

Color = tuple[float, float, float]
Coords = Literal["uv", "position", "normal", "triplanar", "planar", "cylindrical", "spherical", "projective", "box"]
PROJECTED = ("planar", "cylindrical", "spherical", "projective", "box")
"""Coordinates projected from the position (texbake.uv.projections, point by point)."""
Vector = Union[float, tuple[float, float], tuple[float, float, float]]


class Transform(StrictModel):
    """Affine map of a node's coordinates: coords * scale, rotated, + offset."""

    scale: Vector = 1.0
    """Per-axis (or uniform) scale; larger values repeat the pattern more often."""

    rotate: Vector = 0.0
    """Degrees: one angle for 2D coordinates (counter-clockwise), XYZ Euler angles for 3D."""

    offset: Vector = 0.0
    """Added after scaling and rotating."""


class NodeBase(StrictModel):
    """Keys every texture node has."""

    coords: Coords = "uv"
    """Coordinates the node reads: the bake's UVs, object-space position (solid textures), the normal,
    `triplanar`: three planar lookups (position's yz, zx, xy) blended by the normal's components, or UVs
    projected from the position as the UV projections make them (`planar`, `cylindrical`, `spherical`,
    `projective`: a decal or label projected onto the mesh in any bake layout; `box`: the plane the
    normal faces most), with the parameters under the key of that name."""

    planar: PlanarSpec | None = None
    """With `coords: planar`: the projection's frame, scale and offset (default: the xy plane)."""

    cylindrical: CylindricalSpec | None = None
    """With `coords: cylindrical`: the cylinder's axis, origin, height and turns."""

    spherical: SphericalSpec | None = None
    """With `coords: spherical`: the sphere's center and up."""

    projective: ProjectiveSpec | None = None
    """With `coords: projective`: the projector's position, target, up and field of view (or extent)."""

    uv_set: Literal["bake", "input"] = "bake"
    """Which UVs `coords: uv` reads: the bake layout's, or the ones the mesh came with (texture transfer
    from the mesh's own layout into a new one)."""

    triplanar_sharpness: float = Field(default=4.0, gt=0)
    """With `coords: triplanar`: blend weights are |n_axis|^sharpness, normalized."""

    transform: Transform | None = None
    """Scale, rotate and offset the coordinates before the pattern is evaluated."""

    tileable: bool = False
    """The node, and every node it reads, repeats seamlessly over the unit UV square: cell counts and
    frequencies are rounded to whole periods (even ones where a pattern repeats every two cells), noise
    lattices wrap with an integer period. Needs `coords: uv` and no rotation; not for wood or simplex."""


class NoiseParams(StrictModel):
    """Keys every noise-based node has."""

    seed: Seed = 0
    """Permutes the noise's lattice table; 0 is Ken Perlin's own table."""

    time: float = 0.0
    """Animation: the third noise axis for 2D coordinates, a moving offset for 3D ones."""


# Patterns -----------------------------------------------------------------------


class Checker(NodeBase):
    """Two-color checkerboard in UV (2D)."""

    type: Literal["checker"]
    """Node type."""

    scale: tuple[float, float] = (8.0, 8.0)
    """Cells along u and v across the unit square."""

    colors: tuple[Value, Value] = ((0.1, 0.1, 0.1), (0.9, 0.9, 0.9))
    """The two colors (or textures); the first fills the cell at (0, 0)."""


class Checker3D(NodeBase):
    """Solid checkerboard of cubes in 3D."""

    type: Literal["checker3d"]
    """Node type."""

    coords: Coords = "position"
    """Coordinates the node reads (default: object-space position)."""

    scale: Vector = 4.0
    """Cubes per unit along x, y, z."""

    colors: tuple[Value, Value] = ((0.1, 0.1, 0.1), (0.9, 0.9, 0.9))
    """The two colors (or textures); the first fills the cube at the origin."""


class Tiles(NodeBase):
    """A square grid of tiles separated by mortar lines."""

    type: Literal["tiles"]
    """Node type."""

    scale: tuple[float, float] = (4.0, 4.0)
    """Tiles along u and v across the unit square."""

    mortar: float = Field(default=0.05, ge=0.0, lt=1.0)
    """Mortar line width as a fraction of a tile."""

    tile_color: Value = (0.75, 0.72, 0.68)
    """Color (or texture) of the tiles."""

    mortar_color: Value = (0.2, 0.2, 0.2)
    """Color (or texture) of the mortar."""

    color_variation: float = Field(default=0.08, ge=0.0, le=1.0)
    """Per tile, a random brightness in 1 +- this (the mortar keeps its own color)."""

    element_offset: bool = False
    """Each tile reads its texture at a random UV offset (a texture repeated per tile does not repeat)."""

    seed: Seed = 0
    """Seeds the per-tile random values."""


class Bricks(NodeBase):
    """Running-bond bricks: odd rows shifted by half a brick."""

    type: Literal["bricks"]
    """Node type."""

    scale: tuple[float, float] = (4.0, 8.0)
    """Bricks per row (along u) and rows (along v) across the unit square."""

    mortar: float = Field(default=0.05, ge=0.0, lt=1.0)
    """Mortar width as a fraction of a brick's height."""

    shift: float = 0.5
    """Offset of odd rows, in bricks."""

    brick_color: Value = (0.55, 0.2, 0.12)
    """Color (or texture) of the bricks."""

    mortar_color: Value = (0.7, 0.68, 0.62)
    """Color (or texture) of the mortar."""

    color_variation: float = Field(default=0.15, ge=0.0, le=1.0)
    """Per brick, a random brightness in 1 +- this (the mortar keeps its own color)."""

    element_offset: bool = False
    """Each brick reads its texture at a random UV offset (a texture repeated per brick does not repeat)."""

    seed: Seed = 0
    """Seeds the per-brick random values."""


class CircularTiles(NodeBase):
    """Round tiles, one per grid cell, on mortar."""

    type: Literal["circular_tiles"]
    """Node type."""

    scale: tuple[float, float] = (6.0, 6.0)
    """Cells along u and v across the unit square."""

    radius: float = Field(default=0.42, gt=0.0, le=0.5)
    """Tile radius as a fraction of a cell."""

    tile_color: Value = (0.8, 0.78, 0.7)
    """Color (or texture) of the tiles."""

    mortar_color: Value = (0.15, 0.15, 0.17)
    """Color (or texture) between the tiles."""


class OctagonalTiles(NodeBase):
    """Octagons with small square tiles where four octagons meet."""

    type: Literal["octagonal_tiles"]
    """Node type."""

    scale: tuple[float, float] = (5.0, 5.0)
    """Octagons along u and v across the unit square."""

    corner: float = Field(default=0.3, gt=0.0, lt=0.5)
    """How far each octagon's corners are cut back, as a fraction of a cell."""

    mortar: float = Field(default=0.04, ge=0.0, lt=0.5)
    """Mortar width as a fraction of a cell."""

    tile_color: Value = (0.85, 0.83, 0.78)
    """Color (or texture) of the octagons."""

    square_color: Value = (0.1, 0.12, 0.2)
    """Color (or texture) of the small squares."""

    mortar_color: Value = (0.35, 0.35, 0.35)
    """Color (or texture) of the mortar."""


# Noise ------------------------------------------------------------------------------


class Noise(NodeBase, NoiseParams):
    """One octave of lattice noise, signed (about -1..1), one channel."""

    type: Literal["perlin", "value_noise", "simplex"]
    """`perlin`: Ken Perlin's improved noise (2002); `value_noise`; `simplex`."""


class Fractal(NodeBase, NoiseParams):
    """Octaves of noise: `fbm` sums them signed, `turbulence` sums their absolute values."""

    type: Literal["fbm", "turbulence"]
    """Node type."""

    basis: Literal["perlin", "value", "simplex"] = "perlin"
    """Noise summed over the octaves."""

    octaves: int = Field(default=6, ge=1, le=24)
    """Number of octaves."""

    lacunarity: float = Field(default=2.0, gt=1.0)
    """Frequency ratio of successive octaves: octave i has frequency lacunarity^i."""

    persistence: float = Field(default=2.0, gt=0.0)
    """Amplitude divisor of successive octaves: octave i has amplitude 1 / persistence^i."""

    gain: float | None = Field(default=None, gt=0.0)
    """Amplitude ratio of successive octaves (1 / persistence); overrides persistence."""

    bandlimit: bool = True
    """Drop (smoothly) octaves whose period is below two texels of the footprint."""


class Turbulated(StrictModel):
    """Turbulence that perturbs a pattern."""

    amplitude: float = 1.0
    """How strongly the turbulence displaces the pattern."""

    octaves: int = Field(default=5, ge=1, le=24)
    """Octaves of turbulence."""

    scale: float = Field(default=4.0, gt=0.0)
    """Frequency of the turbulence's first octave."""


Stop = tuple[float, Color]


class Marble(NodeBase, NoiseParams):
    """Veined marble: a color ramp of 0.5 + 0.5 sin(2 pi (frequency x + amplitude turbulence))."""

    type: Literal["marble"]
    """Node type."""

    frequency: float = 3.0
    """Veins per unit along the first coordinate axis."""

    turbulence: Turbulated = Turbulated(amplitude=1.4, octaves=7, scale=2.0)
    """Turbulence added to the phase (amplitude in vein periods)."""

    colors: list[Stop] = [
        (0.0, (0.16, 0.16, 0.18)),
        (0.04, (0.38, 0.38, 0.4)),
        (0.14, (0.78, 0.77, 0.74)),
        (0.45, (0.9, 0.89, 0.86)),
        (1.0, (0.95, 0.94, 0.91)),
    ]
    """Ramp stops [position, color] over 0.5 + 0.5 sin(...): narrow dark veins near 0 in light stone."""


class Wood(NodeBase, NoiseParams):
    """Growth rings around the v axis (or the z axis for 3D coordinates), wobbled by turbulence."""

    type: Literal["wood"]
    """Node type."""

    rings: float = 12.0
    """Rings per unit of radius."""

    center: tuple[float, float] = (0.5, -0.5)
    """Ring center in the (u, v) or (x, y) plane."""

    turbulence: Turbulated = Turbulated(amplitude=0.06, octaves=4, scale=3.0)
    """Smooth (signed) noise added to the radius: the rings' wobble."""

    grain: float = Field(default=0.2, ge=0.0)
    """Strength of the fine grain streaks along the rings."""

    grain_scale: float = Field(default=60.0, gt=0.0)
    """Grain streaks per unit across the rings (12 times fewer along them)."""

    light: Color = (0.7, 0.45, 0.25)
    """Early-wood color."""

    dark: Color = (0.35, 0.18, 0.08)
    """Late-wood (ring) color."""


class Granite(NodeBase, NoiseParams):
    """Speckled stone: high-frequency fBm through a three-color ramp."""

    type: Literal["granite"]
    """Node type."""

    frequency: float = 40.0
    """Speckle frequency."""

    colors: list[Stop] = [
        (0.0, (0.08, 0.08, 0.08)),
        (0.45, (0.45, 0.42, 0.4)),
        (0.55, (0.7, 0.62, 0.58)),
        (1.0, (0.95, 0.93, 0.9)),
    ]
    """Ramp stops [position, color] over the remapped fBm."""


class Clouds(NodeBase, NoiseParams):
    """White blobs on a sky, their edges' opacity turbulated."""

    type: Literal["clouds"]
    """Node type."""

    frequency: float = 3.0
    """Cloud frequency."""

    coverage: float = Field(default=0.5, ge=0.0, le=1.0)
    """Share of the sky covered."""

    softness: float = Field(default=0.25, gt=0.0)
    """Width of the turbulated edge."""

    sky: Color = (0.15, 0.35, 0.8)
    """Sky color."""

    cloud: Color = (1.0, 1.0, 1.0)
    """Cloud color."""


class Bark(NodeBase, NoiseParams):
    """Furrowed bark: plates split by a network of narrow furrows (the zero crossings of fBm) that run
    along v, warped by turbulence."""

    type: Literal["bark"]
    """Node type."""

    frequency: float = 10.0
    """Plates across the unit square (along u)."""

    turbulence: Turbulated = Turbulated(amplitude=0.3, octaves=3, scale=2.0)
    """Turbulence that bends the furrows sideways (amplitude in plate widths)."""

    stretch: float = Field(default=8.0, gt=0.0)
    """How much longer the plates are (along v) than wide."""

    furrow_width: float = Field(default=0.1, gt=0.0, le=1.0)
    """Width of the furrows, as a share of the noise's range around its zero crossings."""

    light: Color = (0.42, 0.33, 0.25)
    """Ridge color."""

    dark: Color = (0.12, 0.08, 0.05)
    """Furrow color."""


# Graph nodes ----------------------------------------------------------------------


class Ramp(NodeBase):
    """Color ramp (transfer function) of a scalar input."""

    type: Literal["ramp"]
    """Node type."""

    input: Value
    """The scalar texture (its first channel) mapped through the ramp."""

    stops: list[Stop] = Field(default=[(0.0, (0.0, 0.0, 0.0)), (1.0, (1.0, 1.0, 1.0))], min_length=1)
    """[position, color] pairs, positions increasing."""

    interpolation: Literal["linear", "smooth", "constant"] = "linear"
    """Between stops: linear, smoothstep, or the lower stop's color."""


class Mix(NodeBase):
    """a * (1 - factor) + b * factor; the factor may be a mask texture."""

    type: Literal["mix"]
    """Node type."""

    a: Value
    """First input."""

    b: Value
    """Second input."""

    factor: Value = 0.5
    """Blend factor (its first channel), 0 gives a, 1 gives b."""


class Multiply(NodeBase):
    """a * b, channel by channel."""

    type: Literal["multiply"]
    """Node type."""

    a: Value
    """First input."""

    b: Value
    """Second input."""


class Add(NodeBase):
    """a + b, channel by channel."""

    type: Literal["add"]
    """Node type."""

    a: Value
    """First input."""

    b: Value
    """Second input."""


class ByMaterial(NodeBase):
    """An input per material of the mesh (OBJ `usemtl`, glTF primitives' materials): each texel takes its
    face's material's, `default` where the material is not listed (Substance Painter's ID mask; one
    look per texture set)."""

    type: Literal["by_material"]
    """Node type."""

    materials: dict[str, Value]
    """Material name -> its input."""

    default: Value = 0.0
    """The input of faces whose material is not listed (and where there is no mesh: `texture render`)."""


class Remap(NodeBase):
    """Linear remap of an input from one range to another."""

    type: Literal["remap"]
    """Node type."""

    input: Value
    """Input."""

    from_range: tuple[float, float] = (-1.0, 1.0)
    """Input range."""

    to_range: tuple[float, float] = (0.0, 1.0)
    """Output range."""

    clamp: bool = True
    """Clamp the result to the output range."""


class Slope(NodeBase):
    """Blend by the surface's orientation: alpha = n . direction, flat where alpha is 1."""

    type: Literal["slope"]
    """Node type."""

    flat: Value
    """Texture where the normal points along `direction`."""

    slope: Value
    """Texture where the normal is perpendicular to it (or facing away)."""

    direction: Color = (0.0, 0.0, 1.0)
    """The direction omega (normalized for you)."""

    exponent: float = Field(default=1.0, gt=0.0)
    """alpha is raised to this power: larger values keep `flat` to flatter areas."""


# Images -----------------------------------------------------------------------------

WrapName = Literal["repeat", "mirror", "clamp", "border"]


class Image(NodeBase):
    """An image file sampled at the node's UVs."""

    type: Literal["image"]
    """Node type."""

    path: ImagePath
    """Image file (any format OpenImageIO reads), relative to the config file."""

    colorspace: str | None = None
    """OCIO color space of the file; default: sRGB for 8/16-bit integer files, linear for float files."""

    channels: tuple[str, ...] | None = Field(default=None, min_length=1, max_length=4)
    """Channels to use, by name (`[R, G, B]`, `[diffuse.R, diffuse.G, diffuse.B]`): 1 is gray, 2 gray + alpha,
    3 RGB, 4 RGBA. Default: all of a 1-4 channel file; of more, R, G, B (and A) by name, else the first four."""

    filter: Literal["nearest", "bilinear", "bicubic", "bspline"] = "bilinear"
    """Reconstruction: bicubic is the interpolating Catmull-Rom cubic, bspline the smoother cubic B-spline."""

    clamp_overshoot: bool = False
    """Clamp bicubic results to the range of the 4x4 texels they come from."""

    sample_centers: Literal["cell", "node"] = "cell"
    """`cell`: samples at texel centers (GPUs, OIIO); `node`: on the grid corners, u (W - 1)."""

    wrap: WrapName | tuple[WrapName, WrapName] = "repeat"
    """Outside the unit square: one mode, or [wrap_u, wrap_v]."""

    border_color: Color = (0.0, 0.0, 0.0)
    """Linear color outside the image with `wrap: border`."""

    mipmap: Literal["none", "trilinear", "anisotropic"] = "trilinear"
    """Minification driven by each texel's UV footprint."""

    max_anisotropy: float = Field(default=16.0, ge=1.0, le=64.0)
    """Most probes along the footprint's long axis (anisotropic mode)."""


class Environment(NodeBase, EnvSourceSpec):
    """An environment map (any projection) read by direction: the surface normal (diffuse lookups, e.g.
    of an irradiance map), or the reflection of a fixed view direction about it (a reflection map baked
    for one camera, matcap-style). Directions are the mesh file's, as solid textures read positions."""

    type: Literal["environment"]
    """Node type."""

    direction: Literal["normal", "reflect"] = "normal"
    """Look up along the normal n, or along the reflection r = v - 2 (v . n) n of `view`."""

    view: Direction = (0.0, 0.0, -1.0)
    """The direction the camera looks, for `direction: reflect` (default: down -Z, a camera in front)."""

    strength: float = Field(default=1.0, ge=0)
    """Multiplies the map's values."""


TextureNode = Annotated[
    Union[
        Checker,
        Checker3D,
        Tiles,
        Bricks,
        CircularTiles,
        OctagonalTiles,
        Noise,
        Fractal,
        Marble,
        Wood,
        Granite,
        Clouds,
        Bark,
        Ramp,
        Mix,
        Multiply,
        Add,
        ByMaterial,
        Remap,
        Slope,
        Image,
        Environment,
    ],
    Field(discriminator="type"),
]

Value = Union[float, tuple[float, float, float], tuple[float, float, float, float], str, TextureNode]
"""A number, an RGB(A) color, the name of a node under `textures:`, or an inline node."""

for _model in list(globals().values()):
    if isinstance(_model, type) and issubclass(_model, StrictModel):
        _model.model_rebuild()


def walk(node: StrictModel, loc: tuple[str | int, ...] = ()):
    """Yield (loc, item) for `node`, every node nested in it, and every texture name it refers to.

    Items are node models or `str` names; `loc` is the key path below `node`. A string is a texture
    name only where the schema says a texture may stand (a `Value`), never in an enum or a path.
    """
    yield loc, node
    for key, field in type(node).model_fields.items():
        if _takes_node(field.annotation):
            yield from _walk_value(getattr(node, key), loc + (key,))


def _walk_value(value: object, loc: tuple[str | int, ...]):
    if isinstance(value, str):
        yield loc, value
    elif isinstance(value, NodeBase):
        yield from walk(value, loc)
    elif isinstance(value, (tuple, list)):
        for i, item in enumerate(value):
            yield from _walk_value(item, loc + (i,))
    elif isinstance(value, dict):
        for key, item in value.items():
            yield from _walk_value(item, loc + (key,))


def _takes_node(tp: object) -> bool:
    """True if a field of type `tp` can hold a texture node (and so a node's name)."""
    import types
    import typing

    if isinstance(tp, type):
        return issubclass(tp, NodeBase)
    origin = typing.get_origin(tp)
    if origin is typing.Literal:
        return False
    return (
        any(_takes_node(arg) for arg in typing.get_args(tp) if arg is not Ellipsis)
        if origin or isinstance(tp, types.UnionType)
        else False
    )

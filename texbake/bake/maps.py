"""What every map type's baker works with: the bake context, the map-type table and shared helpers.

Each map type is one module in texbake/bake/kinds/ (its config model, baker and declared facts),
registered with `@map_type`.

A baker is `bake_x(surface, ctx, spec) -> {output_key: (N, C) float32}` in
working units (scene-linear color, object-space vectors, AO in [0, 1]). The
key "output" is the map itself; other keys name the spec field that holds
the path of an extra output (an AO map's `bent_normal`). Encoding for a file
(sRGB for color maps, n * 0.5 + 0.5 for normals, bounds-normalized
positions) happens in `encode`, so float outputs keep the raw values.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from texbake.bake.surface import Surface
from texbake.config.maps import MapOutput, OffsetCage, Transfer, register_model
from texbake.config.schema import Job
from texbake.io.meshes import Mesh, to_object
from texbake.textures.nodes import record

if TYPE_CHECKING:
    from texbake.bake.lightmap import SceneShading
    from texbake.raytrace.scene import RayScene
    from texbake.uv.layout import UVLayout

# Texels evaluated at once by texture graphs: bounds their temporaries.
CHUNK = 1 << 20

Outputs = dict[str, np.ndarray]


@dataclass
class Memo:
    """Per-mesh results made once, on first use, and shared by every map of the mesh."""

    textures: dict[str, Any] | None = None
    """The job's texture records (BakeContext.texture_records)."""
    tangents: tuple[np.ndarray, np.ndarray] | None = None
    """MikkTSpace frames and corner normals (BakeContext.tangent_frames)."""
    seams: tuple[np.ndarray, np.ndarray, Any] | None = None
    """Welded positions, each corner's welded vertex, the faces across each edge (BakeContext.seams)."""
    traces: dict[str, Any] = field(default_factory=dict)
    """Light-map traces by LightmapMap.transport_key."""


@dataclass(frozen=True)
class BakeContext:
    """What bakers may read besides the Surface."""

    mesh: Mesh
    job: Job
    base_dir: Path
    scene: RayScene | None = None
    """The job's RayScene (every mesh), when a map needs rays."""
    face_normals: np.ndarray | None = None
    """(F, 3) unit geometric normals of `mesh`, when a map needs rays."""
    shading: SceneShading | None = None
    """Materials of every mesh at ray hits (light maps)."""
    albedo: object = 0.8
    """This mesh's albedo Value (radiosity)."""
    layout: UVLayout | None = None
    """This mesh's UVLayout."""
    mesh_index: int = 0
    """Index of this mesh in the job's `meshes`."""
    pair_by_name: bool = True
    """Transfer: texels of a part `X_low` only see the high part `X_high`."""
    faces_at: np.ndarray | None = None
    """(H, W) int: the face under each output texel (-1: none), for `adjacent_faces` margins; None for a
    texture baked without a Surface."""
    matches: dict = field(default_factory=dict)
    """Transfer matches already found for this Surface, by (source, cage, front, back): maps share them."""
    memo: Memo = field(default_factory=Memo)

    def texture_records(self) -> dict[str, Any]:
        """The job's named texture nodes as the texture engine reads them; made once."""
        if self.memo.textures is None:
            self.memo.textures = record(dict(self.job.textures))
        return self.memo.textures

    def tangent_frames(self) -> tuple[np.ndarray, np.ndarray]:
        """MikkTSpace frames (F, 3, 4) and corner normals (F, 3, 3) of the mesh in its layout, in the file's
        coordinates; computed once, for every map and the output mesh."""
        if self.memo.tangents is None:
            from texbake.bake.tangents import object_tangents

            assert self.layout is not None
            self.memo.tangents = object_tangents(self.mesh, self.layout)
        return self.memo.tangents

    def seams(self) -> tuple[np.ndarray, np.ndarray, Any]:
        """(V', 3) welded positions, (F, 3) each face corner's welded vertex and the faces across each edge
        (texbake.bake.padding.neighbours_of), for margins that cross UV seams; computed once per mesh."""
        if self.memo.seams is None:
            from texbake.bake.padding import neighbours_of

            assert self.layout is not None
            # Faces meet in 3D where their corners have the same positions (a file's vertices are split at
            # its own UV seams: welded here by exact position).
            unique, inverse = np.unique(self.mesh.positions, axis=0, return_inverse=True)
            corner_vertex = inverse.reshape(-1)[self.layout.vertex_map[self.layout.faces]]
            self.memo.seams = (unique, corner_vertex, neighbours_of(corner_vertex))
        return self.memo.seams


def evaluate_surface(
    node: object, surface: Surface, ctx: BakeContext, shift: tuple[float, float] = (0.0, 0.0)
) -> np.ndarray:
    """A texture graph (or any Value: number, color, name) on every texel of a Surface, in chunks; (N, C) float32.

    `shift` moves every sample by (dx, dy) texels (x right, y down) along the surface: UVs,
    positions and input UVs alike (finite differences of bump textures).
    """
    from texbake.textures.graph import Samples, value  # numba's import waits for the first texture

    node = record(node)  # the texture engine reads records of the config's nodes
    # One texel step: u grows by 1/W to the right, v falls by 1/H downwards.
    step = np.array([[1.0 / surface.width, 0.0, 0.0, -1.0 / surface.height]])
    dx, dy = shift
    materials = ctx.mesh.labels("material")  # what `by_material` nodes read
    parts = []
    for chunk in surface.chunks(CHUNK):
        dpos = chunk.dposition
        uv_input, duv_input = chunk.input_uv, chunk.input_duv
        if uv_input is not None and duv_input is not None:
            uv_input = uv_input + dx * duv_input[:, :2] + dy * duv_input[:, 2:]
        uv, position, normal = chunk.uv, chunk.position, chunk.normal
        if dx or dy:
            uv = uv + np.array([dx / surface.width, -dy / surface.height], np.float32)
            position = position + dx * dpos[:, :3] + dy * dpos[:, 3:]
        if ctx.mesh.world_from_object is not None:
            # Solid textures stick to the object: they read the file's coordinates, not the placed ones.
            linear = np.linalg.inv(ctx.mesh.world_from_object[:3, :3]).T
            position, normal = (a.astype(np.float32) for a in to_object(ctx.mesh, position, normal))  # type: ignore[union-attr]  # to_object returns arrays for arrays given
            dpos = np.concatenate([dpos[:, :3] @ linear, dpos[:, 3:] @ linear], axis=1)
        samples = Samples(
            uv=uv,
            position=position,
            normal=normal,
            duv=step,
            dposition=dpos,
            uv_input=uv_input,
            duv_input=duv_input,
            material=materials.face[chunk.face],
            material_names=materials.names,
            base_dir=ctx.base_dir,
            named=ctx.texture_records(),
            working_space=ctx.job.color.working_space,
            ocio_config=ctx.job.color.config,
        )
        got = value(node, samples)
        parts.append(np.broadcast_to(got, (len(chunk), got.shape[1])).astype(np.float32))
    if not parts:
        return np.zeros((0, 3), np.float32)
    return np.concatenate(parts)


# Map types ----------------------------------------------------------------------------------------

# How an extra output is stored: `color` is color-managed like a color map, `unit_vector` is n * 0.5 + 0.5
# in integer files (raw in float files), `data` is stored as it is (masks).
ExtraKind = str


@dataclass(frozen=True)
class MapKind:
    """A map type: its baker and what the output stage needs to know to store its values.

    Attributes
    ----------
    bake : callable
        baker(surface, ctx, spec) -> {"output": (N, C), extra key: (N, C), "valid": (N,) bool, "miss": (N,)
        bool}; `spec` is the map's own config model (AOMap for `ao`, ...). `valid` marks texels whose
        values count (not inside geometry); `miss`, for transfer maps, texels whose ray met no high mesh.
    is_color : bool
        Color-managed (converted to the output color space) rather than data.
    needs_rays : bool
        Asks for the job's RayScene.
    background : float
        Value of texels outside every chart and beyond the margin.
    extras : dict
        Extra outputs it may write (a config key naming a path) and how each is stored (ExtraKind).
    integer_encoding : callable, optional
        encode(values, spec, ctx) -> (values in [0, 1], decode attributes): how a signed map (its
        domain, texbake.domains) is remapped for a file that holds no negative values.
    material_slot : callable
        slot(spec) -> "base_color", "normal", "occlusion", "emissive", "lightmap" or None: where an output
        mesh's material uses the map.
    mip_rule : str
        How its MIP levels are filtered (texbake.outputs.mips): color, normal, data or nearest; "" is
        color for color maps and data for the others.
    """

    bake: Callable[[Surface, BakeContext, Any], Outputs]
    is_color: bool
    needs_rays: bool = False
    background: float = 0.0
    extras: dict[str, ExtraKind] = field(default_factory=dict)
    integer_encoding: Callable[[np.ndarray, Any, BakeContext], tuple[np.ndarray, dict[str, str]]] | None = None
    material_slot: Callable[[Any], str | None] = lambda spec: None
    mip_rule: str = ""
    margin_mode: str = "extend"
    """How `margin_mode: auto` fills its margin: `extend` or `adjacent_faces` (texbake.bake.padding)."""
    preview: Callable[[Any], str | None] = lambda spec: None
    """preview(spec) -> how `texbake preview` applies the map (texbake.pipeline.preview.PREVIEW_KINDS:
    albedo, normal, object_normal, ao, lightmap), or None for a map it does not show."""
    warmup: tuple[dict[str, Any], ...] = ({},)
    """Config entries (less `type` and `output`) that `texbake warmup` bakes to compile every kernel the
    map reaches (texbake.pipeline.warmup: the job's mesh has a high-poly source and lights)."""

    def rule(self) -> str:
        """The MIP rule of its main output."""
        return self.mip_rule or ("color" if self.is_color else "data")


MAP_KINDS: dict[str, MapKind] = {}
"""Every map type by its `type:` name."""


F = TypeVar("F", bound=Callable[..., Any])


def map_type(name: str, model: type[MapOutput], **options: Any) -> Callable[[F], F]:
    """@map_type(name, model, **options): register the decorated baker as map type `name`, configured by
    `model` (its `type: Literal[name]` model; texbake.config.maps.MAP_MODELS); options are MapKind's other
    fields."""

    def register(baker: F) -> F:
        register_model(name, model)
        MAP_KINDS[name] = MapKind(bake=baker, **options)
        return baker

    return register


# Transfer maps may also write where their rays missed.
TRANSFER_EXTRAS = {"ray_miss": "data"}


def transfer_match(surface: Surface, ctx: BakeContext, spec: Transfer):
    """Where every texel lands on the spec's high mesh (texbake.bake.transfer.match)."""
    from texbake.bake.transfer import load_cage, match, offset_cage

    assert spec.source is not None and ctx.layout is not None
    key = (spec.source, spec.cage, spec.front, spec.back)
    if key not in ctx.matches:
        cage: Mesh | None = None
        if isinstance(spec.cage, OffsetCage):
            cage = offset_cage(ctx.mesh, spec.cage.offset)
        elif spec.cage is not None:
            cage = load_cage(ctx.base_dir / spec.cage, ctx.mesh)
        corners = ctx.layout.vertex_map[ctx.layout.faces]
        ctx.matches[key] = match(
            surface, ctx.mesh, ctx.base_dir / spec.source, spec.front, spec.back, cage, corners, ctx.pair_by_name
        )
    return ctx.matches[key]


def high_mesh(ctx: BakeContext, spec: Transfer):
    """The spec's whole high mesh, placed like this mesh (texbake.bake.transfer.HighPart)."""
    from texbake.bake.transfer import high_part

    assert spec.source is not None
    return high_part(ctx.base_dir / spec.source, None, ctx.mesh.world_from_object)


def with_miss(out: Outputs, spec: Transfer, m) -> Outputs:
    """Add the `ray_miss` mask when the spec asks for it, `miss` (N,) bool for the QA report, and with
    `misses: fill`, `valid` (N,) bool: the texels whose rays hit, from which the others are filled."""
    if spec.ray_miss:
        out["ray_miss"] = (~m.hit).astype(np.float32)[:, None]
    out["miss"] = ~m.hit
    if spec.misses == "fill":
        out["valid"] = m.hit & out["valid"] if "valid" in out else m.hit.copy()
    return out


def at_vertices(of_mesh: Callable[[Mesh], np.ndarray], surface: Surface, ctx: BakeContext, spec: Transfer) -> Outputs:
    """A per-vertex quantity (V, C) of the low mesh interpolated at each texel, or of the high mesh at the matches."""
    from texbake.texel_cover import interpolate

    if spec.source is None:
        assert ctx.layout is not None
        corners = np.ascontiguousarray(ctx.layout.vertex_map[ctx.layout.faces], dtype=np.int64)
        values = np.ascontiguousarray(of_mesh(ctx.mesh), np.float64)
        return {"output": interpolate(values, corners, surface.face, surface.bary)}

    m = transfer_match(surface, ctx, spec)
    high = high_mesh(ctx, spec).mesh
    out = np.einsum("nk,nkc->nc", m.bary, of_mesh(high)[high.faces[m.face]]).astype(np.float32)
    return with_miss({"output": out}, spec, m)


def scale_offset(scale: np.ndarray, offset: np.ndarray) -> dict[str, str]:
    """Decode attributes of a remapped map: value = stored * scale + offset, per channel."""
    return {
        "texbake:scale": " ".join(f"{x:.9g}" for x in np.atleast_1d(scale)),
        "texbake:offset": " ".join(f"{x:.9g}" for x in np.atleast_1d(offset)),
    }


def object_normals(mesh: Mesh, normals: np.ndarray) -> np.ndarray:
    """(N, 3) world-space unit normals in the file's coordinates."""
    out = to_object(mesh, normals=normals)[1]
    assert out is not None
    return out


# The map types register as their modules are imported.
from texbake.bake import kinds as _kinds  # noqa: E402, F401

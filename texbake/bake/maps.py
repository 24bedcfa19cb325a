"""Bakers: per-texel values of each map type, and how they are stored.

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
from typing import TYPE_CHECKING, Any

import numpy as np

from texbake import targets
from texbake.bake.surface import Surface
from texbake.config.schema import (
    AlbedoMap,
    AOMap,
    CavityMap,
    CurvatureMap,
    HeightMap,
    IDMap,
    Job,
    LightmapMap,
    MapSpec,
    NormalMap,
    PositionMap,
    ThicknessMap,
    Transfer,
    WireframeMap,
)  # fmt: skip
from texbake.io.color import as_rgb, distinct_colors
from texbake.io.meshes import Mesh, to_object
from texbake.registry import registrar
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
    warmup: tuple[dict[str, Any], ...] = ({},)
    """Config entries (less `type` and `output`) that `texbake warmup` bakes to compile every kernel the
    map reaches (texbake.pipeline.warmup: the job's mesh has a high-poly source and lights)."""

    def rule(self) -> str:
        """The MIP rule of its main output."""
        return self.mip_rule or ("color" if self.is_color else "data")


MAP_KINDS: dict[str, MapKind] = {}
"""Every map type by its `type:` name."""


map_type = registrar(MAP_KINDS, lambda baker, **options: MapKind(bake=baker, **options))
"""@map_type(name, **options): register the decorated baker as map type `name` (options: MapKind's other fields)."""


# Transfer maps may also write where their rays missed.
_TRANSFER_EXTRAS = {"ray_miss": "data"}


@map_type("albedo", is_color=True, extras=_TRANSFER_EXTRAS,
          material_slot=lambda spec: None if spec.material == "none" else spec.material)  # fmt: skip
def bake_albedo(surface: Surface, ctx: BakeContext, spec: AlbedoMap) -> Outputs:
    """Base color: the named texture graph at each texel, or a high mesh's own colors; (N, C) linear,
    (N, 4) RGB + straight alpha with `opacity`."""
    outputs = _albedo(surface, ctx, spec)
    if spec.opacity is None:
        return outputs
    from texbake.io.color import as_rgb

    alpha = np.clip(evaluate_surface(ctx.job.textures[spec.opacity], surface, ctx)[:, :1], 0.0, 1.0)
    return {**outputs, "output": np.concatenate([as_rgb(outputs["output"]), alpha], axis=1).astype(np.float32)}


def _albedo(surface: Surface, ctx: BakeContext, spec: AlbedoMap) -> Outputs:
    """The albedo's colors without opacity."""
    if spec.source is None:
        return {"output": evaluate_surface(ctx.job.textures[spec.texture], surface, ctx)}  # type: ignore[index]  # validated: the name is defined
    from dataclasses import replace

    from texbake.bake.transfer import transfer_albedo
    from texbake.io.images import read_image

    high = _high(ctx, spec).mesh
    if spec.source_texture is not None:
        high = replace(high, texture=read_image(ctx.base_dir / spec.source_texture)[0])
    m = _transfer(surface, ctx, spec)
    return _with_miss({"output": transfer_albedo(high, m, ctx.job.color.working_space, ctx.job.color.config)}, spec, m)


@map_type("position", is_color=False, integer_encoding=lambda v, spec, ctx: _encode_position(v, spec, ctx))
def bake_position(surface: Surface, ctx: BakeContext, spec: PositionMap) -> Outputs:
    """Position, object or world space; (N, 3)."""
    if spec.space == "world":
        return {"output": surface.position}
    return {"output": to_object(ctx.mesh, surface.position)[0].astype(np.float32)}  # type: ignore[union-attr]  # to_object returns arrays for arrays given


def _transfer(surface: Surface, ctx: BakeContext, spec: Transfer):
    """Where every texel lands on the spec's high mesh (texbake.bake.transfer.match)."""
    from texbake.bake.transfer import load_cage, match

    assert spec.source is not None and ctx.layout is not None
    key = (spec.source, spec.cage, spec.front, spec.back)
    if key not in ctx.matches:
        cage = None if spec.cage is None else load_cage(ctx.base_dir / spec.cage, ctx.mesh)
        corners = ctx.layout.vertex_map[ctx.layout.faces]
        ctx.matches[key] = match(surface, ctx.mesh, ctx.base_dir / spec.source, spec.front, spec.back, cage, corners,
                                 ctx.pair_by_name)  # fmt: skip
    return ctx.matches[key]


def _high(ctx: BakeContext, spec: Transfer):
    """The spec's whole high mesh, placed like this mesh (texbake.bake.transfer.HighPart)."""
    from texbake.bake.transfer import high_part

    assert spec.source is not None
    return high_part(ctx.base_dir / spec.source, None, ctx.mesh.world_from_object)


def _with_miss(out: Outputs, spec: Transfer, m) -> Outputs:
    """Add the `ray_miss` mask when the spec asks for it, and `miss` (N,) bool for the QA report."""
    if spec.ray_miss:
        out["ray_miss"] = (~m.hit).astype(np.float32)[:, None]
    out["miss"] = ~m.hit
    return out


@map_type(
    "height",
    is_color=False,
    extras=_TRANSFER_EXTRAS,
    integer_encoding=lambda v, spec, ctx: _encode_height(v, spec, ctx),
)
def bake_height(surface: Surface, ctx: BakeContext, spec: HeightMap) -> Outputs:
    """(N, 1): signed distance from the low surface to the high one (+ outside), mesh units."""
    m = _transfer(surface, ctx, spec)
    return _with_miss({"output": m.height.astype(np.float32)[:, None]}, spec, m)


@map_type(
    "normal",
    is_color=False,
    extras=_TRANSFER_EXTRAS,
    material_slot=lambda spec: "normal" if spec.space == "tangent" else None,
    mip_rule="normal",
    margin_mode="adjacent_faces",  # object and world space; tangent space stays extended (encode.margin_mode)
    warmup=({"space": "tangent", "ray_miss": "out/{mesh}_miss.png"}, {"space": "tangent", "bump": {"type": "fbm"}}),
)
@map_type("world_normal", is_color=False, extras=_TRANSFER_EXTRAS, mip_rule="normal", margin_mode="adjacent_faces")
def bake_normal(surface: Surface, ctx: BakeContext, spec: NormalMap) -> Outputs:
    """Unit normal in object, world or tangent space: the surface's, bump-mapped, or a high mesh's; (N, 3)."""
    n = surface.normal.astype(np.float64)
    extra: Outputs = {}
    if spec.source is not None:
        m = _transfer(surface, ctx, spec)
        n = m.normal
        _with_miss(extra, spec, m)
    if spec.bump is not None:
        n = _bumped(n, surface, ctx, spec)
    if spec.space == "world":
        return {"output": n.astype(np.float32), **extra}
    # Object and tangent space: in the file's coordinates, where engines compute the tangents.
    n = _object_normals(ctx.mesh, n)
    if spec.space == "object":
        return {"output": n.astype(np.float32), **extra}
    from texbake.bake.tangents import tangent_basis, to_tangent_space

    frames, corner_normals = ctx.tangent_frames()
    basis = tangent_basis(frames, corner_normals, surface.face, surface.bary)
    local = to_tangent_space(n, *basis)
    if (spec.normal_convention or targets.value("normal_y", ctx.job.target)) == "directx":
        local[:, 1] *= -1
    return {"output": local.astype(np.float32), **extra}


def _bumped(n: np.ndarray, surface: Surface, ctx: BakeContext, spec: NormalMap) -> np.ndarray:
    """Blinn's bump mapping with central differences of the height over one texel."""
    h = {
        s: evaluate_surface(spec.bump, surface, ctx, s)[:, 0].astype(np.float64)
        for s in ((1, 0), (-1, 0), (0, 1), (0, -1))
    }
    dpos = surface.dposition
    # Per texel step: dh/dx, dh/dy; the surface's P_x, P_y (x right, y down), so P_u = W P_x, P_v = -H P_y.
    hx = (h[(1, 0)] - h[(-1, 0)]) / 2 * spec.strength
    hy = (h[(0, 1)] - h[(0, -1)]) / 2 * spec.strength
    px, py = dpos[:, :3], dpos[:, 3:]
    # In texel units: B_u P_v-terms become hx (n x -py) and hy (n x px), over |px x -py|.
    # Signed area along n: right for mirrored charts too. (t = -y runs up, as v does.)
    area = (np.cross(px, -py) * n).sum(axis=1, keepdims=True)
    area = np.where(np.abs(area) > 1e-30, area, 1e-30)
    d = (hx[:, None] * np.cross(n, -py) - (-hy)[:, None] * np.cross(n, px)) / area
    out = n + d
    return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-30)


@map_type("uv_mask", is_color=False)
def bake_uv_mask(surface: Surface, ctx: BakeContext, spec: MapSpec) -> Outputs:
    """(N, 1): 1 where the texel's face is valid in the layout."""
    face_valid = getattr(ctx.layout, "face_valid", None)
    valid = np.ones(len(surface), bool) if face_valid is None else face_valid[surface.face]
    return {"output": valid.astype(np.float32)[:, None]}


@map_type("id", is_color=True, mip_rule="nearest")
def bake_id(surface: Surface, ctx: BakeContext, spec: IDMap) -> Outputs:
    """(N, 3): one flat color per mesh (its index in the job), UV chart, material or part."""
    if spec.by == "chart":
        from texbake.uv.metrics import chart_labels

        assert ctx.layout is not None
        n, label = chart_labels(ctx.layout)
        return {"output": distinct_colors(n)[label[surface.face]]}
    if spec.by in ("material", "part"):
        labels = ctx.mesh.labels(spec.by)
        return {"output": distinct_colors(len(labels.names))[labels.face[surface.face]]}
    return {"output": np.repeat(distinct_colors(ctx.mesh_index + 1)[-1:], len(surface), axis=0)}


@map_type("wireframe", is_color=False)
def bake_wireframe(surface: Surface, ctx: BakeContext, spec: WireframeMap) -> Outputs:
    """(N, 1): 1 within `width` texels of the texel's triangle's edges (in the layout), fading over a texel."""
    from texbake.texel_cover import pixel_coordinates

    assert ctx.layout is not None
    xy = pixel_coordinates(ctx.layout.uv, surface.width, surface.height)[ctx.layout.faces]  # (F, 3, 2)
    e = np.stack([xy[:, 2] - xy[:, 1], xy[:, 0] - xy[:, 2], xy[:, 1] - xy[:, 0]], axis=1)  # edge opposite corner k
    length = np.linalg.norm(e, axis=2)  # (F, 3)
    twice_area = np.abs(e[:, 1, 0] * e[:, 2, 1] - e[:, 1, 1] * e[:, 2, 0])  # (F,)
    # Distance to the edge opposite corner k: bary_k times that corner's height over the edge.
    height = twice_area[:, None] / np.maximum(length, 1e-30)
    d = (surface.bary * height[surface.face]).min(axis=1)
    w = spec.width / 2
    return {"output": np.clip(w + 0.5 - d, 0.0, 1.0).astype(np.float32)[:, None]}


@map_type("thickness", is_color=False, needs_rays=True, warmup=({"samples": 4},))
def bake_thickness(surface: Surface, ctx: BakeContext, spec: ThicknessMap) -> Outputs:
    """(N, 1): mean hit distance of rays cast into the surface, over max_distance, in [0, 1]."""
    from texbake.bake.ao import hit_distances

    assert ctx.scene is not None and ctx.face_normals is not None
    reach = float(spec.max_distance or ctx.scene.diagonal / 4)
    t = hit_distances(surface, ctx.scene, ctx.face_normals, spec.samples, spec.seed, reach, inward=True, reduce="mean")
    return {"output": (t / reach).astype(np.float32)[:, None]}


def _at_vertices(of_mesh: Callable[[Mesh], np.ndarray], surface: Surface, ctx: BakeContext, spec: Transfer) -> Outputs:
    """A per-vertex quantity (V, C) of the low mesh interpolated at each texel, or of the high mesh at the matches."""
    from texbake.texel_cover import interpolate

    if spec.source is None:
        assert ctx.layout is not None
        corners = np.ascontiguousarray(ctx.layout.vertex_map[ctx.layout.faces], dtype=np.int64)
        values = np.ascontiguousarray(of_mesh(ctx.mesh), np.float64)
        return {"output": interpolate(values, corners, surface.face, surface.bary)}

    m = _transfer(surface, ctx, spec)
    high = _high(ctx, spec).mesh
    out = np.einsum("nk,nkc->nc", m.bary, of_mesh(high)[high.faces[m.face]]).astype(np.float32)
    return _with_miss({"output": out}, spec, m)


@map_type(
    "curvature",
    is_color=False,
    extras=_TRANSFER_EXTRAS,
    integer_encoding=lambda v, spec, ctx: _encode_curvature(v, spec, ctx),
)
def bake_curvature(surface: Surface, ctx: BakeContext, spec: CurvatureMap) -> Outputs:
    """(N, 1) mean curvature at each texel (vertex estimates interpolated), 1 / mesh units."""
    from texbake.bake.curvature import vertex_curvature

    return _at_vertices(lambda mesh: vertex_curvature(mesh)[:, None], surface, ctx, spec)


@map_type("cavity", is_color=False, background=1.0, extras=_TRANSFER_EXTRAS)
def bake_cavity(surface: Surface, ctx: BakeContext, spec: CavityMap) -> Outputs:
    """(N, 1) cavity in [0, 1]: 1 open, darker in creases (see CavityMap)."""
    from texbake.bake.curvature import vertex_cavity

    def of(mesh: Mesh) -> np.ndarray:
        radius = spec.radius or float(np.linalg.norm(np.ptp(mesh.positions, axis=0))) / 100
        return vertex_cavity(mesh, radius, spec.contrast)[:, None]

    return _at_vertices(of, surface, ctx, spec)


@map_type(
    "ao",
    is_color=False,
    needs_rays=True,
    background=1.0,
    extras={**_TRANSFER_EXTRAS, "bent_normal": "unit_vector"},
    material_slot=lambda spec: "occlusion",
    margin_mode="adjacent_faces",
    warmup=({"samples": 4, "bent_normal": "out/{mesh}_bent.png"},),
)
def bake_ao_map(surface: Surface, ctx: BakeContext, spec: AOMap) -> Outputs:
    """Ambient occlusion (N, 1), and the bent normal (N, 3) when asked for."""
    from texbake.bake.ao import bake_ao

    assert ctx.scene is not None and ctx.face_normals is not None
    scene, face_normals, where = ctx.scene, ctx.face_normals, surface
    m = None
    if spec.source is not None:
        # AO of the high mesh (against itself), at the points the low texels find on it.
        from dataclasses import replace

        from texbake.bake.ao import geometric_normals

        whole = _high(ctx, spec)
        high, scene = whole.mesh, whole.scene
        m = _transfer(surface, ctx, spec)
        face_normals = geometric_normals(high.positions, high.faces)
        where = replace(surface, position=m.position.astype(np.float32), normal=m.normal.astype(np.float32),
                        face=m.face.astype(np.int32))  # fmt: skip
    result = bake_ao(
        where, scene, face_normals, samples=spec.samples, max_distance=spec.max_distance,
        falloff=spec.falloff, sampler=spec.sampler, seed=spec.seed, bent_normal=spec.bent_normal is not None,
    )  # fmt: skip
    out: Outputs = {"output": result.ao[:, None]}
    if result.bent_normal is not None:
        out["bent_normal"] = to_object(ctx.mesh, normals=result.bent_normal)[1].astype(np.float32)  # type: ignore[union-attr]  # to_object returns arrays for arrays given
    return out if m is None else _with_miss(out, spec, m)


# Light maps are linear HDR color: EXR keeps them linear, 8/16-bit previews are sRGB-encoded.
@map_type(
    "lightmap",
    is_color=True,
    needs_rays=True,
    extras={"preview": "color", "direction": "data", "sh_l1x": "data", "sh_l1y": "data", "sh_l1z": "data"},
    material_slot=lambda spec: "lightmap",
    margin_mode="adjacent_faces",
    warmup=({"samples": 2, "bounces": 1},),
)
def bake_lightmap_map(surface: Surface, ctx: BakeContext, spec: LightmapMap) -> Outputs:
    """Irradiance, radiosity or a composite with a base texture; (N, 3) linear HDR, plus validity."""
    from texbake.bake.ao import offset_normals
    from texbake.bake.denoise import denoise_lightmap
    from texbake.bake.lightmap import bake_lightmap

    assert ctx.scene is not None and ctx.face_normals is not None
    # Entries that differ only in what they make of the light share one trace, kept per mesh under the
    # settings of the light transport (LightmapMap.transport_key).
    transport = spec.transport_key()
    if transport not in ctx.memo.traces:
        ctx.memo.traces[transport] = bake_lightmap(
            surface, ctx.scene, ctx.shading, offset_normals(surface, ctx.face_normals), ctx.job.lights,  # type: ignore[arg-type]  # ray maps always get a scene and shading
            samples=spec.samples, bounces=spec.bounces, russian_roulette=spec.russian_roulette,
            leak_threshold=spec.leak_threshold, seed=spec.seed, directions=bool(spec.direction), sh=spec.sh,
            base_dir=ctx.base_dir,
            working=ctx.job.color.working_space, ocio=ctx.job.color.config, mesh=ctx.mesh,
        )  # fmt: skip
    result = ctx.memo.traces[transport]
    irradiance = result.irradiance
    if spec.denoise:
        irradiance = denoise_lightmap(irradiance, surface, result.valid)
    scale = 2.0**spec.exposure
    albedo = (
        as_rgb(evaluate_surface(ctx.albedo, surface, ctx))
        if (spec.preview or spec.output_quantity == "radiosity")
        else None
    )
    if spec.output_quantity == "sh_l1":
        values = result.sh[:, 0]  # the band-0 term E0
        if spec.denoise:
            values = denoise_lightmap(values, surface, result.valid)
    elif spec.composite is not None:
        values = irradiance * as_rgb(evaluate_surface(ctx.job.textures[spec.composite], surface, ctx))
    elif spec.output_quantity == "radiosity":
        values = irradiance * albedo
    else:
        values = irradiance
    out: Outputs = {"output": (values * scale).astype(np.float32), "valid": result.valid}
    if spec.preview:
        out["preview"] = (irradiance * albedo * scale).astype(np.float32)
    for axis, key in enumerate(("sh_l1x", "sh_l1y", "sh_l1z")):
        if getattr(spec, key):
            out[key] = (result.sh[:, 1 + axis] * scale).astype(np.float32)
    if spec.direction:
        # World direction and directionality; integer files hold the direction as n * 0.5 + 0.5.
        integer = not spec.direction.lower().endswith(".exr")  # extra outputs take their format's default type
        d = result.direction.astype(np.float32).copy()
        if integer:
            d[:, :3] = d[:, :3] * 0.5 + 0.5
        out["direction"] = d
    return out


def _scale_offset(scale: np.ndarray, offset: np.ndarray) -> dict[str, str]:
    """Decode attributes of a remapped map: value = stored * scale + offset, per channel."""
    return {
        "texbake:scale": " ".join(f"{x:.9g}" for x in np.atleast_1d(scale)),
        "texbake:offset": " ".join(f"{x:.9g}" for x in np.atleast_1d(offset)),
    }


def _encode_curvature(values: np.ndarray, spec: CurvatureMap, ctx: BakeContext) -> tuple[np.ndarray, dict[str, str]]:
    """0.5 + 0.5 * clamp(curvature * scale): 0.5 is flat (curvature beyond 1/scale is clipped)."""
    scale = spec.scale or float(np.linalg.norm(np.ptp(ctx.mesh.positions, axis=0))) / 20
    stored = (0.5 + 0.5 * np.clip(values * scale, -1.0, 1.0)).astype(np.float32)
    return stored, _scale_offset(np.array([2.0 / scale]), np.array([-1.0 / scale]))


def _encode_height(values: np.ndarray, spec: HeightMap, ctx: BakeContext) -> tuple[np.ndarray, dict[str, str]]:
    """0.5 + 0.5 * height / range: 0.5 at the low surface; range is the spec's, else the largest |height|."""
    reach = spec.range or float(np.abs(values).max(initial=0.0)) or 1.0
    stored = (0.5 + 0.5 * np.clip(values / reach, -1.0, 1.0)).astype(np.float32)
    return stored, _scale_offset(np.array([2.0 * reach]), np.array([-reach]))


def _encode_position(values: np.ndarray, spec: PositionMap, ctx: BakeContext) -> tuple[np.ndarray, dict[str, str]]:
    """Positions normalized to the mesh's bounding box (also recorded as `texbake:bounds`)."""
    lo, hi = position_bounds(ctx.mesh, spec)
    extent = np.where(hi > lo, hi - lo, 1.0)
    bounds = {"texbake:bounds": " ".join(f"{x:.9g}" for x in (*lo, *hi))}
    return ((values - lo) / extent).astype(np.float32), {**bounds, **_scale_offset(extent, lo)}


def _object_normals(mesh: Mesh, normals: np.ndarray) -> np.ndarray:
    """(N, 3) world-space unit normals in the file's coordinates."""
    out = to_object(mesh, normals=normals)[1]
    assert out is not None
    return out


def position_bounds(mesh: Mesh, spec: PositionMap) -> np.ndarray:
    """(2, 3) bounds integer position maps are normalized to: the mesh's, in the map's space."""
    if spec.space == "world":
        return mesh.bounds
    p = mesh.file_positions
    return np.stack([p.min(axis=0), p.max(axis=0)])


# Map types kept in modules of their own register as they are imported.
from texbake.bake import proximity as _proximity  # noqa: E402, F401

"""Normal maps: object, world or tangent space (MikkTSpace), bump-mapped or transferred from a high mesh."""

from __future__ import annotations

from typing import Literal

import numpy as np

from texbake import targets
from texbake.bake.maps import (
    TRANSFER_EXTRAS,
    BakeContext,
    Outputs,
    evaluate_surface,
    map_type,
    object_normals,
    transfer_match,
    with_miss,
)
from texbake.bake.surface import Surface
from texbake.config.maps import MapOutput, Transfer
from texbake.config.textures import Value
from texbake.domains import Domain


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

    def layer_name(self) -> str:
        return "N"  # Houdini's and Nuke's name of the layer

    def channels(self) -> int:
        return 3


class WorldNormalMap(NormalMap):
    """World-space normal (a data map): `normal` with `space: world`."""

    type: Literal["world_normal"]  # type: ignore[assignment]  # narrows the parent's literal
    """Map type."""

    space: Literal["world"] = "world"
    """Always world."""


def _preview(spec: NormalMap) -> str:
    # World-space normals are object-space ones for a mesh without a transform (the preview's mesh is the
    # baked file's, in its own coordinates).
    return "normal" if spec.space == "tangent" else "object_normal"


@map_type(
    "world_normal",
    WorldNormalMap,
    preview=_preview,
    is_color=False,
    extras=TRANSFER_EXTRAS,
    mip_rule="normal",
    margin_mode="adjacent_faces",
)
@map_type(
    "normal",
    NormalMap,
    is_color=False,
    extras=TRANSFER_EXTRAS,
    material_slot=lambda spec: "normal" if spec.space == "tangent" else None,
    preview=_preview,
    mip_rule="normal",
    margin_mode="adjacent_faces",  # object and world space; tangent space stays extended (encode.margin_mode)
    warmup=({"space": "tangent", "ray_miss": "out/{mesh}_miss.png"}, {"space": "tangent", "bump": {"type": "fbm"}}),
)
def bake_normal(surface: Surface, ctx: BakeContext, spec: NormalMap) -> Outputs:
    """Unit normal in object, world or tangent space: the surface's, bump-mapped, or a high mesh's; (N, 3)."""
    n = surface.normal.astype(np.float64)
    extra: Outputs = {}
    if spec.source is not None:
        m = transfer_match(surface, ctx, spec)
        n = m.normal
        with_miss(extra, spec, m)
    if spec.bump is not None:
        n = _bumped(n, surface, ctx, spec)
    if spec.space == "world":
        return {"output": n.astype(np.float32), **extra}
    # Object and tangent space: in the file's coordinates, where engines compute the tangents.
    n = object_normals(ctx.mesh, n)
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

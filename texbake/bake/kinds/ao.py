"""The ambient-occlusion map (and its bent normal), ray-traced with Embree."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from texbake.bake.maps import (
    TRANSFER_EXTRAS,
    BakeContext,
    Outputs,
    high_mesh,
    map_type,
    transfer_match,
    with_miss,
)
from texbake.bake.surface import Surface
from texbake.config.base import Seed
from texbake.config.maps import MapOutput, Transfer
from texbake.io.meshes import to_object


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


@map_type(
    "ao",
    AOMap,
    is_color=False,
    needs_rays=True,
    background=1.0,
    extras={**TRANSFER_EXTRAS, "bent_normal": "unit_vector"},
    material_slot=lambda spec: "occlusion",
    preview=lambda spec: "ao",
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

        whole = high_mesh(ctx, spec)
        high, scene = whole.mesh, whole.scene
        m = transfer_match(surface, ctx, spec)
        face_normals = geometric_normals(high.positions, high.faces)
        where = replace(
            surface,
            position=m.position.astype(np.float32),
            normal=m.normal.astype(np.float32),
            face=m.face.astype(np.int32),
        )
    result = bake_ao(
        where,
        scene,
        face_normals,
        samples=spec.samples,
        max_distance=spec.max_distance,
        falloff=spec.falloff,
        sampler=spec.sampler,
        seed=spec.seed,
        bent_normal=spec.bent_normal is not None,
    )
    out: Outputs = {"output": result.ao[:, None]}
    if result.bent_normal is not None:
        out["bent_normal"] = to_object(ctx.mesh, normals=result.bent_normal)[1].astype(np.float32)  # type: ignore[union-attr]  # to_object returns arrays for arrays given
    return out if m is None else with_miss(out, spec, m)

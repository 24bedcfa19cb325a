"""High-poly to low-poly transfer: rays along the low surface's normal find the high surface.

Each low texel casts one ray from p + front * n toward -n, up to front + back:
the first high surface it meets (coming from outside) is the texel's match.
Its interpolated normal and the signed distance (positive outside the low
surface) are what the normal and height maps take. Texels whose ray meets
nothing are reported in a miss mask and keep the low surface's values.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from texbake.bake.surface import Surface
from texbake.io.meshes import Mesh, load_mesh
from texbake.raytrace.scene import RayScene


@dataclass(frozen=True)
class Match:
    """hit : (N,) bool; normal : (N, 3) high normal at the hit (low normal on a miss);
    height : (N,) signed distance, + outside (0 on a miss); position : (N, 3) the hit (low point on a miss);
    face : (N,) high face hit (-1 on a miss)."""

    hit: np.ndarray
    normal: np.ndarray
    height: np.ndarray
    position: np.ndarray
    face: np.ndarray
    bary: np.ndarray
    """(N, 2) Embree barycentrics (u, v) of the hit on its face."""


@functools.lru_cache(maxsize=4)
def _high(path: str, mtime_ns: int) -> tuple[Mesh, RayScene]:
    mesh = load_mesh(path)
    return mesh, RayScene([mesh])


def high_mesh(path: Path) -> tuple[Mesh, RayScene]:
    """The high-poly mesh and its own RayScene, loaded once per file."""
    p = path.resolve()
    return _high(str(p), p.stat().st_mtime_ns)


def match(surface: Surface, low: Mesh, high: Mesh, scene: RayScene, front: float | None, back: float | None) -> Match:
    """Find the high surface under every low texel (see the module docstring)."""
    diag = float(np.linalg.norm(np.ptp(low.positions, axis=0)))
    front = front or diag / 50
    back = back or front
    n = surface.normal.astype(np.float64)
    origins = (surface.position + front * n).astype(np.float32)
    hits = scene.intersect(origins, (-n).astype(np.float32), front + back)
    hit = hits.hit
    normal = n.copy()
    height = np.zeros(len(surface))
    position = surface.position.astype(np.float64)
    if hit.any():
        face, bary = hits.face[hit], hits.bary[hit].astype(np.float64)
        tri = high.normals[high.faces[face]]
        w0 = (1 - bary[:, 0] - bary[:, 1])[:, None]
        hn = w0 * tri[:, 0] + bary[:, :1] * tri[:, 1] + bary[:, 1:] * tri[:, 2]
        normal[hit] = hn / np.maximum(np.linalg.norm(hn, axis=1, keepdims=True), 1e-30)
        height[hit] = front - hits.t[hit]
        position[hit] = surface.position[hit] + (height[hit])[:, None] * n[hit]
    return Match(hit=hit, normal=normal, height=height, position=position, face=np.where(hit, hits.face, -1),
                 bary=hits.bary.astype(np.float64))  # fmt: skip


def transfer_albedo(high: Mesh, m: Match, working: str = "lin_rec709", ocio: str | None = None) -> np.ndarray:
    """(N, 3) linear base color of the high mesh at the matches: its texture, else its vertex colors; black on misses."""
    from texbake.io.color import SRGB, convert
    from texbake.textures.sampling import MipChain, sample_image

    out = np.zeros((len(m.hit), 3), np.float32)
    idx = np.flatnonzero(m.hit)
    if len(idx) == 0:
        return out
    face, b = m.face[idx], m.bary[idx]
    w = np.column_stack([1 - b[:, 0] - b[:, 1], b[:, 0], b[:, 1]])[:, :, None]
    if high.texture is not None and high.uv is not None:
        uv = (w * high.uv[high.faces[face]]).sum(axis=1)
        chain = MipChain.single(convert(high.texture[..., :3], SRGB, working, ocio))
        out[idx] = sample_image(chain, uv, filter="bilinear")
    elif high.colors is not None:
        out[idx] = convert((w * high.colors[high.faces[face]][:, :, :3]).sum(axis=1), SRGB, working, ocio)
    return out

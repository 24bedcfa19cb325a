"""Look at the bake on the low mesh: render the high bunny, the low bunny, and the low bunny with its
baked tangent-space normal map (decoded with MikkTSpace frames, as an engine does), side by side.

Run from the project root after the bake: `python examples/highpoly/preview.py` writes
examples/highpoly/out/preview.png. Ray cast with texbake's RayScene (Embree), Lambert shading.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from texbake.bake.tangents import from_tangent_space, object_tangents, tangent_basis
from texbake.io.color import LINEAR, SRGB, convert
from texbake.io.images import write_image
from texbake.io.meshes import Mesh, load_mesh
from texbake.raytrace.scene import RayScene
from texbake.textures import evaluate_texture
from texbake.uv.layout import existing_layout

HERE = Path(__file__).resolve().parent
HIGH = HERE.parents[2] / "shared" / "meshes" / "stanford-bunny.obj"
SIZE = 512
LIGHT = np.array([0.5, 0.8, 0.6]) / np.linalg.norm([0.5, 0.8, 0.6])


def camera_rays(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """Orthographic rays over the mesh's bounds, looking down -z; (SIZE^2, 3) origins and directions."""
    lo, hi = mesh.bounds
    half = (hi - lo)[:2].max() * 0.55
    center = (lo + hi) / 2
    y, x = np.mgrid[0:SIZE, 0:SIZE]
    sx = center[0] + ((x + 0.5) / SIZE * 2 - 1) * half
    sy = center[1] - ((y + 0.5) / SIZE * 2 - 1) * half
    origins = np.stack([sx, sy, np.full_like(sx, hi[2] + 1.0)], axis=-1).reshape(-1, 3)
    return origins.astype(np.float32), np.tile(np.float32([0, 0, -1]), (len(origins), 1))


def shade(mesh: Mesh, normal_map: Path | None, rays: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """(SIZE, SIZE, 3) Lambert image of `mesh`, its normals from `normal_map` where given."""
    with RayScene([mesh]) as scene:
        hits = scene.intersect(*rays)
    hit = hits.hit
    face = hits.face[hit]
    u, v = hits.bary[hit, 0].astype(np.float64), hits.bary[hit, 1].astype(np.float64)
    bary = np.column_stack([1 - u - v, u, v])
    n = (bary[:, :, None] * mesh.normals[mesh.faces[face]]).sum(axis=1)
    if normal_map is not None:
        layout = existing_layout(mesh)
        uv = (bary[:, :, None] * layout.uv[layout.faces[face]]).sum(axis=1)
        local = evaluate_texture(
            {"type": "image", "path": str(normal_map), "colorspace": "Raw", "mipmap": "none"}, uv=uv
        )
        basis = tangent_basis(*object_tangents(mesh, layout), face, bary.astype(np.float32))
        n = from_tangent_space(local.astype(np.float64) * 2 - 1, *basis)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    image = np.full((SIZE * SIZE, 3), 0.18)
    image[hit] = (0.08 + 0.85 * np.clip(n @ LIGHT, 0, 1))[:, None] * [0.9, 0.82, 0.7]
    return image.reshape(SIZE, SIZE, 3)


def main() -> None:
    low = load_mesh(HERE / "out" / "bunny_low_baked.obj")
    high = load_mesh(HIGH)
    rays = camera_rays(high)
    panels = [shade(high, None, rays), shade(low, None, rays), shade(low, HERE / "out" / "bunny_low_normal.png", rays)]
    sheet = convert(np.concatenate(panels, axis=1).astype(np.float32), LINEAR, SRGB)
    write_image(HERE / "out" / "preview.png", sheet, pixel_type="uint8", colorspace=SRGB)
    print(f"{HERE / 'out' / 'preview.png'}: high ({len(high.faces)} faces) | low ({len(low.faces)}) | low + normal map")
    # How far each low render is from the high one, where all three see the bunny.
    seen = np.all([(p != 0.18).any(axis=2) for p in panels], axis=0)
    for name, panel in (("low", panels[1]), ("low + normal map", panels[2])):
        rms = np.sqrt(np.mean((panel[seen] - panels[0][seen]) ** 2))
        print(f"  {name}: RMS difference from the high render {rms:.4f} (linear shading, {seen.sum()} pixels)")


if __name__ == "__main__":
    main()

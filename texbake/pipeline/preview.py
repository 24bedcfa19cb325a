"""Preview renders of a baked job: each mesh under a fixed light rig from several views, without its maps
and with them (albedo or the light map's radiosity, tangent-space normal maps decoded with the
MikkTSpace frames of the baked mesh, AO), beside its high-poly `source` when it has one; one contact
sheet per job.

The light rig turns with the camera: a key light from the upper left, a fill from the right, and a
little ambient, so every view is lit alike. Views are orthographic, fitted to the mesh's bounding sphere.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from texbake.bake.maps import MAP_KINDS
from texbake.config.loader import LoadedJob
from texbake.errors import ConfigError, InputError

# View name -> direction toward the camera.
VIEWS = {"front": (0.0, 0.0, 1.0), "back": (0.0, 0.0, -1.0), "side": (1.0, 0.0, 0.0), "left": (-1.0, 0.0, 0.0),
         "top": (0.0, 1.0, 0.0), "three_quarter": (0.6, 0.45, 0.66)}  # fmt: skip
BACKGROUND = 0.18


@dataclass
class BakedMesh:
    """What a preview needs of one baked mesh: the output mesh with its bake UVs and the maps' files."""

    name: str
    mesh_file: Path
    maps: dict[str, Path]
    source: Path | None
    albedo: Any
    exposure: float = 0.0


def baked_meshes(job: LoadedJob, out_dir: Path | None = None) -> list[BakedMesh]:
    """The job's baked meshes and map files, as planned; an InputError when one is not there (not baked yet)."""
    from texbake.pipeline.plan import planned_outputs

    planned = planned_outputs(job, out_dir)
    found = []
    for mesh_spec in job.spec.meshes:
        if mesh_spec.shadow_only:
            continue
        mine = [o for o in planned if o.mesh == mesh_spec.label]
        mesh_file = next((o.path for o in mine if o.key == "mesh:obj"), None) or next(
            (o.path for o in mine if o.key == "mesh:glb"), None
        )
        if mesh_file is None:
            raise ConfigError(f"{job.path}: preview needs the baked mesh with its UVs: set bake.mesh_output and "
                              "mesh_formats (obj or glb)")  # fmt: skip
        maps: dict[str, Path] = {}
        exposure = 0.0
        for o in mine:
            # KTX2 has no OIIO reader: a preview takes the map from another file of the job.
            if o.map_index is None or o.key != "output" or o.path.suffix.lower() == ".ktx2":
                continue
            spec = job.spec.bake.maps[o.map_index]
            slot = MAP_KINDS[spec.type].material_slot(spec)
            if slot == "emissive":
                continue
            kind = {"base_color": "albedo", "normal": "normal"}.get(slot or "", spec.type)
            if kind in ("albedo", "normal", "ao", "lightmap") and kind not in maps:
                maps[kind] = o.path
                if kind == "lightmap":
                    exposure = float(getattr(spec, "exposure", 0.0))
        for path in [mesh_file, *maps.values()]:
            if not path.is_file():
                raise InputError(f"{path}: not there: bake the job first (texbake bake {job.path})")
        source = job.resolve(mesh_spec.source) if mesh_spec.source else None
        found.append(BakedMesh(mesh_spec.label, mesh_file, maps, source, mesh_spec.albedo, exposure))
    return found


def view_directions(views: list[str] | None, turntable: int | None) -> list[tuple[str, np.ndarray]]:
    """(label, unit direction toward the camera) of each view."""
    if turntable:
        return [(f"{360 * k // turntable} deg", np.array([np.sin(2 * np.pi * k / turntable), 0.25,
                                                          np.cos(2 * np.pi * k / turntable)]))
                for k in range(turntable)]  # fmt: skip
    out = []
    for name in views or ["front", "side", "top", "three_quarter"]:
        if name not in VIEWS:
            raise ConfigError(f"--views: unknown view '{name}' (choose from {', '.join(VIEWS)})")
        out.append((name, np.asarray(VIEWS[name])))
    return [(n, d / np.linalg.norm(d)) for n, d in out]


def _rig(normal: np.ndarray, right: np.ndarray, up: np.ndarray, forward: np.ndarray) -> np.ndarray:
    """(N,) Lambert shading of unit normals under the camera-relative rig."""
    key = -forward + 0.8 * up - 0.6 * right
    fill = -forward + 0.9 * right - 0.2 * up
    key, fill = key / np.linalg.norm(key), fill / np.linalg.norm(fill)
    return 0.08 + 0.7 * np.clip(normal @ key, 0, 1) + 0.2 * np.clip(normal @ fill, 0, 1)


def render_mesh(scene: Any, mesh: Any, camera: Any, size: int, albedo: np.ndarray | None, maps: dict[str, np.ndarray],
                tangents: tuple[np.ndarray, np.ndarray] | None, exposure: float = 0.0) -> np.ndarray:  # fmt: skip
    """(size, size, 3) linear image of one mesh (alone in `scene`, a RayScene) from one camera: plain when
    `maps` is empty.

    albedo : (3,) color when no albedo map is given (default 0.8 gray)
    maps : decoded images by kind: `albedo` (linear RGB), `normal` (tangent space, [-1, 1]), `ao`, `lightmap`
    tangents : the mesh's MikkTSpace (tangent, sign) corner frames, for a normal map
    """
    from texbake.bake.tangents import from_tangent_space, tangent_basis
    from texbake.textures.sampling import MipChain, sample_image

    origins, directions = camera.rays(size, size, 1)
    hits = scene.intersect(origins, directions)
    hit = np.flatnonzero(hits.hit)
    image = np.full((size * size, 3), BACKGROUND)
    if len(hit) == 0:
        return image.reshape(size, size, 3)
    face = hits.face[hit]
    u, v = hits.bary[hit, 0].astype(np.float64), hits.bary[hit, 1].astype(np.float64)
    bary = np.column_stack([1 - u - v, u, v])
    n = (bary[:, :, None] * mesh.normals[mesh.faces[face]]).sum(axis=1)
    uv = None if mesh.uv is None else (bary[:, :, None] * mesh.uv[mesh.faces[face]]).sum(axis=1)

    def lookup(img: np.ndarray) -> np.ndarray:
        assert uv is not None  # maps are read only where the mesh has UVs
        return sample_image(MipChain.single(img.astype(np.float32)), uv, filter="bilinear")

    if "normal" in maps and uv is not None and tangents is not None:
        basis = tangent_basis(*tangents, face, bary.astype(np.float32))
        n = from_tangent_space(lookup(maps["normal"])[:, :3].astype(np.float64), *basis)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    right, up, forward = camera.basis()
    n = np.where(((n @ forward) > 0)[:, None], -n, n)
    color = np.broadcast_to(np.asarray(albedo if albedo is not None else (0.8, 0.8, 0.8), np.float64), (len(hit), 3))
    if "albedo" in maps and uv is not None:
        color = lookup(maps["albedo"])[:, :3]
    if "lightmap" in maps and uv is not None:
        # Baked light replaces the rig: radiosity albedo * E / pi at the map's exposure.
        shade = lookup(maps["lightmap"])[:, :3] / np.pi * 2.0**exposure
        value = color * shade
    else:
        value = color * _rig(n, right, up, forward)[:, None]
    if "ao" in maps and uv is not None:
        value = value * lookup(maps["ao"])[:, :1]
    image[hit] = value
    return image.reshape(size, size, 3)


def _decoded(kind: str, path: Path) -> np.ndarray:
    """A baked map as the preview reads it: linear albedo, tangent-space normals in [-1, 1], data as stored."""
    from texbake.io.color import LINEAR, SRGB, convert
    from texbake.io.images import read_image

    pixels, info = read_image(path)
    if kind == "albedo" and not info.is_float:
        return convert(np.ascontiguousarray(pixels[..., :3]), info.colorspace or SRGB, LINEAR)
    if kind == "normal":
        n = pixels[..., :3] * 2 - 1 if not info.is_float else pixels[..., :3]
        if n.shape[2] == 2:  # BC5 keeps X and Y: Z is what makes the normal unit, as shaders rebuild it
            n = np.dstack([n, np.sqrt(np.clip(1.0 - (n**2).sum(axis=2), 0.0, 1.0))])
        return n
    return pixels


@dataclass
class Preview:
    """The contact sheet (H, W, 3) display-ready sRGB, and per mesh and view the RMS difference from the
    source's render of the plain render and of the normal-mapped one (where the mesh has a high-poly source)."""

    sheet: np.ndarray
    rms: list[dict[str, Any]]


def preview(job: LoadedJob, out_dir: Path | None = None, views: list[str] | None = None, turntable: int | None = None,
            size: int = 512) -> Preview:  # fmt: skip
    """Render every baked mesh of the job from each view, plain and with its maps (and its source)."""
    from texbake.bake.impostors import frame_camera
    from texbake.bake.tangents import object_tangents
    from texbake.io.color import LINEAR, SRGB, convert
    from texbake.io.meshes import load_mesh
    from texbake.raytrace.scene import RayScene
    from texbake.textures.render import contact_sheet
    from texbake.uv.layout import existing_layout

    directions = view_directions(views, turntable)
    tiles: list[tuple[str, np.ndarray]] = []
    figures = []
    columns = 2
    for baked in baked_meshes(job, out_dir):
        mesh = load_mesh(baked.mesh_file)
        maps = {kind: _decoded(kind, path) for kind, path in baked.maps.items()}
        tangents = object_tangents(mesh, existing_layout(mesh)) if "normal" in maps else None
        source = load_mesh(baked.source) if baked.source else None
        color = np.asarray(baked.albedo, np.float64) if isinstance(baked.albedo, (int, float, tuple, list)) else None
        color = None if color is None else np.broadcast_to(color, (3,))
        points = np.asarray(mesh.positions, np.float64)
        center = (points.min(axis=0) + points.max(axis=0)) / 2
        radius = float(np.linalg.norm(points - center, axis=1).max()) * 1.02
        # One BVH per mesh for all its views.
        with RayScene([mesh]) as scene, RayScene([source] if source is not None else [mesh]) as source_scene:
            for label, d in directions:
                cam = frame_camera(d, center, radius)
                row = []
                if source is not None:
                    row.append((f"{baked.name} {label}: source",
                                render_mesh(source_scene, source, cam, size, color, {}, None)))  # fmt: skip
                row.append((f"{baked.name} {label}: plain", render_mesh(scene, mesh, cam, size, color, {}, None)))
                row.append((f"{baked.name} {label}: baked maps",
                            render_mesh(scene, mesh, cam, size, color, maps, tangents, baked.exposure)))  # fmt: skip
                columns = max(columns, len(row))
                if source is not None:
                    # Judged on shape alone: the source has no AO or albedo map, so neither does this render.
                    normal_only = render_mesh(scene, mesh, cam, size, color,
                                              {k: v for k, v in maps.items() if k == "normal"}, tangents)  # fmt: skip
                    figures.append({"mesh": baked.name, "view": label, **_rms(row[0][1], row[1][1], normal_only)})
                tiles += row
    display = [(name, np.clip(convert(img.astype(np.float32), LINEAR, SRGB), 0, 1)) for name, img in tiles]
    return Preview(contact_sheet(display, columns), figures)


def _rms(source: np.ndarray, plain: np.ndarray, mapped: np.ndarray) -> dict[str, float]:
    """RMS differences from the source render where all three see the mesh."""
    seen = np.all([(p != BACKGROUND).any(axis=2) for p in (source, plain, mapped)], axis=0)
    return {"plain_rms": float(np.sqrt(np.mean((plain[seen] - source[seen]) ** 2))),
            "normal_mapped_rms": float(np.sqrt(np.mean((mapped[seen] - source[seen]) ** 2)))}  # fmt: skip

"""Preview renders of a baked job: each mesh under a fixed light rig from several views, without its maps,
with each map alone (every albedo, the light map's radiosity, the normal map decoded in its own space:
tangent space with the MikkTSpace frames of the baked mesh, object space as it is; AO), and with all of
them, beside its high-poly `source` when it has one; impostors reconstructed from their atlases beside
the mesh they stand for. One contact sheet per job; each panel's label names what it shows.

The light rig turns with the camera: a key light from the upper left, a fill from the right, and a
little ambient, so every view is lit alike. Views are orthographic, fitted to the mesh's bounding sphere.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from texbake.bake.maps import MAP_KINDS
from texbake.config.loader import LoadedJob
from texbake.errors import ConfigError, InputError

if TYPE_CHECKING:
    from texbake.bake.impostors import ImpostorAtlas
    from texbake.bake.lightmap import SceneShading
    from texbake.config.maps import MapOutput
    from texbake.io.meshes import Mesh
    from texbake.raytrace.camera import Camera
    from texbake.raytrace.scene import RayScene

# View name -> direction toward the camera.
VIEWS = {
    "front": (0.0, 0.0, 1.0),
    "back": (0.0, 0.0, -1.0),
    "side": (1.0, 0.0, 0.0),
    "left": (-1.0, 0.0, 0.0),
    "top": (0.0, 1.0, 0.0),
    "three_quarter": (0.6, 0.45, 0.66),
    "front_left": (-0.5, 0.3, 0.8),
    "back_right": (0.55, 0.35, -0.75),
    "above": (0.25, 0.9, 0.35),
}
DEFAULT_VIEWS = ["three_quarter", "front_left", "back_right", "above"]
"""Views that see several sides of a box each, so no two panels of a simple mesh look alike."""
BACKGROUND = 0.18

# Map kinds a preview shows, and how each is applied.
PREVIEW_KINDS = ("albedo", "normal", "object_normal", "ao", "lightmap")


@dataclass(frozen=True)
class PreviewMap:
    """One baked map a preview applies: its kind (PREVIEW_KINDS), file and label."""

    kind: str
    path: Path
    label: str


@dataclass
class BakedMesh:
    """What a preview needs of one baked mesh: the output mesh with its bake UVs and the maps' files."""

    name: str
    mesh_file: Path
    maps: list[PreviewMap]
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
            raise ConfigError(
                f"{job.path}: preview needs the baked mesh with its UVs: set bake.mesh_output and "
                "mesh_formats (obj or glb)"
            )
        if any(o.piece.tile is not None or o.piece.material is not None for o in mine):
            raise ConfigError(
                f"{job.path}: preview shows one image per map; mesh {mesh_spec.label} bakes texture sets or UDIM"
                " tiles (open its USD stage in usdview, or its OBJ in a DCC)"
            )
        maps: list[PreviewMap] = []
        exposure = 0.0
        for o in mine:
            # KTX2 has no OIIO reader: a preview takes the map from another file of the job.
            if o.map_index is None or o.key != "output" or o.path.suffix.lower() == ".ktx2":
                continue
            spec = job.spec.bake.maps[o.map_index]
            kind = MAP_KINDS[spec.type].preview(spec)
            if kind is None or getattr(spec, "target", "texture") == "vertices":
                continue
            if kind != "albedo" and any(m.kind == kind for m in maps):
                continue  # one of each kind but albedo: every albedo is shown
            maps.append(PreviewMap(kind, o.path, f"{o.path.name}\n{spec.type}{_space(spec)}"))
            if kind == "lightmap":
                exposure = float(getattr(spec, "exposure", 0.0))
        for path in [mesh_file, *(m.path for m in maps)]:
            if not path.is_file():
                raise InputError(f"{path}: not there: bake the job first (texbake bake {job.path})")
        source = job.resolve(mesh_spec.source) if mesh_spec.source else None
        found.append(BakedMesh(mesh_spec.label, mesh_file, maps, source, mesh_spec.albedo, exposure))
    return found


def _space(spec: MapOutput) -> str:
    space = getattr(spec, "space", None)
    return f", {space} space" if space and spec.type == "normal" else ""


def view_directions(views: list[str] | None, turntable: int | None) -> list[tuple[str, np.ndarray]]:
    """(label, unit direction toward the camera) of each view."""
    if turntable:
        return [
            (
                f"{360 * k // turntable} deg",
                np.array([np.sin(2 * np.pi * k / turntable), 0.25, np.cos(2 * np.pi * k / turntable)]),
            )
            for k in range(turntable)
        ]
    out = []
    for name in views or DEFAULT_VIEWS:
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


def render_mesh(
    scene: RayScene,
    mesh: Mesh,
    camera: Camera,
    size: int,
    albedo: np.ndarray | None,
    maps: dict[str, np.ndarray],
    tangents: tuple[np.ndarray, np.ndarray] | None,
    exposure: float = 0.0,
) -> np.ndarray:
    """(size, size, 3) linear image of one mesh (alone in `scene`, a RayScene) from one camera: plain when
    `maps` is empty.

    albedo : (3,) color when no albedo map is given (default 0.8 gray)
    maps : decoded images by kind: `albedo` (linear RGB), `normal` (tangent space, [-1, 1]), `object_normal`
        (the file's coordinates, [-1, 1]), `ao`, `lightmap`
    tangents : the mesh's MikkTSpace (tangent, sign) corner frames, for a tangent-space normal map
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
    elif "object_normal" in maps and uv is not None:
        n = lookup(maps["object_normal"])[:, :3].astype(np.float64)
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
    """A baked map as the preview reads it: linear albedo, normals in [-1, 1] (by the file's own
    `texbake:normal_encoding`), data as stored."""
    from texbake.io.color import LINEAR, SRGB, convert
    from texbake.io.images import read_image

    pixels, info = read_image(path)
    if kind == "albedo" and not info.is_float:
        return convert(np.ascontiguousarray(pixels[..., :3]), info.colorspace or SRGB, LINEAR)
    if kind in ("normal", "object_normal"):
        encoding = info.metadata.get("texbake:normal_encoding", "raw" if info.is_float else "n*0.5+0.5")
        n = pixels[..., :3] * 2 - 1 if encoding == "n*0.5+0.5" else pixels[..., :3]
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


def preview(
    job: LoadedJob,
    out_dir: Path | None = None,
    views: list[str] | None = None,
    turntable: int | None = None,
    size: int = 512,
) -> Preview:
    """Render every baked mesh of the job from each view: plain, with each map alone, with all of them (and
    its source); and every impostor reconstructed from its atlases beside the mesh it stands for."""
    from texbake.io.color import LINEAR, SRGB, convert
    from texbake.textures.render import contact_sheet

    directions = view_directions(views, turntable)
    rows: list[list[tuple[str, np.ndarray]]] = []
    figures: list[dict[str, Any]] = []
    if job.spec.bake.maps or not job.spec.bake.impostors:
        for baked in baked_meshes(job, out_dir):
            _mesh_rows(baked, directions, size, rows, figures)
    for i in range(len(job.spec.bake.impostors)):
        rows += _impostor_rows(job, i, out_dir, directions, size)
    columns = max(len(r) for r in rows)
    # Rows keep their own panels: a short row is padded with empty panels, so columns mean the same thing.
    empty = np.full((size, size, 3), 0.12 / 1.0, np.float32)
    tiles = [t for r in rows for t in r + [("", empty)] * (columns - len(r))]
    display = [
        (name, np.clip(convert(img.astype(np.float32), LINEAR, SRGB), 0, 1) if name else img) for name, img in tiles
    ]
    return Preview(contact_sheet(display, columns, label_lines=3), figures)


def _mesh_rows(
    baked: BakedMesh,
    directions: list[tuple[str, np.ndarray]],
    size: int,
    rows: list[list[tuple[str, np.ndarray]]],
    figures: list[dict[str, Any]],
) -> None:
    """One row per view of a baked mesh: [source,] plain, each map alone, all maps."""
    from texbake.bake.impostors import frame_camera
    from texbake.bake.tangents import object_tangents
    from texbake.io.meshes import load_mesh
    from texbake.raytrace.scene import RayScene
    from texbake.uv.layout import existing_layout

    mesh = load_mesh(baked.mesh_file)
    decoded = [(m, _decoded(m.kind, m.path)) for m in baked.maps]
    tangents = object_tangents(mesh, existing_layout(mesh)) if any(m.kind == "normal" for m in baked.maps) else None
    source = load_mesh(baked.source) if baked.source else None
    color = np.asarray(baked.albedo, np.float64) if isinstance(baked.albedo, (int, float, tuple, list)) else None
    color = None if color is None else np.broadcast_to(color, (3,))
    # Every map of its kind at once: the first albedo, the normal map, AO, the light map.
    combined: dict[str, np.ndarray] = {}
    for m, image in decoded:
        combined.setdefault(m.kind, image)
    normal_only = {k: v for k, v in combined.items() if k in ("normal", "object_normal")}
    points = np.asarray(mesh.positions, np.float64)
    center = (points.min(axis=0) + points.max(axis=0)) / 2
    radius = float(np.linalg.norm(points - center, axis=1).max()) * 1.02
    # One BVH per mesh for all its views.
    with RayScene([mesh]) as scene, RayScene([source] if source is not None else [mesh]) as source_scene:
        for label, d in directions:
            cam = frame_camera(d, center, radius)
            row = []
            if source is not None:
                row.append(
                    (
                        f"{baked.name}, {label}\nhigh-poly source",
                        render_mesh(source_scene, source, cam, size, color, {}, None),
                    )
                )
            plain = render_mesh(scene, mesh, cam, size, color, {}, None)
            row.append((f"{baked.name}, {label}\nplain: no maps", plain))
            for m, image in decoded:
                alone = render_mesh(scene, mesh, cam, size, color, {m.kind: image}, tangents, baked.exposure)
                row.append((f"{baked.name}, {label}\n{m.label}", alone))
            if len(decoded) > 1:
                row.append(
                    (
                        f"{baked.name}, {label}\nall maps",
                        render_mesh(scene, mesh, cam, size, color, combined, tangents, baked.exposure),
                    )
                )
            if source is not None:
                # Judged on shape alone: the source has no AO or albedo map, so neither does this render.
                mapped = render_mesh(scene, mesh, cam, size, color, normal_only, tangents)
                figures.append({"mesh": baked.name, "view": label, **_rms(row[0][1], plain, mapped)})
            rows.append(row)


def _impostor_rows(
    job: LoadedJob, i: int, out_dir: Path | None, directions: list[tuple[str, np.ndarray]], size: int
) -> list[list[tuple[str, np.ndarray]]]:
    """One row per view of impostor `i`: the meshes it stands for, and the impostor from its atlases (the
    three frames around the view blended for octahedral atlases, the nearest frame otherwise), both under
    the rig."""
    import json

    from texbake.bake.impostors import ImpostorAtlas, frame_camera
    from texbake.bake.lightmap import SceneShading, ShadedMesh
    from texbake.pipeline.impostors import files
    from texbake.pipeline.units import load_placed
    from texbake.raytrace.scene import RayScene

    spec = job.spec.bake.impostors[i]
    root = Path(out_dir) if out_dir is not None else job.base_dir
    paths = {name: Path(path) for name, (path, _) in files(job, i, root).items()}
    for path in paths.values():
        if not path.is_file():
            raise InputError(f"{path}: not there: bake the job first (texbake bake {job.path})")
    meta = json.loads(paths["metadata"].read_text())
    atlas = ImpostorAtlas(
        tuple(meta["grid"]),
        meta["frame_size"],
        np.array([f["direction"] for f in meta["frames"]]),
        np.array(meta["center"]),
        meta["radius"],
        placement=meta.get("frame_placement") or "vertices",
        normal_space=meta.get("normal_space", "world"),
    )
    for name in ("albedo", "normal"):
        if name in paths:
            atlas.maps[name] = _atlas(paths[name], name)
    chosen = [ms for ms in job.spec.meshes if spec.mesh is None or ms.label == spec.mesh]
    meshes = [load_placed(ms, job) for ms in chosen]
    rows = []
    with RayScene(meshes) as scene:
        shaded = [ShadedMesh(m, ms.albedo, ms.emission, ms.emission_strength) for m, ms in zip(meshes, chosen)]
        shading = SceneShading(
            shaded, scene, dict(job.spec.textures), job.base_dir, job.spec.color.working_space, job.spec.color.config
        )
        for label, d in directions:
            cam = frame_camera(d, atlas.center, atlas.radius)
            direct = _render_scene(scene, shading, cam, size)
            made = _impostor_view(atlas, spec.layout, d, cam, size)
            name = Path(paths.get("albedo", paths.get("normal", paths["metadata"]))).name
            rows.append(
                [
                    (f"impostor {i}, {label}\nthe mesh", direct),
                    (f"impostor {i}, {label}\n{name}\n{spec.layout} impostor", made),
                ]
            )
    return rows


def _atlas(path: Path, name: str) -> np.ndarray:
    """An impostor atlas as the preview reads it: linear albedo with coverage, normals in [-1, 1]."""
    from texbake.io.color import LINEAR, SRGB, convert
    from texbake.io.images import read_image

    pixels, info = read_image(path, straight_alpha=True)  # the normal atlas's alpha may hold depth: never premultiply
    if name == "albedo" and not info.is_float:
        pixels = pixels.copy()
        pixels[..., :3] = convert(np.ascontiguousarray(pixels[..., :3]), info.colorspace or SRGB, LINEAR)
    if name == "normal":
        pixels = pixels.copy()
        pixels[..., :3] = pixels[..., :3] * 2 - 1
    return pixels


def _impostor_view(atlas: ImpostorAtlas, layout: str, d: np.ndarray, cam: Camera, size: int) -> np.ndarray:
    """(size, size, 3) the impostor seen from direction `d`, shaded by its normal atlas under the rig."""
    from texbake.bake.impostors import reconstruct
    from texbake.textures.sampling import MipChain, sample_image

    def frame(name: str) -> np.ndarray:
        if layout == "octahedral":
            return reconstruct(atlas, name, d)
        k = int(np.argmax(atlas.directions @ d))  # the nearest frame
        f, cols = atlas.frame_size, atlas.grid[0]
        r, c = divmod(k, cols)
        return atlas.maps[name][r * f : (r + 1) * f, c * f : (c + 1) * f]

    albedo = frame("albedo") if "albedo" in atlas.maps else None
    normal = frame("normal") if "normal" in atlas.maps else None
    j, i = np.mgrid[0:size, 0:size]
    uv = np.column_stack([((i + 0.5) / size).ravel(), (1 - (j + 0.5) / size).ravel()])

    def lookup(img: np.ndarray) -> np.ndarray:
        return sample_image(MipChain.single(np.ascontiguousarray(img, np.float32)), uv, filter="bilinear")

    # Coverage from the albedo atlas (the normal atlas's alpha may hold depth).
    alpha = lookup(albedo[..., 3:4])[:, 0] if albedo is not None else np.ones(size * size)
    color = lookup(albedo)[:, :3] if albedo is not None else np.full((size * size, 3), 0.8)
    right, up, forward = cam.basis()
    if normal is not None:
        n = lookup(normal)[:, :3].astype(np.float64)
        if atlas.normal_space == "view":  # x right, y up, z toward the camera: back to world directions
            n = n[:, :1] * right + n[:, 1:2] * up - n[:, 2:3] * forward
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        shade = _rig(n, right, up, forward)
    else:
        shade = np.ones(size * size)
    value = np.clip(color, 0, None) * shade[:, None]
    image = alpha[:, None] * value + (1 - alpha[:, None]) * BACKGROUND
    return image.reshape(size, size, 3)


def _render_scene(scene: RayScene, shading: SceneShading, cam: Camera, size: int) -> np.ndarray:
    """(size, size, 3) the meshes with their albedo under the rig, by the renderer impostor frames are made
    with (texbake.bake.render), to set beside an impostor."""
    from texbake.bake.render import render_view

    view = render_view(scene, shading, cam, size, size, 2, albedo=True, normals=shading.normals)
    right, up, forward = cam.basis()
    n = view.normal.reshape(-1, 3).astype(np.float64)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    value = view.albedo.reshape(-1, 3) * _rig(n, right, up, forward)[:, None]
    alpha = view.alpha.reshape(-1, 1)
    return (alpha * value + (1 - alpha) * BACKGROUND).reshape(size, size, 3)


def _rms(source: np.ndarray, plain: np.ndarray, mapped: np.ndarray) -> dict[str, float]:
    """RMS differences from the source render where all three see the mesh."""
    seen = np.all([(p != BACKGROUND).any(axis=2) for p in (source, plain, mapped)], axis=0)
    return {
        "plain_rms": float(np.sqrt(np.mean((plain[seen] - source[seen]) ** 2))),
        "normal_mapped_rms": float(np.sqrt(np.mean((mapped[seen] - source[seen]) ** 2))),
    }

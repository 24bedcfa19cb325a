"""Run one job: meshes -> UV layouts -> Surfaces -> maps -> files.

The library never prints: progress goes to an optional callback, and the
result is a `JobSummary` the CLI renders (or prints as JSON).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from texbake._version import __version__
from texbake.bake.maps import MAP_KINDS
from texbake.config.loader import LoadedJob
from texbake.config.schema import AlbedoMap, MeshSpec, NormalMap, Transfer
from texbake.errors import ConfigError
from texbake.io.atomic import OutputSet

# Bytes of memory per texel of the target, peak, for the estimate made before work.
BYTES_PER_TEXEL = 120

Progress = Callable[[str, str], None]
"""progress(mesh_name, stage): called as each stage starts."""


@dataclass
class OutputInfo:
    """One file written."""

    path: str
    kind: str
    width: int
    height: int
    channels: int
    pixel_type: str
    colorspace: str | None


@dataclass
class MeshSummary:
    """What happened to one mesh."""

    name: str
    source: str
    faces: int
    vertices: int
    uv_method: str
    charts: int | None
    covered_texels: int
    coverage: float
    overlap_texels: int
    overlap_faces: int
    degenerate_uv_faces: int
    outside_uv_faces: int
    layout: dict[str, float] = field(default_factory=dict)
    """Layout quality (texbake.uv.metrics): stretch, distortion, density spread, folds."""
    outputs: list[OutputInfo] = field(default_factory=list)
    seconds: dict[str, float] = field(default_factory=dict)


@dataclass
class JobSummary:
    """What a job did, for people (the CLI's table) and scripts (`--json`)."""

    config: str
    config_hash: str
    version: str
    resolution: tuple[int, int]
    meshes: list[MeshSummary] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    seconds: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready data."""
        return asdict(self)


class _Timer:
    """Seconds per stage, into a dict, with the progress callback told of each stage."""

    def __init__(self, mesh: str, seconds: dict[str, float], progress: Progress | None) -> None:
        self.mesh, self.seconds, self.progress = mesh, seconds, progress

    def stage(self, name: str) -> _Timer:
        self.name = name
        if self.progress is not None:
            self.progress(self.mesh, name)
        return self

    def __enter__(self) -> None:
        self.start = time.perf_counter()

    def __exit__(self, *exc: object) -> None:
        self.seconds[self.name] = self.seconds.get(self.name, 0.0) + time.perf_counter() - self.start


def available_memory() -> int:
    """Bytes this process may use: the least of physical memory, its address-space limit (RLIMIT_AS)
    and its cgroup's memory.max (containers)."""
    import resource

    limits = []
    try:
        limits.append(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError):
        pass
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        limits.append(soft)
    limits += _cgroup_limits()
    return min(limits, default=1 << 40)


def _cgroup_limits() -> list[int]:
    """memory.max (cgroup v2) or memory.limit_in_bytes (v1) of this process's cgroup, if set."""
    found: list[int] = []
    try:
        lines = Path("/proc/self/cgroup").read_text().splitlines()
    except OSError:
        return found
    for line in lines:
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        rel = parts[2].lstrip("/")
        for name in ("memory.max", "memory.limit_in_bytes"):
            for base in (Path("/sys/fs/cgroup") / rel, Path("/sys/fs/cgroup/memory") / rel):
                try:
                    text = (base / name).read_text().strip()
                except OSError:
                    continue
                if text.isdigit() and int(text) < 1 << 60:
                    found.append(int(text))
    return found


def check_budget(job: LoadedJob) -> None:
    """Refuse, before any work, a job whose estimated memory exceeds this machine's."""
    width, height = job.spec.bake.resolution
    estimate = width * height * job.spec.bake.supersample**2 * BYTES_PER_TEXEL
    available = available_memory()
    if estimate > available:
        raise ConfigError(
            f"{job.where(('bake', 'resolution'))}: bake.resolution: {width}x{height}"
            f" (supersample {job.spec.bake.supersample}) needs about {estimate / 2**30:.1f} GiB,"
            f" this process may use {available / 2**30:.1f} GiB"
        )


def _load(spec: MeshSpec, job: LoadedJob) -> Any:
    from texbake.io.meshes import load_mesh, place, primitive_mesh

    if spec.path is not None:
        mesh = load_mesh(job.resolve(spec.path), spec.label)
    else:
        assert spec.primitive is not None
        mesh = primitive_mesh(spec.primitive, spec.label)
    return place(mesh, spec.transform.world_from_object() if spec.transform else None)


# Transfer keys a map takes from its mesh when it does not set them.
_TRANSFER_KEYS = ("source", "cage", "front", "back")


def effective_map(map_spec: Any, mesh_spec: MeshSpec) -> Any:
    """A map's spec with the mesh's transfer defaults (`source`, `cage`, `front`, `back`) filled in.

    An albedo map with a `texture` evaluates it and takes no `source`.
    """
    if not isinstance(map_spec, Transfer) or (isinstance(map_spec, AlbedoMap) and map_spec.texture is not None):
        return map_spec
    update = {
        k: getattr(mesh_spec, k)
        for k in _TRANSFER_KEYS
        if getattr(map_spec, k) is None and getattr(mesh_spec, k) is not None
    }
    return map_spec.model_copy(update=update) if update else map_spec


def run_job(
    job: LoadedJob, out_dir: Path | None = None, progress: Progress | None = None, allow_outside: bool = False
) -> JobSummary:
    """Bake every map of every mesh of `job`; all files appear together or not at all.

    Parameters
    ----------
    out_dir : Path, optional
        Folder output paths are relative to; default: the config's folder.
    progress : callable, optional
        `progress(mesh, stage)` as each stage starts.
    allow_outside : bool
        Let outputs lie outside the output folder (`../`, absolute paths).

    Raises
    ------
    TexbakeError
        ConfigError for problems of the config, JobError/InputError for the rest.
    """
    from texbake.pipeline.plan import check_inputs, check_outputs

    start = time.perf_counter()
    check_budget(job)
    planned = {(o.mesh, o.map_index, o.key): o.path for o in check_outputs(job, out_dir, allow_outside)}
    check_inputs(job, meshes=False)  # meshes are checked as they load, before any baking
    spec = job.spec
    width, height = spec.bake.resolution
    summary = JobSummary(
        config=str(job.path), config_hash=job.config_hash, version=__version__, resolution=(width, height)
    )
    # Every mesh is loaded first: ray-traced maps see all of them in one scene.
    mesh_seconds: list[dict[str, float]] = [{} for _ in spec.meshes]
    meshes = []
    for mesh_spec, seconds in zip(spec.meshes, mesh_seconds):
        with _Timer(mesh_spec.label, seconds, progress).stage("load"):
            meshes.append(_load(mesh_spec, job))
    scene_seconds: dict[str, float] = {}
    scene = shading = None
    if any(MAP_KINDS[m.type].needs_rays for m in spec.bake.maps):
        from texbake.bake.lightmap import SceneShading, ShadedMesh
        from texbake.raytrace.scene import RayScene

        with _Timer("scene", scene_seconds, progress).stage("scene"):
            scene = RayScene(meshes, threads=_threads())
            shaded = [ShadedMesh(m, ms.albedo, ms.emission, ms.emission_strength) for m, ms in zip(meshes, spec.meshes)]
            shading = SceneShading(shaded, scene, dict(spec.textures), job.base_dir, spec.color.working_space,
                                   spec.color.config)  # fmt: skip
    try:
        with OutputSet() as outputs:
            for mesh_spec, mesh, seconds in zip(spec.meshes, meshes, mesh_seconds):
                if mesh_spec.shadow_only:
                    continue
                seconds.update(scene_seconds)  # the shared scene is reported with the first mesh baked
                scene_seconds = {}
                summary.meshes.append(
                    _bake_mesh(
                        mesh_spec, mesh, scene, shading, job, planned, outputs, summary.warnings, progress, seconds
                    )
                )
    finally:
        if scene is not None:
            scene.close()
    summary.seconds = time.perf_counter() - start
    return summary


def _threads() -> int:
    """Worker threads: what the compiled kernels were given (--threads)."""
    import numba

    return numba.get_num_threads()


def _bake_mesh(
    mesh_spec: MeshSpec,
    mesh: Any,
    scene: Any,
    shading: Any,
    job: LoadedJob,
    planned: dict[tuple[str, int | None, str], Path],
    outputs: OutputSet,
    warnings: list[str],
    progress: Progress | None,
    seconds: dict[str, float],
) -> MeshSummary:
    from texbake.bake.ao import geometric_normals
    from texbake.bake.maps import BakeContext, default_pixel_type, encode, output_colorspace
    from texbake.bake.padding import dilate
    from texbake.bake.rasterize import face_position_derivatives, layout_derivatives, rasterize
    from texbake.io.color import DATA
    from texbake.io.images import write_image
    from texbake.uv import make_layout
    from texbake.uv.metrics import layout_metrics

    spec = job.spec
    width, height = spec.bake.resolution
    timer = _Timer(mesh_spec.label, seconds, progress)

    with timer.stage("uv"):
        layout = make_layout(mesh, spec.uv, max(width, height), warn=warnings.append)
    # Supersampling: bake at `factor` times the resolution per axis, average down (weighted by coverage).
    factor = spec.bake.supersample
    with timer.stage("rasterize"):
        surface, stats = rasterize(mesh, layout, width * factor, height * factor)
        coverage = surface.mask
        covered = np.asarray(coverage.reshape(height, factor, width, factor).any(axis=(1, 3)))
    if not coverage.any():
        raise ConfigError(
            _nothing_covered(mesh, job, layout.method, stats.outside_faces, (width * factor, height * factor))
        )
    if stats.overlap_texels:
        warnings.append(
            f"{mesh.name}: {stats.overlap_texels} texels covered by more than one triangle"
            f" ({len(stats.overlap_faces)} faces overlap in UV space)"
        )
    if stats.outside_faces:
        warnings.append(
            f"{mesh.name}: {stats.outside_faces} faces reach outside the unit UV square; texels there are not baked"
        )
    # One chart count everywhere: the layout's connected UV components, as texbake.uv.metrics measures them.
    metrics = layout_metrics(mesh, layout, max(width, height), stats if factor == 1 else None).to_dict()
    result = MeshSummary(
        name=mesh.name,
        source=str(mesh.source) if mesh.source else f"primitive: {mesh_spec.primitive}",
        faces=len(mesh.faces),
        vertices=len(mesh.positions),
        uv_method=layout.method,
        charts=int(metrics["charts"]),
        covered_texels=int(covered.sum()),
        coverage=float(covered.mean()),
        overlap_texels=stats.overlap_texels,
        overlap_faces=len(stats.overlap_faces),
        degenerate_uv_faces=stats.degenerate_faces,
        outside_uv_faces=stats.outside_faces,
        layout=metrics,
        seconds=seconds,
    )

    input_uv = None if mesh.uv is None else mesh.uv[layout.vertex_map[layout.faces]]
    ctx = BakeContext(
        mesh=mesh, job=spec, base_dir=job.base_dir,
        face_dposition=face_position_derivatives(mesh, layout, width * factor, height * factor),
        input_uv=input_uv,
        face_input_duv=None if input_uv is None else layout_derivatives(input_uv, layout, width * factor, height * factor),
        scene=scene, face_normals=geometric_normals(mesh.positions, mesh.faces) if scene is not None else None,
        shading=shading, albedo=mesh_spec.albedo,
        layout=layout, mesh_index=job.spec.meshes.index(mesh_spec), pair_by_name=mesh_spec.pair_by_name,
    )  # fmt: skip
    maps = [effective_map(m, mesh_spec) for m in spec.bake.maps]
    _warn_unpaired(mesh, mesh_spec, maps, job, warnings)
    metadata = {"Software": f"texbake {__version__}", "texbake:config_hash": job.config_hash, "texbake:mesh": mesh.name}
    albedo_srgb: np.ndarray | None = None
    normal_rgb8: np.ndarray | None = None
    albedo_path: Path | None = None
    for index, map_spec in enumerate(maps):
        kind = MAP_KINDS[map_spec.type]
        with timer.stage(map_spec.type):
            baked = kind.bake(surface, ctx, map_spec)
        # Texels a baker marks invalid (inside geometry) are filled by the padding from valid ones.
        valid = baked.pop("valid", None)
        valid_image = None if valid is None else surface.to_image(valid.astype(np.float32))[..., 0]
        if valid is not None and not valid.all():
            warnings.append(
                f"{mesh.name}: {int((~valid).sum())} {map_spec.type} texels sit inside geometry; filled from neighbours"
            )
        for key, values in baked.items():
            template = map_spec.output if key == "output" else getattr(map_spec, key)
            # `pixel_type` is the main output's; extra outputs take their format's default.
            pixel_type = (map_spec.pixel_type if key == "output" else None) or default_pixel_type(template)
            final = planned[(mesh_spec.label, index, key)]
            label = map_spec.type if key == "output" else key
            with timer.stage(map_spec.type):
                linear, sources = _resolve(surface.to_image(values), coverage, valid_image, factor)
                image = encode(linear, map_spec, key, pixel_type, ctx)
                image[~covered] = kind.background if key == "output" else 0.0
                if not np.array_equal(sources, covered):
                    inside = covered & ~sources
                    image[inside] = dilate(image, sources, width + height)[inside]
                image = dilate(image, covered, spec.bake.margin)
            with timer.stage("write"):
                colored = key == "output" or key == "preview"
                colorspace = output_colorspace(map_spec, pixel_type, spec.color.working_space) if colored else DATA
                write_image(
                    outputs.path(final),
                    image,
                    pixel_type=pixel_type,
                    compression=map_spec.compression if final.suffix.lower() == ".exr" else None,
                    colorspace=colorspace,
                    metadata={**metadata, "texbake:map": label, **_map_metadata(map_spec, label, mesh, pixel_type)},
                )
            result.outputs.append(OutputInfo(str(final), label, width, height, image.shape[2], pixel_type, colorspace))
            if (
                isinstance(map_spec, NormalMap)
                and map_spec.space == "tangent"
                and key == "output"
                and normal_rgb8 is None
            ):
                normal_rgb8 = _normal8(image, pixel_type, map_spec.normal_convention)
            if isinstance(map_spec, AlbedoMap) and key == "output" and albedo_srgb is None:
                albedo_path = final
                albedo_srgb = _srgb8(linear, covered, spec.bake.margin, spec.color.working_space, spec.color.config)

    mesh_files = {
        key[len("mesh:") :]: path
        for (name, _, key), path in planned.items()
        if name == mesh_spec.label and key.startswith("mesh:")
    }
    if mesh_files:
        with timer.stage("mesh"):
            _write_meshes(mesh_files, mesh, layout, albedo_path, albedo_srgb, outputs, result,
                          second_uv_set=spec.bake.second_uv_set, normal_rgb8=normal_rgb8)  # fmt: skip
    return result


def _nothing_covered(mesh: Any, job: LoadedJob, method: str, outside: int, size: tuple[int, int]) -> str:
    """Why a mesh's layout covers no texel center, and what to do."""
    where = f"{job.where(('uv', 'mode'))}: uv.mode: {method}"
    faces = len(mesh.faces)
    if outside == faces:
        return (f"{where}: all {faces} faces of {mesh.name} lie outside the unit UV square [0, 1]^2, so no texel"
                " is baked; use uv: {mode: unwrap} (or move the UVs into the square)")  # fmt: skip
    return (f"{where}: the layout of {mesh.name} covers no texel center at {size[0]}x{size[1]}"
            f" ({outside} of {faces} faces outside [0, 1]^2); raise bake.resolution or use uv: {{mode: unwrap}}")  # fmt: skip


def _warn_unpaired(mesh: Any, mesh_spec: MeshSpec, maps: list[Any], job: LoadedJob, warnings: list[str]) -> None:
    """Name `*_low` parts that find no `*_high` partner in a source (they see the whole high mesh)."""
    from texbake.bake.transfer import load_cached, pairing

    if not mesh_spec.pair_by_name:
        return
    sources = {m.source for m in maps if getattr(m, "source", None)}
    for source in sorted(sources):
        pairs, unpaired = pairing(mesh, load_cached(job.resolve(source)))
        if pairs and unpaired:
            warnings.append(
                f"{mesh.name}: parts {', '.join(unpaired)} have no *_high partner in {source}; they see all of it"
            )


def _map_metadata(map_spec: Any, label: str, mesh: Any, pixel_type: str) -> dict[str, str]:
    """How to decode a data map: positions in integer files are bounds-normalized."""
    from texbake.bake.maps import position_bounds
    from texbake.io.images import INTEGER_TYPES

    if label == "position" and pixel_type in INTEGER_TYPES:
        lo, hi = position_bounds(mesh, map_spec)
        return {"texbake:bounds": " ".join(f"{x:.9g}" for x in (*lo, *hi))}
    if label in ("normal", "world_normal", "bent_normal"):
        return {"texbake:normal_encoding": "n*0.5+0.5" if pixel_type in INTEGER_TYPES else "raw"}
    return {}


def _resolve(image: np.ndarray, coverage: np.ndarray, valid: np.ndarray | None, factor: int):
    """Average a (factor H, factor W, C) image down to (H, W, C), weighted by coverage (and validity).

    Returns the image and the (H, W) mask of texels with valid samples (the fill's sources).
    """
    weight = coverage.astype(np.float32) if valid is None else coverage * valid
    if factor == 1:
        return image, weight > 0
    h, w = image.shape[0] // factor, image.shape[1] // factor
    wsum = weight.reshape(h, factor, w, factor).sum(axis=(1, 3))
    total = (image * weight[..., None]).reshape(h, factor, w, factor, -1).sum(axis=(1, 3))
    return total / np.maximum(wsum, 1e-30)[..., None], wsum > 0


def _srgb8(linear: np.ndarray, covered: np.ndarray, margin: int, working: str, config: str | None) -> np.ndarray:
    """The albedo (H, W, C linear image) as padded 8-bit sRGB RGB: what a GLB embeds."""
    from texbake.bake.padding import dilate
    from texbake.io.color import SRGB, convert

    rgb = linear[..., :3] if linear.shape[2] >= 3 else np.repeat(linear[..., :1], 3, axis=2)
    image = convert(rgb, working, SRGB, config)
    image[~covered] = 0.0
    image = dilate(image, covered, margin)
    return _uint8(image)


def _normal8(image: np.ndarray, pixel_type: str, convention: str) -> np.ndarray:
    """A stored tangent-space normal map (H, W, 3) as glTF embeds it: 8-bit n * 0.5 + 0.5, green up."""
    from texbake.io.images import INTEGER_TYPES

    encoded = image if pixel_type in INTEGER_TYPES else image * 0.5 + 0.5
    if convention == "directx":
        encoded = encoded.copy()
        encoded[..., 1] = 1.0 - encoded[..., 1]
    return _uint8(encoded[..., :3])


def _uint8(image: np.ndarray) -> np.ndarray:
    """[0, 1] values as the nearest 8-bit steps (what a GLB embeds)."""
    return (np.clip(image, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def _write_meshes(
    files: dict[str, Path],
    mesh: Any,
    layout: Any,
    albedo_path: Path | None,
    albedo_srgb: np.ndarray | None,
    outputs: OutputSet,
    result: MeshSummary,
    second_uv_set: bool = False,
    normal_rgb8: np.ndarray | None = None,
) -> None:
    """The mesh with its bake UVs: OBJ + MTL (referencing the albedo) and GLB (embedding it, and the first
    tangent-space normal map with the TANGENT frames it was baked with).

    With `second_uv_set`, the GLB keeps the mesh's own UVs as TEXCOORD_0 and
    carries the bake layout as TEXCOORD_1.
    """
    from texbake.bake.tangents import object_tangents
    from texbake.io.meshes import to_object, write_glb, write_obj

    # The output mesh keeps the file's coordinates (the placement is the engine's to apply).
    positions, normals = to_object(mesh, mesh.positions[layout.vertex_map], mesh.normals[layout.vertex_map])
    assert positions is not None and normals is not None
    for fmt, final in files.items():
        if fmt == "mtl":
            continue  # written with the OBJ
        if fmt == "obj":
            texture = os.path.relpath(albedo_path, final.parent) if albedo_path else None
            mtl = files.get("mtl", final.with_suffix(".mtl"))
            write_obj(
                outputs.path(final),
                positions,
                layout.faces,
                layout.uv,
                normals,
                texture,
                mtl_name=mtl.name,
                mtl_path=outputs.path(mtl) if texture else None,
            )
        else:
            # With a normal map: its MikkTSpace frames as TANGENT (three.js and others do not compute them).
            tangents = None if normal_rgb8 is None else object_tangents(mesh, layout)[0]
            if second_uv_set and mesh.uv is not None:
                write_glb(outputs.path(final), positions, layout.faces, mesh.uv[layout.vertex_map], normals, albedo_srgb,
                          uv1=layout.uv, normal_rgb8=normal_rgb8, tangents=tangents)  # fmt: skip
            else:
                write_glb(outputs.path(final), positions, layout.faces, layout.uv, normals, albedo_srgb,
                          normal_rgb8=normal_rgb8, tangents=tangents)  # fmt: skip
        result.outputs.append(OutputInfo(str(final), f"mesh:{fmt}", 0, 0, 0, "", None))

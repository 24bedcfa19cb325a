"""Run one job: meshes -> UV layouts -> Surfaces -> maps -> files.

The library never prints: progress goes to an optional callback, and the
result is a `JobSummary` the CLI renders (or prints as JSON).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from texbake._version import __version__
from texbake.bake.maps import MAP_KINDS
from texbake.config.loader import LoadedJob
from texbake.config.schema import MeshSpec, Transfer
from texbake.errors import ConfigError
from texbake.io.atomic import OutputSet
from texbake.process import raise_if_stopped
from texbake.summary import JobSummary, MeshSummary

# Bytes of memory per texel of the target, peak, for the estimate made before work.
BYTES_PER_TEXEL = 120

Progress = Callable[[str, str], None]
"""progress(mesh_name, stage): called as each stage starts."""


class _Timer:
    """Seconds per stage, into a dict, with the progress callback told of each stage."""

    def __init__(self, mesh: str, seconds: dict[str, float], progress: Progress | None) -> None:
        self.mesh, self.seconds, self.progress = mesh, seconds, progress

    def stage(self, name: str) -> _Timer:
        raise_if_stopped()  # a stop signal ends the job between stages, also if a library swallowed it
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

    A map that takes no source (an albedo map with a `texture`) is left as it is.
    """
    if not isinstance(map_spec, Transfer) or not map_spec.takes_source():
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
    if spec.bake.probes or any(MAP_KINDS[m.type].needs_rays for m in spec.bake.maps):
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
                if mesh_spec.shadow_only or not (spec.bake.maps or spec.bake.pack):
                    continue
                seconds.update(scene_seconds)  # the shared scene is reported with the first mesh baked
                scene_seconds = {}
                summary.meshes.append(
                    _bake_mesh(
                        mesh_spec, mesh, scene, shading, job, planned, outputs, summary.warnings, progress, seconds
                    )
                )
            if spec.bake.envmaps or spec.bake.probes:
                from texbake.pipeline.environments import run_environments

                if progress is not None:
                    progress("scene", "environments")
                summary.environments = run_environments(job, out_dir or job.base_dir, scene, shading, outputs)
            if spec.bake.impostors:
                from texbake.pipeline.impostors import run_impostors

                if progress is not None:
                    progress("scene", "impostors")
                summary.impostors = run_impostors(job, out_dir or job.base_dir, meshes, outputs)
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
    from texbake.bake.maps import BakeContext
    from texbake.bake.rasterize import rasterize
    from texbake.outputs.encode import Coverage
    from texbake.outputs.maps import finish_map, write_map
    from texbake.outputs.meshes import Material, write_meshes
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
        coverage = Coverage.of(surface.mask, factor)
    if not len(surface):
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
        covered_texels=int(coverage.texels.sum()),
        coverage=float(coverage.texels.mean()),
        overlap_texels=stats.overlap_texels,
        overlap_faces=len(stats.overlap_faces),
        degenerate_uv_faces=stats.degenerate_faces,
        outside_uv_faces=stats.outside_faces,
        layout=metrics,
        seconds=seconds,
    )

    ctx = BakeContext(
        mesh=mesh, job=spec, base_dir=job.base_dir, scene=scene, face_normals=geometric_normals(mesh.positions, mesh.faces) if scene is not None else None,
        shading=shading, albedo=mesh_spec.albedo,
        layout=layout, mesh_index=job.spec.meshes.index(mesh_spec), pair_by_name=mesh_spec.pair_by_name,
    )  # fmt: skip
    maps = [effective_map(m, mesh_spec) for m in spec.bake.maps]
    _warn_unpaired(mesh, mesh_spec, maps, job, warnings)
    metadata = {"Software": f"texbake {__version__}", "texbake:config_hash": job.config_hash, "texbake:mesh": mesh.name}
    material = Material()
    finished: dict[str, Any] = {}  # the first finished map of each type, for packs
    for index, map_spec in enumerate(maps):
        kind = MAP_KINDS[map_spec.type]
        with timer.stage(map_spec.type):
            baked = kind.bake(surface, ctx, map_spec)
        # Texels a baker marks invalid (inside geometry) are filled by the padding from valid ones.
        valid = baked.pop("valid", None)
        miss = baked.pop("miss", None)
        result.qa.append(_qa(mesh.name, index, map_spec, valid, miss, spec.bake.qa, warnings))
        valid_image = None if valid is None else surface.to_image(valid.astype(np.float32))[..., 0]
        for key, values in baked.items():
            final = planned[(mesh_spec.label, index, key)]
            with timer.stage(map_spec.type):
                stored = finish_map(surface.to_image(values), valid_image, coverage, kind, map_spec, key, final, ctx,
                                    metadata)  # fmt: skip
            with timer.stage("write"):
                written = write_map(stored, outputs)
            result.outputs.append(stored.info)
            material.offer(kind, map_spec, key, stored, coverage, ctx, written)
            if key == "output":
                finished.setdefault(map_spec.type, stored)
    for index, pack in enumerate(spec.bake.pack):
        from texbake.outputs.packs import finish_pack

        with timer.stage("pack"):
            stored = finish_pack(pack, finished, surface, coverage, ctx, planned[(mesh_spec.label, None, f"pack:{index}")],
                                 metadata)  # fmt: skip
        with timer.stage("write"):
            written = write_map(stored, outputs)
        result.outputs.append(stored.info)
        material.offer_pack(pack.preset, stored, written)

    mesh_files = {
        key[len("mesh:") :]: path
        for (name, _, key), path in planned.items()
        if name == mesh_spec.label and key.startswith("mesh:")
    }
    if mesh_files:
        if not spec.bake.glb_basisu:
            material.maps.ktx2.clear()
        with timer.stage("mesh"):
            write_meshes(mesh_files, mesh, layout, material, outputs, result, spec.bake.second_uv_set)
    return result


def _qa(mesh: str, index: int, map_spec: Any, valid: np.ndarray | None, miss: np.ndarray | None, limits: Any,
        warnings: list[str]) -> dict[str, Any]:  # fmt: skip
    """The QA entry of one map: shares of texels inside geometry and of transfer rays that met nothing;
    above `bake.qa`'s limits they are warnings too."""
    entry: dict[str, Any] = {"map": index, "type": map_spec.type}
    if valid is not None:
        entry["inside_geometry"] = float((~valid).mean()) if len(valid) else 0.0
        if not valid.all():
            warnings.append(f"{mesh}: {int((~valid).sum())} {map_spec.type} texels sit inside geometry; filled from"
                            " neighbours")  # fmt: skip
    if miss is not None:
        share = float(miss.mean()) if len(miss) else 0.0
        entry["ray_miss"] = share
        if share > limits.ray_miss:
            warnings.append(f"{mesh}: bake.maps[{index}] ({map_spec.type}): {share:.1%} of the transfer rays met no"
                            f" high mesh (closest points used instead; bake.qa.ray_miss is {limits.ray_miss:.0%});"
                            " check front/back or the cage")  # fmt: skip
    return entry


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

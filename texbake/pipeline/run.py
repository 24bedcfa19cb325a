"""Run one job: the walk from a loaded config to its files.

1. check the memory it needs (texbake.pipeline.budget), its outputs and inputs (texbake.pipeline.plan);
2. open the cache session and decide, per mesh, which units miss (what is baked this run);
3. load the meshes and, when a map or step needs rays, build the scene of all of them;
4. run each mesh's units, then the environment, probe and impostor steps (texbake.pipeline.units),
   every file written into one OutputSet: all of them appear together or none does;
5. record the run in the cache and return the JobSummary.

The library never prints: progress goes to an optional callback, and the result is a `JobSummary`
the CLI renders (or prints as JSON).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING

from texbake._version import __version__
from texbake.bake.maps import MAP_KINDS
from texbake.config.loader import LoadedJob
from texbake.io.atomic import OutputSet
from texbake.pipeline.budget import check_budget
from texbake.pipeline.units import JobRun, MeshWork, Progress, Timer, load_placed, loaded, threads
from texbake.summary import JobSummary

if TYPE_CHECKING:
    from texbake.io.cache import Cache
    from texbake.io.meshes import Mesh
    from texbake.pipeline.cache import CacheSession


def _plan_work(job: LoadedJob, session: CacheSession | None) -> tuple[dict[str, MeshWork], bool]:
    """Per mesh, what is baked; and whether the environment and impostor steps run."""
    spec = job.spec
    every = set(range(len(spec.bake.maps)))
    if session is None:
        return {m.label: MeshWork(set(every)) for m in spec.meshes}, True
    work: dict[str, MeshWork] = {}
    for mesh_spec in spec.meshes:
        units = session.keys.of_mesh(mesh_spec.label)
        missed = [u for u in units if session.hit(u) is None]
        # Packs, layers and mesh files are made from every map's values: one of them missing bakes all maps.
        full = any(u.kind in ("pack", "layers", "mesh") for u in missed)
        bake = set(every) if full else {u.index for u in missed if u.kind == "map" and u.index is not None}
        summary = session.cache.get("summary", session.keys.meshes.get(mesh_spec.label, ""))
        material = any(u.kind == "mesh" for u in missed)
        work[mesh_spec.label] = MeshWork(bake, units, prepare=bool(bake) or summary is None, material=material)
    steps = [u for u in session.keys.units if u.kind == "steps"]
    return work, any(session.hit(u) is None for u in steps)


def run_job(
    job: LoadedJob,
    out_dir: Path | None = None,
    progress: Progress | None = None,
    allow_outside: bool = False,
    cache: Cache | None = None,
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
    cache : Cache, optional
        Where outputs, layouts and parsed meshes are kept by content key (texbake.pipeline.cache): what
        it holds is put back instead of baked, and a file already holding its bytes is not written.

    Raises
    ------
    TexbakeError
        ConfigError for problems of the config, JobError/InputError for the rest.
    """
    if any(m.displace is not None for m in job.spec.meshes):
        import tempfile

        from texbake.io import cache as store
        from texbake.pipeline.displaced import with_displaced_sources

        if cache is None:  # displaced meshes live as long as the job
            with tempfile.TemporaryDirectory(prefix="texbake-displaced-") as tmp:
                displaced = with_displaced_sources(job, store.Cache(tmp))
                return _run_job(displaced, out_dir, progress, allow_outside, None)
        job = with_displaced_sources(job, cache)
    return _run_job(job, out_dir, progress, allow_outside, cache)


def _run_job(
    job: LoadedJob, out_dir: Path | None, progress: Progress | None, allow_outside: bool, cache: Cache | None
) -> JobSummary:
    """The job under its policy for non-finite input texels (texbake.io.nonfinite), repairs reported."""
    from texbake.io.nonfinite import policy

    with policy(job.spec.nonfinite) as repairs:
        summary = _run_job_checked(job, out_dir, progress, allow_outside, cache)
    summary.warnings.extend(f"{path}: {what}" for path, what in repairs)
    return summary


def _run_job_checked(
    job: LoadedJob, out_dir: Path | None, progress: Progress | None, allow_outside: bool, cache: Cache | None
) -> JobSummary:
    from texbake.pipeline.cache import open_session
    from texbake.pipeline.plan import check_inputs, check_material_names, check_outputs

    start = time.perf_counter()
    check_budget(job)
    planned_list = check_outputs(job, out_dir, allow_outside)
    session = open_session(job, planned_list, cache)
    work, run_steps = _plan_work(job, session)
    if run_steps or any(w.prepare for w in work.values()):
        check_inputs(job, meshes=False)  # meshes are checked as they load, before any baking
    spec = job.spec
    width, height = spec.bake.resolution
    summary = JobSummary(
        config=str(job.path), config_hash=job.config_hash, version=__version__, resolution=(width, height)
    )
    if session is not None:
        for unit in session.healed:  # verified misses: baked in this run
            where = unit.outputs[0].path if unit.outputs else unit.kind
            summary.warnings.append(f"{where}: its cache entry in {session.cache.root} was damaged and is baked again")
    rays = any(MAP_KINDS[spec.bake.maps[i].type].needs_rays for w in work.values() for i in w.bake)
    steps_need_meshes = run_steps and bool(spec.bake.probes or spec.bake.impostors)
    # Every mesh is loaded first: ray-traced maps see all of them in one scene.
    mesh_seconds: list[dict[str, float]] = [{} for _ in spec.meshes]
    meshes: list[Mesh | None] = []  # None: a mesh nothing of this run reads
    for mesh_spec, seconds in zip(spec.meshes, mesh_seconds):
        if rays or steps_need_meshes or work[mesh_spec.label].prepare:
            with Timer(mesh_spec.label, seconds, progress).stage("load"):
                meshes.append(load_placed(mesh_spec, job, session))
        else:
            meshes.append(None)
    if all(m is not None for m in meshes):  # (validate reads every mesh; a cached run reads none)
        check_material_names(job, loaded(meshes))
    scene_seconds: dict[str, float] = {}
    scene = shading = None
    if rays or (run_steps and spec.bake.probes):
        from texbake.bake.lightmap import SceneShading, ShadedMesh
        from texbake.raytrace.scene import RayScene

        with Timer("scene", scene_seconds, progress).stage("scene"):
            every = loaded(meshes)
            scene = RayScene(every, threads=threads())
            shaded = [ShadedMesh(m, ms.albedo, ms.emission, ms.emission_strength) for m, ms in zip(every, spec.meshes)]
            shading = SceneShading(
                shaded, scene, dict(spec.textures), job.base_dir, spec.color.working_space, spec.color.config
            )
    planned = {(o.mesh, o.map_index, o.key): o.path for o in planned_list}
    try:
        with OutputSet() as outputs:
            run = JobRun(job, planned, outputs, summary.warnings, progress, session)
            for mesh_spec, mesh, seconds in zip(spec.meshes, meshes, mesh_seconds):
                if mesh_spec.shadow_only or not (spec.bake.maps or spec.bake.pack):
                    continue
                seconds.update(scene_seconds)  # the shared scene is reported with the first mesh baked
                scene_seconds = {}
                summary.meshes.append(run.mesh(mesh_spec, mesh, scene, shading, work[mesh_spec.label], seconds))
            run.steps(summary, out_dir or job.base_dir, scene, shading, meshes, run_steps)
    finally:
        if scene is not None:
            scene.close()
    if session is not None:
        from texbake.pipeline.cache import write_run_record

        session.committed()
        write_run_record(session, job, out_dir or job.base_dir)
        summary.cache = {"path": str(session.cache.root), **run.counts}
    summary.seconds = time.perf_counter() - start
    return summary

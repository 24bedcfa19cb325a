"""Run one job: meshes -> UV layouts -> Surfaces -> maps -> files.

The library never prints: progress goes to an optional callback, and the
result is a `JobSummary` the CLI renders (or prints as JSON).
"""

from __future__ import annotations

import functools
import json
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from texbake._version import __version__
from texbake.bake.maps import MAP_KINDS
from texbake.config.loader import LoadedJob
from texbake.config.maps import Transfer
from texbake.config.schema import MeshSpec
from texbake.errors import ConfigError
from texbake.io.atomic import OutputSet
from texbake.process import raise_if_stopped
from texbake.summary import JobSummary, MeshSummary, OutputInfo

if TYPE_CHECKING:
    from texbake.bake.lightmap import SceneShading
    from texbake.bake.maps import BakeContext
    from texbake.bake.surface import Surface
    from texbake.config.maps import MapOutput
    from texbake.config.schema import PackSpec, QALimits
    from texbake.io.cache import Cache
    from texbake.io.meshes import Mesh
    from texbake.outputs.encode import Coverage
    from texbake.outputs.maps import StoredMap
    from texbake.outputs.meshes import Material
    from texbake.pipeline.cache import CacheSession, Unit
    from texbake.raytrace.scene import RayScene
    from texbake.uv.layout import UVLayout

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
    if job.spec.bake.envmaps or job.spec.bake.probes:
        from texbake.envmap.tasks import check_memory
        from texbake.pipeline.environments import env_output, steps

        for loc, step in steps(job):
            check_memory(
                env_output(step, job.base_dir, job.spec.target),
                f"{job.where((*loc, 'size'))}: {'.'.join(map(str, loc[:2]))}[{loc[2]}].size",
                available,
            )


def load_placed(spec: MeshSpec, job: LoadedJob, session: CacheSession | None = None) -> Mesh:
    """A mesh of the job, placed; a file's parse comes from the cache when it holds it."""
    from texbake.io.meshes import load_mesh, place, primitive_mesh

    if spec.path is None:
        assert spec.primitive is not None
        return place(
            primitive_mesh(spec.primitive, spec.label), spec.transform.world_from_object() if spec.transform else None
        )
    key = session.keys.parsed.get(spec.label) if session is not None else None
    got = session.get_arrays("parsed", key) if session is not None and key else None
    if got is not None:
        from texbake.pipeline.cache import mesh_from_arrays

        mesh = mesh_from_arrays(got[0])
    else:
        mesh = load_mesh(job.resolve(spec.path), spec.label)
        if session is not None and key:
            from texbake.pipeline.cache import mesh_to_arrays

            session.put_arrays("parsed", key, mesh_to_arrays(mesh))
    return place(mesh, spec.transform.world_from_object() if spec.transform else None)


def _loaded(meshes: list[Mesh | None]) -> list[Mesh]:
    """Every mesh of the job, when a scene or a step needs them all (they were all loaded then)."""
    every = [m for m in meshes if m is not None]
    assert len(every) == len(meshes), "every mesh is loaded when the scene or a step needs them"
    return every


# Transfer keys a map takes from its mesh when it does not set them.
_TRANSFER_KEYS = ("source", "cage", "front", "back")


def effective_map(map_spec: MapOutput, mesh_spec: MeshSpec) -> MapOutput:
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


@dataclass
class _MeshWork:
    """What a mesh needs this run.

    Attributes
    ----------
    bake : set of int
        Indices into `bake.maps` baked (written when not cached; cached ones only feed packs and the mesh files).
    units : list of Unit
        Its cache units (empty without a cache).
    prepare : bool
        The mesh is loaded, laid out and rasterized (it has work, or its summary is not cached).
    """

    bake: set[int] = field(default_factory=set)
    units: list[Unit] = field(default_factory=list)
    prepare: bool = True
    material: bool = True
    """The mesh files are written (so the baked maps feed their material)."""


def _plan_work(job: LoadedJob, session: CacheSession | None) -> tuple[dict[str, _MeshWork], bool]:
    """Per mesh, what is baked; and whether the environment and impostor steps run."""
    spec = job.spec
    every = set(range(len(spec.bake.maps)))
    if session is None:
        return {m.label: _MeshWork(set(every)) for m in spec.meshes}, True
    work: dict[str, _MeshWork] = {}
    for mesh_spec in spec.meshes:
        units = session.keys.of_mesh(mesh_spec.label)
        missed = [u for u in units if session.hit(u) is None]
        # Packs and mesh files are made from every map's values: one of them missing bakes all maps.
        full = any(u.kind in ("pack", "mesh") for u in missed)
        bake = set(every) if full else {u.index for u in missed if u.kind == "map" and u.index is not None}
        summary = session.cache.get("summary", session.keys.meshes.get(mesh_spec.label, ""))
        material = any(u.kind == "mesh" for u in missed)
        work[mesh_spec.label] = _MeshWork(bake, units, prepare=bool(bake) or summary is None, material=material)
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
    from texbake.pipeline.plan import check_inputs, check_outputs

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
            with _Timer(mesh_spec.label, seconds, progress).stage("load"):
                meshes.append(load_placed(mesh_spec, job, session))
        else:
            meshes.append(None)
    scene_seconds: dict[str, float] = {}
    scene = shading = None
    if rays or (run_steps and spec.bake.probes):
        from texbake.bake.lightmap import SceneShading, ShadedMesh
        from texbake.raytrace.scene import RayScene

        with _Timer("scene", scene_seconds, progress).stage("scene"):
            every = _loaded(meshes)
            scene = RayScene(every, threads=_threads())
            shaded = [ShadedMesh(m, ms.albedo, ms.emission, ms.emission_strength) for m, ms in zip(every, spec.meshes)]
            shading = SceneShading(
                shaded, scene, dict(spec.textures), job.base_dir, spec.color.working_space, spec.color.config
            )
    planned = {(o.mesh, o.map_index, o.key): o.path for o in planned_list}
    try:
        with OutputSet() as outputs:
            run = _JobRun(job, planned, outputs, summary.warnings, progress, session)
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


def _threads() -> int:
    """Worker threads: what the compiled kernels were given (--threads)."""
    import numba

    return numba.get_num_threads()


@dataclass
class _MeshBake:
    """What the units of one mesh's bake share."""

    spec: MeshSpec
    surface: Surface
    coverage: Coverage
    ctx: BakeContext
    metadata: dict[str, str]
    """Attributes every file of the mesh carries."""
    timer: _Timer
    result: MeshSummary
    material: Material | None
    """The mesh files' material, when they are written: the maps and packs offer it their files."""
    finished: dict[str, StoredMap] = field(default_factory=dict)
    """The first finished map of each type, for packs."""


class _JobRun:
    """One job's baking into its OutputSet, with the cache's hits put back instead of baked."""

    def __init__(
        self,
        job: LoadedJob,
        planned: dict[tuple[str, int | None, str], Path],
        outputs: OutputSet,
        warnings: list[str],
        progress: Progress | None,
        session: CacheSession | None,
    ) -> None:
        self.job, self.planned, self.outputs = job, planned, outputs
        self.warnings, self.progress, self.session = warnings, progress, session
        self.counts = {"baked": 0, "restored": 0, "current": 0}
        """Cache units by what became of them: baked, put back from the cache, already in place."""

    # Cache units ---------------------------------------------------------------------------------

    def _unit(self, units: list[Unit], kind: str, index: int | None) -> Unit | None:
        return next((u for u in units if u.kind == kind and u.index == index), None)

    def _replay(self, unit: Unit, result: MeshSummary | None) -> dict[Path, Path]:
        """Put a cached unit's files back (where they differ) and its report into the summary; returns
        each restored final path -> the file holding its bytes."""
        assert self.session is not None
        entry = self.session.hits[unit.key]
        self.counts["current" if self.session.current(unit) else "restored"] += 1
        restored = self.session.restore(unit, self.outputs)
        if result is not None:
            for position, info in entry.get("info", []):
                result.outputs.append(OutputInfo(**{**info, "path": str(unit.outputs[position].path)}))
            if "qa" in entry:
                result.qa.append({**entry["qa"], "map": unit.index})
        self.warnings.extend(entry.get("warnings", []))
        return restored

    def _store(
        self, unit: Unit | None, result: MeshSummary | None, outputs_before: int, warnings_before: int, **data: Any
    ) -> None:
        """Store a unit just made, with the outputs and warnings it added to the summary."""
        self.counts["baked"] += 1
        if self.session is None or unit is None:
            return
        positions = {str(o.path): i for i, o in enumerate(unit.outputs)}
        info = []
        for o in result.outputs[outputs_before:] if result is not None else []:
            info.append([positions[o.path], {k: v for k, v in vars(o).items() if k != "path"}])
        self.session.store(unit, self.outputs, {**data, "info": info, "warnings": self.warnings[warnings_before:]})

    # Meshes --------------------------------------------------------------------------------------

    def mesh(
        self,
        mesh_spec: MeshSpec,
        mesh: Mesh | None,
        scene: RayScene | None,
        shading: SceneShading | None,
        work: _MeshWork,
        seconds: dict[str, float],
    ) -> MeshSummary:
        """One mesh's maps, packs and mesh files: baked, or put back from the cache (`mesh` None: not loaded)."""
        if not work.prepare:
            return self._cached_mesh(mesh_spec, work, seconds)
        assert mesh is not None, "a mesh with units to make is loaded"
        return self._bake_mesh(mesh_spec, mesh, scene, shading, work, seconds)

    def _cached_mesh(self, mesh_spec: MeshSpec, work: _MeshWork, seconds: dict[str, float]) -> MeshSummary:
        """A mesh whose every output is cached: its summary and files from the cache, nothing loaded."""
        assert self.session is not None
        if self.progress is not None:
            self.progress(mesh_spec.label, "cached")
        entry = self.session.cache.get("summary", self.session.keys.meshes[mesh_spec.label])
        assert entry is not None  # _plan_work prepares a mesh whose summary is not cached
        result = MeshSummary(**entry["summary"], seconds=seconds)
        if mesh_spec.path is not None:  # the cache is shared by copies of a project: name this one's file
            result.source = str(self.job.resolve(mesh_spec.path))
        self.warnings.extend(entry["warnings"])
        for unit in work.units:
            self._replay(unit, result)
        return result

    def _through_cache(
        self,
        units: list[Unit],
        kind: str,
        index: int | None,
        result: MeshSummary | None,
        needed: bool,
        make: Callable[[dict[Path, Path]], dict[str, Any] | None],
    ) -> None:
        """Run one unit of the plan with the cache around it.

        A hit's files are put back; the unit is made (`make(restored)`, `restored`: each put-back final path ->
        the file holding its bytes) when it missed, or when it hit but is `needed` (its values feed packs or
        the mesh files). A miss is stored with the outputs and warnings it added and what `make` returns.
        """
        unit = self._unit(units, kind, index)
        hit = unit is not None and self.session is not None and self.session.hit(unit) is not None
        restored = self._replay(unit, result) if hit and unit is not None else {}
        if hit and not needed:
            return
        outputs_before, warnings_before = len(result.outputs) if result is not None else 0, len(self.warnings)
        data = make(restored) or {}
        if hit:
            del self.warnings[warnings_before:]  # the entry's warnings were put back with it
        else:
            self._store(unit, result, outputs_before, warnings_before, **data)

    def _bake_mesh(
        self,
        mesh_spec: MeshSpec,
        mesh: Mesh,
        scene: RayScene | None,
        shading: SceneShading | None,
        work: _MeshWork,
        seconds: dict[str, float],
    ) -> MeshSummary:
        """Prepare a mesh, then run its units: every map, every pack, its mesh files."""
        from texbake.bake.ao import geometric_normals
        from texbake.bake.maps import BakeContext
        from texbake.bake.padding import face_image
        from texbake.outputs.meshes import Material

        job, spec = self.job, self.job.spec
        timer = _Timer(mesh_spec.label, seconds, self.progress)
        warnings_before = len(self.warnings)
        layout, surface, coverage, result = self._prepare(mesh_spec, mesh, timer, seconds)
        if self.session is not None:
            summary_data = {k: v for k, v in asdict(result).items() if k not in ("outputs", "qa", "seconds")}
            self.session.cache.put(
                "summary",
                self.session.keys.meshes[mesh_spec.label],
                {"summary": summary_data, "warnings": self.warnings[warnings_before:]},
            )
        width, height = spec.bake.resolution
        ctx = BakeContext(
            mesh=mesh,
            job=spec,
            base_dir=job.base_dir,
            scene=scene,
            shading=shading,
            albedo=mesh_spec.albedo,
            face_normals=geometric_normals(mesh.positions, mesh.faces) if scene is not None else None,
            layout=layout,
            mesh_index=job.spec.meshes.index(mesh_spec),
            pair_by_name=mesh_spec.pair_by_name,
            faces_at=face_image(surface.pixel, surface.face, width, height, spec.bake.supersample),
        )
        maps = [effective_map(m, mesh_spec) for m in spec.bake.maps]
        if mesh_spec.pair_by_name and any(getattr(m, "source", None) for m in maps):
            with timer.stage("source"):  # the high meshes load here first (kept for the maps that read them)
                _warn_unpaired(mesh, mesh_spec, maps, job, self.warnings)
        m = _MeshBake(
            mesh_spec,
            surface,
            coverage,
            ctx,
            {"Software": f"texbake {__version__}", "texbake:mesh": mesh.name},
            timer,
            result,
            Material(obj_normal_map=spec.bake.obj_normal_map) if work.material else None,
        )
        for index, map_spec in enumerate(maps):
            self._through_cache(
                work.units,
                "map",
                index,
                result,
                index in work.bake,
                functools.partial(self._bake_map, m, index, map_spec),
            )
        for index, pack in enumerate(spec.bake.pack):
            self._through_cache(
                work.units, "pack", index, result, m.material is not None, functools.partial(self._pack, m, index, pack)
            )
        if any(name == mesh_spec.label and key.startswith("mesh:") for name, _, key in self.planned):
            self._through_cache(work.units, "mesh", None, result, False, lambda restored: self._mesh_files(m))
        return result

    def _prepare(
        self, mesh_spec: MeshSpec, mesh: Mesh, timer: _Timer, seconds: dict[str, float]
    ) -> tuple[UVLayout, Surface, Coverage, MeshSummary]:
        """Layout (from the cache when it holds it), Surface, coverage and the summary's mesh fields."""
        from texbake.bake.rasterize import rasterize
        from texbake.outputs.encode import Coverage
        from texbake.uv.metrics import layout_metrics

        spec = self.job.spec
        width, height = spec.bake.resolution
        with timer.stage("uv"):
            layout = self._layout(mesh_spec, mesh)
        # Supersampling: bake at `factor` times the resolution per axis, average down (weighted by coverage).
        factor = spec.bake.supersample
        with timer.stage("rasterize"):
            surface, stats = rasterize(mesh, layout, width * factor, height * factor)
            coverage = Coverage.of(surface.mask, factor)
        if not len(surface):
            raise ConfigError(
                _nothing_covered(mesh, self.job, layout.method, stats.outside_faces, (width * factor, height * factor))
            )
        limits = spec.bake.qa
        covered = max(1, int(coverage.texels.sum()) * factor * factor)
        if stats.overlap_texels and stats.overlap_texels / covered > limits.overlap:
            self.warnings.append(
                f"{mesh.name}: {stats.overlap_texels} texels covered by more than one triangle"
                f" ({len(stats.overlap_faces)} faces overlap in UV space)"
            )
        if stats.outside_faces:
            self.warnings.append(
                f"{mesh.name}: {stats.outside_faces} faces reach outside the unit UV square; texels there are not baked"
            )
        # One chart count everywhere: the layout's connected UV components, as texbake.uv.metrics measures them.
        metrics = layout_metrics(mesh, layout, max(width, height), stats if factor == 1 else None).to_dict()
        if metrics["stretch_l2"] > limits.stretch:
            self.warnings.append(
                f"{mesh.name}: the UV layout stretches the surface (L2 stretch"
                f" {metrics['stretch_l2']:.2f}; bake.qa.stretch is {limits.stretch:g})"
            )
        if metrics["texel_density_spread"] > limits.density_spread:
            self.warnings.append(
                f"{mesh.name}: texel density varies {metrics['texel_density_spread']:.1f}x over the"
                f" surface (p95 / p5; bake.qa.density_spread is {limits.density_spread:g})"
            )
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
        return layout, surface, coverage, result

    def _layout(self, mesh_spec: MeshSpec, mesh: Mesh) -> UVLayout:
        """The mesh's UV layout: from the cache when it holds it (its warnings replayed), else made and stored."""
        from texbake.uv import make_layout

        spec = self.job.spec
        resolution = max(spec.bake.resolution)
        key = self.session.keys.layouts.get(mesh_spec.label) if self.session is not None else None
        if self.session is not None and key:
            got = self.session.get_arrays("layout", key)
            if got is not None:
                from texbake.pipeline.cache import layout_from_arrays

                self.warnings.extend(got[1].get("warnings", []))
                return layout_from_arrays(got[0])
        made: list[str] = []
        layout = make_layout(mesh, spec.uv, resolution, warn=made.append)
        self.warnings.extend(made)
        if self.session is not None and key:
            from texbake.pipeline.cache import layout_to_arrays

            self.session.put_arrays("layout", key, layout_to_arrays(layout), warnings=made)
        return layout

    def _bake_map(self, m: _MeshBake, index: int, map_spec: MapOutput, restored: dict[Path, Path]) -> dict[str, Any]:
        """Bake one map; write its outputs unless the cache put them back (`restored`: final -> bytes' path).
        Returns what its cache entry keeps besides the files (its QA entry)."""
        from texbake.outputs.maps import finish_map, write_map
        from texbake.pipeline.cache import settings_hash

        kind = MAP_KINDS[map_spec.type]
        if getattr(map_spec, "target", "texture") == "vertices":
            return self._bake_vertices(m, index, map_spec, restored)
        with m.timer.stage(map_spec.type):
            baked = kind.bake(m.surface, m.ctx, map_spec)
        # Texels a baker marks invalid (inside geometry) are filled by the padding from valid ones.
        valid = baked.pop("valid", None)
        miss = baked.pop("miss", None)
        qa = _qa(m.ctx.mesh.name, index, map_spec, valid, miss, self.job.spec.bake.qa, self.warnings)
        if not restored:
            m.result.qa.append(qa)
        valid_image = None if valid is None else m.surface.to_image(valid.astype(np.float32))[..., 0]
        baked = _finite(baked, qa, m.ctx.mesh.name, index, map_spec.type, self.job.spec.bake.qa.nan, self.warnings)
        metadata = {**m.metadata, "texbake:settings_hash": settings_hash(self.job, m.spec, "map", map_spec)}
        for key, values in baked.items():
            final = self.planned[(m.spec.label, index, key)]
            with m.timer.stage(map_spec.type):
                stored = finish_map(
                    m.surface.to_image(values), valid_image, m.coverage, kind, map_spec, key, final, m.ctx, metadata
                )
            if final in restored:
                written = restored[final]
            else:
                with m.timer.stage("write"):
                    written = write_map(stored, self.outputs)
                m.result.outputs.append(stored.info)
            if m.material is not None:
                m.material.offer(kind, map_spec, key, stored, m.coverage, m.ctx, written)
            if key == "output":
                m.finished.setdefault(map_spec.type, stored)
        return {"qa": qa}

    def _bake_vertices(
        self, m: _MeshBake, index: int, map_spec: MapOutput, restored: dict[Path, Path]
    ) -> dict[str, Any]:
        """A `target: vertices` map: baked at samples over the faces, averaged into vertex colors, written
        with the mesh (PLY or GLB) unless the cache put it back."""
        from texbake.bake.vertices import to_vertices, vertex_surface
        from texbake.io.meshes import write_vertex_colors

        kind = MAP_KINDS[map_spec.type]
        mesh = m.ctx.mesh
        with m.timer.stage(map_spec.type):
            width, height = self.job.spec.bake.resolution
            baked = kind.bake(vertex_surface(mesh, m.ctx.layout, width, height), m.ctx, map_spec)
            colors = to_vertices(baked["output"], mesh)
        qa: dict[str, Any] = {"map": index, "type": map_spec.type, "target": "vertices"}
        if not restored:
            m.result.qa.append(qa)
        final = self.planned[(m.spec.label, index, "output")]
        if final not in restored:
            with m.timer.stage("write"):
                write_vertex_colors(
                    self.outputs.path(final),
                    mesh,
                    colors,
                    self.job.spec.color.working_space,
                    self.job.spec.color.config,
                )
            m.result.outputs.append(OutputInfo(str(final), map_spec.type, 0, 0, colors.shape[1], "uint8", None))
        return {"qa": qa}

    def _pack(self, m: _MeshBake, index: int, pack: PackSpec, restored: dict[Path, Path]) -> None:
        """One channel pack of the mesh's finished maps; written unless the cache put it back (then made
        only for the mesh files' material)."""
        from texbake.outputs.maps import write_map
        from texbake.outputs.packs import finish_pack
        from texbake.pipeline.cache import settings_hash

        final = self.planned[(m.spec.label, None, f"pack:{index}")]
        metadata = {**m.metadata, "texbake:settings_hash": settings_hash(self.job, m.spec, "pack", pack)}
        with m.timer.stage("pack"):
            stored = finish_pack(pack, m.finished, m.surface, m.coverage, m.ctx, final, metadata)
        if final in restored:
            written = restored[final]
        else:
            with m.timer.stage("write"):
                written = write_map(stored, self.outputs)
            m.result.outputs.append(stored.info)
        if m.material is not None:
            m.material.offer_pack(pack.preset, stored, written)

    def _mesh_files(self, m: _MeshBake) -> None:
        """The mesh's OBJ/MTL/GLB files with the material its maps and packs offered."""
        from texbake.outputs.meshes import write_meshes

        files = {
            key[len("mesh:") :]: path
            for (name, _, key), path in self.planned.items()
            if name == m.spec.label and key.startswith("mesh:")
        }
        assert m.material is not None  # _plan_work: the mesh files are written
        if not self.job.spec.bake.glb_basisu:
            m.material.maps.ktx2.clear()
        with m.timer.stage("mesh"):
            write_meshes(
                files, m.ctx.mesh, m.ctx.layout, m.material, self.outputs, m.result, self.job.spec.bake.second_uv_set
            )

    # Environments and impostors ------------------------------------------------------------------

    def steps(
        self,
        summary: JobSummary,
        root: Path,
        scene: RayScene | None,
        shading: SceneShading | None,
        meshes: list[Mesh | None],
        run_steps: bool,
    ) -> None:
        """The job's environment, probe and impostor steps: run, or put back from the cache."""
        spec = self.job.spec
        if not (spec.bake.envmaps or spec.bake.probes or spec.bake.impostors):
            return
        unit = None
        if self.session is not None:
            unit = next((u for u in self.session.keys.units if u.kind == "steps"), None)
        if not run_steps and unit is not None:
            entry = self.session.hits[unit.key]  # type: ignore[union-attr]
            self._replay(unit, None)
            # The reports name files by absolute path: those of the folder the entry was made in.
            text = json.dumps([entry["environments"], entry["impostors"]]).replace(
                json.dumps(entry["root"])[1:-1], json.dumps(str(root))[1:-1]
            )
            summary.environments, summary.impostors = json.loads(text)
            return
        warnings_before = len(self.warnings)
        if spec.bake.envmaps or spec.bake.probes:
            from texbake.pipeline.environments import run_environments

            if self.progress is not None:
                self.progress("scene", "environments")
            summary.environments = run_environments(self.job, root, scene, shading, self.outputs)
        if spec.bake.impostors:
            from texbake.pipeline.impostors import run_impostors

            if self.progress is not None:
                self.progress("scene", "impostors")
            summary.impostors = run_impostors(self.job, root, _loaded(meshes), self.outputs)
        self._store(
            unit,
            None,
            0,
            warnings_before,
            environments=summary.environments,
            impostors=summary.impostors,
            root=str(root),
        )


def _qa(
    mesh: str,
    index: int,
    map_spec: MapOutput,
    valid: np.ndarray | None,
    miss: np.ndarray | None,
    limits: QALimits,
    warnings: list[str],
) -> dict[str, Any]:
    """The QA entry of one map: shares of texels inside geometry and of transfer rays that met nothing;
    above `bake.qa`'s limits they are warnings too."""
    entry: dict[str, Any] = {"map": index, "type": map_spec.type}
    filled = getattr(map_spec, "misses", "nearest") == "fill"
    if valid is not None and filled and miss is not None:
        valid = valid | miss  # the misses' fill is reported as misses, not as texels inside geometry
    if valid is not None:
        entry["inside_geometry"] = float((~valid).mean()) if len(valid) else 0.0
        if not valid.all():
            warnings.append(
                f"{mesh}: {int((~valid).sum())} {map_spec.type} texels sit inside geometry; filled from neighbours"
            )
    if miss is not None:
        share = float(miss.mean()) if len(miss) else 0.0
        entry["ray_miss"] = share
        if share > limits.ray_miss:
            warnings.append(
                f"{mesh}: bake.maps[{index}] ({map_spec.type}): {share:.1%} of the transfer rays met no"
                f" high mesh ({'filled from the texels that hit' if filled else 'closest points used instead'};"
                f" bake.qa.ray_miss is {limits.ray_miss:.0%}); check front/back or the cage"
            )
    return entry


def _finite(
    baked: dict[str, np.ndarray],
    qa: dict[str, Any],
    mesh: str,
    index: int,
    kind: str,
    limit: float,
    warnings: list[str],
) -> dict[str, np.ndarray]:
    """A baker's outputs with values that are not finite numbers replaced by 0; the count of texels that had
    one goes into the QA entry (`nan_texels`), and above `bake.qa.nan` into a warning."""
    bad_texels = 0
    clean = {}
    for key, values in baked.items():
        finite = np.isfinite(values)
        if finite.all():
            clean[key] = values
            continue
        bad = ~finite.reshape(len(values), -1).all(axis=1)
        bad_texels = max(bad_texels, int(bad.sum()))
        clean[key] = np.where(finite, values, np.float32(0)).astype(values.dtype)
    qa["nan_texels"] = bad_texels
    texels = max(1, len(next(iter(baked.values())))) if baked else 1
    if bad_texels and bad_texels / texels > limit:
        warnings.append(
            f"{mesh}: bake.maps[{index}] ({kind}): {bad_texels} texels were not finite numbers"
            " (NaN or infinity, replaced by 0)"
        )
    return clean


def _nothing_covered(mesh: Mesh, job: LoadedJob, method: str, outside: int, size: tuple[int, int]) -> str:
    """Why a mesh's layout covers no texel center, and what to do."""
    where = f"{job.where(('uv', 'mode'))}: uv.mode: {method}"
    faces = len(mesh.faces)
    if outside == faces:
        return (
            f"{where}: all {faces} faces of {mesh.name} lie outside the unit UV square [0, 1]^2, so no texel"
            " is baked; use uv: {mode: unwrap} (or move the UVs into the square)"
        )
    return (
        f"{where}: the layout of {mesh.name} covers no texel center at {size[0]}x{size[1]}"
        f" ({outside} of {faces} faces outside [0, 1]^2); raise bake.resolution or use uv: {{mode: unwrap}}"
    )


def _warn_unpaired(mesh: Mesh, mesh_spec: MeshSpec, maps: list[MapOutput], job: LoadedJob, warnings: list[str]) -> None:
    """Name `*_low` parts that find no `*_high` partner in a source (they see the whole high mesh)."""
    from texbake.bake.transfer import load_cached, pairing

    if not mesh_spec.pair_by_name:
        return
    sources = {m.source for m in maps if isinstance(m, Transfer) and m.source}
    for source in sorted(sources):
        pairs, unpaired = pairing(mesh, load_cached(job.resolve(source)))
        if pairs and unpaired:
            warnings.append(
                f"{mesh.name}: parts {', '.join(unpaired)} have no *_high partner in {source}; they see all of it"
            )

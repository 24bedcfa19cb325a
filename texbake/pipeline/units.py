"""One mesh's units (prepare, every map, every pack, its mesh files) and the job's steps, each run
through one cache wrapper (`JobRun._through_cache`: restore on a hit, store after a make)."""

from __future__ import annotations

import functools
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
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
from texbake.pipeline.plan import piece_key, piece_resolution
from texbake.pipeline.qa import finite, map_qa, nothing_covered, warn_unpaired
from texbake.process import raise_if_stopped
from texbake.summary import JobSummary, MeshSummary, OutputInfo
from texbake.texture_sets import WHOLE, Piece

if TYPE_CHECKING:
    from texbake.bake.lightmap import SceneShading
    from texbake.bake.maps import BakeContext, MapKind
    from texbake.bake.surface import Surface
    from texbake.config.maps import MapOutput
    from texbake.config.schema import PackSpec
    from texbake.io.meshes import Mesh
    from texbake.outputs.encode import Coverage
    from texbake.outputs.layers import Layer
    from texbake.outputs.maps import StoredMap
    from texbake.outputs.meshes import Material
    from texbake.pipeline.cache import CacheSession, Unit
    from texbake.raytrace.scene import RayScene
    from texbake.uv.layout import UVLayout


Progress = Callable[[str, str], None]
"""progress(mesh_name, stage): called as each stage starts."""


@dataclass
class MeshWork:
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


class Timer:
    """Seconds per stage, into a dict, with the progress callback told of each stage."""

    def __init__(self, mesh: str, seconds: dict[str, float], progress: Progress | None) -> None:
        self.mesh, self.seconds, self.progress = mesh, seconds, progress

    def stage(self, name: str) -> Timer:
        raise_if_stopped()  # a stop signal ends the job between stages, also if a library swallowed it
        self.name = name
        if self.progress is not None:
            self.progress(self.mesh, name)
        return self

    def __enter__(self) -> None:
        self.start = time.perf_counter()

    def __exit__(self, *exc: object) -> None:
        self.seconds[self.name] = self.seconds.get(self.name, 0.0) + time.perf_counter() - self.start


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


def _set_faces(mesh: Mesh, material: str) -> np.ndarray:
    """(K,) int64 the faces of `mesh`'s material `material`: its texture set's."""
    labels = mesh.labels("material")
    return np.flatnonzero(labels.face == labels.names.index(material))


def loaded(meshes: list[Mesh | None]) -> list[Mesh]:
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


def threads() -> int:
    """Worker threads: what the compiled kernels were given (--threads)."""
    import numba

    return numba.get_num_threads()


@dataclass
class MeshBake:
    """What the units of one mesh's bake share."""

    spec: MeshSpec
    surface: Surface
    coverage: Coverage
    ctx: BakeContext
    metadata: dict[str, str]
    """Attributes every file of the mesh carries."""
    timer: Timer
    result: MeshSummary
    material: Material | None
    """The mesh files' material of its texture set, when they are written (and the piece is the set's first
    tile): the maps and packs offer it their files."""
    finished: dict[str, StoredMap] = field(default_factory=dict)
    """The first finished map of each type, for packs."""
    layers: dict[tuple[int, int], Layer] = field(default_factory=dict)
    """Finished layers of multi-layer EXRs by (`bake.layers` index, its `maps` index)."""
    piece: Piece = WHOLE
    """The texture set and UDIM tile its units bake."""
    first: bool = True
    """The mesh's first piece: its units also do the mesh's once-only work (high-mesh pairing,
    vertex-color maps)."""


class JobRun:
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

    def _unit(self, units: list[Unit], kind: str, index: int | None, piece: Piece = WHOLE) -> Unit | None:
        return next((u for u in units if u.kind == kind and u.index == index and u.piece == piece), None)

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
        work: MeshWork,
        seconds: dict[str, float],
    ) -> MeshSummary:
        """One mesh's maps, packs and mesh files: baked, or put back from the cache (`mesh` None: not loaded)."""
        if not work.prepare:
            return self._cached_mesh(mesh_spec, work, seconds)
        assert mesh is not None, "a mesh with units to make is loaded"
        return self._bake_mesh(mesh_spec, mesh, scene, shading, work, seconds)

    def _cached_mesh(self, mesh_spec: MeshSpec, work: MeshWork, seconds: dict[str, float]) -> MeshSummary:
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
        piece: Piece = WHOLE,
    ) -> None:
        """Run one unit of the plan with the cache around it.

        A hit's files are put back; the unit is made (`make(restored)`, `restored`: each put-back final path ->
        the file holding its bytes) when it missed, or when it hit but is `needed` (its values feed packs or
        the mesh files). A miss is stored with the outputs and warnings it added and what `make` returns.
        """
        unit = self._unit(units, kind, index, piece)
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
        work: MeshWork,
        seconds: dict[str, float],
    ) -> MeshSummary:
        """Prepare a mesh, then run its units: every map, every pack and layer set, piece by piece (each
        texture set's UDIM tiles: one piece's images at a time), its mesh files."""
        from texbake.outputs.meshes import Material
        from texbake.pipeline.plan import mesh_sets

        spec = self.job.spec
        timer = Timer(mesh_spec.label, seconds, self.progress)
        sets = mesh_sets(self.job, mesh_spec)
        pieces = sets.pieces
        # One material per texture set for the mesh files; a set's first tile offers it its files.
        materials: dict[str | None, Material] = {}
        if work.material:
            for piece in pieces:
                materials.setdefault(piece.material, Material(obj_normal_map=spec.bake.obj_normal_map))
        offering = {piece.material: piece for piece in reversed(pieces)}
        result: MeshSummary | None = None
        prepared: list[str] = []  # what preparing the mesh warned of (its summary's cache entry keeps it)
        with timer.stage("uv"):  # one layout for every piece
            layout = self._layout(mesh_spec, mesh, sets.per_material)
        m: MeshBake | None = None
        shared: tuple[Any, Any, Any] | None = (
            None  # what the pieces share: textures, seams, frames (UV shifts keep them)
        )
        for piece in pieces:
            m = None  # the last piece's buffers go before this one's are made
            before = len(self.warnings)
            # A texture set's first tile counts its faces' degenerate UVs; the mesh's first piece the rest.
            first, set_first = piece == pieces[0], offering[piece.material] == piece
            piece_layout, surface, coverage, made = self._prepare(
                mesh_spec, mesh, layout, timer, seconds, piece, first, set_first
            )
            prepared += self.warnings[before:]
            if result is None:
                result = made
            else:  # a further piece: its texels count with the mesh's
                result.covered_texels += made.covered_texels
                result.overlap_texels += made.overlap_texels
                result.degenerate_uv_faces += made.degenerate_uv_faces
            if piece.tile is not None and piece.tile not in result.tiles:
                result.tiles.append(piece.tile)
            if piece.material is not None and piece.material not in result.texture_sets:
                result.texture_sets.append(piece.material)
            m = self._mesh_bake(mesh_spec, mesh, scene, shading, piece_layout, surface, coverage, timer, result, piece)
            del surface, coverage, piece_layout
            if shared is not None:
                m.ctx.memo.textures, m.ctx.memo.seams, m.ctx.memo.tangents = shared
            m.first, m.material = first, materials.get(piece.material) if set_first else None
            if piece.material is not None:
                m.metadata["texbake:texture_set"] = piece.material
            self._piece_units(m, work)
            shared = (m.ctx.memo.textures, m.ctx.memo.seams, m.ctx.memo.tangents)
        assert result is not None and m is not None
        result.tiles.sort()
        last = m
        if len(pieces) > 1:
            texels = sum(w * h for w, h in (piece_resolution(self.job, piece) for piece in pieces))
            result.coverage = result.covered_texels / texels
        if self.session is not None:
            summary_data = {k: v for k, v in asdict(result).items() if k not in ("outputs", "qa", "seconds")}
            self.session.cache.put(
                "summary", self.session.keys.meshes[mesh_spec.label], {"summary": summary_data, "warnings": prepared}
            )
        if any(name == mesh_spec.label and key.startswith("mesh:") for name, _, key in self.planned):
            assert materials  # _plan_work: the mesh files are written
            every = np.arange(len(mesh.faces), dtype=np.int64)
            named = [(name, every if name is None else _set_faces(mesh, name), materials[name]) for name in materials]
            self._through_cache(
                work.units, "mesh", None, result, False, lambda restored: self._mesh_files(last, named, layout)
            )
        return result

    def _mesh_bake(
        self,
        mesh_spec: MeshSpec,
        mesh: Mesh,
        scene: RayScene | None,
        shading: SceneShading | None,
        layout: UVLayout,
        surface: Surface,
        coverage: Coverage,
        timer: Timer,
        result: MeshSummary,
        piece: Piece,
    ) -> MeshBake:
        """What the units of a mesh's `piece` (a texture set's UDIM tile) share: its context in `layout`."""
        from texbake.bake.ao import geometric_normals
        from texbake.bake.maps import BakeContext
        from texbake.bake.padding import face_image

        job, spec = self.job, self.job.spec
        width, height = piece_resolution(job, piece)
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
        return MeshBake(
            mesh_spec,
            surface,
            coverage,
            ctx,
            {"Software": f"texbake {__version__}", "texbake:mesh": mesh.name},
            timer,
            result,
            None,
            piece=piece,
        )

    def _piece_units(self, m: MeshBake, work: MeshWork) -> None:
        """The map, pack and layer-set units of a mesh (of one piece: a texture set's UDIM tile)."""
        spec = self.job.spec
        maps = [effective_map(map_spec, m.spec) for map_spec in spec.bake.maps]
        first = m.first
        if first:
            if m.spec.pair_by_name and any(getattr(map_spec, "source", None) for map_spec in maps):
                with m.timer.stage("source"):  # the high meshes load here first (kept for the maps that read them)
                    warn_unpaired(m.ctx.mesh, m.spec, maps, self.job, self.warnings)
        for index, map_spec in enumerate(maps):
            vertices = getattr(map_spec, "target", "texture") == "vertices"
            if vertices and not first:
                continue  # written once, with the mesh
            self._through_cache(
                work.units,
                "map",
                index,
                m.result,
                index in work.bake,
                functools.partial(self._bake_map, m, index, map_spec),
                WHOLE if vertices else m.piece,
            )
        for index, pack in enumerate(spec.bake.pack):
            self._through_cache(
                work.units,
                "pack",
                index,
                m.result,
                m.material is not None,
                functools.partial(self._pack, m, index, pack),
                m.piece,
            )
        for index in range(len(spec.bake.layers)):
            self._through_cache(
                work.units, "layers", index, m.result, False, functools.partial(self._layer_file, m, index), m.piece
            )

    def _prepare(
        self,
        mesh_spec: MeshSpec,
        mesh: Mesh,
        layout: UVLayout,
        timer: Timer,
        seconds: dict[str, float],
        piece: Piece = WHOLE,
        first: bool = True,
        set_first: bool = True,
    ) -> tuple[UVLayout, Surface, Coverage, MeshSummary]:
        """The layout of `piece` in the mesh's `layout` (its UDIM tile's square moved to [0, 1]^2; `layout`
        itself without tiles), its Surface (the piece's texture set's faces only), coverage and the
        summary's mesh fields (whole for the mesh's `first` piece; a further one's texels, and its faces'
        degenerate UVs in its texture set's first tile, `set_first`)."""
        from texbake.bake.rasterize import rasterize
        from texbake.outputs.encode import Coverage
        from texbake.texture_sets import restricted
        from texbake.udim import shifted, straddling
        from texbake.uv.metrics import layout_metrics

        spec = self.job.spec
        width, height = piece_resolution(self.job, piece)
        piece_layout = layout if piece.tile is None else shifted(layout, piece.tile)
        # A texture set's image holds its faces alone: the others are collapsed outside it for the raster
        # (the bake keeps the whole layout: frames, seams and textures are the mesh's).
        raster_layout, hidden = piece_layout, 0
        if piece.material is not None:
            own = _set_faces(mesh, piece.material)
            raster_layout, hidden = restricted(piece_layout, own), len(mesh.faces) - len(own)
        # Supersampling: bake at `factor` times the resolution per axis, average down (weighted by coverage).
        factor = spec.bake.supersample
        with timer.stage("rasterize"):
            surface, stats = rasterize(mesh, raster_layout, width * factor, height * factor)
            coverage = Coverage.of(surface.mask, factor)
        del raster_layout
        if not len(surface) and piece.material is not None:
            raise ConfigError(
                f"{self.job.where(('bake', 'texture_sets'))}: bake.texture_sets: texture set {piece.material} of"
                f" {mesh.name} covers no texel center{f' of UDIM tile {piece.tile}' if piece.tile else ''} at"
                f" {width * factor}x{height * factor} (its {len(mesh.faces) - hidden} faces' UVs lie outside"
                " [0, 1]^2 or are too small); move its UVs, or set texture_sets: atlas"
            )
        if not len(surface):
            raise ConfigError(
                nothing_covered(mesh, self.job, layout.method, stats.outside_faces, (width * factor, height * factor))
            )
        if piece != WHOLE:
            # The other pieces' faces lie outside this one's square: faces reach outside only across tiles.
            across = straddling(layout.uv, layout.faces) if first and piece.tile is not None else 0
            if across:
                self.warnings.append(
                    f"{mesh.name}: {across} faces cross UDIM tile borders; each tile bakes the part inside it"
                )
            stats = replace(stats, outside_faces=0, degenerate_faces=stats.degenerate_faces - hidden)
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
        # (The whole layout's: measured with a split mesh's first piece, whose summary the others add to.)
        if not first:
            sets_first = piece.material is not None and set_first
            summary = self._tile_summary(mesh, coverage, stats, stats.degenerate_faces if sets_first else 0)
            return piece_layout, surface, coverage, summary
        measured = stats if factor == 1 and piece == WHOLE else None
        metrics = layout_metrics(mesh, layout, max(width, height), measured).to_dict()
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
        return piece_layout, surface, coverage, result

    @staticmethod
    def _tile_summary(mesh: Mesh, coverage: Coverage, stats: Any, degenerate: int = 0) -> MeshSummary:
        """What a split mesh's further piece adds to its summary: its covered and overlapping texels (and a
        texture set's first tile its degenerate faces)."""
        return MeshSummary(
            name=mesh.name,
            source="",
            faces=0,
            vertices=0,
            uv_method="",
            charts=None,
            covered_texels=int(coverage.texels.sum()),
            coverage=0.0,
            overlap_texels=stats.overlap_texels,
            overlap_faces=0,
            degenerate_uv_faces=degenerate,
            outside_uv_faces=0,
        )

    def _layout(self, mesh_spec: MeshSpec, mesh: Mesh, per_material: bool) -> UVLayout:
        """The mesh's UV layout (each texture set's on its own, `per_material`, where the method makes charts):
        from the cache when it holds it (its warnings replayed), else made and stored."""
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
        if spec.uv.mode in ("unwrap", "box") and per_material:
            from texbake.uv.layout import by_sets

            # Each texture set is unwrapped on its own: its charts fill a square of their own.
            face_set = mesh.labels("material").face
            layout = by_sets(mesh, face_set, lambda part: make_layout(part, spec.uv, resolution, warn=made.append))
        else:
            layout = make_layout(mesh, spec.uv, resolution, warn=made.append)
        self.warnings.extend(made)
        if self.session is not None and key:
            from texbake.pipeline.cache import layout_to_arrays

            self.session.put_arrays("layout", key, layout_to_arrays(layout), warnings=made)
        return layout

    def _bake_map(self, m: MeshBake, index: int, map_spec: MapOutput, restored: dict[Path, Path]) -> dict[str, Any]:
        """Bake one map; write its outputs unless the cache put them back (`restored`: final -> bytes' path).
        Returns what its cache entry keeps besides the files (its QA entry)."""
        from texbake.outputs.maps import finish_map
        from texbake.pipeline.cache import settings_hash

        kind = MAP_KINDS[map_spec.type]
        if getattr(map_spec, "target", "texture") == "vertices":
            return self._bake_vertices(m, index, map_spec, restored)
        with m.timer.stage(map_spec.type):
            baked = kind.bake(m.surface, m.ctx, map_spec)
        # Texels a baker marks invalid (inside geometry) are filled by the padding from valid ones.
        valid = baked.pop("valid", None)
        miss = baked.pop("miss", None)
        qa = map_qa(m.ctx.mesh.name, index, map_spec, valid, miss, self.job.spec.bake.qa, self.warnings)
        if m.piece.material is not None:
            qa["texture_set"] = m.piece.material
        if m.piece.tile is not None:
            qa["tile"] = m.piece.tile
        if not restored:
            m.result.qa.append(qa)
        valid_image = None if valid is None else m.surface.to_image(valid.astype(np.float32))[..., 0]
        baked = finite(baked, qa, m.ctx.mesh.name, index, map_spec.type, self.job.spec.bake.qa.nan, self.warnings)
        metadata = {
            **m.metadata,
            "texbake:settings_hash": settings_hash(self.job, m.spec, "map", map_spec, self._own_size(m)),
        }
        for key, values in baked.items():
            final = self._final(m, index, key)
            with m.timer.stage(map_spec.type):
                stored = finish_map(
                    m.surface.to_image(values), valid_image, m.coverage, kind, map_spec, key, final, m.ctx, metadata
                )
            written = self._written(m, stored, final, restored)
            if m.material is not None:
                m.material.offer(kind, map_spec, key, self._tile_set(m, stored), m.coverage, m.ctx, written)
            if key == "output":
                m.finished.setdefault(map_spec.type, stored)
                self._layers_of(m, index, kind, map_spec, values, valid_image)
        return {"qa": qa}

    def _own_size(self, m: MeshBake) -> tuple[int, int] | None:
        """The piece's image size where it is not the job's (bake.tile_resolution, set_resolution)."""
        size = piece_resolution(self.job, m.piece)
        return None if size == self.job.spec.bake.resolution else size

    def _final(self, m: MeshBake, index: int | None, key: str) -> Path:
        """The final path of output `key` of map `index` (None: a pack's or layer set's, named in `key`),
        in the mesh's piece (texture set, UDIM tile)."""
        return self.planned[(m.spec.label, index, piece_key(key, m.piece))]

    def _written(self, m: MeshBake, stored: StoredMap, final: Path, restored: dict[Path, Path]) -> Path:
        """Where a finished map's bytes are: the cache's copy when the cache put it back, else the file
        written now (and listed in the summary)."""
        from texbake.outputs.maps import write_map

        if final in restored:
            return restored[final]
        with m.timer.stage("write"):
            written = write_map(stored, self.outputs)
        m.result.outputs.append(stored.info)
        return written

    def _tile_set(self, m: MeshBake, stored: StoredMap) -> StoredMap:
        """A tile's finished map as the mesh files' material names it: its file with `<UDIM>` for the tile
        number (USD's and Mari's name of the set; the job's output paths hold it in the file name)."""
        if m.piece.tile is None:
            return stored
        from texbake.udim import udim_name

        path = Path(stored.info.path)
        name = udim_name(path.name, m.piece.tile)
        return replace(stored, info=replace(stored.info, path=str(path.with_name(name))))

    def _layers_of(
        self, m: MeshBake, index: int, kind: MapKind, map_spec: MapOutput, values: np.ndarray, valid: np.ndarray | None
    ) -> None:
        """Finish map `index`'s main output once more for each multi-layer EXR that holds it."""
        from texbake.config.loader import layer_map_index
        from texbake.outputs.layers import finish_layer
        from texbake.pipeline.cache import settings_hash

        spec = self.job.spec
        for i, layers in enumerate(spec.bake.layers):
            final = self._final(m, None, f"layers:{i}")
            metadata = {
                **m.metadata,
                "texbake:settings_hash": settings_hash(self.job, m.spec, "layers", layers, self._own_size(m)),
            }
            for j, layer in enumerate(layers.maps):
                if layer_map_index(spec, layer.map) == index:
                    with m.timer.stage("layers"):
                        image = m.surface.to_image(values)
                        m.layers[(i, j)] = finish_layer(
                            image, valid, m.coverage, kind, map_spec, layer, final, m.ctx, metadata
                        )

    def _layer_file(self, m: MeshBake, index: int, restored: dict[Path, Path]) -> None:
        """One multi-layer EXR of the mesh, from the layers its maps finished; written unless the cache put
        it back."""
        from texbake.outputs.layers import write_layer_file
        from texbake.pipeline.cache import settings_hash

        layers = self.job.spec.bake.layers[index]
        final = self._final(m, None, f"layers:{index}")
        if final in restored:
            return
        found = [m.layers[(index, j)] for j in range(len(layers.maps))]
        metadata = {
            **m.metadata,
            "texbake:settings_hash": settings_hash(self.job, m.spec, "layers", layers, self._own_size(m)),
        }
        with m.timer.stage("write"):
            m.result.outputs.append(write_layer_file(final, found, layers.compression, metadata, self.outputs))

    def _bake_vertices(
        self, m: MeshBake, index: int, map_spec: MapOutput, restored: dict[Path, Path]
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

    def _pack(self, m: MeshBake, index: int, pack: PackSpec, restored: dict[Path, Path]) -> None:
        """One channel pack of the mesh's finished maps; written unless the cache put it back (then made
        only for the mesh files' material)."""
        from texbake.outputs.packs import finish_pack
        from texbake.pipeline.cache import settings_hash

        final = self._final(m, None, f"pack:{index}")
        metadata = {
            **m.metadata,
            "texbake:settings_hash": settings_hash(self.job, m.spec, "pack", pack, self._own_size(m)),
        }
        with m.timer.stage("pack"):
            stored = finish_pack(pack, m.finished, m.surface, m.coverage, m.ctx, final, metadata)
        written = self._written(m, stored, final, restored)
        if m.material is not None:
            roles = tuple(role for role, _ in pack.channels())
            m.material.offer_pack(pack.preset, self._tile_set(m, stored), written, roles)

    def _mesh_files(
        self, m: MeshBake, materials: list[tuple[str | None, np.ndarray, Material]], layout: UVLayout
    ) -> None:
        """The mesh's OBJ/MTL/GLB/USD files in its whole `layout`, with the material of each texture set
        (its material's name, None: the one set; its faces) its maps and packs offered."""
        from texbake.outputs.meshes import TextureSet, write_meshes

        files = {
            key[len("mesh:") :]: path
            for (name, _, key), path in self.planned.items()
            if name == m.spec.label and key.startswith("mesh:")
        }
        if not self.job.spec.bake.glb_basisu:
            for _, _, material in materials:
                material.maps.ktx2.clear()
        sets = [TextureSet(name, faces, material) for name, faces, material in materials]
        with m.timer.stage("mesh"):
            write_meshes(files, m.ctx.mesh, layout, sets, self.outputs, m.result, self.job.spec.bake.second_uv_set)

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
            summary.impostors = run_impostors(self.job, root, loaded(meshes), self.outputs)
        self._store(
            unit,
            None,
            0,
            warnings_before,
            environments=summary.environments,
            impostors=summary.impostors,
            root=str(root),
        )

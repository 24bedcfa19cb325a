"""Incremental re-bakes: what each output's bytes depend on, hashed, and the cache entries under that key.

A job is cut into units, each a set of outputs made together:

- `map`: one entry of `bake.maps` for one mesh (its output and its extras);
- `pack`: one entry of `bake.pack` for one mesh;
- `mesh`: a mesh's OBJ/MTL/GLB;
- `steps`: the job's environment maps, probes and impostors, together.

A unit's key is the SHA-256 of everything that determines its bytes:

- the code: texbake's own source files and the versions of the libraries that compute or encode
  (numpy, numba, OpenImageIO, OpenColorIO, Embree, xatlas, trimesh, the texture encoders);
- the settings every map of a mesh shares: `uv`, `color`, `textures`, `bake.resolution`,
  `bake.margin`, `bake.supersample`, `bake.qa`, the mesh's own entry and its index;
- the bytes of the files the unit reads: the mesh (and an OBJ's MTL and its images) and every file
  the map's fields declare (texbake.config.inputs: its source, cage, source texture) with those of
  the textures it names. A ray-traced map also reads every mesh of the scene with what their fields
  name (albedo and emission images), and the lights' files (a cube's six faces);
- the unit's own spec: the map (with the mesh's transfer defaults filled in), the pack and the keys
  of the maps it reads, the mesh output settings and the keys of every map and pack of the mesh;
  for `steps`, the whole config and every file the job reads.

Files are hashed by content; a file whose stat (size, times, inode) has not changed since it was
hashed is not read again (`Cache.file_hash`). A unit whose entry exists and whose outputs on disk
already hold the cached bytes writes nothing; one whose outputs are missing or differ gets the
cached bytes back; only the rest is baked. UV layouts and parsed meshes are cached too (`layout`,
`mesh` entries), so a changed map setting neither re-unwraps nor re-parses the OBJ.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from texbake.bake.maps import MAP_KINDS
from texbake.config.inputs import files_of, reached
from texbake.config.loader import LoadedJob, format_path
from texbake.io.cache import Cache
from texbake.pipeline.plan import PlannedOutput, _obj_references, _resolved, input_files, piece_key, piece_resolution
from texbake.texture_sets import WHOLE, Piece

if TYPE_CHECKING:
    from texbake.config.schema import MeshSpec
    from texbake.io.atomic import OutputSet
    from texbake.io.meshes import Mesh
    from texbake.uv.layout import UVLayout

# Libraries whose versions change output bytes (distribution names).
_LIBRARIES = (
    "numpy",
    "numba",
    "scipy",
    "OpenImageIO",
    "opencolorio",
    "embreex",
    "xatlas",
    "trimesh",
    "ispc-texcomp",
    "alktx2",
    "pyoidn",
)

# Bake settings every map of a mesh shares (the rest of `bake` is per unit).
_SHARED_BAKE = ("resolution", "margin", "margin_mode", "margin_mips", "fill", "supersample", "qa")

# Mesh keys that do not change its geometry or layout (what a layout's key leaves out).
_NOT_GEOMETRY = {
    "albedo",
    "emission",
    "emission_strength",
    "source",
    "cage",
    "front",
    "back",
    "pair_by_name",
    "shadow_only",
}


@cache
def code_version() -> str:
    """SHA-256 of texbake's source files (not the CLI's) and the versions of the libraries it computes with."""
    from importlib import metadata

    import texbake

    package = Path(texbake.__file__).parent
    h = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        rel = path.relative_to(package)
        if rel.parts[0] == "cli":
            continue
        h.update(str(rel).encode() + b"\0" + path.read_bytes() + b"\0")
    for name in _LIBRARIES:
        try:
            version = metadata.version(name)
        except metadata.PackageNotFoundError:
            version = "-"
        h.update(f"{name}={version}\0".encode())
    return h.hexdigest()


def _hash(*parts: object) -> str:
    """SHA-256 of JSON-dumpable parts (canonical: sorted keys)."""
    return hashlib.sha256(json.dumps(parts, sort_keys=True, separators=(",", ":"), default=str).encode()).hexdigest()


def _dump(model: Any) -> Any:
    """A model as plain JSON data (tuples as lists: as a record read back has them)."""
    data = model.model_dump(mode="json") if hasattr(model, "model_dump") else model
    return json.loads(json.dumps(data, default=str))


@dataclass
class Unit:
    """Outputs made together, under one key.

    Attributes
    ----------
    kind : str
        `map`, `pack`, `mesh` or `steps`.
    mesh : str
        The mesh's label (`-` for steps).
    index : int or None
        Index into `bake.maps` or `bake.pack`.
    key : str
    outputs : list of PlannedOutput
    reads : dict
        The input files the key covers: path -> SHA-256.
    spec : dict
        The unit's own settings as hashed (plan compares them with the last run's).
    """

    kind: str
    mesh: str
    index: int | None
    key: str
    outputs: list[PlannedOutput]
    reads: dict[str, str]
    spec: Any
    piece: Piece = WHOLE
    """The texture set and UDIM tile its outputs hold."""

    @property
    def label(self) -> str:
        """How plan and the summary name the unit: `crate: bake.maps[1] (ao)`."""
        if self.kind == "steps":
            return "environments and impostors"
        loc = self.outputs[0].loc if self.outputs else ()
        what = format_path(loc[:3]) if self.kind in ("map", "pack", "layers") else "mesh files"
        kind = f" ({self.spec['map']['type']})" if self.kind == "map" else ""
        material = f" set {self.piece.material}" if self.piece.material is not None else ""
        tile = f" tile {self.piece.tile}" if self.piece.tile is not None else ""
        return f"{self.mesh}: {what}{kind}{material}{tile}"


@dataclass
class JobKeys:
    """The units of a job, and the keys of each mesh's layout, parsed file and summary."""

    units: list[Unit] = field(default_factory=list)
    layouts: dict[str, str] = field(default_factory=dict)
    meshes: dict[str, str] = field(default_factory=dict)
    parsed: dict[str, str] = field(default_factory=dict)

    def of_mesh(self, label: str) -> list[Unit]:
        return [u for u in self.units if u.mesh == label]


class FileHashes:
    """Content hashes of the job's files, by resolved path (through the cache's stat memo)."""

    def __init__(self, job: LoadedJob, cache: Cache) -> None:
        self.job, self.cache = job, cache

    def of(self, relative: str | None) -> dict[str, str]:
        """{path: hash} of a file named in the config; a mesh brings its OBJ's MTL and images."""
        if not relative:
            return {}
        path = _resolved(self.job.base_dir / relative)
        found = {str(path): self.cache.file_hash(path)}
        if path.suffix.lower() == ".obj":
            for ref in _obj_references(path):
                if ref.is_file():
                    found[str(ref)] = self.cache.file_hash(ref)
        return found

    def read_by(self, node: object) -> dict[str, str]:
        """{path: hash} of every file `node` reads: its declared inputs and those of the textures it names
        (texbake.config.inputs), a mesh with its OBJ's MTL and images, a cube with its six faces."""
        found: dict[str, str] = {}
        for item in reached(node, self.job.spec.textures):
            for path in files_of(item, self.job.base_dir):
                found.update(self.of(str(path)))
        return found


def _shared_settings(job: LoadedJob) -> dict[str, Any]:
    """The settings every map of a mesh shares, as dumped JSON."""
    spec = job.spec
    return {
        "uv": _dump(spec.uv),
        "color": _dump(spec.color),
        "textures": {k: _dump(v) for k, v in spec.textures.items()},
        "bake": {k: _dump(getattr(spec.bake, k)) for k in _SHARED_BAKE},
    }


def settings_hash(
    job: LoadedJob, mesh_spec: MeshSpec, kind: str, spec: Any, size: tuple[int, int] | None = None
) -> str:
    """SHA-256 of the settings a map (`kind` "map", with the mesh's transfer defaults) or pack is made
    with: its own spec, its mesh's entry, the shared settings and `size` (a UDIM tile's or texture set's
    own image size, where it is not bake.resolution); not the bytes of the files it reads.

    It is the `texbake:settings_hash` of the file: two configs that differ only in other maps give the
    map the same hash (and the same bytes).
    """
    from texbake.pipeline.units import effective_map

    own = _dump(effective_map(spec, mesh_spec) if kind == "map" else spec)
    mesh = _dump(mesh_spec)
    if mesh_spec.displace is not None:  # its source is a file in the cache folder: hash what the config says
        mesh.pop("source", None)
        if own.get("source") == mesh_spec.source:
            own["source"] = "displace"
    return _hash(_shared_settings(job), mesh, kind, own, *(() if size is None else (list(size),)))


def job_keys(job: LoadedJob, planned: list[PlannedOutput], cache: Cache) -> JobKeys:
    """The units of `job` and their keys.

    Raises
    ------
    OSError
        An input cannot be read (the job's own checks then say which and why).
    """
    from texbake.pipeline.units import effective_map

    spec = job.spec
    files = FileHashes(job, cache)
    code = code_version()
    base = _resolved(job.base_dir)

    store = _resolved(cache.root)

    def portable(reads: dict[str, str]) -> list[tuple[str, str]]:
        # Keys name files relative to the config: a copy of the project elsewhere (a CI checkout) hits;
        # files the cache made (displaced meshes) are named within it.
        return sorted((_in_store(Path(p), store) or _relative(Path(p), base), h) for p, h in reads.items())

    shared = {"code": code, **_shared_settings(job)}
    if spec.color.config:
        shared["ocio"] = portable(files.of(spec.color.config))
    # What every ray-traced map reads: the whole scene with its materials, and the lights.
    scene: dict[str, Any] = {"meshes": [], "lights": [_dump(light) for light in spec.lights], "files": {}}
    for mesh_spec in spec.meshes:
        scene["meshes"].append(_dump(mesh_spec))
        scene["files"].update(files.read_by(mesh_spec))
    for light in spec.lights:
        scene["files"].update(files.read_by(light))
    keys = JobKeys()
    by_mesh: dict[str, list[PlannedOutput]] = {}
    for out in planned:
        by_mesh.setdefault(out.mesh, []).append(out)
    for index, mesh_spec in enumerate(spec.meshes):
        if mesh_spec.shadow_only:
            continue
        label = mesh_spec.label
        outs = by_mesh.get(label, [])
        mesh_files = files.of(mesh_spec.path)
        geometry = {k: v for k, v in _dump(mesh_spec).items() if k not in _NOT_GEOMETRY}
        keys.parsed[label] = _hash(
            code, "mesh", portable(mesh_files), mesh_spec.label, mesh_spec.path, mesh_spec.primitive
        )
        keys.layouts[label] = _hash(
            code,
            "layout",
            portable(mesh_files),
            geometry,
            shared["uv"],
            max(spec.bake.resolution),
            spec.bake.texture_sets,
        )
        common = _hash(shared, _dump(mesh_spec), index, portable(mesh_files))
        keys.meshes[label] = common
        context = {"settings": _shared_settings(job), "mesh": _dump(mesh_spec)}  # what plan compares too
        # One unit per map, pack and layer set, and per piece (texture set, UDIM tile) of a mesh that has them.
        pieces = list(dict.fromkeys(o.piece for o in outs if not o.key.startswith("mesh:"))) or [WHOLE]
        split = any(p != WHOLE for p in pieces)
        map_keys: list[str] = []
        pack_keys: list[str] = []
        for piece in pieces:
            in_piece = [o for o in outs if o.piece == piece]
            piece_maps: list[str] = []
            for i, m in enumerate(spec.bake.maps):
                mine = [o for o in in_piece if o.map_index == i]
                if split and not mine:
                    continue  # a split mesh's target: vertices map is its own group (WHOLE), written once
                effective = effective_map(m, mesh_spec)
                data = _dump(effective)
                reads = {**mesh_files, **files.read_by(effective)}
                unit_spec: dict[str, Any] = {"map": data}
                if MAP_KINDS[m.type].needs_rays:
                    reads.update(scene["files"])
                    unit_spec["scene"] = {"meshes": scene["meshes"], "lights": scene["lights"]}
                size = piece_resolution(job, piece)
                own_size = () if size == spec.bake.resolution else (list(size),)
                key = _hash(common, "map", unit_spec, portable(reads), *piece.parts(), *own_size)
                piece_maps.append(key)
                keys.units.append(Unit("map", label, i, key, mine, reads, {**unit_spec, **context}, piece))
            map_keys += piece_maps
            if split and piece == WHOLE:
                continue  # the group of a split mesh's target: vertices maps has no packs or layers
            for i, pack in enumerate(spec.bake.pack):
                data = _dump(pack)
                reads = files.read_by(pack)
                key = _hash(common, "pack", data, piece_maps, portable(reads))
                pack_keys.append(key)
                mine = [o for o in in_piece if o.key == piece_key(f"pack:{i}", piece)]
                keys.units.append(
                    Unit("pack", label, i, key, mine, reads, {"pack": data, "maps": piece_maps, **context}, piece)
                )
            for i, layers in enumerate(spec.bake.layers):
                data = _dump(layers)
                key = _hash(common, "layers", data, piece_maps)
                mine = [o for o in in_piece if o.key == piece_key(f"layers:{i}", piece)]
                keys.units.append(
                    Unit("layers", label, i, key, mine, {}, {"layers": data, "maps": piece_maps, **context}, piece)
                )
        mine = [o for o in outs if o.key.startswith("mesh:")]
        if mine:
            root = mine[0].path.parent
            settings = {
                k: _dump(getattr(spec.bake, k))
                for k in ("mesh_output", "mesh_formats", "glb_basisu", "second_uv_set", "texture_sets")
            }
            # Paths count: an MTL names its maps by their paths relative to it.
            paths = sorted(_relative(o.path, root) for o in outs)
            key = _hash(common, "mesh", settings, paths, map_keys, pack_keys)
            keys.units.append(
                Unit(
                    "mesh",
                    label,
                    None,
                    key,
                    mine,
                    dict(mesh_files),
                    {"output": settings, "maps": map_keys + pack_keys, **context},
                )
            )
    steps = [o for o in planned if o.key in ("envmap", "impostor")]
    if steps:
        reads = {}
        for path, _, _ in input_files(job)[1:]:
            if path.is_file():
                reads[str(path)] = cache.file_hash(path)
        spec_data = spec.model_dump(mode="json")
        key = _hash(code, "steps", spec_data, portable(reads), [_relative(o.path, job.base_dir) for o in steps])
        keys.units.append(Unit("steps", "-", None, key, steps, reads, {"config": spec_data}))
    return keys


def _in_store(path: Path, store: Path) -> str | None:
    """`cache:<path within the cache>` for a file the cache holds, else None."""
    return f"cache:{path.relative_to(store).as_posix()}" if path.is_relative_to(store) else None


def _relative(path: Path, root: Path) -> str:
    import os

    return os.path.relpath(path, root)


# Parsed meshes and layouts as arrays ---------------------------------------------------------------


def mesh_to_arrays(mesh: Mesh) -> dict[str, np.ndarray]:
    """A loaded (not placed) Mesh as named arrays; `mesh_from_arrays` gives it back."""
    arrays: dict[str, np.ndarray] = {"positions": mesh.positions, "faces": mesh.faces, "normals": mesh.normals}
    for name in ("uv", "texture", "texture_uv", "colors"):
        if getattr(mesh, name) is not None:
            arrays[name] = getattr(mesh, name)
    groups = {}
    for kind, labels in (mesh.groups or {}).items():
        arrays[f"group.{kind}"] = labels.face
        groups[kind] = list(labels.names)
    meta = {
        "name": mesh.name,
        "source": None if mesh.source is None else str(mesh.source),
        "groups": groups,
        "has_groups": mesh.groups is not None,
    }
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    return arrays


def mesh_from_arrays(arrays: dict[str, np.ndarray]) -> Mesh:
    """The Mesh `mesh_to_arrays` stored."""
    from texbake.io.mesh_parts import Labels
    from texbake.io.meshes import Mesh

    meta = json.loads(arrays["meta"].tobytes())
    groups = {k: Labels(tuple(v), arrays[f"group.{k}"]) for k, v in meta["groups"].items()}
    return Mesh(
        name=meta["name"],
        positions=arrays["positions"],
        faces=arrays["faces"],
        normals=arrays["normals"],
        uv=arrays.get("uv"),
        source=None if meta["source"] is None else Path(meta["source"]),
        texture=arrays.get("texture"),
        texture_uv=arrays.get("texture_uv"),
        colors=arrays.get("colors"),
        groups=groups if meta["has_groups"] else None,
    )


def layout_to_arrays(layout: UVLayout) -> dict[str, np.ndarray]:
    """A UVLayout as named arrays."""
    arrays = {"uv": layout.uv, "faces": layout.faces, "vertex_map": layout.vertex_map}
    for name in ("face_valid", "face_rank"):
        if getattr(layout, name) is not None:
            arrays[name] = getattr(layout, name)
    meta = {"method": layout.method, "charts": layout.charts}
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    return arrays


def layout_from_arrays(arrays: dict[str, np.ndarray]) -> UVLayout:
    """The UVLayout `layout_to_arrays` stored."""
    from texbake.uv.layout import UVLayout

    meta = json.loads(arrays["meta"].tobytes())
    return UVLayout(
        uv=arrays["uv"],
        faces=arrays["faces"],
        vertex_map=arrays["vertex_map"],
        method=meta["method"],
        charts=meta["charts"],
        face_valid=arrays.get("face_valid"),
        face_rank=arrays.get("face_rank"),
    )


# A job's use of the cache ---------------------------------------------------------------------------


class CacheSession:
    """One job's lookups and stores: which units are cached, putting their files back, storing new ones.

    Parameters
    ----------
    cache : Cache
    keys : JobKeys
    """

    def __init__(self, cache: Cache, keys: JobKeys) -> None:
        self.cache, self.keys = cache, keys
        self.hits: dict[str, dict[str, Any]] = {}  # unit key -> its entry
        self.healed: list[Unit] = []  # units whose cached files were damaged: baked again in this run
        for unit in keys.units:
            entry = self._lookup(unit)
            if entry is not None:
                self.hits[unit.key] = entry
        self._written: list[tuple[Path, str]] = []  # (final, SHA-256) of files this job puts in place

    def _lookup(self, unit: Unit) -> dict[str, Any] | None:
        entry = self.cache.get(unit.kind, unit.key)
        if entry is None:
            return None
        blobs = entry.get("files")
        if not isinstance(blobs, list) or len(blobs) != len(unit.outputs):
            return None
        if not all(isinstance(b, str) for b in blobs):
            return None
        states = [self.cache.blob_state(b) for b in blobs]
        if "corrupt" in states:
            self.healed.append(unit)  # a verified miss: the unit is baked in this run, not failed
        return entry if all(s == "ok" for s in states) else None

    def hit(self, unit: Unit) -> dict[str, Any] | None:
        """The entry of a cached unit, or None."""
        return self.hits.get(unit.key)

    def current(self, unit: Unit) -> bool:
        """True if the unit is cached and every output on disk holds its cached bytes already."""
        entry = self.hit(unit)
        if entry is None:
            return False
        for out, blob in zip(unit.outputs, entry["files"]):
            try:
                if self.cache.file_hash(out.path) != blob:
                    return False
            except OSError:
                return False
        return True

    def restore(self, unit: Unit, outputs: OutputSet) -> dict[Path, Path]:
        """Put a cached unit's files in place (through the job's OutputSet) where they are missing or differ.

        Returns
        -------
        dict
            final path -> the path holding its bytes now (the final file, or its temporary one).

        Raises
        ------
        JobError
            A cached file turned out corrupt (the entry is removed: the next run bakes it).
        """
        from texbake.errors import JobError

        entry = self.hits[unit.key]
        where: dict[Path, Path] = {}
        for out, blob in zip(unit.outputs, entry["files"]):
            try:
                same = out.path.is_file() and self.cache.file_hash(out.path) == blob
            except OSError:
                same = False
            if same:
                where[out.path] = out.path
                continue
            data = self.cache.get_bytes(blob)
            if data is None:
                raise JobError(
                    f"{out.path}: its cache entry in {self.cache.root} is corrupt and was removed; run again to bake it"
                )
            tmp = outputs.path(out.path)
            tmp.write_bytes(data)
            where[out.path] = tmp
            self._written.append((out.path, blob))
        return where

    def store(self, unit: Unit, outputs: OutputSet, data: dict[str, Any]) -> None:
        """Store a unit just made: the bytes of its files (being written through `outputs`) and `data`."""
        blobs = []
        for out in unit.outputs:
            tmp = outputs.temp_of(out.path)
            if tmp is None:  # a file the unit did not write after all: not cacheable
                return
            blobs.append(self.cache.put_file(tmp))
        for out, blob in zip(unit.outputs, blobs):
            self._written.append((out.path, blob))
        self.cache.put(unit.kind, unit.key, {**data, "files": blobs})

    def committed(self) -> None:
        """After the job's files are in place: remember their hashes (the next run does not read them)."""
        import contextlib

        for final, blob in self._written:
            with contextlib.suppress(OSError):
                self.cache.remember_hash(final, blob)

    # Layouts, parsed meshes and mesh summaries -------------------------------------------------

    def get_arrays(self, kind: str, key: str) -> tuple[dict[str, np.ndarray], dict[str, Any]] | None:
        """The arrays and entry data of a `layout` or `parsed` entry, or None."""
        entry = self.cache.get(kind, key)
        if entry is None or not isinstance(entry.get("arrays"), str):
            return None
        arrays = self.cache.get_arrays(entry["arrays"])
        return None if arrays is None else (arrays, entry)

    def put_arrays(self, kind: str, key: str, arrays: dict[str, np.ndarray], **data: Any) -> None:
        self.cache.put(kind, key, {**data, "arrays": self.cache.put_arrays(arrays)})


def open_session(job: LoadedJob, planned: list[PlannedOutput], cache: Cache | None) -> CacheSession | None:
    """The job's cache session, or None without a cache or when an input cannot be read (the job's own
    checks then report it)."""
    if cache is None:
        return None
    try:
        return CacheSession(cache, job_keys(job, planned, cache))
    except OSError:
        return None


def run_record_key(job: LoadedJob, root: Path) -> str:
    """Key of the record of the last run of this config into this output folder."""
    return _hash("run", str(_resolved(job.path)), str(_resolved(root)))


def write_run_record(session: CacheSession, job: LoadedJob, root: Path) -> None:
    """Remember each unit's key, inputs and settings, so that `plan` can say what changed since."""
    units = {u.label: {"key": u.key, "reads": u.reads, "spec": u.spec} for u in session.keys.units}
    session.cache.put("run", run_record_key(job, root), {"units": units})


@dataclass(frozen=True)
class UnitStatus:
    """What `bake` would do with a unit, and why.

    Attributes
    ----------
    unit : Unit
    action : str
        `current` (its files hold the cached bytes), `restore` (cached; files missing or changed) or `bake`.
    why : list of str
        For `bake`: the inputs and settings that changed since the last run, or why it is new.
    """

    unit: Unit
    action: str
    why: list[str]


def plan_units(job: LoadedJob, planned: list[PlannedOutput], cache: Cache, root: Path) -> list[UnitStatus]:
    """What a `bake` of `job` into `root` would bake, put back or leave, with the reasons.

    Raises
    ------
    OSError
        An input cannot be read.
    """
    from texbake.pipeline.displaced import with_displaced_sources

    job = with_displaced_sources(job, cache)  # their keys hash the displaced meshes, made here if new
    session = CacheSession(cache, job_keys(job, planned, cache))
    record = cache.get("run", run_record_key(job, root)) or {}
    previous = record.get("units", {})
    found = []
    for unit in session.keys.units:
        if session.hit(unit) is not None:
            found.append(UnitStatus(unit, "current" if session.current(unit) else "restore", []))
            continue
        found.append(UnitStatus(unit, "bake", _why(unit, previous.get(unit.label))))
    return found


def _why(unit: Unit, last: dict[str, Any] | None) -> list[str]:
    """The differences between a unit and its last run's record."""
    if not last:
        return ["new: not baked before into this folder (or the record was cleared)"]
    if last.get("key") == unit.key:
        return ["not in the cache (cleared, or the entry was damaged)"]
    why = []
    before = last.get("reads", {})
    for path in sorted(set(before) | set(unit.reads)):
        if path not in unit.reads:
            why.append(f"no longer reads {path}")
        elif path not in before:
            why.append(f"reads {path} (new input)")
        elif before[path] != unit.reads[path]:
            why.append(f"{path} changed")
    spec, last_spec = dict(unit.spec), dict(last.get("spec") or {})
    if spec.pop("maps", None) != last_spec.pop("maps", None):
        why.append("a map or pack it is made from changed")
    why += [f"setting {name} changed" for name in _changed(last_spec, spec)]
    return why or ["texbake, a library it computes with, or a shared setting changed"]


def _changed(before: Any, after: Any, prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two dumped specs."""
    if isinstance(before, dict) and isinstance(after, dict):
        names = []
        for k in sorted(set(before) | set(after), key=str):
            names += _changed(before.get(k), after.get(k), f"{prefix}.{k}" if prefix else str(k))
        return names
    return [] if before == after else [prefix or "(all)"]

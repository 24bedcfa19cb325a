"""What a job reads and writes, known before any work: the checks `validate` and `bake` share.

Every output path is resolved (placeholders filled, normalized, symlinks
followed) once, here; the runner writes exactly these paths. A job is refused
with a ConfigError (exit 2), naming the config key, when an output

- is the same file as another output, or as any file the job reads;
- lies outside the output folder (unless `allow_outside`);
- cannot be written (its folder is a file, is not writable, or it is a directory).
"""

from __future__ import annotations

import contextlib
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from texbake.bake.maps import MAP_KINDS
from texbake.config.inputs import files_of, inputs
from texbake.config.loader import LoadedJob, Loc, format_path, mesh_formats
from texbake.config.textures import Image, walk
from texbake.errors import ConfigError, InputError
from texbake.io.formats import obj_material_file
from texbake.texture_sets import WHOLE, Piece, file_name
from texbake.udim import FIRST as FIRST_TILE
from texbake.udim import fill_tile

if TYPE_CHECKING:
    from texbake.config.schema import MeshSpec
    from texbake.io.meshes import Mesh


@dataclass(frozen=True)
class PlannedOutput:
    """One file a job writes.

    Attributes
    ----------
    path : Path
        Resolved final path.
    loc : tuple
        Config key it comes from (`bake.maps[2].output`, `bake.mesh_output`).
    mesh : str
        The mesh it belongs to.
    key : str
        `output`, an extra (`bent_normal`, ...), `pack:I`, `layers:I`, or `mesh:obj`, `mesh:mtl`, `mesh:glb`;
        a texture set's or UDIM tile's adds `@MATERIAL`, `@TILE` (piece_key).
    map_index : int or None
        Index into `bake.maps`; None for mesh files.
    piece : Piece
        The texture set and UDIM tile it holds (texbake.texture_sets.WHOLE: the mesh's one image).
    """

    path: Path
    loc: Loc
    mesh: str
    key: str
    map_index: int | None = None
    piece: Piece = WHOLE


def piece_key(key: str, piece: Piece) -> str:
    """A planned output's key for `piece` (the key itself for the whole mesh)."""
    return key + piece.suffix()


def piece_resolution(job: LoadedJob, piece: Piece) -> tuple[int, int]:
    """(width, height) of `piece`'s images: its tile's (bake.tile_resolution), else its texture set's
    (bake.set_resolution), else the job's."""
    bake = job.spec.bake
    if piece.tile is not None and piece.tile in bake.tile_resolution:
        return bake.tile_resolution[piece.tile]
    if piece.material is not None and piece.material in bake.set_resolution:
        return bake.set_resolution[piece.material]
    return bake.resolution


def fill(template: str, job: LoadedJob, mesh: str, kind: str, piece: Piece = WHOLE, material: str = "") -> str:
    """A path template with `{mesh}`, `{type}`, `{width}`, `{height}` (the piece's), `{config}`, `{frame}`
    filled (`{frame}`: `bake.frame` as an integer, 0 when unset; `{frame:04d}` pads it), `{material}` (the
    piece's texture set, else `material`: the name of the mesh's one set) and the UDIM tile's tokens
    (texbake.udim)."""
    width, height = piece_resolution(job, piece)
    frame = int(round(job.spec.bake.frame or 0))
    if piece.tile is not None:
        template = fill_tile(template, piece.tile)
    udim = piece.tile or FIRST_TILE
    named = file_name(piece.material if piece.material is not None else material or mesh)
    return template.format(
        mesh=mesh, type=kind, width=width, height=height, config=job.path.stem, frame=frame, udim=udim, material=named
    )


@dataclass(frozen=True)
class MeshSets:
    """A mesh's texture sets and the UDIM tiles each holds, as the plan finds them.

    Attributes
    ----------
    materials : tuple of str
        The mesh's materials (OBJ `usemtl`, glTF primitives' materials; the mesh's name where it has none).
    per_material : bool
        A texture set per material; else one set for all.
    pieces : tuple of Piece
        What each map's images hold, set by set and tile by tile.
    """

    materials: tuple[str, ...]
    per_material: bool
    pieces: tuple[Piece, ...]

    @property
    def name(self) -> str:
        """The one set's name (`{material}` without sets): the mesh's material, if it has one."""
        return self.materials[0] if len(self.materials) == 1 else ""


@dataclass(frozen=True)
class _UVFacts:
    """What the plan reads of a mesh file: its materials, and where its own UVs lie."""

    materials: tuple[str, ...]
    tiles: tuple[tuple[int, ...], ...] | None
    """The UDIM tiles of each material's faces (None: no usable UVs)."""
    overlap: bool
    """The materials lie over one another in UV (texbake.texture_sets.own_uv_spaces)."""
    problem: str | None
    """What keeps the UVs from being UDIM tiles (none, non-finite, outside 1001-1999), if anything."""


_FACTS: dict[tuple[str, int, int], _UVFacts] = {}
"""Facts of mesh files by (path, mtime, size): a job's plan is made more than once."""


def _uv_facts(job: LoadedJob, mesh_spec: MeshSpec) -> _UVFacts:
    """The mesh's materials and its own UVs' tiles and overlap (the file is read once per version)."""
    from texbake.io.meshes import load_mesh, primitive_mesh

    if mesh_spec.path is None:
        assert mesh_spec.primitive is not None
        return _facts_of(primitive_mesh(mesh_spec.primitive, mesh_spec.label))
    path = job.resolve(mesh_spec.path)
    try:
        stat = path.stat()
    except OSError as exc:
        raise InputError(f"{path}: cannot read mesh: {exc.strerror}") from None
    memo = (str(path), stat.st_mtime_ns, stat.st_size)
    if memo not in _FACTS:
        _FACTS[memo] = _facts_of(load_mesh(path, mesh_spec.label))
    return _FACTS[memo]


def _facts_of(mesh: Mesh) -> _UVFacts:
    from texbake.texture_sets import own_uv_spaces
    from texbake.udim import tile_problem, tiles_of

    labels = mesh.labels("material")
    if mesh.uv is None:
        return _UVFacts(labels.names, None, False, "mesh has no UVs; use uv.mode: unwrap")
    if not np.isfinite(mesh.uv).all():
        return _UVFacts(labels.names, None, False, "mesh has non-finite UVs")
    tiles = tuple(tiles_of(mesh.uv, mesh.faces[labels.face == k]) for k in range(len(labels.names)))
    overlap = len(labels.names) > 1 and own_uv_spaces(mesh.uv, mesh.faces, labels.face)
    return _UVFacts(labels.names, tiles, overlap, tile_problem(mesh.uv, mesh.faces))


def names_material(job: LoadedJob) -> bool:
    """True when a texture output's path names `{material}`."""
    from texbake.config.loader import placeholders, tile_outputs

    return any("material" in placeholders(path) for _, path in tile_outputs(job.spec))


def mesh_sets(job: LoadedJob, mesh_spec: MeshSpec) -> MeshSets:
    """A mesh's texture sets (bake.texture_sets) and the UDIM tiles of each, in a job that bakes tiles
    (texbake.config.loader bakes_tiles). The mesh file is read where the answer depends on it.

    Raises
    ------
    InputError
        The mesh cannot be read, or its UVs cannot be tiles (a UDIM job).
    """
    from texbake.config.loader import bakes_tiles

    spec = job.spec
    tiled = bakes_tiles(spec)
    mode, existing = spec.bake.texture_sets, spec.uv.mode == "existing"
    splits = mode == "material" or (mode == "auto" and existing)
    if not tiled and not names_material(job) and not (splits and _may_split(job, mesh_spec)):
        return MeshSets((), False, (WHOLE,))  # one piece, whatever the file holds: it is not read
    facts = _uv_facts(job, mesh_spec)
    several = len(facts.materials) > 1
    per_material = several and (mode == "material" or (mode == "auto" and existing and facts.overlap))
    sets: tuple[str | None, ...] = facts.materials if per_material else (None,)
    if not tiled:
        return MeshSets(facts.materials, per_material, tuple(Piece(name) for name in sets))
    if not existing:  # an unwrap over uv.tiles tiles: each holds charts
        tiles = range(FIRST_TILE, FIRST_TILE + spec.uv.tiles)
        return MeshSets(facts.materials, per_material, tuple(Piece(name, t) for name in sets for t in tiles))
    where = job.resolve(mesh_spec.path) if mesh_spec.path is not None else mesh_spec.label
    if facts.problem or facts.tiles is None:
        raise InputError(f"{where}: {facts.problem}")
    if per_material:
        pieces = tuple(Piece(name, t) for name, held in zip(facts.materials, facts.tiles) for t in held)
    else:
        pieces = tuple(Piece(None, t) for t in sorted({t for held in facts.tiles for t in held}))
    return MeshSets(facts.materials, per_material, pieces)


def _may_split(job: LoadedJob, mesh_spec: MeshSpec) -> bool:
    """False when the mesh's file cannot hold several materials (texbake.io.meshes.several_materials)."""
    from texbake.io.meshes import several_materials

    return mesh_spec.path is not None and several_materials(job.resolve(mesh_spec.path))


def _check_piece_resolutions(job: LoadedJob, planned: list[PlannedOutput]) -> None:
    """Every tile of bake.tile_resolution and set of bake.set_resolution is one some mesh bakes (a typo
    would leave its images at the job's size)."""
    bake = job.spec.bake
    tiles = sorted({o.piece.tile for o in planned if o.piece.tile is not None})
    sets = list(dict.fromkeys(o.piece.material for o in planned if o.piece.material is not None))
    for key, listed, baked in (
        ("tile_resolution", bake.tile_resolution, tiles),
        ("set_resolution", bake.set_resolution, sets),
    ):
        for name in listed:
            if name not in baked:
                what = "UDIM tile" if key == "tile_resolution" else "texture set"
                held = ", ".join(map(str, baked)) or "none"
                at = ("bake", key, name)
                raise ConfigError(f"{job.where(at)}: {format_path(at)}: no mesh bakes {what} {name} (baked: {held})")


def _check_names_material(job: LoadedJob, mesh_spec: MeshSpec, sets: MeshSets) -> None:
    """Every texture output of a mesh that bakes a texture set per material names `{material}`, and no two
    of its materials name the same files."""
    from texbake.config.loader import placeholders, tile_outputs

    named: dict[str, str] = {}
    for material in sets.materials:
        other = named.setdefault(file_name(material), material)
        if other != material:
            at = ("bake", "texture_sets")
            raise ConfigError(
                f"{job.where(at)}: {format_path(at)}: mesh {mesh_spec.label}'s materials '{other}' and '{material}'"
                f" both name their files {file_name(material)} (`{{material}}` keeps letters, digits, '.', '-' and"
                " '_'): rename one, or set texture_sets: atlas"
            )

    for loc, template in tile_outputs(job.spec):
        if "material" not in placeholders(template):
            names = ", ".join(sets.materials[:4]) + (", ..." if len(sets.materials) > 4 else "")
            why = "bake.texture_sets: material" if job.spec.bake.texture_sets == "material" else "their UVs overlap"
            raise ConfigError(
                f"{job.where(loc)}: {format_path(loc)}: mesh {mesh_spec.label} bakes a texture set per material"
                f" ({len(sets.materials)}: {names}; {why}): name the set with {{material}} in '{template}',"
                " or set bake.texture_sets: atlas"
            )


def _resolved(path: str | Path) -> Path:
    return Path(os.path.realpath(path))


def planned_outputs(job: LoadedJob, out_dir: Path | None = None) -> list[PlannedOutput]:
    """Every file the job will write, in the order the runner writes them.

    Raises
    ------
    ConfigError
        A mesh bakes a texture set per material and an output does not name `{material}`.
    """
    spec = job.spec
    root = out_dir or job.base_dir
    planned: list[PlannedOutput] = []
    for mesh_spec in spec.meshes:
        if mesh_spec.shadow_only:
            continue
        mesh = mesh_spec.label
        first_dir: Path | None = None
        has_material = False
        # The texture outputs piece by piece: each texture set's, each UDIM tile's (a target: vertices map
        # writes the mesh once).
        sets = mesh_sets(job, mesh_spec)
        if sets.per_material:
            _check_names_material(job, mesh_spec, sets)
        pieces = sets.pieces
        for piece in pieces:
            for i, m in enumerate(spec.bake.maps):
                vertices = getattr(m, "target", "texture") == "vertices"
                if vertices and piece != pieces[0]:
                    continue
                at = WHOLE if vertices else piece
                for key in ("output", *getattr(m, "extra_outputs", ())):
                    template = getattr(m, key, None)
                    if not template:
                        continue
                    path = _resolved(root / fill(template, job, mesh, m.type, at, sets.name))
                    first_dir = first_dir or path.parent
                    planned.append(PlannedOutput(path, ("bake", "maps", i, key), mesh, piece_key(key, at), i, at))
                slot = MAP_KINDS[m.type].material_slot(m)
                has_material = has_material or obj_material_file(slot, m.output, m.pixel_type)
            for i, pack in enumerate(spec.bake.pack):
                path = _resolved(root / fill(pack.output, job, mesh, "pack", piece, sets.name))
                first_dir = first_dir or path.parent
                key = piece_key(f"pack:{i}", piece)
                planned.append(PlannedOutput(path, ("bake", "pack", i, "output"), mesh, key, piece=piece))
            for i, layers in enumerate(spec.bake.layers):
                path = _resolved(root / fill(layers.output, job, mesh, "layers", piece, sets.name))
                first_dir = first_dir or path.parent
                key = piece_key(f"layers:{i}", piece)
                planned.append(PlannedOutput(path, ("bake", "layers", i, "output"), mesh, key, piece=piece))
        formats = mesh_formats(spec)
        if spec.bake.mesh_output and formats and first_dir is not None:
            from texbake.outputs.meshes import MESH_FORMATS  # the writers import numba: only when there are meshes

            stem = first_dir / fill(spec.bake.mesh_output, job, mesh, "mesh")
            for fmt in formats:
                # The format's own file under `mesh:FORMAT`, the others it writes under `mesh:SUFFIX`.
                written = MESH_FORMATS[fmt]
                files = [(fmt, written.suffix or fmt)] + [(c, c) for c in written.companions(has_material)]
                for key, suffix in files:
                    path = _resolved(stem.with_name(stem.name + f".{suffix}"))
                    planned.append(PlannedOutput(path, ("bake", "mesh_output"), mesh, f"mesh:{key}"))
    _check_piece_resolutions(job, planned)
    # The environment and impostor modules import compiled kernels: only for jobs that have such steps.
    if spec.bake.envmaps or spec.bake.probes:
        from texbake.pipeline.environments import planned as environment_outputs

        for path_text, loc in environment_outputs(job, root):
            planned.append(PlannedOutput(_resolved(path_text), loc, "-", "envmap"))
    if spec.bake.impostors:
        from texbake.pipeline.impostors import planned as impostor_outputs

        for path_text, loc in impostor_outputs(job, root):
            planned.append(PlannedOutput(_resolved(path_text), loc, "-", "impostor"))
    return planned


def input_files(job: LoadedJob) -> list[tuple[Path, Loc, str]]:
    """Every file the job reads (resolved), with the key that names it and its kind (`config`, a
    texbake.config.inputs kind: `mesh`, `image`, `envmap`, `ocio`, or `material`: an OBJ's MTL and the
    images it names); the config itself first. The config's fields declare what they read."""
    found: list[tuple[Path, Loc, str]] = [(_resolved(job.path), (), "config")]
    for item in inputs(job.spec):
        for path in files_of(item, job.base_dir):
            found.append((_resolved(path), item.loc, item.kind))
            if item.kind == "mesh" and path.suffix.lower() == ".obj":
                found.extend((p, item.loc, "material") for p in _obj_references(_resolved(path)))
    return found


_MTLLIB = re.compile(rb"^\s*mtllib\s+(.+?)\s*$", re.MULTILINE)
_MAPS = re.compile(rb"^\s*(?:map_\w+|bump|disp|decal|norm)\s+(?:-\S+\s+\S+\s+)*(\S.*?)\s*$", re.MULTILINE)


def _obj_references(obj: Path) -> list[Path]:
    """Material libraries an OBJ names, and the images those name (what trimesh reads with it)."""
    try:
        data = obj.read_bytes()
    except OSError:
        return []
    found: list[Path] = []
    first = data.find(b"mtllib")  # a plain search first: the line regex costs 0.13 s on a 5 MB scan
    if first < 0:
        return found
    for m in _MTLLIB.finditer(data, data.rfind(b"\n", 0, first) + 1):
        mtl = _resolved(obj.parent / m.group(1).decode("utf-8", "replace"))
        found.append(mtl)
        try:
            text = mtl.read_bytes()
        except OSError:
            continue
        found.extend(_resolved(mtl.parent / t.group(1).decode("utf-8", "replace")) for t in _MAPS.finditer(text))
    return found


def check_outputs(job: LoadedJob, out_dir: Path | None = None, allow_outside: bool = False) -> list[PlannedOutput]:
    """The planned outputs, after refusing any that collide, overwrite an input, escape or cannot be written.

    Raises
    ------
    ConfigError
        `file:line:col: key: message` naming the path and what is wrong.
    """
    planned = planned_outputs(job, out_dir)
    root = _resolved(out_dir or job.base_dir)
    inputs = {path: loc for path, loc, _ in reversed(input_files(job))}
    seen: dict[Path, PlannedOutput] = {}
    probed: dict[Path, str | None] = {}  # one probe per output folder
    for out in planned:
        problem: str | None
        if out.path in inputs:
            read_by = format_path(inputs[out.path]) if inputs[out.path] else "the config file itself"
            problem = f"would overwrite an input of the job ({read_by})"
        elif out.path in seen:
            other = seen[out.path]
            problem = f"the same file as {format_path(other.loc)} (mesh {other.mesh})"
        elif not allow_outside and not out.path.is_relative_to(root):
            problem = f"lies outside the output folder {root} (pass --allow-outside to allow it)"
        else:
            problem = writable_problem(out.path, probed)
        if problem:
            raise ConfigError(f"{job.where(out.loc)}: {format_path(out.loc)}: {out.path}: {problem}")
        seen[out.path] = out
    return planned


def writable_problem(path: Path, probed: dict[Path, str | None] | None = None) -> str | None:
    """Why `path` cannot be written as a file, or None; `probed` remembers folders already probed."""
    if path.is_dir():
        return "is a directory"
    if probed is None:
        return _folder_problem(path.parent)
    if path.parent not in probed:
        probed[path.parent] = _folder_problem(path.parent)
    return probed[path.parent]


def _folder_problem(folder: Path) -> str | None:
    """Why no file can be written in `folder` (made if missing), or None.

    The nearest existing folder is probed by creating and removing an entry in it (as root,
    permission bits say yes where the file system says no).
    """
    parent = folder
    while not parent.exists():
        if parent.parent == parent:
            return "no existing folder above it"
        parent = parent.parent
    if not parent.is_dir():
        return f"{parent} is a file, not a folder"
    missing = folder.relative_to(parent).parts
    probe = parent / (missing[0] if missing else f".texbake-probe-{os.getpid()}")
    try:
        if missing:
            try:
                probe.mkdir()
            except FileExistsError:
                return None  # another job (a batch worker) made it meanwhile: it can be written
            with contextlib.suppress(OSError):  # another job may be writing in it already
                probe.rmdir()
        else:
            probe.touch(exist_ok=False)
            probe.unlink()
    except OSError as exc:
        return f"cannot write in {parent}: {exc.strerror or exc}"
    return None


def _check_envmap(job: LoadedJob, i: int) -> None:
    """An envmap step's input opens as the environment map it says it is (headers only)."""
    from texbake.envmap.files import EnvSource, check_source

    src = job.spec.bake.envmaps[i].input
    try:
        check_source(EnvSource(str(job.base_dir / src.path), src.projection, src.layout))
    except ConfigError as exc:
        loc = ("bake", "envmaps", i, "input")
        raise ConfigError(f"{job.where(loc)}: {format_path(loc)}: {exc}") from None


def _check_denoiser(job: LoadedJob) -> None:
    """A map with `denoise: true` needs Intel Open Image Denoise installed (the `denoise` extra)."""
    import importlib.util

    for i, m in enumerate(job.spec.bake.maps):
        if getattr(m, "denoise", False) and importlib.util.find_spec("pyoidn") is None:
            loc = ("bake", "maps", i, "denoise")
            raise ConfigError(
                f"{job.where(loc)}: {format_path(loc)}: needs Intel Open Image Denoise, which is not"
                ' installed: pip install "texbake[denoise]" (or set denoise: false)'
            )


def _check_image(job: LoadedJob, path: Path, loc: Loc) -> None:
    """An input image opens, as bake will open it: its header, and a float file's texels under the job's
    `nonfinite` policy (integer files hold no NaN). Every problem is a ConfigError at its key (exit 2)."""
    from texbake.io.images import read_image, read_info
    from texbake.io.nonfinite import policy

    try:
        if read_info(path).is_float:
            with policy(job.spec.nonfinite):
                read_image(path)
    except InputError as exc:
        raise ConfigError(f"{job.where(loc)}: {format_path(loc)}: {exc}") from None


def check_inputs(job: LoadedJob, meshes: bool = True) -> None:
    """Open what the job reads, as `bake` will: meshes (parsed), images (headers), the OCIO config and
    every color space named, and (with `meshes`) a mesh's own UVs where the layout is `existing`.

    Raises
    ------
    ConfigError
        For the config's own values (color spaces, a layout that covers nothing).
    InputError
        For a file that cannot be read as what it should be.
    """
    from texbake.config.loader import bakes_tiles
    from texbake.io.color import colorspace_problem
    from texbake.io.images import read_info
    from texbake.io.meshes import load_mesh
    from texbake.textures.image import select_channels

    spec = job.spec
    _check_denoiser(job)
    files = input_files(job)
    for path, loc, kind in files:
        if kind in ("image", "envmap"):
            _check_image(job, path, loc)
    for node in spec.textures.values():
        for _, item in walk(node):
            if isinstance(item, Image) and item.channels:
                path = job.resolve(item.path)
                select_channels(read_info(path).channel_names, item.channels, str(path))
    # Color spaces: the OCIO config loads, and every name the job uses is in it.
    named: list[tuple[str, Loc]] = [(spec.color.working_space, ("color", "working_space"))]
    for name, node in spec.textures.items():
        for loc, item in walk(node):
            if isinstance(item, Image) and item.colorspace:
                named.append((item.colorspace, ("textures", name, *loc, "colorspace")))
    for i, m in enumerate(spec.bake.maps):
        if declared := m.declared_colorspace():
            named.append((declared, ("bake", "maps", i, "colorspace")))
    for i, step in enumerate(spec.bake.envmaps):
        if step.input.colorspace:
            named.append((step.input.colorspace, ("bake", "envmaps", i, "input", "colorspace")))
        _check_envmap(job, i)
    for value, loc in named:
        problem = colorspace_problem(value, spec.color.config)
        if problem:
            raise ConfigError(f"{job.where(loc)}: {format_path(loc)}: {problem}")
    # Meshes parse; a mesh baked into its own UVs has some in the unit square.
    loaded: dict[Path, Mesh] = {}
    for path, loc, kind in files if meshes else []:
        if kind != "mesh":
            continue
        mesh = loaded[path] = loaded.get(path) or load_mesh(path)
        if loc[0] != "meshes" or loc[2] != "path" or spec.uv.mode != "existing" or spec.meshes[int(loc[1])].shadow_only:
            continue
        if mesh.uv is None:
            raise ConfigError(
                f"{job.where(('uv', 'mode'))}: uv.mode: 'existing', but {path.name} has no UVs; use mode: unwrap"
            )
        if bakes_tiles(spec):
            continue  # its tiles are checked with the plan (mesh_sets)
        if not _any_face_in_unit_square(mesh.uv[mesh.faces]):
            raise ConfigError(
                f"{job.where(('uv', 'mode'))}: uv.mode: 'existing', but none of the {len(mesh.faces)} faces of"
                f" {path.name} has UVs in the unit square [0, 1]^2, so no texel would be baked; use mode: unwrap"
            )
        if mesh_sets(job, spec.meshes[int(loc[1])]).per_material:
            labels = mesh.labels("material")
            for k, name in enumerate(labels.names):
                own = mesh.faces[labels.face == k]
                if not _any_face_in_unit_square(mesh.uv[own]):
                    raise ConfigError(
                        f"{job.where(('bake', 'texture_sets'))}: bake.texture_sets: texture set {name} of"
                        f" {path.name}: none of its {len(own)} faces has UVs in the unit square [0, 1]^2, so no"
                        " texel of it would be baked; move its UVs, or set texture_sets: atlas"
                    )
    if meshes:
        check_material_names(job, list(loaded.values()))


def check_material_names(job: LoadedJob, meshes: list[Mesh]) -> None:
    """Every material a `by_material` texture names is one of the job's meshes' (a typo would give its
    faces the default)."""
    from texbake.config.textures import ByMaterial

    # (A mesh without materials is one of its own name, as it bakes.)
    known = {name for mesh in meshes if mesh.groups for name in mesh.labels("material").names}
    known |= {mesh_spec.label for mesh_spec in job.spec.meshes}
    for texture, node in job.spec.textures.items():
        for loc, item in walk(node):
            if not isinstance(item, ByMaterial):
                continue
            for name in item.materials:
                if name not in known:
                    at = ("textures", texture, *loc, "materials", name)
                    listed = ", ".join(sorted(known)) or "none"
                    raise ConfigError(
                        f"{job.where(at)}: {format_path(at)}: no mesh has a material '{name}' (theirs: {listed})"
                    )


def _any_face_in_unit_square(tri_uv: np.ndarray) -> bool:
    """True if some face's (F, 3, 2) UV bounding box overlaps the open unit square."""
    return bool(((tri_uv.max(axis=1) > 0) & (tri_uv.min(axis=1) < 1)).all(axis=1).any())


def check_command_output(option: str, path: str, reads: list[str], extensions: tuple[str, ...]) -> Path:
    """A command's output file, refused (ConfigError) when its format is not one of `extensions`, when it
    is a file the command reads, or when it cannot be written.

    `option` names it in the message (`--output`, `--preview`).
    """
    resolved = _resolved(path)
    if resolved.suffix.lower() not in extensions:
        raise ConfigError(f"{option} '{path}': unsupported format '{resolved.suffix}' (valid: {', '.join(extensions)})")
    if resolved in {_resolved(r) for r in reads}:
        raise ConfigError(f"{option} '{path}': would overwrite an input of the command")
    problem = writable_problem(resolved)
    if problem:
        raise ConfigError(f"{option} '{path}': {problem}")
    return resolved

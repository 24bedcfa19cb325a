"""Load a YAML config into a validated `Job`, with errors at file:line:column.

YAML is parsed once into a node tree (which keeps every key's position) and
constructed with the safe loader only. Pydantic validates the data; its error
locations are mapped back to YAML positions and worded as one line with the
key path and, for unknown keys and values, the closest valid choice.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import re
import string
import types
import typing
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from texbake import targets
from texbake.config.base import StrictModel
from texbake.config.compose import assemble, named_stream
from texbake.config.compose import where as node_where
from texbake.config.inputs import files_of, inputs
from texbake.config.maps import MAP_MODELS
from texbake.config.schema import Job, job_model
from texbake.config.textures import Image, NodeBase, TextureNode, walk
from texbake.errors import ConfigError
from texbake.io.formats import MESH_EXTENSIONS, OUTPUT_IMAGE_EXTENSIONS, TEXTURE_CODECS, TEXTURE_EXTENSIONS

Loc = tuple[str | int, ...]

# Placeholders allowed in output paths.
OUTPUT_FIELDS = ("mesh", "type", "width", "height", "config", "frame", "udim", "material")


@dataclass(frozen=True)
class LoadedJob:
    """A validated job and where it came from.

    Attributes
    ----------
    spec : Job
        The typed config.
    path : Path
        The config file.
    base_dir : Path
        Folder that relative input paths are resolved against.
    config_hash : str
        SHA-256 of the canonical JSON of `spec`: equal configs, equal hash.
    """

    spec: Job
    path: Path
    base_dir: Path
    config_hash: str
    marks: _Marks | None = field(default=None, compare=False, repr=False)

    def resolve(self, relative: str) -> Path:
        """An input path from the config, made absolute."""
        return (self.base_dir / relative).resolve()

    def where(self, loc: Loc) -> str:
        """`file:line:column` of the config key at `loc` (the file alone for a job built from a dict)."""
        return _where(self.path, self.marks.node_at(loc)[0] if self.marks else None)


class TextureFile(StrictModel):
    """A file of texture nodes for `texbake texture render`."""

    textures: dict[str, TextureNode]
    """Named texture nodes."""

    render: str
    """The node to render."""


# YAML with positions ----------------------------------------------------------


class _Marks:
    """Positions of YAML nodes by key path."""

    def __init__(self, root: yaml.Node | None) -> None:
        self.root = root

    def node_at(self, loc: Iterable[str | int]) -> tuple[yaml.Node | None, list[str | int]]:
        """The deepest node along `loc`, and the part of `loc` that names real keys.

        Elements of `loc` that are not YAML keys (pydantic's union tags) are skipped.
        """
        node, path = self.root, list[str | int]()
        for part in loc:
            if isinstance(node, yaml.MappingNode):
                child = next((v for k, v in node.value if k.value == str(part)), None)
                if child is None:
                    key = next((k for k, _ in node.value if k.value == str(part)), None)
                    if key is not None:
                        return key, path + [part]
                    continue
                node, path = child, path + [part]
            elif isinstance(node, yaml.SequenceNode) and isinstance(part, int):
                if part >= len(node.value):
                    break
                node, path = node.value[part], path + [part]
        return node, path

    def key_node(self, loc: Loc) -> yaml.Node | None:
        """The node of the key itself (for an unknown key), else its value."""
        parent, _ = self.node_at(loc[:-1])
        if isinstance(parent, yaml.MappingNode):
            for k, _v in parent.value:
                if k.value == str(loc[-1]):
                    return k
        return parent


def _where(file: Path, node: yaml.Node | None) -> str:
    """`file:line:column` of a node, in the file it was written in (a base config's, for a merged key)."""
    return f"{file}" if node is None else node_where(node, file)


def format_path(path: Iterable[str | int]) -> str:
    """`('bake', 'maps', 0, 'type')` -> `bake.maps[0].type`."""
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


# Bounds on what a config may expand to: an alias bomb or a deep nest is refused before any walk.
MAX_CONFIG_BYTES = 16 * 2**20
MAX_NODES = 200_000
MAX_DEPTH = 64


def _check_tree(root: yaml.Node | None, file: Path) -> None:
    """Refuse trees too large (after alias expansion) or too deep, then duplicate keys.

    Sizes are counted once per distinct node (aliases share nodes), so the count itself is linear in
    the file even when the expansion is exponential.
    """
    if root is None:
        return
    size: dict[int, int] = {}
    # Iterative post-order walk over distinct nodes: (node, depth, children done?).
    stack: list[tuple[yaml.Node, int, bool]] = [(root, 1, False)]
    while stack:
        node, depth, done = stack.pop()
        if depth > MAX_DEPTH:
            raise ConfigError(f"{_where(file, node)}: nested more than {MAX_DEPTH} levels deep")
        children = _children(node)
        if done:
            size[id(node)] = 1 + sum(size[id(c)] for c in children)
            if size[id(node)] > MAX_NODES:
                raise ConfigError(
                    f"{_where(file, node)}: expands to more than {MAX_NODES:,} values (aliases repeated too often)"
                )
        elif id(node) not in size:
            stack.append((node, depth, True))
            stack.extend((c, depth + 1, False) for c in children if id(c) not in size)
    _check_duplicate_keys(root, file, set())


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def _check_duplicate_keys(node: yaml.Node, file: Path, seen_nodes: set[int]) -> None:
    """YAML silently keeps the last of two equal keys; we call it an error (each distinct node once).

    A merge key (`<<: *base`) brings keys that the mapping's own keys may override, as YAML intends.
    """
    if id(node) in seen_nodes:
        return
    seen_nodes.add(id(node))
    if isinstance(node, yaml.MappingNode):
        seen: set[str] = set()
        for k, _ in node.value:
            if not isinstance(k, yaml.ScalarNode):
                # A complex key (`? [a, b]`): every key of a texbake config is a name.
                raise ConfigError(
                    f"{_where(file, k)}: a key must be a name, not a {'list' if isinstance(k, yaml.SequenceNode) else 'mapping'}"
                )
            if k.tag != "tag:yaml.org,2002:merge" and k.value in seen:
                raise ConfigError(f"{_where(file, k)}: duplicate key '{k.value}'")
            seen.add(k.value)
    for child in _children(node):
        _check_duplicate_keys(child, file, seen_nodes)


# Model introspection for suggestions ------------------------------------------


def _members(tp: Any) -> list[Any]:
    """The leaf types of a type: Annotated and Union wrappers removed, recursively."""
    origin = typing.get_origin(tp)
    if origin is typing.Annotated:
        return _members(typing.get_args(tp)[0])
    if origin in (typing.Union, types.UnionType):
        return [m for a in typing.get_args(tp) for m in _members(a)]
    return [tp]


def _tags(model: Any) -> tuple[str, ...]:
    """The `type:` values that select a model of a tagged union."""
    if isinstance(model, type) and issubclass(model, BaseModel) and "type" in model.model_fields:
        return typing.get_args(model.model_fields["type"].annotation)
    return ()


def _step(tp: Any, part: str | int) -> Any:
    """The type found at `part` below `tp`, or None if `part` is not a key or index of it."""
    for m in _members(tp):
        origin = typing.get_origin(m)
        if isinstance(m, type) and issubclass(m, BaseModel):
            if isinstance(part, str) and part in m.model_fields:
                return m.model_fields[part].annotation
            if part in _tags(m):
                return m
        elif origin in (list, tuple) and isinstance(part, int):
            args = typing.get_args(m)
            return args[0] if origin is list or args[-1] is Ellipsis else args[min(part, len(args) - 1)]
        elif origin is dict and isinstance(part, str):
            return typing.get_args(m)[1]
    return None


def _model_at(loc: Loc, root: type[BaseModel] = Job) -> type[BaseModel] | None:
    """The schema model that owns the keys at `loc`; pydantic's union labels in `loc` are skipped."""
    tp: Any = root
    for part in loc:
        found = _step(tp, part)
        if found is not None:
            tp = found
    models = [m for m in _members(tp) if isinstance(m, type) and issubclass(m, BaseModel)]
    return models[0] if len(models) == 1 else None


def _suggest(value: object, choices: Iterable[str]) -> str:
    match = difflib.get_close_matches(str(value), list(choices), n=1, cutoff=0.5)
    return f"; did you mean '{match[0]}'?" if match else ""


def _quoted(text: str) -> list[str]:
    """The choices in pydantic's "'a', 'b' or 'c'" (or "1 or 2" for numbers)."""
    return re.findall(r"'([^']*)'", text) or [t for t in re.split(r",\s*|\s+or\s+", text) if t]


def _describe(err: Any, root: type[BaseModel] = Job) -> str:
    """One pydantic error as a short sentence, with a suggestion where one fits."""
    kind, loc, ctx = err["type"], tuple(err["loc"]), err.get("ctx", {})
    if kind == "extra_forbidden":
        model = _model_at(loc[:-1], root)
        fields = list(model.model_fields) if model else []
        hint = _suggest(loc[-1], fields) or (f"; valid keys: {', '.join(fields)}" if fields else "")
        return f"unknown key '{loc[-1]}'{hint}"
    if kind == "literal_error":
        choices = _quoted(ctx.get("expected", ""))
        return f"invalid value {err['input']!r}{_suggest(err['input'], choices)} (valid: {', '.join(choices)})"
    if kind == "union_tag_invalid":
        choices = _quoted(ctx.get("expected_tags", ""))
        return f"unknown type {ctx.get('tag')!r}{_suggest(ctx.get('tag'), choices)} (valid: {', '.join(choices)})"
    if kind == "union_tag_not_found":
        return "missing key 'type'"
    if kind == "missing" and isinstance(loc[-1], int):
        return f"too few values: needs at least {loc[-1] + 1}"  # a fixed-length list (a tuple) is short
    if kind == "missing":
        return f"missing required key '{loc[-1]}'"
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    shown = err.get("input")
    return msg if isinstance(shown, (dict, list)) or kind == "model_type" else f"{msg} (got {shown!r})"


# Checks that need more than the schema ----------------------------------------


def _texture_errors(job: Job, base_dir: Path) -> list[tuple[Loc, str]]:
    """Texture graphs: image files exist, names refer to defined nodes, no cycles."""
    errors: list[tuple[Loc, str]] = []
    graph: dict[str, set[str]] = {}
    for key, tex in job.textures.items():
        graph[key] = set()
        for loc, item in walk(tex):
            where = ("textures", key, *loc)
            if isinstance(item, str):
                if item in job.textures:
                    graph[key].add(item)
                else:
                    errors.append((where, f"no texture named '{item}'{_suggest(item, job.textures)}"))
    # Mesh materials may name textures or hold nodes too.
    for i, mesh in enumerate(getattr(job, "meshes", None) or []):
        for key in ("albedo", "emission"):
            v = getattr(mesh, key)
            items = [((), v)] if isinstance(v, str) else (walk(v) if isinstance(v, NodeBase) else [])
            for loc, item in items:
                where = ("meshes", i, key, *loc)
                if isinstance(item, str) and item not in job.textures:
                    errors.append((where, f"no texture named '{item}'{_suggest(item, job.textures)}"))
    cycle = _find_cycle(graph)
    if cycle:
        errors.append((("textures", cycle[0]), "texture graph has a cycle: " + " -> ".join(cycle)))

    return errors


def _input_errors(node: object, base_dir: Path, loc: Loc = ()) -> list[tuple[Loc, str]]:
    """The files `node` names (its fields declare which: texbake.config.inputs) that cannot be read."""
    errors: list[tuple[Loc, str]] = []
    for item in inputs(node, loc):
        for path in files_of(item, base_dir):
            named = str(path.relative_to(base_dir)) if path.is_relative_to(base_dir) else str(path)
            if missing := _missing(base_dir, named):
                errors.append((item.loc, missing))
    return errors


def _missing(base_dir: Path, relative: str) -> str | None:
    """Why the input file `relative` cannot be read, or None if it is a file."""
    path = base_dir / relative
    if path.is_file():
        return None
    if path.is_dir():
        return f"{relative} is a directory, not a file"
    return f"file not found: {relative}"


def _semantic_errors(job: Job, base_dir: Path) -> list[tuple[Loc, str]]:
    """References, files and output paths: what pydantic cannot know, in the order the config reads."""
    outputs: dict[str, int] = {}  # output path -> the map that writes it
    return [
        *_input_errors(job, base_dir),
        *_mesh_errors(job),
        *_texture_errors(job, base_dir),
        *_map_errors(job, outputs),
        *_pack_errors(job, outputs),
        *_layer_errors(job, outputs),
        *_tile_errors(job),
        *_set_errors(job),
        *_layout_errors(job),
    ]


def _mesh_errors(job: Job) -> list[tuple[Loc, str]]:
    """Mesh formats are known, names are unique, displacements name a texture."""
    errors: list[tuple[Loc, str]] = []
    names: dict[str, int] = {}
    for i, mesh in enumerate(job.meshes):
        if mesh.path is not None and Path(mesh.path).suffix.lower() not in MESH_EXTENSIONS:
            errors.append(
                (
                    ("meshes", i, "path"),
                    f"unsupported mesh format '{Path(mesh.path).suffix}' (valid: {', '.join(MESH_EXTENSIONS)})",
                )
            )
        if mesh.label in names:
            errors.append((("meshes", i, "name"), f"mesh name '{mesh.label}' is used twice"))
        names[mesh.label] = i
        if mesh.displace is not None:
            height = mesh.displace.texture
            if height not in job.textures:
                errors.append(
                    (
                        ("meshes", i, "displace", "texture"),
                        f"no texture named '{height}'{_suggest(height, job.textures)}",
                    )
                )
            if mesh.shadow_only:
                errors.append((("meshes", i, "displace"), "a shadow_only mesh gets no maps to displace into"))

    return errors


def _map_errors(job: Job, outputs: dict[str, int]) -> list[tuple[Loc, str]]:
    """Maps: texture references, sources, output paths and formats, no two maps on one file (`outputs`
    gets every path a map writes)."""
    errors: list[tuple[Loc, str]] = []
    baked_meshes = sum(not mesh.shadow_only for mesh in job.meshes)
    if baked_meshes == 0:
        errors.append((("meshes",), "every mesh is shadow_only: nothing to bake"))
    for i, m in enumerate(job.bake.maps):
        for key, name in m.texture_names().items():
            if name not in job.textures:
                defined = f" (defined: {', '.join(job.textures)})" if job.textures else " (none defined)"
                errors.append(
                    (("bake", "maps", i, key), f"no texture named '{name}'{_suggest(name, job.textures)}{defined}")
                )
        # A transfer map needs a source, its own or every baked mesh's.
        need = m.source_need()
        if need and getattr(m, "source", None) is None:
            lacking = [
                mesh.label
                for mesh in job.meshes
                if not mesh.shadow_only and mesh.source is None and mesh.displace is None
            ]
            if lacking:
                errors.append(
                    (("bake", "maps", i), f"{m.type} needs {need}, on the map or on mesh {', '.join(lacking)}")
                )
        paths = [("output", m.output)]
        for extra in getattr(m, "extra_outputs", ()):
            if getattr(m, extra, None):
                paths.append((extra, getattr(m, extra)))
        vertices = getattr(m, "target", "texture") == "vertices"
        if vertices:
            errors += _vertex_target_problems(m, i)
        for key, path in paths:
            loc = ("bake", "maps", i, key)
            textures: tuple[str, ...] = TEXTURE_EXTENSIONS if key == "output" else OUTPUT_IMAGE_EXTENSIONS
            if vertices and key == "output":
                textures = VERTEX_COLOR_EXTENSIONS
            problem = _output_problem(path, m.pixel_type if key == "output" else None, baked_meshes > 1, textures)
            if problem is None and key == "output":
                problem = _encoding_problem(m, path) or storage_problem(m, path, job.target)
            if problem:
                errors.append((loc, problem))
            elif path in outputs:
                errors.append((loc, f"bake.maps[{outputs[path]}] writes the same file"))
            outputs.setdefault(path, i)
    return errors


def _pack_errors(job: Job, outputs: dict[str, int]) -> list[tuple[Loc, str]]:
    """Packs: the maps and textures they read are there, their files are nobody else's."""
    errors: list[tuple[Loc, str]] = []
    baked_meshes = sum(not mesh.shadow_only for mesh in job.meshes)
    baked_types = {m.type for m in job.bake.maps}
    for i, pack in enumerate(job.bake.pack):
        where: tuple[str, str, int] = ("bake", "pack", i)
        for source in pack.sources():
            ref = source if isinstance(source, str) else getattr(source, "map", None)
            if ref is not None and ref not in baked_types:
                listed = ", ".join(sorted(baked_types)) or "none"
                errors.append(
                    (where, f"no map of type '{ref}' in bake.maps{_suggest(ref, baked_types)} (baked: {listed})")
                )
            texture = getattr(source, "texture", None)
            if texture is not None and texture not in job.textures:
                errors.append((where, f"no texture named '{texture}'{_suggest(texture, job.textures)}"))
        pack_problem = _output_problem(pack.output, pack.pixel_type, baked_meshes > 1, TEXTURE_EXTENSIONS)
        pack_problem = pack_problem or _encoding_problem(pack, pack.output)
        if pack_problem:
            errors.append(((*where, "output"), pack_problem))
        elif pack.output in outputs:
            errors.append(((*where, "output"), f"bake.maps[{outputs[pack.output]}] writes the same file"))
    return errors


def _layer_errors(job: Job, outputs: dict[str, int]) -> list[tuple[Loc, str]]:
    """Multi-layer EXRs: each names a texture map of the job once, under a layer name of its own."""
    errors: list[tuple[Loc, str]] = []
    baked_meshes = sum(not mesh.shadow_only for mesh in job.meshes)
    types = [m.type for m in job.bake.maps]
    for i, layers in enumerate(job.bake.layers):
        where: Loc = ("bake", "layers", i)
        problem = _output_problem(layers.output, "half", baked_meshes > 1, (".exr",))
        if problem is None and layers.output in outputs:
            problem = f"bake.maps[{outputs[layers.output]}] writes the same file"
        if problem:
            errors.append(((*where, "output"), problem))
        names: dict[str, int] = {}
        for j, layer in enumerate(layers.maps):
            at = (*where, "maps", j)
            index = layer_map_index(job, layer.map)
            if index is None:
                listed = ", ".join(f"{k}: {t}" for k, t in enumerate(types)) or "none"
                ref = layer.map
                hint = _suggest(ref, types) if isinstance(ref, str) else ""
                errors.append(((*at, "map"), f"no map {ref!r} in bake.maps{hint} (baked: {listed})"))
                continue
            if getattr(job.bake.maps[index], "target", "texture") == "vertices":
                errors.append(((*at, "map"), f"bake.maps[{index}] has target: vertices: it has no image to layer"))
                continue
            name = layer.name or job.bake.maps[index].layer_name()
            if name in names:
                errors.append(((*at, "name"), f"layer '{name}' is also maps[{names[name]}]'s: give one a `name`"))
            names.setdefault(name, j)
    return errors


def tile_outputs(job: Job) -> list[tuple[Loc, str]]:
    """Every texture output a job writes per UDIM tile when it bakes tiles: maps' (but `target:
    vertices`), packs' and layer sets'."""
    found: list[tuple[Loc, str]] = []
    for i, m in enumerate(job.bake.maps):
        if getattr(m, "target", "texture") == "vertices":
            continue
        found.append((("bake", "maps", i, "output"), m.output))
        for extra in getattr(m, "extra_outputs", ()):
            if getattr(m, extra, None):
                found.append((("bake", "maps", i, extra), getattr(m, extra)))
    found += [(("bake", "pack", i, "output"), p.output) for i, p in enumerate(job.bake.pack)]
    found += [(("bake", "layers", i, "output"), s.output) for i, s in enumerate(job.bake.layers)]
    return found


def bakes_tiles(job: Job) -> bool:
    """True when an output path names a UDIM tile: then every mesh bakes each tile its own UVs hold."""
    from texbake.udim import has_tile_token

    return any(has_tile_token(path) for _, path in tile_outputs(job))


def mesh_formats(job: Job) -> list[str]:
    """The output mesh formats a job writes: `bake.mesh_formats`, less the default GLB of a UDIM job (glTF
    has no tiles)."""
    if bakes_tiles(job) and "mesh_formats" not in job.bake.model_fields_set:
        return [f for f in job.bake.mesh_formats if f != "glb"]
    return list(job.bake.mesh_formats)


def _tile_errors(job: Job) -> list[tuple[Loc, str]]:
    """A UDIM job: every texture output names its tile, the tiles are the meshes' own UVs or `uv.tiles`,
    no GLB or USDZ."""
    from texbake.udim import TOKENS, has_tile_token

    if not bakes_tiles(job):
        if job.uv.tiles > 1 and job.uv.mode in ("unwrap", "box") and tile_outputs(job):
            loc, _ = tile_outputs(job)[0]
            return [(loc, f"uv.tiles is {job.uv.tiles}: the outputs need a UDIM tile in their names ({TOKENS[0]})")]
        return []
    errors: list[tuple[Loc, str]] = []
    first = next(format_path(loc) for loc, path in tile_outputs(job) if has_tile_token(path))
    for loc, path in tile_outputs(job):
        if not has_tile_token(path):
            errors.append((loc, f"{first} names a UDIM tile: this output needs one of {', '.join(TOKENS)} too"))
        elif has_tile_token(str(Path(path).parent)):
            errors.append((loc, f"'{path}': the UDIM tile goes in the file's name, not its folder"))
    if job.uv.mode not in ("existing", "unwrap", "box"):
        errors.append((("uv", "mode"), f"UDIM tiles ({first}) are the meshes' own UVs or an unwrap's (uv.tiles)"))
    elif job.uv.mode != "existing" and job.uv.tiles == 1:
        errors.append((("uv", "tiles"), f"{first} names a UDIM tile: give uv.tiles (how many), or uv.mode: existing"))
    if "glb" in job.bake.mesh_formats and job.bake.mesh_output and "mesh_formats" in job.bake.model_fields_set:
        at = ("bake", "mesh_formats", job.bake.mesh_formats.index("glb"))
        errors.append((at, "glTF has no UDIM tiles: write obj or usd (USD names the tiles with <UDIM>)"))
    if "usdz" in job.bake.mesh_formats and job.bake.mesh_output:
        at = ("bake", "mesh_formats", job.bake.mesh_formats.index("usdz"))
        errors.append((at, "a USDZ package (AR Quick Look) holds no UDIM tiles: write usd or usdc"))
    return errors


def _set_errors(job: Job) -> list[tuple[Loc, str]]:
    """Texture sets per material: an unwrap lays out each material in one square (not over UDIM tiles)."""
    if job.bake.texture_sets == "material" and job.uv.mode in ("unwrap", "box") and job.uv.tiles > 1:
        return [
            (
                ("bake", "texture_sets"),
                f"an unwrap lays out each material's texture set in one square: uv.tiles ({job.uv.tiles})"
                " spreads one atlas over tiles; set texture_sets: atlas, or uv.tiles: 1",
            )
        ]
    return []


def layer_map_index(job: Job, ref: str | int) -> int | None:
    """The index into `bake.maps` a layer names (a type: the first map of it), or None."""
    if isinstance(ref, int):
        return ref if 0 <= ref < len(job.bake.maps) else None
    return next((k for k, m in enumerate(job.bake.maps) if m.type == ref), None)


def _layout_errors(job: Job) -> list[tuple[Loc, str]]:
    """The output mesh's name and the UV padding fit the job."""
    errors: list[tuple[Loc, str]] = []
    baked_meshes = sum(not mesh.shadow_only for mesh in job.meshes)
    if job.bake.mesh_output:
        problem = template_problem(job.bake.mesh_output)
        if problem is None and baked_meshes > 1 and "mesh" not in _placeholders(job.bake.mesh_output):
            problem = "several meshes need '{mesh}' in the mesh output name"
        if problem:
            errors.append((("bake", "mesh_output"), problem))
        errors.extend(_mesh_format_errors(job))
    packs = job.uv.mode in ("unwrap", "box") and "padding" in job.uv.model_fields_set  # a default padding is fitted
    problem = padding_problem(job.uv.padding, min(job.bake.resolution)) if packs else None
    if problem:
        errors.append((("uv", "padding"), problem))
    return errors


def _mesh_format_errors(job: Job) -> list[tuple[Loc, str]]:
    """Output mesh formats whose library is not installed (USD's usd-core is an extra)."""
    from texbake.io.mtlx import MTLX_EXTRA, mtlx_available
    from texbake.io.usd import USD_EXTRA, USD_FORMATS, usd_available

    for i, fmt in enumerate(job.bake.mesh_formats):
        if fmt in USD_FORMATS and not usd_available():
            return [(("bake", "mesh_formats", i), f"{USD_EXTRA}, or remove '{fmt}'")]
        if fmt == "mtlx" and not mtlx_available():
            return [(("bake", "mesh_formats", i), f"{MTLX_EXTRA}, or remove 'mtlx'")]
    return []


def padding_problem(padding: int, resolution: int) -> str | None:
    """Why `padding` texels between charts cannot fit a `resolution`-texel map, or None.

    Packing needs room for charts between the gaps: padding may be at most a quarter of the side.
    """
    if padding * 4 > resolution:
        return (
            f"{padding} texels between charts cannot fit in a {resolution}-texel map"
            f" (at most {resolution // 4} at this resolution)"
        )
    return None


def template_problem(path: str) -> str | None:
    """What is wrong with the placeholders of an output path template, if anything.

    The template is filled with values of the real types, so a format spec that cannot apply
    (`{mesh:d}`, `{width:s}`) is found here, not after baking.
    """
    try:
        fields = _placeholders(path)
    except ValueError as exc:
        return f"bad placeholder in '{path}': {exc}"
    bad = [f for f in fields if f not in OUTPUT_FIELDS]
    if bad:
        return (
            f"unknown placeholder '{{{bad[0]}}}'{_suggest(bad[0], OUTPUT_FIELDS)}"
            f" (valid: {', '.join('{' + f + '}' for f in OUTPUT_FIELDS)})"
        )
    try:
        filled = path.format(
            mesh="mesh", type="albedo", width=1024, height=1024, config="job", frame=1, udim=1001, material="m"
        )
    except (ValueError, KeyError, IndexError, AttributeError) as exc:
        return f"bad placeholder in '{path}': {exc}"
    if not filled.strip() or Path(filled).name in ("", ".", ".."):
        return f"'{path}' names no file"
    return None


# Files a `target: vertices` map writes: the mesh with its vertex colors.
VERTEX_COLOR_EXTENSIONS = (".ply", ".glb")


def _vertex_target_problems(m: Any, i: int) -> list[tuple[Loc, str]]:
    """Keys a `target: vertices` map cannot take (they are about images)."""
    found: list[tuple[Loc, str]] = []
    for key in (*getattr(m, "extra_outputs", ()), "encoding"):
        if getattr(m, key, None):
            found.append((("bake", "maps", i, key), f"{key} is for texture targets; target: vertices writes the mesh"))
    if getattr(m, "denoise", False):
        found.append((("bake", "maps", i, "denoise"), "denoise works on images; target: vertices has none"))
    return found


def _placeholders(path: str) -> list[str]:
    """The placeholder names of a template (`{mesh}_{type}.png` -> mesh, type); raises ValueError when malformed."""
    return [f for _, f, _, _ in string.Formatter().parse(path) if f is not None]


def placeholders(path: str) -> set[str]:
    """The placeholder names of a template; none for a malformed one (template_problem names it)."""
    try:
        return set(_placeholders(path))
    except ValueError:
        return set()


def _output_problem(
    path: str, pixel_type: str | None, several_meshes: bool, extensions: tuple[str, ...] = OUTPUT_IMAGE_EXTENSIONS
) -> str | None:
    """What is wrong with an output path template, if anything."""
    problem = template_problem(path)
    if problem:
        return problem
    ext = Path(path).suffix.lower()
    if ext not in extensions:
        return f"unsupported image format '{ext}' (valid: {', '.join(extensions)})"
    if ext == ".png" and pixel_type in ("half", "float"):
        return f"PNG cannot store {pixel_type} pixels (use uint8 or uint16 in pixel_type)"
    if several_meshes and "mesh" not in _placeholders(path):
        return "several meshes need '{mesh}' in the output path"
    return None


def _encoding_problem(m: Any, path: str) -> str | None:
    """What keeps a map's main output from taking its `encoding:` codec (the file format's codecs, an
    encoder that is not installed)."""
    from texbake.domains import Domain, default_codec
    from texbake.io.ktx2 import BASIS_CODECS, BASIS_EXTRA, basis_available

    codec = m.encoding.codec if m.encoding is not None else None
    ext = Path(path).suffix.lower()
    if ext == ".ktx2":
        domain = m.domain() if hasattr(m, "domain") else Domain.UNIT
        chosen = codec or default_codec(ext, domain, m.channels() if hasattr(m, "channels") else 3)
        if chosen in BASIS_CODECS and not basis_available():
            return f"{BASIS_EXTRA}, or choose a BCn codec (encoding: {{codec: bc7}})"
    if codec is None:
        return None
    codecs = TEXTURE_CODECS.get(ext, ())
    if codec not in codecs:
        takes = f"'{ext}' files take {', '.join(codecs)}" if codecs else f"'{ext}' files take no codec"
        return f"encoding.codec '{codec}' cannot be written to {Path(path).name}: {takes}"
    return None


def storage_problem(m: Any, path: str, target: str) -> str | None:
    """What a map's main output would lose in the file `path` names (texbake.domains.plan), or None."""
    from texbake.domains import GPU_EXTENSIONS, StorageProblem, default_codec, default_pixel_type, file_storage, plan
    from texbake.targets import float_vectors

    ext = Path(path).suffix.lower()
    domain = m.domain()
    if ext in GPU_EXTENSIONS and m.pixel_type is not None:
        return (
            f"pixel_type {m.pixel_type} does not apply to {ext} files: their codec sets what is stored"
            " (remove pixel_type, or write .exr or .tx)"
        )
    codec = m.encoding.codec if m.encoding is not None else None
    if ext in GPU_EXTENSIONS:
        codec = codec or default_codec(ext, domain, m.channels())
    storage = file_storage(path, m.pixel_type or default_pixel_type(path, domain), codec)
    try:
        plan(
            domain,
            storage,
            m.channels(),
            float_vectors=float_vectors(m, target),
            self_describing=m.self_describing(),
        )
    except StorageProblem as exc:
        return f"a {m.type} map ({domain.value} values) cannot be stored in {Path(path).name}: {exc}"
    return None


def _find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle of node names (first name repeated at the end), or None."""
    state: dict[str, int] = {}  # 1 visiting, 2 done
    path: list[str] = []

    def visit(name: str) -> list[str] | None:
        state[name] = 1
        path.append(name)
        for nxt in sorted(graph.get(name, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        path.pop()
        state[name] = 2
        return None

    for name in graph:
        if name not in state and (found := visit(name)):
            return found
    return None


# Entry point ------------------------------------------------------------------


def config_hash(job: Job) -> str:
    """SHA-256 of the job's canonical JSON (key order and comments do not matter).

    Only the keys the config sets count: a texbake whose schema gains keys (with defaults) gives the
    same hash, so the maps' metadata, and their bytes, stay the same.
    """
    text = json.dumps(job.model_dump(mode="json", exclude_unset=True), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def read_config(file: Path) -> str:
    """The text of a config file: a regular file of at most MAX_CONFIG_BYTES, UTF-8."""
    import stat

    try:
        st = file.stat()
    except FileNotFoundError:
        raise ConfigError(f"{file}: config file not found") from None
    except OSError as exc:
        raise ConfigError(f"{file}: cannot read config: {exc.strerror or exc}") from None
    if stat.S_ISDIR(st.st_mode):
        raise ConfigError(f"{file}: is a directory, not a config file")
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(f"{file}: not a regular file (a device or a pipe); give a YAML file")
    if st.st_size > MAX_CONFIG_BYTES:
        raise ConfigError(
            f"{file}: {st.st_size / 2**20:.0f} MiB is too large for a config (at most {MAX_CONFIG_BYTES >> 20} MiB)"
        )
    try:
        return file.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{file}: not UTF-8 text (byte {exc.start}); a config is a YAML file") from None
    except OSError as exc:
        raise ConfigError(f"{file}: cannot read config: {exc.strerror or exc}") from None


def _parse(file: Path) -> tuple[Any, _Marks]:
    """Read and safe-load a YAML file, keeping node positions."""
    return parse_text(read_config(file), file)


def parse_text(text: str, file: Path) -> tuple[Any, _Marks]:
    """Safe-load config text (named `file` in messages) within the config bounds, keeping node positions;
    with the files its `extends:` / `include:` name merged in and its `vars:` substituted
    (texbake.config.compose)."""
    try:
        root = assemble(_compose(text, file), file, _compose, read_config)
        _check_tree(root, file)  # the merged tree, within the same bounds
        data = yaml.SafeLoader("").construct_document(root) if root is not None else None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        name = mark.name if mark and mark.name and not mark.name.startswith("<") else file
        place = f"{name}:{mark.line + 1}:{mark.column + 1}" if mark else str(file)
        raise ConfigError(f"{place}: YAML syntax error: {exc.problem or exc}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{file}: YAML error: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{file}: nested more than {MAX_DEPTH} levels deep") from None
    return data, _Marks(root)


def _compose(text: str, file: Path) -> yaml.Node | None:
    """The node tree of one file's text, checked against the config bounds (size, depth, duplicate keys)."""
    if len(text.encode("utf-8")) > MAX_CONFIG_BYTES:
        raise ConfigError(f"{file}: too large for a config (at most {MAX_CONFIG_BYTES >> 20} MiB)")
    loader = yaml.SafeLoader(named_stream(text, file))
    try:
        root = loader.get_single_node()
    finally:
        loader.dispose()
    _check_tree(root, file)
    return root


def _validate(model: type[BaseModel], data: Any, file: Path, marks: _Marks) -> Any:
    """model.model_validate(data); every error (MAX_REPORTED at most) worded at file:line:column."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        # A misspelled key also makes its real name "missing": report the typo first.
        priority = {"extra_forbidden": 0, "union_tag_invalid": 1, "literal_error": 1}
        errs = sorted(exc.errors(include_url=False), key=lambda e: priority.get(e["type"], 2))
        lines = list(dict.fromkeys(_worded(err, model, file, marks) for err in errs))
        raise ConfigError(lines[0], lines, len(lines)) from None


def _worded(err: Any, model: type[BaseModel], file: Path, marks: _Marks) -> str:
    """One pydantic error as `file:line:column: key: message`."""
    loc = tuple(err["loc"])
    if err["type"] == "union_tag_invalid":
        loc += ("type",)  # the subject is the `type:` value
    if err["type"] == "missing" and isinstance(loc[-1], int):
        node, shown = marks.node_at(loc[:-1])  # the short list itself
    elif err["type"] in ("extra_forbidden", "missing"):
        # The key itself is the subject: point at it (or at its parent mapping).
        node = marks.key_node(loc)
        shown = marks.node_at(loc[:-1])[1] + [loc[-1]]
    else:
        node, shown = marks.node_at(loc)
    return f"{_where(file, node)}: {format_path(shown)}: {_describe(err, model)}"


def _raise_first(file: Path, marks: _Marks, problems: list[tuple[Loc, str]]) -> None:
    """A ConfigError holding every problem (the first MAX_REPORTED), each at its file:line:column."""
    if problems:
        lines = [f"{_where(file, marks.node_at(loc)[0])}: {format_path(loc)}: {msg}" for loc, msg in problems]
        raise ConfigError(lines[0], lines, len(lines))


_KEY = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")


def _set_key(data: Any, dotted: str, value: Any) -> None:
    """Set `dotted` (`bake.resolution`, `meshes[0].path`) in nested dicts and lists to `value`.

    Mappings along the way are made if missing; list items must exist. Raises ConfigError naming `--set`.
    """
    where = f"--set {dotted}"
    parts: list[str | int] = []
    for piece in dotted.split("."):
        m = _KEY.fullmatch(piece)
        if not m:
            raise ConfigError(f"{where}: '{piece}' is not a key (write keys as a.b[0].c)")
        parts.append(m.group(1))
        parts += [int(i) for i in re.findall(r"\d+", m.group(2))]
    node = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                size = len(node) if isinstance(node, list) else 0
                raise ConfigError(f"{where}: no item {part} (the list has {size})")
            if last:
                node[part] = value
            else:
                node = node[part]
        elif not isinstance(node, dict):
            raise ConfigError(f"{where}: '{part}' is under a value that is not a mapping")
        elif last:
            node[part] = value
        else:
            node = node.setdefault(part, {})


def parse_override(text: str) -> tuple[str, Any]:
    """`KEY=VALUE` of `--set` as (key, value), the value read as YAML (`4096`, `[1, 2]`, `true`, `name`)."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"--set '{text}': write KEY=VALUE (bake.resolution=4096, meshes[0].path=crate_v2.obj)")
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError as exc:
        raise ConfigError(f"--set '{text}': the value is not YAML: {str(exc).splitlines()[0]}") from None
    return key.strip(), value


ONLY_STEPS = ("pack", "envmaps", "probes", "impostors", "mesh")
"""Steps `--only` names besides map types."""


def _only(data: dict, only: Iterable[str], file: Path) -> None:
    """Keep the maps whose type is in `only` (and the steps it names: pack, envmaps, probes, impostors, mesh)."""

    job_model()  # the map types registered
    types_ = list(MAP_MODELS)
    wanted = set(only)
    unknown = sorted(wanted - set(types_) - set(ONLY_STEPS))
    if unknown:
        raise ConfigError(
            f"--only {','.join(unknown)}: not a map type or step (map types: {', '.join(types_)};"
            f" steps: {', '.join(ONLY_STEPS)})"
        )
    bake = data.get("bake")
    if not isinstance(bake, dict):
        return
    if isinstance(bake.get("maps"), list):
        bake["maps"] = [m for m in bake["maps"] if not isinstance(m, dict) or m.get("type") in wanted]
    for step in ("pack", "envmaps", "probes", "impostors"):
        if step not in wanted:
            bake.pop(step, None)
    if "mesh" not in wanted:
        bake["mesh_output"] = None  # the output mesh embeds maps a partial re-bake does not make
    if not any(bake.get(k) for k in ("maps", "pack", "envmaps", "probes", "impostors")):
        raise ConfigError(f"{file}: --only {','.join(sorted(wanted))}: the config bakes none of these")


def load_job(
    path: str | Path, overrides: Iterable[tuple[str, Any]] = (), only: Iterable[str] | None = None
) -> LoadedJob:
    """Read, parse and validate a config file.

    Parameters
    ----------
    overrides : (key, value) pairs
        `--set` values, applied before validation (`parse_override`).
    only : map types and steps
        `--only`: bake these maps (and steps) of the config and nothing else.

    Raises
    ------
    ConfigError
        With `file:line:column: key.path: message` for the first problem found.
    """
    file = Path(path)
    data, marks = _parse(file)
    if not isinstance(data, dict):
        raise ConfigError(f"{file}: a config must be a mapping of keys (version, meshes, bake, ...)")
    return _load(data, file, marks, overrides, only)


def load_job_data(
    data: dict,
    path: str | Path = "<dict>",
    base_dir: str | Path | None = None,
    overrides: Iterable[tuple[str, Any]] = (),
    only: Iterable[str] | None = None,
) -> LoadedJob:
    """A job from a mapping (the Python API), through exactly the checks a file goes through.

    `path` names it in messages and in `{config}`; relative inputs resolve against `base_dir` (default:
    the current folder). The config's bounds (depth, size, finite numbers) are checked on its YAML dump.
    """
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: a config must be a mapping of keys (version, meshes, bake, ...)")
    file = Path(base_dir or Path.cwd()) / Path(path).name
    try:
        text = yaml.safe_dump(data, sort_keys=False)
    except (yaml.YAMLError, RecursionError) as exc:
        raise ConfigError(f"{path}: not representable as YAML: {str(exc).splitlines()[0]}") from None
    # Read back as a file is (a fresh copy, within the bounds); positions in the dump mean nothing to the caller.
    parsed, _ = parse_text(text, file)
    return _load(parsed or {}, file, _Marks(None), overrides, only)


def _load(
    data: dict, file: Path, marks: _Marks, overrides: Iterable[tuple[str, Any]], only: Iterable[str] | None
) -> LoadedJob:
    """Validate parsed config data (after `--set` and `--only`) into a LoadedJob."""
    for key, value in overrides:
        _set_key(data, key, value)
    if only is not None:
        _only(data, only, file)
    job = _validate(job_model(), data, file, marks)
    base_dir = file.resolve().parent
    _raise_first(file, marks, _semantic_errors(job, base_dir))
    digest = config_hash(job)
    fitted = min(job.uv.padding, min(job.bake.resolution) // 4)
    if fitted != job.uv.padding:
        # The default padding shrinks to fit small maps (a padding the config sets is checked above).
        job = job.model_copy(update={"uv": job.uv.model_copy(update={"padding": fitted})})
    if job.bake.frame is not None and any(getattr(light, "animate", None) for light in job.lights):
        # Animated lights at the job's frame: the job then holds the values it bakes with.
        job = job.model_copy(update={"lights": [light.at(job.bake.frame) for light in job.lights]})
    if job.color.config is not None:
        # The OCIO config is read relative to the config file, like every other input.
        job = job.model_copy(
            update={"color": job.color.model_copy(update={"config": str(base_dir / job.color.config)})}
        )
    # Lat-long orientations left open (environment inputs, outputs, sky lights, environment nodes) are
    # the engine target's: an HDRI lights the bake as that engine shows it.
    job = _filled(job, "latlong", targets.value("latlong", job.target))
    return LoadedJob(spec=job, path=file, base_dir=base_dir, config_hash=digest, marks=marks)


def _filled(node: Any, key: str, value: object) -> Any:
    """`node` with every model field `key` that is None set to `value`, at any depth (unchanged parts shared)."""
    if isinstance(node, BaseModel):
        updates = {}
        for name in type(node).model_fields:
            item = getattr(node, name)
            if name == key and item is None:
                updates[name] = value
            elif (new := _filled(item, key, value)) is not item:
                updates[name] = new
        return node.model_copy(update=updates) if updates else node
    if isinstance(node, (list, tuple)):
        items = [_filled(item, key, value) for item in node]
        return type(node)(items) if any(a is not b for a, b in zip(items, node)) else node
    if isinstance(node, dict):
        entries = {k: _filled(v, key, value) for k, v in node.items()}
        return entries if any(entries[k] is not node[k] for k in node) else node
    return node


@dataclass(frozen=True)
class LoadedTexture:
    """A texture file for `texbake texture render`: the node to render and its named neighbours."""

    node: Any
    named: dict[str, Any]
    path: Path
    base_dir: Path

    def image_paths(self) -> list[Path]:
        """Every image file the texture reads."""
        return [
            self.base_dir / item.path
            for node in self.named.values()
            for _, item in walk(node)
            if isinstance(item, Image)
        ]


def load_texture_file(path: str | Path) -> LoadedTexture:
    """A YAML file holding one texture node (with `type:`), or `textures:` plus `render: NAME`."""
    file = Path(path)
    data, marks = _parse(file)
    if not isinstance(data, dict):
        raise ConfigError(f"{file}: a texture file must be a mapping (a node with 'type', or 'textures' and 'render')")
    if "type" in data:
        data = {"textures": {"texture": data}, "render": "texture"}
    spec = _validate(TextureFile, data, file, marks)
    base_dir = file.resolve().parent
    if spec.render not in spec.textures:
        _raise_first(
            file, marks, [(("render",), f"no texture named '{spec.render}'{_suggest(spec.render, spec.textures)}")]
        )
    shell = Job.model_construct(textures=spec.textures, meshes=[], bake=None)
    _raise_first(file, marks, _input_errors(spec.textures, base_dir, ("textures",)) + _texture_errors(shell, base_dir))
    return LoadedTexture(node=spec.textures[spec.render], named=dict(spec.textures), path=file, base_dir=base_dir)

"""Which files a config node reads, declared on the field that names them: one walker answers for
`validate`, the plan and the cache.

A field whose value names an input file is typed with an alias below (a `str` annotated with `Reads`);
`inputs(node)` yields every such value in a node and in the nodes, lists and dicts nested in it, and
`files_of` turns one into the files on disk (a cube's `{face}` names six). A new file-reading key
typed so is checked, planned and hashed with no other change.

Imports nothing heavy: the config schema uses the aliases.
"""

from __future__ import annotations

import functools
import typing
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel

Kind = Literal["mesh", "image", "envmap", "ocio"]
Loc = tuple[str | int, ...]


FACE_NAMES = ("px", "nx", "py", "ny", "pz", "nz")
"""What `{face}` becomes in a cube map's six file names, +X -X +Y -Y +Z -Z."""
PARABOLOID_NAMES = ("front", "back")


@dataclass(frozen=True)
class Reads:
    """Marks a `str` field whose value is a file the job reads, of `kind`."""

    kind: Kind


MeshPath = Annotated[str, Reads("mesh")]
ImagePath = Annotated[str, Reads("image")]
EnvPath = Annotated[str, Reads("envmap")]
"""An environment map: one file, or `{face}` for a cube's six (or a dual paraboloid's two)."""
OcioPath = Annotated[str, Reads("ocio")]


@dataclass(frozen=True)
class Input:
    """One file-naming value of a config.

    Attributes
    ----------
    loc : the config key path to the value, as error messages name it
    path : the value as written (relative to the config file)
    kind : what the file is
    node : the model holding the field (an environment map's `projection` is beside its path)
    """

    loc: Loc
    path: str
    kind: Kind
    node: BaseModel


def inputs(node: object, loc: Loc = ()) -> Iterator[Input]:
    """Every file-naming value in `node` and below it, in field order."""
    if isinstance(node, BaseModel):
        marks = _marks(type(node))
        for name in type(node).model_fields:
            value = getattr(node, name)
            if value is None:
                continue
            if name in marks and isinstance(value, str):
                yield Input((*loc, name), value, marks[name], node)
            else:
                yield from inputs(value, (*loc, name))
    elif isinstance(node, (list, tuple)):
        for i, item in enumerate(node):
            yield from inputs(item, (*loc, i))
    elif isinstance(node, Mapping):
        for key, item in node.items():
            yield from inputs(item, (*loc, key))


def reached(node: object, textures: Mapping[str, BaseModel], loc: Loc = ()) -> list[Input]:
    """Inputs of `node` and of every texture it names (a string equal to a key of `textures`, found in
    any field that is not a file name), followed through the textures' own names."""
    found: list[Input] = []
    seen: set[str] = set()
    todo: list[tuple[object, Loc]] = [(node, loc)]
    while todo:
        item, where = todo.pop(0)
        found.extend(inputs(item, where))
        for name in _names(item, textures):
            if name not in seen:
                seen.add(name)
                todo.append((textures[name], ("textures", name)))
    return found


def files_of(item: Input, base_dir: Path) -> list[Path]:
    """The files on disk `item` names, under `base_dir` (an environment map's `{face}` expanded by its
    projection, as texbake.envmap reads it)."""
    path = str(base_dir / item.path)
    if item.kind == "envmap":
        return [Path(p) for p in source_files(path, getattr(item.node, "projection", None))]
    return [Path(path)]


def source_files(path: str, projection: str | None = None) -> list[str]:
    """The files an environment map's name stands for: `{face}` expanded (px .. nz, or front back for a
    dual paraboloid), else the path itself."""
    if "{face}" not in path:
        return [path]
    names = PARABOLOID_NAMES if projection == "dualparaboloid" else FACE_NAMES
    return [path.replace("{face}", n) for n in names]


def _names(node: object, textures: Mapping[str, BaseModel]) -> Iterator[str]:
    """Texture names in `node`: string values (outside file-name fields) that are keys of `textures`."""
    if isinstance(node, str):
        if node in textures:
            yield node
    elif isinstance(node, BaseModel):
        skip = _marks(type(node)).keys() | _enums(type(node))
        for name in type(node).model_fields:
            if name not in skip:
                yield from _names(getattr(node, name), textures)
    elif isinstance(node, (list, tuple)):
        for item in node:
            yield from _names(item, textures)
    elif isinstance(node, Mapping):
        for item in node.values():
            yield from _names(item, textures)


@functools.cache
def _marks(cls: type[BaseModel]) -> dict[str, Kind]:
    """{field: kind} of the fields of `cls` typed with a Reads alias (also inside `X | None`)."""
    found: dict[str, Kind] = {}
    for name, field in cls.model_fields.items():
        mark = next((m for m in field.metadata if isinstance(m, Reads)), None) or _mark_in(field.annotation)
        if mark is not None:
            found[name] = mark.kind
    return found


@functools.cache
def _enums(cls: type[BaseModel]) -> frozenset[str]:
    """Fields of `cls` whose values are from a fixed list (`Literal`): never a texture's name."""
    return frozenset(
        name
        for name, field in cls.model_fields.items()
        if typing.get_origin(field.annotation) is Literal
        or all(typing.get_origin(a) is Literal or a is type(None) for a in typing.get_args(field.annotation) or [0])
    )


def _mark_in(tp: object) -> Reads | None:
    if typing.get_origin(tp) is Annotated:
        base, *extras = typing.get_args(tp)
        return next((m for m in extras if isinstance(m, Reads)), None) or _mark_in(base)
    for arg in typing.get_args(tp):
        if (mark := _mark_in(arg)) is not None:
            return mark
    return None

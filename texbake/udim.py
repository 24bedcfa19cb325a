"""UDIM tiles: a layout whose UVs span several unit squares bakes one image per square that holds faces.

Tile numbers are Mari's: 1001 + u + 10 v for the square [u, u + 1) x [v, v + 1), u in 0..9 (v up, as UVs).
Output paths name a tile with `<UDIM>` (Mari, OIIO, USD), `%(UDIM)d` (Houdini), `{udim}` (texbake's
placeholder) or `<UVTILE>` (`u1_v1`, Mudbox and Katana: one-based u and v).
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

TOKENS = ("<UDIM>", "%(UDIM)d", "{udim}", "<UVTILE>")
"""What marks a tile's number in an output path."""

FIRST = 1001
"""The tile of the unit square [0, 1)^2."""


def has_tile_token(template: str) -> bool:
    """True when an output path names a tile."""
    return any(token in template for token in TOKENS)


def tile_number(u: int, v: int) -> int:
    """Mari's number of the square [u, u + 1) x [v, v + 1)."""
    return FIRST + u + 10 * v


def tile_offset(tile: int) -> tuple[int, int]:
    """(u, v) of the bottom-left corner of `tile`."""
    index = tile - FIRST
    return index % 10, index // 10


def fill_tile(template: str, tile: int) -> str:
    """`template` with every tile token but `{udim}` (a format placeholder, filled with the others)
    replaced by `tile`'s name: its number, or `u1_v1` for `<UVTILE>`."""
    u, v = tile_offset(tile)
    number, uvtile = str(tile), f"u{u + 1}_v{v + 1}"
    return template.replace("<UDIM>", number).replace("%(UDIM)d", number).replace("<UVTILE>", uvtile)


def face_tiles(uv: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F,) the tile of each face: the square holding its UV centroid.

    Parameters
    ----------
    uv : (V, 2) float
    faces : (F, 3) int
    """
    center = uv[faces].mean(axis=1)
    cell = np.floor(center).astype(np.int64)
    return FIRST + cell[:, 0] + 10 * cell[:, 1]


def tiles_of(uv: np.ndarray, faces: np.ndarray) -> tuple[int, ...]:
    """The tiles that hold faces, ascending."""
    return tuple(int(t) for t in np.unique(face_tiles(uv, faces)))


MAX_V = 100
"""Rows of tiles a layout may use (tiles 1001 to 1999: Mari's range)."""


def tile_problem(uv: np.ndarray, faces: np.ndarray) -> str | None:
    """What keeps a layout from being UDIM tiles: face centers outside 0 <= u < 10, 0 <= v < MAX_V."""
    center = uv[faces].mean(axis=1)
    bad = ~((center[:, 0] >= 0) & (center[:, 0] < 10) & (center[:, 1] >= 0) & (center[:, 1] < MAX_V))
    if bad.any():
        return f"{int(bad.sum())} faces lie outside the UDIM range (0 <= u < 10, 0 <= v < {MAX_V}: tiles 1001-1999)"
    return None


def straddling(uv: np.ndarray, faces: np.ndarray) -> int:
    """How many faces have corners in more than one tile (beyond a millionth of a tile)."""
    corners = uv[faces]
    low = np.floor(corners.mean(axis=1, keepdims=True))
    outside = (corners < low - 1e-6) | (corners > low + 1 + 1e-6)
    return int(outside.any(axis=(1, 2)).sum())


def shifted(layout: Any, tile: int) -> Any:
    """`layout` (a texbake.uv.layout.UVLayout) with tile `tile`'s square moved onto [0, 1]^2: what its image rasterizes (the other tiles'
    faces then lie outside the square)."""
    u, v = tile_offset(tile)
    return replace(layout, uv=layout.uv - np.array([u, v], dtype=layout.uv.dtype))


def udim_name(name: str, tile: int) -> str:
    """A tile's file name as its set's: `<UDIM>` in place of its number, `<UVTILE>` of its `u1_v1`."""
    u, v = tile_offset(tile)
    for mark, token in ((str(tile), "<UDIM>"), (f"u{u + 1}_v{v + 1}", "<UVTILE>")):
        if mark in name:
            head, _, tail = name.rpartition(mark)
            return f"{head}{token}{tail}"
    return name


def tile_files(pattern: str) -> list[tuple[int, Path]]:
    """The files of a tile set on disk, by tile: `pattern` names the tile with one token (`<UDIM>`,
    `%(UDIM)d` or `{udim}`: four digits; `<UVTILE>`: `u1_v1`) in its file name."""
    path = Path(pattern)
    name = re.escape(path.name)
    for token in ("<UDIM>", "%(UDIM)d", "{udim}"):
        name = name.replace(re.escape(token), r"(?P<udim>\d{4})")
    name = name.replace(re.escape("<UVTILE>"), r"u(?P<u>\d+)_v(?P<v>\d+)")
    found: list[tuple[int, Path]] = []
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        return found
    for candidate in sorted(folder.iterdir()):
        match = re.fullmatch(name, candidate.name)
        if match is None or not candidate.is_file():
            continue
        if match.groupdict().get("udim") is not None:
            tile = int(match["udim"])
        else:
            tile = tile_number(int(match["u"]) - 1, int(match["v"]) - 1)
        if tile >= FIRST:
            found.append((tile, candidate))
    return sorted(found)

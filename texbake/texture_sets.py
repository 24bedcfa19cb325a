"""Texture sets: a mesh with several materials bakes one set of maps per material, each material's faces
in their own UV space (Substance Painter's texture sets); `{material}` names the set in output paths.

`bake.texture_sets`:

- `auto`: a set per material where the materials' faces have their own UV space: the mesh's own UVs
  (`uv.mode: existing`), with materials that overlap one another in UV; else one atlas.
- `material`: a set per material always (an unwrap lays out each material's faces on their own).
- `atlas`: one set for every material (one layout, the maps shared).

A Piece is what one image of each map holds: a texture set's faces in one UDIM tile. A job without sets
or tiles bakes one piece, the whole mesh.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Piece:
    """One image of each of a mesh's maps: a texture set's faces in one UDIM tile."""

    material: str | None = None
    """The texture set's material; None: the mesh's one set (every face)."""
    tile: int | None = None
    """The UDIM tile; None: the job bakes no tiles."""

    def suffix(self) -> str:
        """What tells this piece's outputs apart in a planned key: `@MATERIAL`, `@TILE`, both, or nothing."""
        return "".join(f"@{part}" for part in self.parts())

    def parts(self) -> tuple[str | int, ...]:
        """The material and the tile it has (what a cache key adds)."""
        return tuple(part for part in (self.material, self.tile) if part is not None)


WHOLE = Piece()
"""The piece of a job without texture sets or tiles: every face."""


def file_name(material: str) -> str:
    """A material's name as output paths hold it: characters other than letters, digits, `.`, `-` and `_`
    become `_` (a name with `/` or `:` stays one file name)."""
    name = re.sub(r"[^A-Za-z0-9._-]", "_", material).strip(".")
    return name or "_"


SHARED = 0.25
"""Two materials have their own UV spaces when their faces share more than this fraction of the cells
the smaller one covers (a shared atlas shares cells only along chart borders)."""


def own_uv_spaces(uv: np.ndarray, faces: np.ndarray, face_set: np.ndarray, cells: int = 64) -> bool:
    """True when some two materials' faces lie over one another in UV (texture sets), False when they share
    one atlas side by side.

    Each face marks the cell of a `cells` x `cells` grid per UV tile that holds its UV centroid.

    Parameters
    ----------
    uv : (V, 2) float
    faces : (F, 3) int
    face_set : (F,) int
        The material of each face.
    """
    center = uv[faces].mean(axis=1)
    cell = np.floor(center * cells).astype(np.int64)
    cell_id = (cell[:, 0] - cell[:, 0].min()) * (int(cell[:, 1].max() - cell[:, 1].min()) + 1) + (
        cell[:, 1] - cell[:, 1].min()
    )
    occupied = [np.unique(cell_id[face_set == k]) for k in np.unique(face_set)]
    for a in range(len(occupied)):
        for b in range(a + 1, len(occupied)):
            shared = np.intersect1d(occupied[a], occupied[b], assume_unique=True).size
            if shared > SHARED * min(occupied[a].size, occupied[b].size):
                return True
    return False


OUTSIDE = -1.0
"""Where a restricted layout puts the faces of other sets: a point outside every tile."""


def restricted(layout: Any, faces: np.ndarray) -> Any:
    """`layout` (a texbake.uv.layout.UVLayout) with only `faces` (K,) in its UV space: every other face
    collapsed onto one point outside the unit square, so its image rasterizes the set's faces alone."""
    keep = np.zeros(len(layout.faces), bool)
    keep[faces] = True
    far = len(layout.uv)
    uv = np.vstack([layout.uv, np.full((1, 2), OUTSIDE, dtype=layout.uv.dtype)])
    vertex_map = np.append(layout.vertex_map, layout.vertex_map[0] if far else 0)
    return replace(layout, uv=uv, faces=np.where(keep[:, None], layout.faces, far), vertex_map=vertex_map)

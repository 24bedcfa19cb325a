"""Pieces of mesh files: OBJ triangles back in file order with their object and material names,
glTF nodes merged with their transforms and names.

trimesh splits an OBJ by material and may return the pieces out of order; texbake keeps "face i of
the file is face i" and labels faces, so pairing by name and ID maps by part or material work.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Labels:
    """A named labelling of faces: names (K,) and face (F,) int64 indices into them."""

    names: tuple[str, ...]
    face: np.ndarray


def labels_of(per_face: list[str]) -> Labels:
    names = tuple(dict.fromkeys(per_face))
    index = {n: i for i, n in enumerate(names)}
    return Labels(names, np.fromiter((index[n] for n in per_face), np.int64, len(per_face)))


def obj_in_file_order(path: Path, loaded: Any, pieces: bool) -> tuple[Any, dict[str, Labels] | None]:
    """The OBJ's triangles in file order, with per-triangle object (`o`, else `g`) and material names.

    A polygon of k corners is k - 2 fan triangles, as trimesh splits it. Where trimesh's pieces came back
    in another order they are matched to the file's triangles by their corner positions. Without a match
    (a file trimesh read differently) the mesh stays as loaded, unlabelled. A file trimesh read as one
    piece and that names nothing (`o`, `g`, `usemtl`) is in file order already: it is not scanned.
    """
    data = path.read_bytes()
    if not pieces and re.search(rb"^(o|g|usemtl) ", data, re.MULTILINE) is None:
        return loaded, None
    scan = _scan_obj(data)
    if scan is None:
        return loaded, None
    file_corners, labels = scan
    faces = np.asarray(loaded.faces)
    if len(file_corners) != len(faces):
        return loaded, None
    order = _match_triangles(np.asarray(loaded.vertices, np.float64)[faces], file_corners)
    if order is None:
        return loaded, None
    if not np.array_equal(order, np.arange(len(order))):
        normals = np.asarray(loaded.vertex_normals)
        loaded = loaded.copy(include_cache=True)
        loaded.faces = faces[order]
        loaded.vertex_normals = normals  # (setting faces clears them)
    return loaded, labels or None


def _scan_obj(data: bytes) -> tuple[np.ndarray, dict[str, Labels]] | None:
    """An OBJ's triangles as corner positions (T, 3, 3) in file order, and their object/material labels.

    Vectorized: one pass sorts lines by their keyword; numbers are parsed in bulk.
    """
    lines = data.splitlines()
    kind = np.array([line[:2] for line in lines], dtype="S2")
    is_v, is_f = kind == b"v ", kind == b"f "
    v_at, f_at = np.flatnonzero(is_v), np.flatnonzero(is_f)
    if len(f_at) == 0:
        return None
    try:
        positions = np.array([lines[i].split()[1:4] for i in v_at], dtype=np.float64).reshape(
            -1, 3
        )  # (x y z [w | r g b])
        face_lines = [lines[i][2:] for i in f_at]
        counts = np.fromiter((len(line.split()) for line in face_lines), np.int64, len(face_lines))
        corners = np.array(re.sub(rb"/\S*", b"", b" ".join(face_lines)).split(), dtype=np.int64)
    except ValueError:
        return None
    if len(corners) != counts.sum() or (counts < 3).any():
        return None
    # Negative indices count back from the vertices read so far.
    before = np.repeat(np.searchsorted(v_at, f_at), counts)
    corners = np.where(corners > 0, corners - 1, before + corners)
    if (corners < 0).any() or (corners >= len(positions)).any():
        return None
    # Fan triangles (c0, ci, ci+1) of every polygon, as trimesh splits them.
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    per = counts - 2
    line = np.repeat(np.arange(len(counts)), per)
    i = np.arange(per.sum()) - np.repeat(np.cumsum(per) - per, per) + 1
    base = start[line]
    triangles = np.stack([corners[base], corners[base + i], corners[base + i + 1]], axis=1)

    def named(keyword: bytes) -> list[str] | None:
        at = [k for k in np.flatnonzero(kind == keyword[:2]) if lines[k].startswith(keyword)]
        if not at:
            return None
        names = [lines[k][len(keyword) :].strip().decode("utf-8", "replace") or "default" for k in at]
        which = np.searchsorted(at, f_at[line], side="right") - 1
        return [names[w] if w >= 0 else "default" for w in which]

    labels = {}
    part = named(b"o ") or named(b"g ")
    if part is not None:
        labels["part"] = labels_of(part)
    material = named(b"usemtl ")
    if material is not None:
        labels["material"] = labels_of(material)
    return positions[triangles], labels


def _match_triangles(loaded: np.ndarray, file: np.ndarray) -> np.ndarray | None:
    """Index into `loaded` (T, 3, 3) of each triangle of `file` (T, 3, 3), matched by corner positions
    in any order; None if the two sets differ."""

    def keys(tri: np.ndarray) -> np.ndarray:
        # Each triangle's corners in lexicographic order, as 9 numbers.
        rows = tri.reshape(-1, 3)
        place = np.empty(len(rows), np.int64)
        place[np.lexsort(rows.T[::-1])] = np.arange(len(rows))
        within = np.argsort(place.reshape(-1, 3), axis=1)
        return np.take_along_axis(tri, within[:, :, None], axis=1).reshape(len(tri), 9)

    a, b = keys(loaded), keys(file)
    if np.array_equal(a, b):
        return np.arange(len(a))
    oa, ob = np.lexsort(a.T[::-1]), np.lexsort(b.T[::-1])
    if not np.array_equal(a[oa], b[ob]):
        return None
    order = np.empty(len(a), np.int64)
    order[ob] = oa
    return order


def merge_scene(scene: Any, gltf: bool) -> tuple[Any, dict[str, Labels] | None, np.ndarray | None]:
    """A scene's meshes merged in node order with their transforms, normals kept; for glTF, with node and
    material names per face; and the parts' own UVs, stacked (V, 2), where every part has some.

    trimesh's merge packs the images of different materials into one and moves the UVs into it: the merged
    mesh's UVs then read that image, the stacked ones are the file's (texture sets, UDIM tiles).
    """
    import trimesh

    parts, names, materials = [], [], []
    for node in scene.graph.nodes_geometry:
        transform, geometry = scene.graph[node]
        g = scene.geometry[geometry]
        if not isinstance(g, trimesh.Trimesh) or len(g.faces) == 0:
            continue
        if not np.allclose(transform, np.eye(4)):
            g = g.copy(include_cache=True)  # (without the cache, the file's normals would be lost)
            g.apply_transform(transform)
        parts.append(g)
        names += [str(node)] * len(g.faces)
        material = getattr(getattr(g.visual, "material", None), "name", None) or "default"
        materials += [str(material)] * len(g.faces)
    if not parts:
        return scene, None, None
    uvs = [getattr(g.visual, "uv", None) for g in parts]
    own = None
    if all(uv is not None and len(uv) == len(g.vertices) for uv, g in zip(uvs, parts)):
        own = np.vstack([np.asarray(uv, np.float64) for uv in uvs])
    merged = parts[0] if len(parts) == 1 else trimesh.util.concatenate(parts)
    if not gltf or len(parts) == 1:
        return merged, None, own
    return merged, {"part": labels_of(names), "material": labels_of(materials)}, own

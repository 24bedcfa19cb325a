"""Meshes through trimesh: loading, primitives, facts, and export.

Meshes are loaded without processing, so face i of the file (after quads are
split into two triangles) stays face i everywhere in texbake, and vertices
are split wherever UVs or normals are (one UV per vertex).
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from texbake.errors import InputError, JobError
from texbake.io.formats import MESH_EXTENSIONS
from texbake.io.mesh_parts import Labels, merge_scene, obj_in_file_order


def place(mesh: Mesh, world_from_object: np.ndarray | None) -> Mesh:
    """The mesh moved into the world by an affine (4, 4) matrix; normals by its inverse transpose."""
    if world_from_object is None or np.array_equal(world_from_object, np.eye(4)):
        return mesh
    m = np.asarray(world_from_object, np.float64)
    if np.linalg.det(m[:3, :3]) < 0:
        raise InputError(
            f"{mesh.source or mesh.name}: transform mirrors the mesh (negative determinant); not supported"
        )
    normals = mesh.normals @ np.linalg.inv(m[:3, :3])  # n' = M^-T n, as rows
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    return replace(
        mesh,
        positions=mesh.positions @ m[:3, :3].T + m[:3, 3],
        normals=normals,
        world_from_object=m,
        file_space=(mesh.positions, mesh.normals),
    )


def to_object(
    mesh: Mesh, points: np.ndarray | None = None, normals: np.ndarray | None = None
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """World-space (N, 3) points and unit normals of a placed mesh, back in its file's coordinates."""
    m = mesh.world_from_object
    if m is None:
        return points, normals
    if points is not None:
        points = (np.asarray(points, np.float64) - m[:3, 3]) @ np.linalg.inv(m[:3, :3]).T
    if normals is not None:
        normals = np.asarray(normals, np.float64) @ m[:3, :3]  # n = M^T n', as rows
        normals = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    return points, normals


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh as texbake sees it.

    Attributes
    ----------
    name : str
    positions : (V, 3) float64
    faces : (F, 3) int64
        Vertex indices, counter-clockwise seen from the front.
    normals : (V, 3) float64
        Unit vertex normals: the file's, exactly; else area-weighted face normals, smoothed across UV seams.
    uv : (V, 2) float64 or None
        The mesh's own UVs (v up, OBJ convention), if it has any.
    source : Path or None
        The file it came from.
    """

    name: str
    positions: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    uv: np.ndarray | None = None
    source: Path | None = None
    texture: np.ndarray | None = None
    """(H, W, C) float32 base-color image the file's material references (as stored: sRGB-encoded), if any."""
    texture_uv: np.ndarray | None = None
    """(V, 2) the UVs `texture` is read at, where they are not `uv`: trimesh packs the images of a file's
    several materials into one `texture`, with UVs moved into it."""
    colors: np.ndarray | None = None
    """(V, 4) float32 vertex colors in [0, 1] (as stored: sRGB-encoded), if the file has them."""
    groups: dict[str, Labels] | None = None
    """Named face labellings from the file: "part" (OBJ objects or groups, glTF nodes), "material"."""
    world_from_object: np.ndarray | None = None
    """(4, 4) placement applied to `positions` and `normals` (they are world space); None: identity."""
    file_space: tuple[np.ndarray, np.ndarray] | None = None
    """(positions, normals) as the file has them, kept when the mesh is placed (exact, no round trip)."""

    @property
    def file_positions(self) -> np.ndarray:
        """(V, 3) positions in the file's coordinates (object space)."""
        return self.positions if self.file_space is None else self.file_space[0]

    @property
    def file_normals(self) -> np.ndarray:
        """(V, 3) unit normals in the file's coordinates."""
        return self.normals if self.file_space is None else self.file_space[1]

    def labels(self, kind: str) -> Labels:
        """The file's `kind` labelling ("part" or "material"); one label, the mesh's name, where it has none."""
        if self.groups and kind in self.groups:
            return self.groups[kind]
        return Labels((self.name,), np.zeros(len(self.faces), np.int64))

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) float64: min and max corner."""
        return np.stack([self.positions.min(axis=0), self.positions.max(axis=0)])


def _quads_in_file_order(faces: np.ndarray) -> np.ndarray:
    """Undo trimesh's stacking of all-quad meshes, so quad k gives triangles 2k and 2k + 1.

    trimesh splits a mesh of only quads (q0 q1 q2 q3) into all first halves
    (q0 q1 q2) followed by all second halves (q2 q3 q0); mixed meshes it keeps
    in order. The stacked pattern is recognised by every pair sharing q0 and q2.
    """
    half = len(faces) // 2
    if len(faces) < 2 or len(faces) % 2:
        return faces
    first, second = faces[:half], faces[half:]
    if not (np.array_equal(first[:, 0], second[:, 2]) and np.array_equal(first[:, 2], second[:, 0])):
        return faces
    return np.stack([first, second], axis=1).reshape(-1, 3)


# Largest vertex coordinate accepted: beyond it, extents and ray offsets lose all precision.
MAX_COORDINATE = 1e12
# Copies of a vertex (split at UV seams) whose normals differ by less than this are smoothed together.
SEAM_SMOOTHING_ANGLE = 60.0
# Copies whose normals differ by no more than this per component already agree.
_SAME_NORMAL = 1e-6


def _position_keys(positions: np.ndarray) -> np.ndarray:
    """(V, 3) int64: positions on a grid of 1e-7 of the mesh's size (equal keys: one position)."""
    scale = float(np.ptp(positions, axis=0).max()) or 1.0
    return np.round(positions / (scale * 1e-7)).astype(np.int64)


def same_position(positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices at one position (within 1e-7 of the mesh's size): the first vertex of each group (W,)
    and every vertex's group (V,)."""
    _, first, group = np.unique(_position_keys(positions), axis=0, return_index=True, return_inverse=True)
    return first, group.ravel()


def _all_apart(positions: np.ndarray) -> bool:
    """True if no two vertices share a position (as same_position groups them): distinct hashes of the
    keys prove it with one sort of (V,) integers, 10x faster than grouping the (V, 3) keys."""
    key = _position_keys(positions)
    hashed = np.sort(key[:, 0] * 73856093 ^ key[:, 1] * 19349663 ^ key[:, 2] * 83492791)
    return not bool((hashed[1:] == hashed[:-1]).any())


def _seamless_normals(positions: np.ndarray, faces: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Vertex normals that agree across UV seams.

    Vertices split only because their UVs differ get, from trimesh, normals
    averaged over their own side of the seam; copies of one position whose
    normals are within SEAM_SMOOTHING_ANGLE are given the area-weighted normal
    of all their faces. Copies farther apart (hard edges: a crate's corners)
    keep their own, and so do copies that already agree (authored normals,
    or a mesh texbake wrote): re-smoothing would change what an engine
    decodes its normal maps with.
    """
    if _all_apart(positions):  # a welded mesh (a scan's PLY): no seams to smooth, nothing more to compute
        return normals
    _, group = same_position(positions)
    counts = np.bincount(group)
    shared = np.flatnonzero(counts[group] > 1)
    if len(shared) == 0:  # (hashes that collided)
        return normals
    tri = positions[faces]
    weighted = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # area-weighted face normals
    sums = np.zeros_like(positions)
    for k in range(3):
        np.add.at(sums, faces[:, k], weighted)
    out = normals.copy()
    cos_limit = np.cos(np.radians(SEAM_SMOOTHING_ANGLE))
    order = shared[np.argsort(group[shared], kind="stable")]
    bounds = np.flatnonzero(np.diff(group[order])) + 1
    runs = np.split(order, bounds)
    # Pairs (the usual seam) at once; larger groups one by one.
    pairs = np.array([r for r in runs if len(r) == 2], dtype=np.int64).reshape(-1, 2)
    if len(pairs):
        a, b = pairs[:, 0], pairs[:, 1]
        close = ((normals[a] * normals[b]).sum(axis=1) >= cos_limit)[:, None]
        same = (np.abs(normals[a] - normals[b]).max(axis=1) <= _SAME_NORMAL)[:, None]
        for this, other in ((a, b), (b, a)):
            s = sums[this] + np.where(close, sums[other], 0.0)
            length = np.linalg.norm(s, axis=1, keepdims=True)
            out[this] = np.where((length > 0) & close & ~same, s / np.maximum(length, 1e-300), normals[this])
    for members in (r for r in runs if len(r) > 2):
        n = normals[members]
        close = (n @ n.T) >= cos_limit  # (m, m)
        differ = close & (np.abs(n[:, None] - n[None]).max(axis=2) > _SAME_NORMAL)
        s = close.astype(np.float64) @ sums[members]
        length = np.linalg.norm(s, axis=1, keepdims=True)
        smooth = (length > 0) & differ.any(axis=1, keepdims=True)
        out[members] = np.where(smooth, s / np.maximum(length, 1e-300), n)
    return out


# Faces meeting at more than this keep a hard edge (split normals) where texbake welds a mesh itself.
HARD_EDGE_ANGLE = 60.0


def auto_smooth(
    positions: np.ndarray, faces: np.ndarray, angle: float = HARD_EDGE_ANGLE
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Weld a triangle soup by position, keeping hard edges: a vertex is split between faces whose
    normals differ by more than `angle` degrees (a cube keeps its six flat sides).

    Each corner's normal is the area-weighted sum of the normals of the faces around its position
    that lie within `angle` of its own face; corners with the same position and normal become one vertex.

    Returns
    -------
    positions : (V', 3) float64
    faces : (F, 3) int64
    normals : (V', 3) float64, unit
    """
    tri = positions[faces]
    weighted = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # area-weighted face normals
    unit = weighted / np.maximum(np.linalg.norm(weighted, axis=1, keepdims=True), 1e-300)
    _, weld = same_position(positions)
    corner_vertex = weld[faces.reshape(-1)]  # (3F,)
    corner_face = np.repeat(np.arange(len(faces)), 3)
    # Every pair of corners at one position (both orders, and each with itself).
    order = np.argsort(corner_vertex, kind="stable")
    starts = np.flatnonzero(np.r_[True, np.diff(corner_vertex[order]) != 0])
    sizes = np.diff(np.r_[starts, len(order)])
    group_of = np.repeat(np.arange(len(starts)), sizes)
    a = np.repeat(np.arange(len(order)), sizes[group_of])
    b = starts[group_of[a]] + (
        np.arange(len(a)) - np.repeat(np.cumsum(sizes[group_of]) - sizes[group_of], sizes[group_of])
    )
    ca, cb = order[a], order[b]
    near = (unit[corner_face[ca]] * unit[corner_face[cb]]).sum(axis=1) >= np.cos(np.radians(angle)) - 1e-12
    normals = np.zeros((len(corner_vertex), 3))
    np.add.at(normals, ca[near], weighted[corner_face[cb[near]]])
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    # One vertex per (position, normal).
    key = np.column_stack([corner_vertex, np.round(normals * 1e6).astype(np.int64)])
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return positions[faces.reshape(-1)[first]], inverse.reshape(-1, 3).astype(np.int64), normals[first]


def _from_trimesh(
    name: str, tm: Any, source: Path | None, smooth_seams: bool = True, own_uv: np.ndarray | None = None
) -> Mesh:
    """A Mesh of a trimesh; `own_uv`: the file's UVs where trimesh moved them (merge_scene)."""
    positions = np.asarray(tm.vertices, dtype=np.float64)
    faces = _quads_in_file_order(np.asarray(tm.faces, dtype=np.int64))
    where = source or name
    if faces.size == 0 or positions.size == 0:
        raise InputError(f"{where}: mesh has no triangles")
    if not np.isfinite(positions).all():
        raise InputError(f"{where}: mesh has non-finite vertex positions (NaN or infinity)")
    reach = float(np.abs(positions).max())
    if reach > MAX_COORDINATE:
        raise InputError(
            f"{where}: vertex coordinates reach {reach:.3g}, beyond {MAX_COORDINATE:.0e} (units gone wrong?)"
        )
    if faces.min() < 0 or faces.max() >= len(positions):
        raise InputError(f"{where}: face indices out of range")
    normals = np.asarray(tm.vertex_normals, dtype=np.float64)
    if smooth_seams:
        normals = _seamless_normals(positions, faces, normals)
    uv = getattr(tm.visual, "uv", None)
    uv = None if uv is None or len(uv) != len(positions) else np.asarray(uv, dtype=np.float64)
    texture_uv = None
    if own_uv is not None and len(own_uv) == len(positions) and uv is not None and not np.array_equal(own_uv, uv):
        uv, texture_uv = own_uv, uv
    texture = colors = None
    material = getattr(tm.visual, "material", None)
    image = getattr(material, "image", None) or getattr(material, "baseColorTexture", None)
    # (trimesh puts a 2 x 2 placeholder image on meshes whose material names no texture.)
    if image is not None and uv is not None and min(image.size) > 2:
        texture = np.asarray(image.convert("RGBA"), dtype=np.float32) / 255.0
    if getattr(tm.visual, "kind", None) == "vertex":
        colors = np.asarray(tm.visual.vertex_colors, dtype=np.float32) / 255.0
    return Mesh(
        name=name,
        positions=positions,
        faces=faces,
        normals=normals,
        uv=uv,
        source=source,
        texture=texture,
        texture_uv=texture_uv if texture is not None else None,
        colors=colors,
    )


def load_mesh(path: str | Path, name: str | None = None) -> Mesh:
    """Read a mesh file; several objects in one file are merged into one mesh, with their names kept as
    "part" and "material" labels.

    The file's own normals are kept. OBJ faces keep file order (trimesh splits files by material;
    the pieces are put back in order).

    Raises
    ------
    InputError
        Unreadable file, unknown format, no triangles, bad values.
    """
    import trimesh

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in MESH_EXTENSIONS:
        raise InputError(f"{p}: unsupported mesh format '{p.suffix}' (valid: {', '.join(MESH_EXTENSIONS)})")
    problem = _sniff(p, suffix)
    if problem:
        raise InputError(f"{p}: {problem}")
    try:
        # Not force="mesh": trimesh's scene merge drops the file's normals.
        loaded = trimesh.load(str(p), process=False)
    except Exception as exc:  # noqa: BLE001 - trimesh raises many kinds
        raise InputError(f"{p}: cannot read mesh: {exc or type(exc).__name__}") from None
    groups, own_uv = None, None
    # Normals the file states are what engines shade (and decode normal maps) with: kept as they are.
    pieces = list(loaded.geometry.values()) if isinstance(loaded, trimesh.Scene) else [loaded]
    stated = bool(pieces) and all("vertex_normals" in getattr(g, "_cache", {}) for g in pieces)
    pieces_merged = isinstance(loaded, trimesh.Scene)
    if pieces_merged:
        loaded, groups, own_uv = merge_scene(loaded, gltf=suffix in (".glb", ".gltf"))
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        only = "" if isinstance(loaded, (trimesh.Trimesh, trimesh.Scene)) else f" (only a {type(loaded).__name__})"
        raise InputError(f"{p}: no triangles could be read from it{only} (not a valid {suffix[1:].upper()} file?)")
    if suffix == ".obj":
        loaded, groups = obj_in_file_order(p, loaded, pieces=pieces_merged)
    if suffix == ".stl":
        # STL is a triangle soup: weld it (hard edges kept), or every triangle is a chart of its own.
        loaded, stated = _welded(loaded), True
    return replace(_from_trimesh(name or p.stem, loaded, p, not stated, own_uv), groups=groups)


def _welded(tm: Any) -> Any:
    """A trimesh welded by `auto_smooth`, its normals stated."""
    import trimesh

    positions, faces, normals = auto_smooth(np.asarray(tm.vertices, np.float64), np.asarray(tm.faces, np.int64))
    return trimesh.Trimesh(vertices=positions, faces=faces, vertex_normals=normals, process=False)


# What each binary format's file starts with.
_MAGIC = {".glb": (b"glTF", "a GLB"), ".ply": (b"ply", "a PLY")}


def _sniff(path: Path, suffix: str) -> str | None:
    """Why `path` cannot be a mesh file of its extension's format (cheap checks), or None."""
    if path.is_dir():
        return "is a directory, not a mesh file"
    try:
        with path.open("rb") as f:
            head = f.read(1 << 16)
    except OSError as exc:
        return f"cannot read: {exc.strerror or exc}"
    if not head:
        return "the file is empty"
    if suffix in _MAGIC and not head.startswith(_MAGIC[suffix][0]):
        return f"not {_MAGIC[suffix][1]} file (it does not start with {_MAGIC[suffix][0].decode()!r})"
    if suffix in (".obj", ".off", ".gltf") and b"\0" in head:
        return f"holds binary data: not a text {suffix[1:].upper()} file"
    return None


def primitive_mesh(kind: str, name: str | None = None) -> Mesh:
    """A unit-sized built-in primitive (box, sphere, torus, plane, cylinder), no UVs."""
    import trimesh

    makers = {
        "box": lambda: trimesh.creation.box(extents=(1.0, 1.0, 1.0)),
        "sphere": lambda: trimesh.creation.icosphere(subdivisions=3, radius=0.5),
        "torus": lambda: trimesh.creation.torus(major_radius=0.35, minor_radius=0.15),
        "plane": lambda: trimesh.Trimesh(
            vertices=[[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]],
            faces=[[0, 1, 2], [0, 2, 3]],
            process=False,
        ),
        "cylinder": lambda: trimesh.creation.cylinder(radius=0.5, height=1.0, sections=48),
    }
    tm = makers[kind]()
    if kind in ("box", "cylinder"):
        return _from_trimesh(name or kind, _welded(tm), None, smooth_seams=False)  # hard edges stay hard
    return _from_trimesh(name or kind, tm, None)


# Facts for `texbake info` ------------------------------------------------------


def mesh_facts(path: str | Path) -> dict[str, Any]:
    """Faces, vertices, bounds, UV sets, watertightness and degenerate faces of a file."""
    import trimesh

    mesh = load_mesh(path)
    tm = trimesh.Trimesh(vertices=mesh.positions, faces=mesh.faces, process=False)
    welded = trimesh.Trimesh(vertices=mesh.positions, faces=mesh.faces, process=True)
    areas = tm.area_faces
    diag = float(np.linalg.norm(mesh.bounds[1] - mesh.bounds[0]))
    degenerate = int(np.count_nonzero(areas <= (1e-12 * diag * diag)))
    uv_sets = []
    if mesh.uv is not None:
        uv_sets.append(
            {
                "name": "uv0",
                "min": mesh.uv.min(axis=0).tolist(),
                "max": mesh.uv.max(axis=0).tolist(),
            }
        )
    return {
        "path": str(path),
        "faces": int(len(mesh.faces)),
        "vertices": int(len(mesh.positions)),
        "bounds": mesh.bounds.tolist(),
        "uv_sets": uv_sets,
        "parts": list(mesh.labels("part").names) if mesh.groups and "part" in mesh.groups else [],
        "materials": list(mesh.labels("material").names)
        if mesh.groups and "material" in mesh.groups
        else _gltf_materials(Path(path)),
        "watertight": bool(welded.is_watertight),
        "degenerate_faces": degenerate,
        "surface_area": float(areas.sum()),
    }


def several_materials(path: Path) -> bool:
    """True when a mesh file may hold several materials (two `usemtl` names in an OBJ, two materials in a
    glTF), read without parsing the mesh; PLY, STL and OFF hold none."""
    import re

    suffix = path.suffix.lower()
    if suffix in (".gltf", ".glb"):
        return len(_gltf_materials(path)) > 1
    if suffix != ".obj":
        return False
    try:
        data = path.read_bytes()
    except OSError:
        return True  # the parse then says what is wrong
    if data.count(b"usemtl") < 2:  # a plain count first: the line regex costs more on a large file
        return False
    return len(set(re.findall(rb"^[ \t]*usemtl[ \t]+(.*?)[ \t\r]*$", data, re.MULTILINE))) > 1


def _gltf_materials(path: Path) -> list[str]:
    """Material names a glTF/GLB file declares (`material N` for unnamed ones); [] for other formats."""
    import json
    import struct

    try:
        if path.suffix.lower() == ".gltf":
            doc = json.loads(path.read_text(encoding="utf-8"))
        elif path.suffix.lower() == ".glb":
            data = path.read_bytes()
            (length,) = struct.unpack_from("<I", data, 12)
            doc = json.loads(data[20 : 20 + length])
        else:
            return []
    except (OSError, ValueError, struct.error):
        return []
    return [m.get("name") or f"material {i}" for i, m in enumerate(doc.get("materials", []))]


# Export -------------------------------------------------------------------------


@dataclass(frozen=True)
class ObjMaterial:
    """A material of an OBJ's MTL: its name, its faces, its maps (paths relative to the OBJ).

    Attributes
    ----------
    name : str
    faces : (K,) int or None
        Its faces; None: every face.
    texture : str or None
        The albedo image, referenced as `map_Kd`.
    maps : dict
        More MTL statements and their images (`map_Bump -bm 1`, `map_Ke`, ...).
    """

    name: str
    faces: np.ndarray | None = None
    texture: str | None = None
    maps: dict[str, str] = field(default_factory=dict)

    def mtl(self) -> str:
        """Its `newmtl` block."""
        text = f"newmtl {self.name}\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nillum 1\n"
        text += f"map_Kd {self.texture}\n" if self.texture is not None else ""
        if "map_Ke" in self.maps:
            text += "Ke 1 1 1\n"  # the emission map's factor
        return text + "".join(f"{key} {value}\n" for key, value in self.maps.items())


def write_obj(
    path: str | Path,
    positions: np.ndarray,
    faces: np.ndarray,
    uv: np.ndarray,
    normals: np.ndarray,
    texture: str | None = None,
    mtl_name: str | None = None,
    mtl_path: str | Path | None = None,
    mtl_maps: dict[str, str] | None = None,
    materials: list[ObjMaterial] | None = None,
) -> None:
    """Write OBJ (+ MTL when `texture` is given).

    Parameters
    ----------
    positions : (V, 3) float
    faces : (F, 3) int
        Face i is written as the i-th `f` line.
    uv : (V, 2) float
        v up, as OBJ expects.
    normals : (V, 3) float
    texture : str, optional
        Path of the albedo image relative to the OBJ, referenced as `map_Kd`.
    mtl_name, mtl_path : optional
        Name the OBJ's `mtllib` refers to, and where the MTL is written
        (default: the OBJ's stem + .mtl, beside it).
    mtl_maps : dict, optional
        More MTL statements and their image paths relative to the OBJ (`map_Bump -bm 1`, `map_Ke`, ...).
        An MTL is written when there is a `texture` or any of these.
    materials : list of ObjMaterial, optional
        Several materials, each on its faces (`usemtl` where the material changes): then `texture` and
        `mtl_maps` are theirs, and an MTL is written.
    """
    p = Path(path)
    mtl_name = mtl_name or f"{p.stem}.mtl"
    sets = materials or [ObjMaterial("baked", None, texture, mtl_maps or {})]
    out = io.StringIO()
    out.write("# written by texbake\n")
    has_mtl = len(sets) > 1 or sets[0].texture is not None or bool(sets[0].maps)
    if has_mtl:
        out.write(f"mtllib {mtl_name}\n")
    np.savetxt(out, positions, fmt="v %.9g %.9g %.9g")
    np.savetxt(out, uv, fmt="vt %.9g %.9g")
    # Full float precision: engines compute MikkTSpace from these very normals.
    np.savetxt(out, normals, fmt="vn %.9g %.9g %.9g")
    idx = np.asarray(faces, dtype=np.int64) + 1
    triple = np.repeat(idx, 3, axis=1)
    if len(sets) == 1:
        if has_mtl:
            out.write(f"usemtl {sets[0].name}\n")
        # Smooth shading: importers (Blender) then keep the stated normals shared across faces, as texbake baked.
        out.write("s 1\n")
        np.savetxt(out, triple, fmt="f %d/%d/%d %d/%d/%d %d/%d/%d")
    else:
        out.write("s 1\n")
        which = np.zeros(len(idx), np.int64)
        for k, material in enumerate(sets):
            which[material.faces] = k
        # The faces in their order, a `usemtl` where the material changes.
        starts = np.flatnonzero(np.diff(which, prepend=-1))
        for start, stop in zip(starts, [*starts[1:], len(idx)]):
            out.write(f"usemtl {sets[which[start]].name}\n")
            np.savetxt(out, triple[start:stop], fmt="f %d/%d/%d %d/%d/%d %d/%d/%d")
    if has_mtl:
        mtl = "# written by texbake\n" + "\n".join(material.mtl() for material in sets)
        write_file(mtl_path or p.with_suffix(".mtl"), mtl.encode("utf-8"))
    write_file(p, out.getvalue().encode("utf-8"))


def write_glb(path: str | Path, *args: Any, **kwargs: Any) -> None:
    """Write a binary glTF: glb_bytes(path, ...)'s bytes."""
    write_file(path, glb_bytes(path, *args, **kwargs))


def glb_bytes(
    path: str | Path,
    positions: np.ndarray,
    faces: np.ndarray,
    uv: np.ndarray,
    normals: np.ndarray,
    texture_rgb8: np.ndarray | None = None,
    uv1: np.ndarray | None = None,
    normal_rgb8: np.ndarray | None = None,
    tangents: np.ndarray | None = None,
    alpha_cutoff: float | None = None,
    maps: GlbMaps | None = None,
) -> bytes:
    """A binary glTF, with the albedo (and a tangent-space normal map) embedded as PNG.

    Parameters
    ----------
    path : str or Path
        The file it is for (what an error names).
    texture_rgb8 : (H, W, 3) or (H, W, 4) uint8, optional
        sRGB-encoded albedo (and linear alpha), row 0 at the top (glTF's v-down flip is done by trimesh).
    uv1 : (V, 2) float, optional
        A second UV set (v up), written as TEXCOORD_1 (light-map UVs); the textures then read it.
    normal_rgb8 : (H, W, 3) uint8, optional
        Tangent-space normal map, n * 0.5 + 0.5, +Y up (glTF's convention): the material's normalTexture.
    alpha_cutoff : float, optional
        The material is alphaMode MASK with this cutoff, and double-sided (cut-out cards, billboards).
    tangents : (F, 3, 4) float, optional
        MikkTSpace frames per face corner, written as TANGENT (w: bitangent sign for v up, as glTF
        viewers expect); vertices are split where corners of one vertex differ.
    maps : GlbMaps, optional
        The material's other maps (occlusion, metallic-roughness, emission, blended alpha), a light map
        kept in the material's extras, and KTX2 versions of its textures (KHR_texture_basisu).
    """
    import trimesh
    from PIL import Image

    if tangents is not None:
        # One glTF vertex per (vertex, frame): corners of a vertex share a frame but for rare fan splits.
        keys = np.concatenate([faces.reshape(-1, 1).astype(np.float64), tangents.reshape(-1, 4)], axis=1)
        _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
        source = faces.reshape(-1)[first]
        positions, normals, uv = positions[source], normals[source], uv[source]
        uv1 = None if uv1 is None else uv1[source]
        faces = inverse.reshape(-1, 3)
        frame = tangents.reshape(-1, 4)[first]
    # glTF wants unit NORMAL and TANGENT vectors (the validator's ACCESSOR_VECTOR3_NON_UNIT): degenerate
    # faces leave zero or undefined ones, replaced by a unit vector (+Z; a tangent orthogonal to the normal).
    normals = _unit_vectors(normals, np.array([0.0, 0.0, 1.0]))
    if tangents is not None:
        xyz = frame[:, :3] - (frame[:, :3] * normals).sum(axis=1, keepdims=True) * normals
        side = np.where(np.abs(normals[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        fallback = np.cross(normals, side)
        length = np.linalg.norm(xyz, axis=1, keepdims=True)
        xyz = np.where((length > 1e-8) & np.isfinite(length), xyz, fallback)
        frame = np.column_stack([_unit_vectors(xyz, np.array([1.0, 0.0, 0.0])), np.where(frame[:, 3] < 0, -1.0, 1.0)])
    visual: Any
    images = {}
    if texture_rgb8 is not None:
        images["baseColorTexture"] = Image.fromarray(texture_rgb8, mode="RGBA" if texture_rgb8.shape[2] == 4 else "RGB")
    if normal_rgb8 is not None:
        images["normalTexture"] = Image.fromarray(normal_rgb8, mode="RGB")
    maps = maps or GlbMaps()
    made: dict[int, Any] = {}  # one image per array: an ORM pack is both occlusion and metallic-roughness
    for slot, image in maps.textures().items():
        images[slot] = made.setdefault(id(image), Image.fromarray(image, mode="RGB"))
    masked: dict[str, Any] = {}
    if alpha_cutoff is not None:
        masked = {"alphaMode": "MASK", "alphaCutoff": alpha_cutoff, "doubleSided": True}
    elif maps.blend:
        masked = {"alphaMode": "BLEND"}
    if maps.emissive is not None:
        masked["emissiveFactor"] = [1.0, 1.0, 1.0]  # the texture is the emission
    # Without maps a plain default material: white, non-metal, rough (no placeholder image). A
    # metallic-roughness texture holds the values itself (the factors multiply it).
    metallic = 1.0 if maps.metallic_roughness is not None else 0.0
    base = None if "baseColorTexture" in images else [255, 255, 255, 255]
    material = trimesh.visual.material.PBRMaterial(
        baseColorFactor=base, metallicFactor=metallic, roughnessFactor=1.0, **images, **masked
    )
    visual = trimesh.visual.TextureVisuals(uv=uv, material=material)
    tm = trimesh.Trimesh(vertices=positions, faces=faces, vertex_normals=normals, visual=visual, process=False)
    # trimesh writes extra attributes as "_NAME"; renamed below. glTF's v runs down.
    if uv1 is not None:
        tm.vertex_attributes["TEXCOORD_1"] = np.column_stack([uv1[:, 0], 1.0 - uv1[:, 1]]).astype(np.float32)
    if tangents is not None:
        tm.vertex_attributes["TANGENT"] = frame.astype(np.float32)
    try:
        data = trimesh.exchange.gltf.export_glb(tm, include_normals=True)
    except Exception as exc:  # noqa: BLE001
        raise JobError(f"{path}: cannot write GLB: {exc}") from None
    if uv1 is not None:
        data = _rename_glb_attribute(data, "_TEXCOORD_1", "TEXCOORD_1", texture_set=1)
    if tangents is not None:
        data = _rename_glb_attribute(data, "_TANGENT", "TANGENT")
    if len(made) < len(maps.textures()):
        data = _share_images(data)
    if maps.lightmap is not None or maps.ktx2 or maps.emissive_strength > 1.0:
        data = _add_lightmap_and_ktx2(data, maps, texture_set=1 if uv1 is not None else 0)
    return data


def merge_glb(parts: list[bytes], names: list[str]) -> bytes:
    """One GLB of single-primitive GLBs (glb_bytes', one per texture set): one mesh whose primitives are
    theirs in order, each with its own material (named `names[i]`), their buffers, images and textures
    concatenated into the first's scene.

    Parameters
    ----------
    parts : list of bytes
        GLBs of one mesh with one primitive each.
    names : list of str
        The material name of each.
    """
    import json

    counted = ("accessors", "bufferViews", "images", "samplers", "textures", "materials")
    out: dict[str, Any] = {}
    primitives: list[dict] = []
    binary = b""
    for part, name in zip(parts, names):
        doc, data = _split_glb(part)
        if not out:
            out = {k: v for k, v in doc.items() if k not in (*counted, "meshes", "buffers")}
            out.update({k: [] for k in counted})
            out["meshes"] = [{k: v for k, v in doc["meshes"][0].items() if k != "primitives"}]
        base = {k: len(out[k]) for k in counted}
        binary += b"\x00" * (-len(binary) % 8)
        offset = len(binary)
        binary += data
        # Every index into a counted array moves by what the parts before put there.
        for view in doc.get("bufferViews", []):
            out["bufferViews"].append({**view, "buffer": 0, "byteOffset": view.get("byteOffset", 0) + offset})
        for accessor in doc.get("accessors", []):
            moved = {**accessor}
            if "bufferView" in moved:
                moved["bufferView"] += base["bufferViews"]
            out["accessors"].append(moved)
        for image in doc.get("images", []):
            out["images"].append({**image, "bufferView": image["bufferView"] + base["bufferViews"]})
        out["samplers"] += doc.get("samplers", [])
        for texture in json.loads(json.dumps(doc.get("textures", []))):
            if "source" in texture:
                texture["source"] += base["images"]
            if "sampler" in texture:
                texture["sampler"] += base["samplers"]
            basisu = texture.get("extensions", {}).get("KHR_texture_basisu")
            if basisu is not None:
                basisu["source"] += base["images"]
            out["textures"].append(texture)
        materials = json.loads(json.dumps(doc.get("materials", [])))
        for slot in _texture_slots({"materials": materials}):
            slot["index"] += base["textures"]
        for material in materials:
            lightmap = material.get("extras", {}).get("texbake_lightmap")
            if lightmap is not None:
                lightmap["index"] += base["textures"]
            material["name"] = name
            out["materials"].append(material)
        for primitive in doc["meshes"][0]["primitives"]:
            moved = {**primitive, "attributes": {k: v + base["accessors"] for k, v in primitive["attributes"].items()}}
            if "indices" in moved:
                moved["indices"] += base["accessors"]
            if "material" in moved:
                moved["material"] += base["materials"]
            primitives.append(moved)
        if doc.get("extensionsUsed"):
            out["extensionsUsed"] = sorted({*out.get("extensionsUsed", []), *doc["extensionsUsed"]})
    out["meshes"][0]["primitives"] = primitives
    out["buffers"] = [{"byteLength": len(binary)}]
    for key in counted:  # glTF's arrays hold at least one element
        if not out[key]:
            del out[key]
    return _join_glb(out, binary)


def _share_images(glb: bytes) -> bytes:
    """One texture for images of identical bytes (trimesh embeds an image once per slot): material slots
    are pointed at the first, and the unused textures, images and buffer views are dropped."""
    doc, binary = _split_glb(glb)
    views = doc["bufferViews"]

    def view_bytes(i: int) -> bytes:
        v = views[i]
        return binary[v.get("byteOffset", 0) : v.get("byteOffset", 0) + v["byteLength"]]

    first_image: dict[bytes, int] = {}
    image_of = [first_image.setdefault(view_bytes(im["bufferView"]), i) for i, im in enumerate(doc["images"])]
    first_texture: dict[tuple, int] = {}
    texture_of = [
        first_texture.setdefault((image_of[t["source"]], t.get("sampler")), i) for i, t in enumerate(doc["textures"])
    ]
    for slot in _texture_slots(doc):
        slot["index"] = texture_of[slot["index"]]
    # Keep what is still used, renumbered in order.
    kept_textures = sorted(set(texture_of))
    kept_images = sorted({image_of[doc["textures"][t]["source"]] for t in kept_textures})
    new_texture = {old: new for new, old in enumerate(kept_textures)}
    new_image = {old: new for new, old in enumerate(kept_images)}
    for slot in _texture_slots(doc):
        slot["index"] = new_texture[slot["index"]]
    doc["textures"] = [
        {**doc["textures"][t], "source": new_image[image_of[doc["textures"][t]["source"]]]} for t in kept_textures
    ]
    images = [doc["images"][i] for i in kept_images]
    used_views = sorted(
        {a["bufferView"] for a in doc.get("accessors", []) if "bufferView" in a} | {im["bufferView"] for im in images}
    )
    new_view, packed = {}, b""
    for new, old in enumerate(used_views):
        packed += b"\x00" * (-len(packed) % 4)
        chunk = view_bytes(old)
        new_view[old] = new
        views[old] = {**views[old], "byteOffset": len(packed)}
        packed += chunk
    doc["bufferViews"] = [views[old] for old in used_views]
    for accessor in doc.get("accessors", []):
        if "bufferView" in accessor:
            accessor["bufferView"] = new_view[accessor["bufferView"]]
    doc["images"] = [{**im, "bufferView": new_view[im["bufferView"]]} for im in images]
    doc["buffers"][0]["byteLength"] = len(packed)
    return _join_glb(doc, packed)


@dataclass(frozen=True)
class MeshGeometry:
    """The output mesh in the bake layout, in the file's coordinates.

    Attributes
    ----------
    name : str
        The mesh's name (`{mesh}`).
    positions, normals : (V, 3) float
    faces : (F, 3) int
    uv : (V, 2) float
        The bake layout (v up).
    own_uv : (V, 2) float or None
        The mesh's own UVs at the same vertices, if it has any.
    """

    name: str
    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    uv: np.ndarray
    own_uv: np.ndarray | None

    def subset(self, faces: np.ndarray) -> MeshGeometry:
        """The geometry of faces `faces` (K,) alone, in their order, with the vertices they use."""
        used, local = np.unique(self.faces[faces], return_inverse=True)
        own = None if self.own_uv is None else self.own_uv[used]
        return MeshGeometry(
            self.name, self.positions[used], self.normals[used], local.reshape(-1, 3), self.uv[used], own
        )


@dataclass
class GlbMaps:
    """A GLB material's maps besides base color and normal (8-bit, row 0 at the top).

    Attributes
    ----------
    occlusion : (H, W, 3) uint8, optional
        Ambient occlusion in R (glTF's occlusionTexture).
    metallic_roughness : (H, W, 3) uint8, optional
        Roughness in G, metallic in B (glTF's metallicRoughnessTexture; an ORM pack, R = occlusion).
    emissive : (H, W, 3) uint8, optional
        sRGB emission over `emissive_strength` (emissiveTexture, emissiveFactor 1).
    emissive_strength : float
        What the texture is multiplied by (KHR_materials_emissive_strength when above 1): emission above
        1 keeps its hue instead of clipping per channel.
    blend : bool
        The base color's alpha is transparency (alphaMode BLEND).
    lightmap : (H, W, 3) uint8, optional
        sRGB light map (radiosity x 2^exposure), kept in the material's `extras.texbake_lightmap`.
    lightmap_exposure : float
    ktx2 : dict
        KTX2 (Basis Universal) bytes by material slot (baseColorTexture, ...): added to that texture as
        KHR_texture_basisu, the PNG staying as the fallback for readers without it.
    """

    occlusion: np.ndarray | None = None
    metallic_roughness: np.ndarray | None = None
    emissive: np.ndarray | None = None
    emissive_strength: float = 1.0
    blend: bool = False
    lightmap: np.ndarray | None = None
    lightmap_exposure: float = 0.0
    ktx2: dict[str, bytes] = field(default_factory=dict)

    def textures(self) -> dict[str, np.ndarray]:
        """The PBR material slots these maps fill, by glTF name."""
        slots = {
            "occlusionTexture": self.occlusion,
            "metallicRoughnessTexture": self.metallic_roughness,
            "emissiveTexture": self.emissive,
        }
        return {k: v for k, v in slots.items() if v is not None}


def _split_glb(glb: bytes) -> tuple[dict, bytes]:
    """(JSON document, BIN chunk) of a GLB."""
    import json
    import struct

    json_len = struct.unpack_from("<I", glb, 12)[0]
    doc = json.loads(glb[20 : 20 + json_len])
    rest = glb[20 + json_len :]
    binary = rest[8 : 8 + struct.unpack_from("<I", rest, 0)[0]] if rest else b""
    return doc, binary


def _join_glb(doc: dict, binary: bytes) -> bytes:
    """A GLB of a JSON document and a BIN chunk (both padded to 4 bytes: JSON with spaces, BIN with zeros)."""
    import json
    import struct

    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    binary += b"\x00" * (-len(binary) % 4)
    chunks = struct.pack("<I4s", len(text), b"JSON") + text + struct.pack("<I4s", len(binary), b"BIN\x00") + binary
    return struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks


def _add_lightmap_and_ktx2(glb: bytes, maps: GlbMaps, texture_set: int) -> bytes:
    """Add the light map (a texture named in the material's extras), the KTX2 sources of textures and the
    emission's strength."""
    from PIL import Image

    doc, binary = _split_glb(glb)
    material = doc["materials"][0]

    added: dict[bytes, int] = {}

    def add_image(data: bytes, mime: str) -> int:
        """The index of an image holding `data`: one image per distinct file (an ORM is embedded once)."""
        nonlocal binary
        if data in added:
            return added[data]
        binary += b"\x00" * (-len(binary) % 4)
        doc["bufferViews"].append({"buffer": 0, "byteOffset": len(binary), "byteLength": len(data)})
        binary += data
        doc.setdefault("images", []).append({"bufferView": len(doc["bufferViews"]) - 1, "mimeType": mime})
        added[data] = len(doc["images"]) - 1
        return added[data]

    for slot, data in maps.ktx2.items():
        holder = (
            material.get("pbrMetallicRoughness", {})
            if slot in ("baseColorTexture", "metallicRoughnessTexture")
            else material
        )
        if slot in holder:
            texture = doc["textures"][holder[slot]["index"]]
            texture["extensions"] = {"KHR_texture_basisu": {"source": add_image(data, "image/ktx2")}}
    if maps.ktx2:
        doc["extensionsUsed"] = sorted({*doc.get("extensionsUsed", []), "KHR_texture_basisu"})
    if maps.emissive_strength > 1.0:
        extensions = material.setdefault("extensions", {})
        extensions["KHR_materials_emissive_strength"] = {"emissiveStrength": float(maps.emissive_strength)}
        doc["extensionsUsed"] = sorted({*doc.get("extensionsUsed", []), "KHR_materials_emissive_strength"})
    if maps.lightmap is not None:
        png = io.BytesIO()
        Image.fromarray(maps.lightmap, mode="RGB").save(png, format="PNG")
        doc.setdefault("textures", []).append({"source": add_image(png.getvalue(), "image/png")})
        material["extras"] = {
            "texbake_lightmap": {
                "index": len(doc["textures"]) - 1,
                "texCoord": texture_set,
                "exposure": maps.lightmap_exposure,
                "encoding": "sRGB of radiosity x 2^exposure",
            }
        }
    doc["buffers"][0]["byteLength"] = len(binary)
    return _join_glb(doc, binary)


def _unit_vectors(v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """(N, 3) v normalized; rows of zero or non-finite length become `fallback`."""
    v = np.asarray(v, np.float64)
    length = np.linalg.norm(v, axis=1, keepdims=True)
    good = (length > 1e-12) & np.isfinite(length)
    return np.where(good, v / np.where(good, length, 1.0), fallback)


def write_file(path: str | Path, data: bytes) -> None:
    """Write a file as it is (atomicity is the caller's: texbake.io.atomic)."""
    try:
        Path(path).write_bytes(data)
    except OSError as exc:
        raise JobError(f"{path}: cannot write: {exc.strerror or exc}") from None


def _rename_glb_attribute(glb: bytes, old: str, new: str, texture_set: int | None = None) -> bytes:
    """Rename a vertex attribute in a GLB's JSON chunk (header and chunk lengths rewritten).

    `texture_set` points every material texture at that TEXCOORD set.
    """
    doc, binary = _split_glb(glb)
    for m in doc.get("meshes", []):
        for prim in m.get("primitives", []):
            attrs = prim.get("attributes", {})
            if old in attrs:
                attrs[new] = attrs.pop(old)
    if texture_set is not None:
        for slot in _texture_slots(doc):
            slot["texCoord"] = texture_set
    return _join_glb(doc, binary)


def _texture_slots(doc: dict) -> list[dict]:
    """Every material's texture references (`{"index": ..., "texCoord": ...}`), PBR block included."""
    return [
        slot
        for mat in doc.get("materials", [])
        for slot in [*mat.get("pbrMetallicRoughness", {}).values(), *mat.values()]
        if isinstance(slot, dict) and "index" in slot
    ]


def write_layout_mesh(path: str | Path, mesh: Mesh, layout: Any) -> None:
    """A mesh with a UV layout (vertices split at its seams), as OBJ, GLB or PLY."""
    import trimesh

    positions = mesh.positions[layout.vertex_map]
    normals = mesh.normals[layout.vertex_map]
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".obj":
        write_obj(p, positions, layout.faces, layout.uv, normals)
    elif ext == ".glb":
        write_glb(p, positions, layout.faces, layout.uv, normals)
    else:
        tm = trimesh.Trimesh(
            vertices=positions,
            faces=layout.faces,
            vertex_normals=normals,
            visual=trimesh.visual.TextureVisuals(uv=layout.uv),
            process=False,
        )
        write_file(p, trimesh.exchange.ply.export_ply(tm, encoding="binary", include_attributes=True))


def write_vertex_colors(
    path: str | Path, mesh: Mesh, colors: np.ndarray, working: str = "lin_rec709", ocio: str | None = None
) -> None:
    """The mesh (in the file's coordinates) with per-vertex colors, as PLY (8-bit sRGB) or GLB (COLOR_0:
    glTF's linear colors, 8-bit).

    Parameters
    ----------
    colors : (V, 1 or 3) float
        Linear values in the working space (one channel: gray), clipped to [0, 1].
    """
    import trimesh

    from texbake.io.color import SRGB, as_rgb, convert

    rgb = np.clip(as_rgb(np.asarray(colors, dtype=np.float32)), 0.0, 1.0)
    p = Path(path)
    if p.suffix.lower() == ".ply":
        rgb = np.clip(convert(rgb.astype(np.float32), working, SRGB, ocio), 0.0, 1.0)
    rgba = np.column_stack([(rgb * 255.0 + 0.5).astype(np.uint8), np.full(len(rgb), 255, np.uint8)])
    # Vertices only zero-area faces use have no normal of their own: glTF's NORMAL must be unit length.
    normals = _unit_vectors(mesh.file_normals, np.array([0.0, 0.0, 1.0]))
    tm = trimesh.Trimesh(
        vertices=mesh.file_positions, faces=mesh.faces, vertex_normals=normals, vertex_colors=rgba, process=False
    )
    data = tm.export(file_type="ply" if p.suffix.lower() == ".ply" else "glb")
    assert isinstance(data, bytes)  # binary formats
    write_file(p, data)

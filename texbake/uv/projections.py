"""UV projections: planar, cylindrical, spherical, projective, box.

Each takes a mesh and returns a UVLayout (faces in the mesh's order). Frames
are affine: a point's coordinates in a frame are inv([a b c]) (p - origin),
so a non-orthogonal frame is inverted for you.

- planar: (s, t) of the frame, times `scale` plus `offset`.
- cylindrical: z along the axis; u = alpha * phi / 2 pi + offset, v = z / height + offset.
- spherical: the pole along `up`; u = phi / 2 pi, v = theta / pi with theta
  measured from the south pole, so the north pole sits at the top (v = 1).
- Seams: cylindrical and spherical triangles that straddle phi = 0 get their
  own copies of the vertices on the low side, shifted by +1 in u, so no
  triangle spans more than half the square; a vertex on the pole (phi
  undefined) takes the mean u of its triangle's other corners.
- projective: a slide projector (camera position, target, up; perspective
  `fov` or orthographic `extent`; `aspect` = width / height). Faces facing
  away or outside the frustum are flagged in `face_valid`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from texbake.config.base import StrictModel
from texbake.config.projections import CylindricalSpec, PlanarSpec, ProjectiveSpec, SphericalSpec
from texbake.io.meshes import Mesh
from texbake.rotation import euler_xyz
from texbake.uv.layout import UVLayout


def frame_matrix(rotate=None, axes=None) -> np.ndarray:
    """(3, 3) matrix whose columns are the frame's axes (rotation in XYZ Euler degrees, or explicit axes)."""
    if axes is not None:
        m = np.asarray(axes, dtype=np.float64).T
        if abs(np.linalg.det(m)) < 1e-12:
            raise ValueError("the frame's axes are linearly dependent")
        return m
    return euler_xyz(rotate if rotate is not None else (0.0, 0.0, 0.0))


def to_frame(points: np.ndarray, origin, matrix: np.ndarray) -> np.ndarray:
    """(N, 3) coordinates of points in the frame (origin, columns of matrix)."""
    return np.linalg.solve(matrix, (np.asarray(points, np.float64) - np.asarray(origin, np.float64)).T).T


def axis_frame(axis, reference=None) -> np.ndarray:
    """Orthonormal frame with z along `axis` and x toward `reference` (projected), columns x, y, z."""
    z = np.asarray(axis, np.float64)
    z = z / np.linalg.norm(z)
    ref = np.asarray(reference if reference is not None else (1.0, 0.0, 0.0) if abs(z[0]) < 0.9 else (0.0, 1.0, 0.0))
    x = ref - (ref @ z) * z
    if np.linalg.norm(x) < 1e-9:
        x = np.array([0.0, 1.0, 0.0]) - z[1] * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _per_corner(mesh: Mesh, uv_vertex: np.ndarray, method: str, face_valid=None, face_rank=None) -> UVLayout:
    return UVLayout(
        uv=uv_vertex,
        faces=mesh.faces.copy(),
        vertex_map=np.arange(len(mesh.positions)),
        method=method,
        face_valid=face_valid,
        face_rank=face_rank,
    )


# Point by point: the UVs each projection gives a point (texture nodes' `coords: planar` and the like) --


def planar_uv(
    points: np.ndarray, origin=(0, 0, 0), rotate=None, axes=None, scale=(1.0, 1.0), offset=(0.0, 0.0)
) -> np.ndarray:
    """(N, 2) planar UVs of (N, 3) points: the frame's first two coordinates, times `scale` plus `offset`."""
    local = to_frame(points, origin, frame_matrix(rotate, axes))
    return local[:, :2] * np.asarray(scale, np.float64) + np.asarray(offset, np.float64)


def cylindrical_uv(
    points: np.ndarray, axis=(0, 0, 1), origin=(0, 0, 0), height=1.0, alpha=1.0, offset=(0.0, 0.0), reference=None
) -> np.ndarray:
    """(N, 2): u = alpha phi / 2 pi + offset_u (phi in [0, 2 pi)), v = z / height + offset_v."""
    local = to_frame(points, origin, axis_frame(axis, reference))
    phi = np.mod(np.arctan2(local[:, 1], local[:, 0]), 2 * np.pi)
    return np.column_stack([alpha * phi / (2 * np.pi) + offset[0], local[:, 2] / height + offset[1]])


def spherical_uv(points: np.ndarray, center=(0, 0, 0), up=(0, 0, 1), reference=None) -> np.ndarray:
    """(N, 2): u = phi / 2 pi, v = 1 - polar / pi (the north pole at v = 1)."""
    local = to_frame(points, center, axis_frame(up, reference))
    r = np.linalg.norm(local, axis=1)
    polar = np.arccos(np.clip(local[:, 2] / np.maximum(r, 1e-300), -1.0, 1.0))
    phi = np.mod(np.arctan2(local[:, 1], local[:, 0]), 2 * np.pi)
    return np.column_stack([phi / (2 * np.pi), 1.0 - polar / np.pi])


def projective_uv(
    points: np.ndarray,
    position,
    target,
    up=(0, 1, 0),
    fov: float | None = 45.0,
    extent: float | None = None,
    aspect: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """(N, 2) slide-projector UVs (the image's NDC mapped to [0, 1]^2) and (N,) depth along the view."""
    eye = np.asarray(position, np.float64)
    forward = np.asarray(target, np.float64) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.asarray(up, np.float64))
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    rel = np.asarray(points, np.float64) - eye
    x, y, depth = rel @ right, rel @ true_up, rel @ forward
    if extent is not None:  # orthographic: `extent` is the full height
        half_h = extent / 2
        sx, sy = x / (half_h * aspect), y / half_h
    else:
        assert fov is not None, "perspective needs a field of view"
        t = np.tan(np.radians(fov) / 2)
        d = np.where(depth > 1e-12, depth, 1e-12)
        sx, sy = x / (d * t * aspect), y / (d * t)
    return np.column_stack([0.5 + 0.5 * sx, 0.5 + 0.5 * sy]), depth


def box_uv(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(N, 2): the position on the axis plane the normal faces most (yz, zx or xy), as box mapping does."""
    p = np.asarray(points, np.float64)
    axis = np.argmax(np.abs(np.asarray(normals, np.float64)), axis=1)
    planes = np.array([[1, 2], [2, 0], [0, 1]])[axis]
    return np.take_along_axis(p, planes, axis=1)


# Whole meshes: layouts ----------------------------------------------------------------------------


def planar(mesh: Mesh, origin=(0, 0, 0), rotate=None, axes=None, scale=(1.0, 1.0), offset=(0.0, 0.0)) -> UVLayout:
    """Project onto the frame's first two axes (the third is dropped)."""
    return _per_corner(mesh, planar_uv(mesh.positions, origin, rotate, axes, scale, offset), "planar")


def _split_seam(mesh: Mesh, u: np.ndarray, v: np.ndarray, pole: np.ndarray, method: str) -> UVLayout:
    """Per-corner UVs with wrap-around and pole fixes, vertices shared where the corners agree."""
    corner_u = u[mesh.faces].copy()  # (F, 3)
    corner_v = v[mesh.faces]
    corner_pole = pole[mesh.faces]
    # Poles: phi is undefined there; take the mean u of the triangle's other corners (wrap-aware below).
    for k in range(3):
        others = [j for j in range(3) if j != k]
        o = corner_u[:, others]
        # Bring the other two together across the seam before averaging.
        o = np.where(np.abs(o[:, :1] - o) > 0.5, o + np.sign(o[:, :1] - o), o)
        mean = o.mean(axis=1)
        corner_u[:, k] = np.where(corner_pole[:, k], mean, corner_u[:, k])
    # Seam: a triangle spanning more than half the square wraps; shift its low corners by +1.
    span = corner_u.max(axis=1) - corner_u.min(axis=1)
    wrap = span > 0.5
    corner_u[wrap] = np.where(corner_u[wrap] < 0.5, corner_u[wrap] + 1.0, corner_u[wrap])
    corner_uv = np.stack([corner_u, corner_v], axis=2).reshape(-1, 2)
    # Share a vertex between corners with the same mesh vertex and the same UV.
    key = np.column_stack([mesh.faces.reshape(-1), np.round(corner_uv * 2**24).astype(np.int64)])
    unique, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return UVLayout(
        uv=corner_uv[first],
        faces=inverse.reshape(-1, 3).astype(np.int64),
        vertex_map=unique[:, 0].astype(np.int64),
        method=method,
    )


def cylindrical(
    mesh: Mesh, axis=(0, 0, 1), origin=(0, 0, 0), height=1.0, alpha=1.0, offset=(0.0, 0.0), reference=None
) -> UVLayout:
    """u = alpha phi / 2 pi + offset_u, v = z / height + offset_v, around `axis` through `origin`."""
    local = to_frame(mesh.positions, origin, axis_frame(axis, reference))
    r = np.hypot(local[:, 0], local[:, 1])
    phi = np.mod(np.arctan2(local[:, 1], local[:, 0]), 2 * np.pi)
    pole = r < 1e-12 * max(1.0, float(np.abs(local).max()))
    layout = _split_seam(mesh, phi / (2 * np.pi), local[:, 2] / height, pole, "cylindrical")
    layout.uv[:, 0] = layout.uv[:, 0] * alpha + offset[0]
    layout.uv[:, 1] += offset[1]
    return layout


def spherical(mesh: Mesh, center=(0, 0, 0), up=(0, 0, 1), reference=None) -> UVLayout:
    """u = phi / 2 pi, v = theta / pi (theta from the south pole: the north pole is at v = 1)."""
    local = to_frame(mesh.positions, center, axis_frame(up, reference))
    r = np.linalg.norm(local, axis=1)
    polar = np.arccos(np.clip(local[:, 2] / np.maximum(r, 1e-300), -1.0, 1.0))  # from the north pole
    phi = np.mod(np.arctan2(local[:, 1], local[:, 0]), 2 * np.pi)
    pole = np.hypot(local[:, 0], local[:, 1]) < 1e-9 * np.maximum(r, 1e-300)
    return _split_seam(mesh, phi / (2 * np.pi), 1.0 - polar / np.pi, pole, "spherical")


def projective(
    mesh: Mesh,
    position,
    target,
    up=(0, 1, 0),
    fov: float | None = 45.0,
    extent: float | None = None,
    aspect: float = 1.0,
) -> UVLayout:
    """Slide-projector UVs: NDC of each vertex mapped to [0, 1]^2; `face_valid` flags faces it can light."""
    eye = np.asarray(position, np.float64)
    forward = np.asarray(target, np.float64) - eye
    forward /= np.linalg.norm(forward)
    uv, depth = projective_uv(mesh.positions, position, target, up, fov, extent, aspect)
    # Valid faces: in front of the projector, facing it, inside the frustum.
    tri = mesh.positions[mesh.faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    center = tri.mean(axis=1)
    facing = (normal * (eye - center if extent is None else -forward)).sum(axis=1) > 0
    corners = uv[mesh.faces]
    tol = 1e-9
    inside = ((corners >= -tol) & (corners <= 1 + tol)).all(axis=(1, 2)) & (depth[mesh.faces] > 0).all(axis=1)
    valid = facing & inside
    # Where faces overlap in the image, the projector lights the nearest valid one.
    rank = np.where(valid, depth[mesh.faces].mean(axis=1), np.inf)
    return _per_corner(mesh, uv, "projective", face_valid=valid, face_rank=rank)


def box(mesh: Mesh, resolution: int, padding: int, timeout: float = 600.0) -> UVLayout:
    """Six planar projections by each face's dominant normal axis, packed into one layout by xatlas."""
    from texbake.uv.box import box_charts
    from texbake.uv.unwrap import pack_charts

    chart_uv, chart_faces, chart_vertices, n_charts = box_charts(mesh)
    return pack_charts(mesh, chart_uv, chart_faces, chart_vertices, resolution, padding, timeout, "box", n_charts)


# Each projection as one entry: its parameters' config model, its UVs point by point (texture nodes'
# `coords:`), its layout of a whole mesh (`uv.mode`) and the parameters that fit it to a mesh. -------


@dataclass(frozen=True)
class PointProjection:
    """A projection of positions to UVs, by the `uv.mode` and `coords:` name it is registered under.

    Attributes
    ----------
    spec : the config model of its parameters (texbake.config.projections)
    uv : (points (N, 3), spec) -> (N, 2) UVs
    layout : (mesh, spec) -> the mesh's UVLayout
    fit : mesh -> the parameters that fill the unit square with the mesh's bounds
    period : spec -> the u period of a projection that wraps around (None: it does not)
    """

    spec: type[StrictModel]
    uv: Callable[[np.ndarray, Any], np.ndarray]
    layout: Callable[[Mesh, Any], UVLayout]
    fit: Callable[[Mesh], dict[str, object]]
    period: Callable[[Any], float | None] = lambda spec: None


def _bounds(mesh: Mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    lo, hi = mesh.bounds
    return lo, hi, (lo + hi) / 2, hi - lo


def _fit_planar(mesh: Mesh) -> dict[str, object]:
    """The XY extent scaled uniformly into the square, centered."""
    lo, _, _, size = _bounds(mesh)
    s = 1.0 / max(float(size[:2].max()), 1e-300)
    offset = -lo[:2] * s + (1.0 - size[:2] * s) / 2
    return {"scale": (s, s), "offset": tuple(float(x) for x in offset)}


def _fit_cylindrical(mesh: Mesh) -> dict[str, object]:
    """The Z axis through the center, v spanning the height."""
    lo, _, center, size = _bounds(mesh)
    return {"origin": (float(center[0]), float(center[1]), float(lo[2])), "height": max(float(size[2]), 1e-300)}


def _fit_projective(mesh: Mesh) -> dict[str, object]:
    """An orthographic view down -Z framing the mesh."""
    _, hi, center, size = _bounds(mesh)
    diag = float(np.linalg.norm(size)) or 1.0
    aspect = float(size[0] / size[1]) if size[1] > 0 and size[0] > 0 else 1.0
    return {
        "position": (float(center[0]), float(center[1]), float(hi[2] + diag)),
        "target": tuple(float(x) for x in center),
        "extent": float(size[1]) or diag,
        "aspect": aspect,
    }


POINT_PROJECTIONS: dict[str, PointProjection] = {
    "planar": PointProjection(
        PlanarSpec,
        lambda q, c: planar_uv(q, c.origin, c.rotate, c.axes, c.scale, c.offset),
        lambda mesh, c: planar(mesh, c.origin, c.rotate, c.axes, c.scale, c.offset),
        _fit_planar,
    ),
    "cylindrical": PointProjection(
        CylindricalSpec,
        lambda q, c: cylindrical_uv(q, c.axis, c.origin, c.height, c.alpha, c.offset),
        lambda mesh, c: cylindrical(mesh, c.axis, c.origin, c.height, c.alpha, c.offset),
        _fit_cylindrical,
        lambda c: c.alpha,
    ),
    "spherical": PointProjection(
        SphericalSpec,
        lambda q, c: spherical_uv(q, c.center, c.up),
        lambda mesh, c: spherical(mesh, c.center, c.up),
        lambda mesh: {"center": tuple(float(x) for x in _bounds(mesh)[2])},
        lambda c: 1.0,
    ),
    "projective": PointProjection(
        ProjectiveSpec,
        lambda q, c: projective_uv(q, c.position, c.target, c.up, None if c.extent else c.fov, c.extent, c.aspect)[0],
        lambda mesh, c: projective(mesh, c.position, c.target, c.up, c.fov, c.extent, c.aspect),
        _fit_projective,
    ),
}
"""Every projection of positions by name (`box` projects by the normal too: box_uv, box)."""


def fitted_parameters(mesh: Mesh, method: str) -> dict[str, object]:
    """The parameters that fit projection `method`'s default frame to the mesh's bounds, so its UVs fill
    the unit square; none for methods that are no such projection."""
    return POINT_PROJECTIONS[method].fit(mesh) if method in POINT_PROJECTIONS else {}

"""Views of the job's scene through a camera: ray-cast with Embree (the job's RayScene), shaded with the
meshes' own texture graphs (as light-map bounces read them), averaged over each pixel's samples.

Per pixel: `alpha` is the share of its samples that hit; every other quantity is the mean over the
samples that hit (0 where none did), so an image composites as straight (unpremultiplied) alpha.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from texbake.bake.lightmap import SceneShading
from texbake.raytrace.camera import Camera
from texbake.raytrace.scene import RayScene


@dataclass(frozen=True)
class View:
    """A rendered view, each array (H, W, ...) with row 0 at the top.

    alpha : (H, W) coverage in [0, 1]
    albedo : (H, W, 3) linear
    normal : (H, W, 3) world shading normal facing the camera (unit where covered)
    depth : (H, W) distance along the view direction from the camera's plane (orthographic) or
        along the ray (perspective)
    position : (H, W, 3) world position
    """

    alpha: np.ndarray
    albedo: np.ndarray
    normal: np.ndarray
    depth: np.ndarray
    position: np.ndarray


def render_view(
    scene: RayScene,
    shading: SceneShading | None,
    camera: Camera,
    width: int,
    height: int,
    supersample: int = 1,
    albedo: bool = True,
    normals: np.ndarray | None = None,
    adaptive: bool = False,
) -> View:
    """Ray-cast one view; `shading` gives albedo (None or `albedo=False`: white).

    normals : (V, 3) the scene's vertex normals, in its vertex order (default: the shading's, else the
        area-weighted face normals)
    adaptive : trace every pixel's center first and supersample only the pixels at an edge: where the
        3 x 3 pixels around it do not all hit or all miss, or span more than 16 pixels of depth
        (coverage is all that supersampling changes inside a smooth surface)
    """
    if normals is None:
        normals = shading.normals if shading is not None else _vertex_normals(scene)
    normals = np.ascontiguousarray(normals, np.float32)
    if not adaptive or supersample == 1:
        return _render(scene, shading, camera, width, height, supersample, albedo, normals, None)
    first = _render(scene, shading, camera, width, height, 1, albedo, normals, None)
    edge = _edges(first, float(np.max(camera.pixel_size(height, first.depth))))
    pixels = np.flatnonzero(edge.ravel())
    if len(pixels) == 0:
        return first
    fine = _render(scene, shading, camera, width, height, supersample, albedo, normals, pixels)
    out = {}
    for name in ("alpha", "albedo", "normal", "depth", "position"):
        whole = getattr(first, name).copy()
        flat = whole.reshape(width * height, -1)
        flat[pixels] = getattr(fine, name).reshape(len(pixels), -1)
        out[name] = whole
    return View(**out)


def _edges(view: View, pixel: float) -> np.ndarray:
    """(H, W) bool: pixels whose 3 x 3 neighbourhood mixes hits and misses, or jumps more than 16 pixels in
    depth (an occluding edge in front of a surface; smooth surfaces seen at a grazing angle stay below it)."""
    from scipy.ndimage import maximum_filter, minimum_filter

    hit = view.alpha > 0
    mixed = maximum_filter(hit, 3) != minimum_filter(hit, 3)
    depth = np.where(hit, view.depth, np.nan)
    lo = minimum_filter(np.where(hit, depth, np.inf), 3)
    hi = maximum_filter(np.where(hit, depth, -np.inf), 3)
    return mixed | (hit & (hi - lo > 16 * pixel))


def _render(
    scene: RayScene,
    shading: SceneShading | None,
    camera: Camera,
    width: int,
    height: int,
    supersample: int,
    albedo: bool,
    normals: np.ndarray,
    pixels: np.ndarray | None,
) -> View:
    """Trace the pixels (all, or `pixels`) with s x s samples each and resolve them."""
    origins, directions = camera.rays(width, height, supersample, pixels)
    hits = scene.intersect(origins, directions)
    s2 = supersample * supersample
    _, _, forward = camera.basis()
    orthographic = camera.projection == "orthographic"
    alpha, normal, depth, position = _resolve(
        scene.positions,
        scene.faces,
        normals,
        hits.face,
        hits.bary,
        hits.t,
        origins,
        directions,
        np.asarray(forward, np.float32),
        orthographic,
        s2,
    )
    count = len(alpha)
    color = np.ones((count, 3), np.float32) * (alpha > 0)[:, None]
    if shading is not None and albedo:
        hit = np.flatnonzero(hits.hit)
        if len(hit):
            face, bary = hits.face[hit], hits.bary[hit].astype(np.float64)
            wi = directions[hit].astype(np.float64)
            p, nrm, ng = shading.hit_frame(face, bary, wi)
            footprint = _footprint(camera, height * supersample, wi, ng, hits.t[hit].astype(np.float64))
            values = np.zeros((len(origins), 3))
            values[hit] = shading.albedo(hits.mesh[hit], face, bary, p, nrm, dposition=footprint)
            color = (values.reshape(-1, s2, 3).sum(axis=1) / np.maximum(alpha * s2, 1)[:, None]).astype(np.float32)
    shape = (height, width) if pixels is None else (count,)
    return View(
        alpha=alpha.reshape(shape),
        albedo=color.reshape(*shape, 3),
        normal=normal.reshape(*shape, 3),
        depth=depth.reshape(shape),
        position=position.reshape(*shape, 3),
    )


def _footprint(camera: Camera, rows: int, wi: np.ndarray, ng: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(N, 6) world footprint (dP/dx, dP/dy) of one sample step at each hit: the ray differentials (one
    sample apart along the image's x and y) carried to the hit's plane (Igehy 1999)."""
    right, up, _ = camera.basis()
    size = np.asarray(camera.pixel_size(rows, t), np.float64).reshape(-1, 1)
    cos = (ng * wi).sum(axis=1, keepdims=True)
    cos = np.where(np.abs(cos) > 1e-6, cos, np.copysign(1e-6, cos))
    out = []
    for axis in (right, up):
        d = size * axis  # the neighbour ray's offset on the plane through the hit facing the camera
        out.append(d - (d * ng).sum(axis=1, keepdims=True) / cos * wi)
    return np.concatenate(out, axis=1)


def _vertex_normals(scene: RayScene) -> np.ndarray:
    """Per scene vertex: the area-weighted mean of its faces' normals (when no shading is given)."""
    p = scene.positions.astype(np.float64)
    tri = p[scene.faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    out = np.zeros_like(p)
    for k in range(3):
        np.add.at(out, scene.faces[:, k], fn)
    return out / np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-30)


@numba.njit(cache=True, parallel=True)
def _resolve(positions, faces, normals, face, bary, t, origins, directions, forward, orthographic, s2):
    """Per pixel (s2 consecutive rays): coverage, and the mean over hits of the interpolated normal (turned
    toward the camera, renormalized), the depth and the position."""
    n = face.shape[0] // s2
    alpha = np.zeros(n, np.float32)
    normal = np.zeros((n, 3), np.float32)
    depth = np.zeros(n, np.float32)
    position = np.zeros((n, 3), np.float32)
    for px in numba.prange(n):
        cnt = 0
        nx = ny = nz = dd = qx = qy = qz = 0.0
        for r in range(px * s2, (px + 1) * s2):
            f = face[r]
            if f < 0:
                continue
            cnt += 1
            u, v = bary[r, 0], bary[r, 1]
            w = 1.0 - u - v
            i0, i1, i2 = faces[f, 0], faces[f, 1], faces[f, 2]
            hx = w * positions[i0, 0] + u * positions[i1, 0] + v * positions[i2, 0]
            hy = w * positions[i0, 1] + u * positions[i1, 1] + v * positions[i2, 1]
            hz = w * positions[i0, 2] + u * positions[i1, 2] + v * positions[i2, 2]
            mx = w * normals[i0, 0] + u * normals[i1, 0] + v * normals[i2, 0]
            my = w * normals[i0, 1] + u * normals[i1, 1] + v * normals[i2, 1]
            mz = w * normals[i0, 2] + u * normals[i1, 2] + v * normals[i2, 2]
            if mx * directions[r, 0] + my * directions[r, 1] + mz * directions[r, 2] > 0:
                mx, my, mz = -mx, -my, -mz
            length = np.sqrt(mx * mx + my * my + mz * mz)
            if length > 1e-20:
                mx, my, mz = mx / length, my / length, mz / length
            nx += mx
            ny += my
            nz += mz
            if orthographic:
                dd += (
                    (hx - origins[r, 0]) * forward[0]
                    + (hy - origins[r, 1]) * forward[1]
                    + (hz - origins[r, 2]) * forward[2]
                )
            else:
                dd += t[r]
            qx += hx
            qy += hy
            qz += hz
        if cnt:
            alpha[px] = cnt / s2
            length = np.sqrt(nx * nx + ny * ny + nz * nz)
            if length > 1e-20:
                normal[px, 0], normal[px, 1], normal[px, 2] = nx / length, ny / length, nz / length
            depth[px] = dd / cnt
            position[px, 0], position[px, 1], position[px, 2] = qx / cnt, qy / cnt, qz / cnt
    return alpha, normal, depth, position

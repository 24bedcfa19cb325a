"""Sample patterns and ray generation for ray-traced bakers.

Randomness is seeded per texel, never per thread or per chunk: texel k's
samples are the job's base pattern (a scrambled Sobol' point set, or plain
random points) shifted by a Cranley-Patterson rotation hashed from
(seed, k). The same config therefore gives the same rays, whatever the
chunking or thread count.

Directions are cosine-weighted over the hemisphere around the normal
(Malley's method: uniform points on the disc, lifted), with the tangent
frame of Duff et al. 2017 ("Building an Orthonormal Basis, Revisited").
"""

from __future__ import annotations

import numba
import numpy as np

from texbake.raytrace.rng import hash64


def base_pattern(samples: int, sampler: str = "sobol", seed: int = 0, dims: int = 2) -> np.ndarray:
    """(samples, dims) points in [0, 1)^dims shared by all texels (before each texel's shift)."""
    if sampler == "sobol":
        from scipy.stats import qmc

        engine = qmc.Sobol(d=dims, scramble=True, seed=seed)
        m = int(np.ceil(np.log2(max(samples, 1))))
        return engine.random_base2(m)[:samples]
    return np.random.default_rng(seed).random((samples, dims))


@numba.njit(cache=True, inline="always")
def _unit(x: np.uint64) -> float:
    return float(x >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@numba.njit(cache=True, inline="always")
def cosine_direction(u1, u2):
    """Local direction (x, y, z), z up, with density cos(theta) / pi."""
    r = np.sqrt(u1)
    phi = 2.0 * np.pi * u2
    return r * np.cos(phi), r * np.sin(phi), np.sqrt(max(0.0, 1.0 - u1))


@numba.njit(cache=True, inline="always")
def _frame(nx, ny, nz):
    """Tangent (x, y, z) and bitangent (x, y, z) of a unit normal (Duff et al. 2017)."""
    sign = 1.0 if nz >= 0.0 else -1.0
    a = -1.0 / (sign + nz)
    b = nx * ny * a
    return 1.0 + sign * nx * nx * a, sign * b, -sign * nx, b, sign + ny * ny * a, -ny


@numba.njit(cache=True, nogil=True)
def hemisphere_rays(position, normal, offset_normal, texel_ids, pattern, seed, epsilon, origins, directions):
    """Cosine-weighted rays, `samples` per texel, texel-major.

    Parameters
    ----------
    position, normal, offset_normal : (T, 3) float32
        Sample point, the hemisphere's axis (unit), and the direction the
        origin is pushed off the surface (unit, geometric).
    texel_ids : (T,) int64
        Global texel index: seeds each texel's rotation of the pattern.
    pattern : (S, 2) float64
    origins, directions : (T * S, 3) float32, written.
    """
    t_count = position.shape[0]
    s_count = pattern.shape[0]
    # Serial and GIL-free: callers run one batch per worker thread.
    for k in range(t_count):
        h = hash64(np.uint64(texel_ids[k]) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(seed))
        shift_u = _unit(h)
        shift_v = _unit(hash64(h))
        nx, ny, nz = np.float64(normal[k, 0]), np.float64(normal[k, 1]), np.float64(normal[k, 2])
        tx, ty, tz, bx, by, bz = _frame(nx, ny, nz)
        ox = position[k, 0] + epsilon * offset_normal[k, 0]
        oy = position[k, 1] + epsilon * offset_normal[k, 1]
        oz = position[k, 2] + epsilon * offset_normal[k, 2]
        for s in range(s_count):
            u1 = pattern[s, 0] + shift_u
            u2 = pattern[s, 1] + shift_v
            u1 = u1 - 1.0 if u1 >= 1.0 else u1
            u2 = u2 - 1.0 if u2 >= 1.0 else u2
            x, y, z = cosine_direction(u1, u2)
            r = k * s_count + s
            origins[r, 0], origins[r, 1], origins[r, 2] = ox, oy, oz
            directions[r, 0] = x * tx + y * bx + z * nx
            directions[r, 1] = x * ty + y * by + z * ny
            directions[r, 2] = x * tz + y * bz + z * nz


@numba.njit(cache=True)
def orthonormal_frames(normals):
    """Tangents (N, 3) and bitangents (N, 3) of unit normals (N, 3), as the ray generators build them."""
    t = np.empty((normals.shape[0], 3))
    b = np.empty((normals.shape[0], 3))
    for k in range(normals.shape[0]):
        t[k, 0], t[k, 1], t[k, 2], b[k, 0], b[k, 1], b[k, 2] = _frame(normals[k, 0], normals[k, 1], normals[k, 2])
    return t, b


@numba.njit(cache=True)
def cosine_directions(points):
    """(N, 2) points in [0, 1)^2 -> (N, 3) local directions around +z, density cos(theta) / pi."""
    out = np.empty((points.shape[0], 3))
    for k in range(points.shape[0]):
        out[k, 0], out[k, 1], out[k, 2] = cosine_direction(points[k, 0], points[k, 1])
    return out


@numba.njit(cache=True, nogil=True)
def cosine_about(normals, points):
    """(N, 3) world directions, cosine-weighted about unit normals (N, 3), from points (N, 2) in [0, 1)^2
    (the frame and mapping of `hemisphere_rays`)."""
    out = np.empty((normals.shape[0], 3))
    for k in range(normals.shape[0]):
        tx, ty, tz, bx, by, bz = _frame(normals[k, 0], normals[k, 1], normals[k, 2])
        x, y, z = cosine_direction(points[k, 0], points[k, 1])
        out[k, 0] = x * tx + y * bx + z * normals[k, 0]
        out[k, 1] = x * ty + y * by + z * normals[k, 1]
        out[k, 2] = x * tz + y * bz + z * normals[k, 2]
    return out


@numba.njit(cache=True, nogil=True)
def rotated_points(pattern, shift, samples, paths, dim, count):
    """(len(paths), count) numbers in [0, 1): dimensions dim .. dim + count - 1 of the base `pattern`
    (S, D) point `path % samples`, rotated by `shift` (T, D) of texel `path // samples`, modulo 1."""
    out = np.empty((paths.shape[0], count))
    for k in range(paths.shape[0]):
        s, t = paths[k] % samples, paths[k] // samples
        for c in range(count):
            v = pattern[s, dim + c] + shift[t, dim + c]
            out[k, c] = v - 1.0 if v >= 1.0 else v
    return out

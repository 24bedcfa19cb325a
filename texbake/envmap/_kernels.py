"""Compiled kernels of the environment maps: every projection's direction <-> image mapping, seamless
bilinear lookups, solid-angle-integrating resampling, SH9 projection and GGX prefiltering.

Conventions (docs/envmaps.md):
- Directions are in the map's canonical frame: right-handed, +Y up (the pole), as OIIO's lat-long.
- Image coordinates (f, s, t): face f, s in [0, 1] left to right, t in [0, 1] top to bottom
  (row = t * H, texel centers at (i + 0.5) / W).
- Faces are padded by one texel on every side (`pad_faces`), filled across the projection's own
  seams (the cube's edges, the lat-long's wrap and poles, the octahedron's folds), so a bilinear
  lookup never clamps at a seam.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# Projection ids; texbake.envmap.projections names them.
LATLONG, CUBE, MIRRORBALL, ANGULAR, DUALPARABOLOID, OCTAHEDRAL, EQUAL_AREA = range(7)


# Direction -> image -------------------------------------------------------------------------


@numba.njit(cache=True, inline="always")
def _rotate(m: np.ndarray, x: float, y: float, z: float) -> tuple[float, float, float]:
    """m (3, 3) times the vector (x, y, z)."""
    return (
        m[0, 0] * x + m[0, 1] * y + m[0, 2] * z,
        m[1, 0] * x + m[1, 1] * y + m[1, 2] * z,
        m[2, 0] * x + m[2, 1] * y + m[2, 2] * z,
    )


@numba.njit(cache=True, inline="always")
def _cube_from(x: float, y: float, z: float) -> tuple[int, float, float]:
    """OpenGL's cube-map face table: face (+X -X +Y -Y +Z -Z), sc, tc over the major axis."""
    ax, ay, az = abs(x), abs(y), abs(z)
    if ax >= ay and ax >= az:
        f, ma, sc, tc = (0, ax, -z, -y) if x > 0 else (1, ax, z, -y)
    elif ay >= az:
        f, ma, sc, tc = (2, ay, x, z) if y > 0 else (3, ay, x, -z)
    else:
        f, ma, sc, tc = (4, az, x, -y) if z > 0 else (5, az, -x, -y)
    return f, 0.5 * (sc / ma + 1.0), 0.5 * (tc / ma + 1.0)


@numba.njit(cache=True)
def _equal_area_square(x: float, y: float, z: float) -> tuple[float, float]:
    """pbrt-v4's EqualAreaSphereToSquare (Clarberg 2008) with the pole on z: (u, v) in [0, 1]^2."""
    ax, ay, az = abs(x), abs(y), abs(z)
    r = math.sqrt(max(1.0 - az, 0.0))
    a, b = max(ax, ay), min(ax, ay)
    phi = math.atan2(b, a) * 2.0 / math.pi if a > 0 else 0.0
    if ax < ay:
        phi = 1.0 - phi
    v = phi * r
    u = r - v
    if z < 0:
        u, v = 1.0 - v, 1.0 - u
    u = math.copysign(u, x)
    v = math.copysign(v, y)
    return 0.5 * (u + 1.0), 0.5 * (v + 1.0)


@numba.njit(cache=True)
def from_direction(proj: int, x: float, y: float, z: float) -> tuple[int, float, float]:
    """(face, s, t) of a unit direction."""
    if proj == LATLONG:
        return 0, 0.5 - math.atan2(x, z) / (2.0 * math.pi), math.acos(min(max(y, -1.0), 1.0)) / math.pi
    if proj == CUBE:
        return _cube_from(x, y, z)
    if proj == MIRRORBALL:
        # The ball seen from +Z (camera looking down -Z): its normal halves view and reflection.
        nx, ny, nz = x, y, z + 1.0
        n = math.sqrt(nx * nx + ny * ny + nz * nz)
        if n < 1e-12:
            return 0, 1.0, 0.5
        return 0, 0.5 * (nx / n + 1.0), 0.5 * (1.0 - ny / n)
    if proj == ANGULAR:
        # Debevec's light probe: the distance from the center is the angle from -Z, over pi.
        r = math.acos(min(max(-z, -1.0), 1.0)) / math.pi
        q = math.sqrt(x * x + y * y)
        a, b = (r * x / q, r * y / q) if q > 1e-12 else (0.0, 0.0)
        return 0, 0.5 * (a + 1.0), 0.5 * (1.0 - b)
    if proj == DUALPARABOLOID:
        # Face 0 holds z >= 0, face 1 z < 0 (mirrored in x so both read unmirrored from inside).
        if z >= 0:
            return 0, 0.5 * (x / (1.0 + z) + 1.0), 0.5 * (1.0 - y / (1.0 + z))
        return 1, 0.5 * (-x / (1.0 - z) + 1.0), 0.5 * (1.0 - y / (1.0 - z))
    if proj == OCTAHEDRAL:
        # Cigolle et al. 2014 with the pole on +Y: the upper hemisphere is the inner diamond; s -> +x, t -> +z.
        n = abs(x) + abs(y) + abs(z)
        a, b = x / n, z / n
        if y < 0:
            a, b = math.copysign(1.0 - abs(b), a), math.copysign(1.0 - abs(a), b)
        return 0, 0.5 * (a + 1.0), 0.5 * (b + 1.0)
    s, t = _equal_area_square(x, z, y)
    return 0, s, t


# Image -> direction -------------------------------------------------------------------------


@numba.njit(cache=True)
def _cube_to(f: int, s: float, t: float) -> tuple[float, float, float]:
    sc, tc = 2.0 * s - 1.0, 2.0 * t - 1.0
    if f == 0:
        x, y, z = 1.0, -tc, -sc
    elif f == 1:
        x, y, z = -1.0, -tc, sc
    elif f == 2:
        x, y, z = sc, 1.0, tc
    elif f == 3:
        x, y, z = sc, -1.0, -tc
    elif f == 4:
        x, y, z = sc, -tc, 1.0
    else:
        x, y, z = -sc, -tc, -1.0
    n = math.sqrt(x * x + y * y + z * z)
    return x / n, y / n, z / n


@numba.njit(cache=True)
def _equal_area_sphere(s: float, t: float) -> tuple[float, float, float]:
    """pbrt-v4's EqualAreaSquareToSphere (pole on z) of (s, t) in [0, 1]^2."""
    u, v = 2.0 * s - 1.0, 2.0 * t - 1.0
    up, vp = abs(u), abs(v)
    sd = 1.0 - (up + vp)
    d = abs(sd)
    r = 1.0 - d
    phi = (math.pi / 4.0) * ((vp - up) / r + 1.0) if r > 0 else math.pi / 4.0
    z = math.copysign(1.0 - r * r, sd)
    cp = math.copysign(math.cos(phi), u)
    sp = math.copysign(math.sin(phi), v)
    k = r * math.sqrt(max(2.0 - r * r, 0.0))
    return cp * k, sp * k, z


@numba.njit(cache=True)
def to_direction(proj: int, f: int, s: float, t: float) -> tuple[float, float, float, bool]:
    """Unit direction of image point (f, s, t), and whether the point lies on the map."""
    if proj == LATLONG:
        theta, phi = t * math.pi, (0.5 - s) * 2.0 * math.pi
        st = math.sin(theta)
        return st * math.sin(phi), math.cos(theta), st * math.cos(phi), True
    if proj == CUBE:
        x, y, z = _cube_to(f, s, t)
        return x, y, z, True
    a, b = 2.0 * s - 1.0, 1.0 - 2.0 * t
    r2 = a * a + b * b
    if proj == MIRRORBALL:
        if r2 > 1.0:
            return 0.0, 0.0, 1.0, False
        nz = math.sqrt(1.0 - r2)
        return 2.0 * nz * a, 2.0 * nz * b, 2.0 * nz * nz - 1.0, True
    if proj == ANGULAR:
        if r2 > 1.0:
            return 0.0, 0.0, 1.0, False
        r = math.sqrt(r2)
        theta = r * math.pi
        k = math.sin(theta) / r if r > 1e-12 else math.pi
        return a * k, b * k, -math.cos(theta), True
    if proj == DUALPARABOLOID:
        # Outside the disc the formula continues onto the other hemisphere: still a direction.
        z = (1.0 - r2) / (1.0 + r2)
        x, y = a * (1.0 + z), b * (1.0 + z)
        if f == 1:
            x, z = -x, -z
        return x, y, z, r2 <= 1.0
    if proj == OCTAHEDRAL:
        a, b = 2.0 * s - 1.0, 2.0 * t - 1.0
        y = 1.0 - abs(a) - abs(b)
        if y < 0:
            a, b = math.copysign(1.0 - abs(b), a), math.copysign(1.0 - abs(a), b)
        n = math.sqrt(a * a + y * y + b * b)
        return a / n, y / n, b / n, True
    x, z, y = _equal_area_sphere(s, t)
    return x, y, z, True


@numba.njit(cache=True)
def solid_angle_density(proj: int, f: int, s: float, t: float) -> float:
    """dOmega / (ds dt) at an image point: the texel's solid angle is this over (W * H)."""
    if proj == LATLONG:
        return 2.0 * math.pi * math.pi * math.sin(t * math.pi)
    if proj == CUBE:
        a, b = 2.0 * s - 1.0, 2.0 * t - 1.0
        return 4.0 / (1.0 + a * a + b * b) ** 1.5
    if proj == EQUAL_AREA:
        return 4.0 * math.pi
    # Disc projections by their radius r in the unit disc (a, b) = (2s - 1, 1 - 2t): dA(a, b) = 4 ds dt.
    a, b = 2.0 * s - 1.0, 1.0 - 2.0 * t
    r2 = a * a + b * b
    if proj == MIRRORBALL:
        return 16.0 if r2 <= 1.0 else 0.0  # theta = 2 asin(r): Omega(r) = 4 pi r^2, uniform in area
    if proj == ANGULAR:
        r = math.sqrt(r2)
        return 4.0 * math.pi * (math.sin(math.pi * r) / r if r > 1e-9 else math.pi) if r <= 1.0 else 0.0
    if proj == DUALPARABOLOID:
        return 16.0 / (1.0 + r2) ** 2 if r2 <= 1.0 else 0.0
    # Central differences of the mapping, clamped inside the unit square.
    h = 1e-4
    s0, s1 = max(s - h, 0.0), min(s + h, 1.0)
    t0, t1 = max(t - h, 0.0), min(t + h, 1.0)
    ax, ay, az, _ = to_direction(proj, f, s1, t)
    bx, by, bz, _ = to_direction(proj, f, s0, t)
    cx, cy, cz, _ = to_direction(proj, f, s, t1)
    dx, dy, dz, _ = to_direction(proj, f, s, t0)
    ux, uy, uz = (ax - bx) / (s1 - s0), (ay - by) / (s1 - s0), (az - bz) / (s1 - s0)
    vx, vy, vz = (cx - dx) / (t1 - t0), (cy - dy) / (t1 - t0), (cz - dz) / (t1 - t0)
    wx, wy, wz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    return math.sqrt(wx * wx + wy * wy + wz * wz)


@numba.njit(cache=True)
def texel_solid_angle(proj: int, f: int, i: int, j: int, w: int, h: int) -> float:
    """Solid angle of texel (i, j) of face f: exact for lat-long rows and cube texels, else the density at
    its center times its area (0 when its center is off the map)."""
    if proj == LATLONG:
        return 2.0 * math.pi / w * (math.cos(j * math.pi / h) - math.cos((j + 1) * math.pi / h))
    if proj == CUBE:
        a0, a1 = 2.0 * i / w - 1.0, 2.0 * (i + 1) / w - 1.0
        b0, b1 = 2.0 * j / h - 1.0, 2.0 * (j + 1) / h - 1.0
        return _corner(a0, b0) - _corner(a0, b1) - _corner(a1, b0) + _corner(a1, b1)
    s, t = (i + 0.5) / w, (j + 0.5) / h
    if not to_direction(proj, f, s, t)[3]:
        return 0.0
    return solid_angle_density(proj, f, s, t) / (w * h)


@numba.njit(cache=True)
def _corner(x: float, y: float) -> float:
    """Solid angle of the rectangle (0, 0)-(x, y) on the plane z = 1 seen from the origin (signed)."""
    return math.atan2(x * y, math.sqrt(x * x + y * y + 1.0))


# Padding across seams ----------------------------------------------------------------------


@numba.njit(cache=True)
def _clamped_bilinear(face: np.ndarray, s: float, t: float, out: np.ndarray) -> None:
    """Bilinear lookup of an unpadded (H, W, C) face, clamped at its edges."""
    h, w, c = face.shape
    x = min(max(s * w - 0.5, 0.0), w - 1.0)
    y = min(max(t * h - 0.5, 0.0), h - 1.0)
    i0, j0 = int(x), int(y)
    i1, j1 = min(i0 + 1, w - 1), min(j0 + 1, h - 1)
    fx, fy = x - i0, y - j0
    for k in range(c):
        top = face[j0, i0, k] * (1 - fx) + face[j0, i1, k] * fx
        bottom = face[j1, i0, k] * (1 - fx) + face[j1, i1, k] * fx
        out[k] = top * (1 - fy) + bottom * fy


@numba.njit(cache=True)
def fill_off_map(proj: int, faces: np.ndarray) -> np.ndarray:
    """A copy of the faces whose texels off the map (outside a disc) repeat the disc's rim along their radius,
    so lookups at the rim never blend in what lies outside."""
    nf, h, w, c = faces.shape
    out = faces.copy()
    for f in range(nf):
        for j in range(h):
            for i in range(w):
                s, t = (i + 0.5) / w, (j + 0.5) / h
                if to_direction(proj, f, s, t)[3]:
                    continue
                a, b = 2.0 * s - 1.0, 2.0 * t - 1.0
                r = math.sqrt(a * a + b * b)
                # The last texel center inside the disc on this radius.
                k = 1.0
                while k > 0:
                    ii = int((a / r * k + 1.0) * 0.5 * w)
                    jj = int((b / r * k + 1.0) * 0.5 * h)
                    ii, jj = min(max(ii, 0), w - 1), min(max(jj, 0), h - 1)
                    if to_direction(proj, f, (ii + 0.5) / w, (jj + 0.5) / h)[3]:
                        out[f, j, i] = faces[f, jj, ii]
                        break
                    k -= 0.5 / w
    return out


@numba.njit(cache=True)
def pad_faces(proj: int, faces: np.ndarray) -> np.ndarray:
    """(F, H + 2, W + 2, C) float32: the faces with a one-texel border taken across each seam."""
    nf, h, w, c = faces.shape
    out = np.zeros((nf, h + 2, w + 2, c), np.float32)
    out[:, 1:-1, 1:-1] = faces
    tmp = np.zeros(c)
    for f in range(nf):
        for j in range(-1, h + 1):
            for i in range(-1, w + 1):
                if 0 <= i < w and 0 <= j < h:
                    continue
                if proj == CUBE:
                    # The border texel's center lies on the face's plane beyond its edge: its direction
                    # falls in the neighbouring face, read there.
                    x, y, z = _cube_to(f, (i + 0.5) / w, (j + 0.5) / h)
                    g, s, t = _cube_from(x, y, z)
                    _clamped_bilinear(faces[g], s, t, tmp)
                    out[f, j + 1, i + 1] = tmp
                    continue
                ii, jj = i, j
                if proj == LATLONG:
                    # Across a pole: the same row, half a turn away; across u = 0 / 1: wrap.
                    if jj < 0 or jj >= h:
                        jj = 0 if jj < 0 else h - 1
                        ii += w // 2
                    ii %= w
                elif proj == OCTAHEDRAL:
                    # The square's edges fold onto themselves, mirrored about their midpoints.
                    if jj < 0 or jj >= h:
                        jj = 0 if jj < 0 else h - 1
                        ii = w - 1 - ii
                    if ii < 0 or ii >= w:
                        ii = 0 if ii < 0 else w - 1
                        jj = h - 1 - jj
                ii, jj = min(max(ii, 0), w - 1), min(max(jj, 0), h - 1)
                out[f, j + 1, i + 1] = faces[f, jj, ii]
    return out


# Lookups -----------------------------------------------------------------------------------


@numba.njit(cache=True)
def bilinear(padded: np.ndarray, f: int, s: float, t: float, weight: float, out: np.ndarray) -> None:
    """out += weight * the bilinear lookup of padded face f at (s, t)."""
    _, hp, wp, c = padded.shape
    x = min(max(s * (wp - 2) + 0.5, 0.0), wp - 1.000001)
    y = min(max(t * (hp - 2) + 0.5, 0.0), hp - 1.000001)
    i0, j0 = int(x), int(y)
    fx, fy = x - i0, y - j0
    w00, w10 = (1 - fx) * (1 - fy) * weight, fx * (1 - fy) * weight
    w01, w11 = (1 - fx) * fy * weight, fx * fy * weight
    for k in range(c):
        out[k] += (
            padded[f, j0, i0, k] * w00
            + padded[f, j0, i0 + 1, k] * w10
            + padded[f, j0 + 1, i0, k] * w01
            + padded[f, j0 + 1, i0 + 1, k] * w11
        )


@numba.njit(cache=True, parallel=True)
def lookup(proj: int, padded: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """(N, C) float32 bilinear lookups of unit directions (N, 3)."""
    n, c = dirs.shape[0], padded.shape[3]
    out = np.zeros((n, c), np.float32)
    for i in numba.prange(n):
        acc = np.zeros(c)
        f, s, t = from_direction(proj, dirs[i, 0], dirs[i, 1], dirs[i, 2])
        bilinear(padded, f, s, t, 1.0, acc)
        out[i] = acc
    return out


@numba.njit(cache=True)
def to_image_many(proj: int, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """from_direction over (N, 3) directions: face (N,), s (N,), t (N,)."""
    n = dirs.shape[0]
    face, s, t = np.zeros(n, np.int64), np.zeros(n), np.zeros(n)
    for i in range(n):
        face[i], s[i], t[i] = from_direction(proj, dirs[i, 0], dirs[i, 1], dirs[i, 2])
    return face, s, t


@numba.njit(cache=True)
def to_direction_many(proj: int, face: np.ndarray, s: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """to_direction over N image points: (N, 3) directions and (N,) on-map flags."""
    n = face.shape[0]
    out, valid = np.zeros((n, 3)), np.zeros(n, np.bool_)
    for i in range(n):
        out[i, 0], out[i, 1], out[i, 2], valid[i] = to_direction(proj, face[i], s[i], t[i])
    return out, valid


@numba.njit(cache=True, parallel=True)
def lookup_border_latlong(image: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """(N, C) bilinear lookups of a border-sampled lat-long (H, W, C), as OIIO's environment() reads
    every lat-long: texel (i, j) sits at s = i / (W - 1), t = j / (H - 1) (first and last rows on the
    poles, first and last columns on the seam)."""
    h, w, c = image.shape
    n = dirs.shape[0]
    out = np.zeros((n, c), np.float32)
    for q in numba.prange(n):
        _, s, t = from_direction(LATLONG, dirs[q, 0], dirs[q, 1], dirs[q, 2])
        x, y = min(max(s * (w - 1), 0.0), w - 1.0), min(max(t * (h - 1), 0.0), h - 1.0)
        i0, j0 = min(int(x), w - 2), min(int(y), h - 2)
        fx, fy = x - i0, y - j0
        for k in range(c):
            top = image[j0, i0, k] * (1 - fx) + image[j0, i0 + 1, k] * fx
            bottom = image[j0 + 1, i0, k] * (1 - fx) + image[j0 + 1, i0 + 1, k] * fx
            out[q, k] = top * (1 - fy) + bottom * fy
    return out


@numba.njit(cache=True, parallel=True)
def directions(proj: int, f: int, h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    """(H, W, 3) texel-center directions of face f and (H, W) whether each lies on the map."""
    out = np.zeros((h, w, 3))
    valid = np.zeros((h, w), np.bool_)
    for j in numba.prange(h):
        for i in range(w):
            x, y, z, ok = to_direction(proj, f, (i + 0.5) / w, (j + 0.5) / h)
            out[j, i, 0], out[j, i, 1], out[j, i, 2], valid[j, i] = x, y, z, ok
    return out, valid


@numba.njit(cache=True, parallel=True)
def solid_angles(proj: int, nf: int, h: int, w: int) -> np.ndarray:
    """(F, H, W) solid angle of every texel (texel_solid_angle)."""
    out = np.zeros((nf, h, w))
    for row in numba.prange(nf * h):
        f, j = row // h, row % h
        for i in range(w):
            out[f, j, i] = texel_solid_angle(proj, f, i, j, w, h)
    return out


@numba.njit(cache=True, parallel=True)
def resample(
    src_proj: int, padded: np.ndarray, rotation: np.ndarray, dst_proj: int, nf: int, h: int, w: int, max_grid: int
) -> np.ndarray:
    """(F, H, W, C) float32: each output texel the average over its solid angle of the source.

    An output texel covering k source texels averages an n x n grid of stratified bilinear lookups,
    n = ceil(sqrt(k) - 1/2) (at most `max_grid`), weighted by solid angle; n = 1 is a bilinear lookup
    at its center. `rotation` (3, 3) takes output directions to the source's frame. Texels off the
    map (outside a mirror ball's disc) are 0.
    """
    _, hs, ws, c = padded.shape
    src_texels = (hs - 2) * (ws - 2)
    out = np.zeros((nf, h, w, c), np.float32)
    for row in numba.prange(nf * h):
        f, j = row // h, row % h
        acc = np.zeros(c)
        for i in range(w):
            s0, t0 = (i + 0.5) / w, (j + 0.5) / h
            x, y, z, ok = to_direction(dst_proj, f, s0, t0)
            if not ok:
                continue
            # Texels of the source under this texel: the ratio of their solid angles.
            rx, ry, rz = _rotate(rotation, x, y, z)
            g, s, t = from_direction(src_proj, rx, ry, rz)
            ratio = (solid_angle_density(dst_proj, f, s0, t0) / (w * h)) / max(
                solid_angle_density(src_proj, g, s, t) / src_texels, 1e-30
            )
            # A bilinear lookup's tent spans two texels: it alone covers up to 1.5 x 1.5 source texels.
            n = min(max(int(math.ceil(math.sqrt(ratio) - 0.5)), 1), max_grid)
            acc[:] = 0.0
            if n == 1:
                bilinear(padded, g, s, t, 1.0, acc)
            else:
                total = 0.0
                for b in range(n):
                    for a in range(n):
                        ss, tt = (i + (a + 0.5) / n) / w, (j + (b + 0.5) / n) / h
                        x, y, z, ok = to_direction(dst_proj, f, ss, tt)
                        if not ok:
                            continue
                        wgt = solid_angle_density(dst_proj, f, ss, tt) if dst_proj <= CUBE else 1.0
                        rx, ry, rz = _rotate(rotation, x, y, z)
                        g, s, t = from_direction(src_proj, rx, ry, rz)
                        bilinear(padded, g, s, t, wgt, acc)
                        total += wgt
                for k in range(c):
                    acc[k] /= max(total, 1e-30)
            for k in range(c):
                out[f, j, i, k] = acc[k]
    return out


# Spherical harmonics -----------------------------------------------------------------------


@numba.njit(cache=True)
def sh9_basis(x: float, y: float, z: float, out: np.ndarray) -> None:
    """The 9 real SH basis functions of degree <= 2 (Ramamoorthi & Hanrahan 2001's order)."""
    out[0] = 0.28209479177387814
    out[1] = 0.4886025119029199 * y
    out[2] = 0.4886025119029199 * z
    out[3] = 0.4886025119029199 * x
    out[4] = 1.0925484305920792 * x * y
    out[5] = 1.0925484305920792 * y * z
    out[6] = 0.31539156525252005 * (3.0 * z * z - 1.0)
    out[7] = 1.0925484305920792 * x * z
    out[8] = 0.5462742152960396 * (x * x - y * y)


@numba.njit(cache=True, parallel=True)
def sh9_project(proj: int, faces: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """(9, C) coefficients of the map's radiance, each texel weighted by its solid angle; the weights are
    normalized to 4 pi so a constant map projects exactly."""
    nf, h, w, c = faces.shape
    rows = nf * h
    partial = np.zeros((rows, 9, c + 1))
    for row in numba.prange(rows):
        f, j = row // h, row % h
        basis = np.zeros(9)
        acc = np.zeros((9, c))
        total = 0.0
        # A lat-long row shares one solid angle.
        row_omega = texel_solid_angle(proj, f, 0, j, w, h) if proj == LATLONG else 0.0
        for i in range(w):
            s, t = (i + 0.5) / w, (j + 0.5) / h
            x, y, z, ok = to_direction(proj, f, s, t)
            if not ok:
                continue
            rx, ry, rz = _rotate(rotation, x, y, z)
            d_omega = row_omega if proj == LATLONG else texel_solid_angle(proj, f, i, j, w, h)
            sh9_basis(rx, ry, rz, basis)
            for k in range(c):
                v = faces[f, j, i, k] * d_omega
                for m in range(9):
                    acc[m, k] += v * basis[m]
            total += d_omega
        partial[row, :, :c] = acc
        partial[row, 0, c] = total
    total = partial.sum(axis=0)
    scale = 4.0 * math.pi / total[0, c]
    return total[:, :c] * scale


@numba.njit(cache=True, parallel=True)
def convolve_cosine(
    dirs: np.ndarray, src_dirs: np.ndarray, src_radiance: np.ndarray, src_omega: np.ndarray
) -> np.ndarray:
    """(N, C) irradiance at normals dirs (N, 3): the sum over source texels of L max(n . w, 0) dOmega."""
    n, m, c = dirs.shape[0], src_dirs.shape[0], src_radiance.shape[1]
    out = np.zeros((n, c), np.float32)
    for i in numba.prange(n):
        acc = np.zeros(c)
        for k in range(m):
            cos = dirs[i, 0] * src_dirs[k, 0] + dirs[i, 1] * src_dirs[k, 1] + dirs[i, 2] * src_dirs[k, 2]
            if cos > 0:
                wgt = cos * src_omega[k]
                for ch in range(c):
                    acc[ch] += src_radiance[k, ch] * wgt
        out[i] = acc
    return out


# GGX prefiltering (split-sum IBL) ------------------------------------------------------------


@numba.njit(cache=True, inline="always", fastmath=True)
def _flat_rgb(buf: np.ndarray, offset: int, size: int, f: int, s: float, t: float) -> tuple[float, float, float]:
    """Bilinear RGB lookup in a padded cube level stored flat: 6 faces of (size + 2)^2 x 3."""
    side = size + 2
    x = min(max(s * size + 0.5, 0.0), side - 1.000001)
    y = min(max(t * size + 0.5, 0.0), side - 1.000001)
    i0, j0 = int(x), int(y)
    fx, fy = x - i0, y - j0
    a = offset + ((f * side + j0) * side + i0) * 3
    b = a + side * 3
    w00, w10, w01, w11 = (1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy
    r = buf[a] * w00 + buf[a + 3] * w10 + buf[b] * w01 + buf[b + 3] * w11
    g = buf[a + 1] * w00 + buf[a + 4] * w10 + buf[b + 1] * w01 + buf[b + 4] * w11
    bl = buf[a + 2] * w00 + buf[a + 5] * w10 + buf[b + 2] * w01 + buf[b + 5] * w11
    return r, g, bl


@numba.njit(cache=True, parallel=True, fastmath=True)
def ggx_filter(buf: np.ndarray, offsets: np.ndarray, sizes: np.ndarray, size: int, samples: np.ndarray) -> np.ndarray:
    """(6, size, size, 3) float32: one prefiltered cube level.

    buf, offsets, sizes : the padded RGB source cube mips stored flat (level l's faces at offsets[l],
    of sizes[l] texels a side); samples : (K, 5) local (x, y, z, weight, lod) of the level's
    importance samples about the normal (z), with N = V = R (Karis 2013).
    """
    top = len(sizes) - 1
    out = np.zeros((6, size, size, 3), np.float32)
    for row in numba.prange(6 * size):
        f, j = row // size, row % size
        for i in range(size):
            nx, ny, nz = _cube_to(f, (i + 0.5) / size, (j + 0.5) / size)
            # An orthonormal frame about n (Duff et al. 2017).
            sign = 1.0 if nz >= 0 else -1.0
            a = -1.0 / (sign + nz)
            b = nx * ny * a
            tx, ty, tz = 1.0 + sign * nx * nx * a, sign * b, -sign * nx
            bx, by, bz = b, sign + ny * ny * a, -ny
            r = g = bl = 0.0
            total = 0.0
            for q in range(samples.shape[0]):
                lx, ly, lz, wgt, lod = samples[q, 0], samples[q, 1], samples[q, 2], samples[q, 3], samples[q, 4]
                face, s, t = _cube_from(
                    lx * tx + ly * bx + lz * nx, lx * ty + ly * by + lz * ny, lx * tz + ly * bz + lz * nz
                )
                lod = min(lod, float(top))
                l0 = int(lod)
                fl = lod - l0
                r0, g0, b0 = _flat_rgb(buf, offsets[l0], sizes[l0], face, s, t)
                if fl > 0:
                    l1 = min(l0 + 1, top)
                    r1, g1, b1 = _flat_rgb(buf, offsets[l1], sizes[l1], face, s, t)
                    r0, g0, b0 = r0 + (r1 - r0) * fl, g0 + (g1 - g0) * fl, b0 + (b1 - b0) * fl
                r += r0 * wgt
                g += g0 * wgt
                bl += b0 * wgt
                total += wgt
            out[f, j, i, 0], out[f, j, i, 1], out[f, j, i, 2] = r / total, g / total, bl / total
    return out

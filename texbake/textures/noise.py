"""Lattice noises and their fractal sums, as compiled kernels over arrays of points.

- `perlin`: Ken Perlin's improved noise (SIGGRAPH 2002), with his permutation
  table, fade curve 6t^5 - 15t^4 + 10t^3 and 12-edge gradient set (hashed as in
  his reference code). Signed, about [-1, 1]. With seed 0 it equals his
  reference implementation; 2D points are evaluated at z = 0 (only the four
  z = 0 corners contribute there, so 2D is the 3D noise on that plane).
- `value`: hashed lattice values smoothed by a cubic B-spline, about [-1, 1].
- `simplex`: 2D/3D simplex noise (Gustavson's formulation, same permutation
  table and gradient set as `perlin`), about [-1, 1].

Fractal sums over octaves i = 0..n-1 at frequency lacunarity^i and amplitude
gain^i (gain = 1 / persistence): `fbm` sums the signed noise, `turbulence`
its absolute value. Band-limiting: an octave whose period falls below two
texel footprints (frequency * footprint >= 0.5 cycles per texel) is dropped;
from 0.25 cycles per texel it is faded out smoothly, so baked noise does not alias.
"""

from __future__ import annotations

import numba
import numpy as np

# Ken Perlin's permutation table (Improved Noise reference implementation, 2002).
PERLIN_PERMUTATION = np.array(
    """
151 160 137 91 90 15 131 13 201 95 96 53 194 233 7 225 140 36 103 30 69 142
8 99 37 240 21 10 23 190 6 148 247 120 234 75 0 26 197 62 94 252 219 203
117 35 11 32 57 177 33 88 237 149 56 87 174 20 125 136 171 168 68 175 74 165
71 134 139 48 27 166 77 146 158 231 83 111 229 122 60 211 133 230 220 105 92 41
55 46 245 40 244 102 143 54 65 25 63 161 1 216 80 73 209 76 132 187 208 89
18 169 200 196 135 130 116 188 159 86 164 100 109 198 173 186 3 64 52 217 226 250
124 123 5 202 38 147 118 126 255 82 85 212 207 206 59 227 47 16 58 17 182 189
28 42 223 183 170 213 119 248 152 2 44 154 163 70 221 153 101 155 167 43 172 9
129 22 39 253 19 98 108 110 79 113 224 232 178 185 112 104 218 246 97 228 251 34
242 193 238 210 144 12 191 179 162 241 81 51 145 235 249 14 239 107 49 192 214 31
181 199 106 157 184 84 204 176 115 121 50 45 127 4 150 254 138 236 205 93 222 114
67 29 24 72 243 141 128 195 78 66 215 61 156 180
""".split(),
    dtype=np.int64,
)

BASES = {"perlin": 0, "value": 1, "simplex": 2}


def permutation(seed: int = 0) -> np.ndarray:
    """The doubled (512,) permutation table; seed 0 is Perlin's own, others a seeded shuffle of it."""
    table = PERLIN_PERMUTATION.copy()
    if seed:
        table = np.random.default_rng(seed).permutation(table)
    return np.concatenate([table, table])


# Perlin's improved noise ----------------------------------------------------------


@numba.njit(cache=True, inline="always")
def _fade(t):
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


@numba.njit(cache=True, inline="always")
def _lerp(t, a, b):
    return a + t * (b - a)


def _gradient_table() -> np.ndarray:
    """(16, 3): Perlin's hash-to-gradient rule as vectors, so `_grad` needs no branches.

    His code picks u = h < 8 ? x : y, v = h < 4 ? y : (h == 12 || h == 14 ? x : z)
    and returns +-u +-v by the two low bits; a dot product with these vectors
    gives the same sums, bit for bit (the extra terms are exact zeros).
    """
    table = np.zeros((16, 3))
    for h in range(16):
        u = 0 if h < 8 else 1
        v = 1 if h < 4 else (0 if h in (12, 14) else 2)
        table[h, u] += -1.0 if h & 1 else 1.0
        table[h, v] += -1.0 if h & 2 else 1.0
    return table


_GRADIENTS = _gradient_table()


@numba.njit(cache=True, inline="always")
def _grad(h, x, y, z):
    g = _GRADIENTS[h & 15]
    return g[0] * x + g[1] * y + g[2] * z


@numba.njit(cache=True, inline="always")
def _wrap(i, period):
    """Lattice index `i` in the table: modulo `period` first when the noise is periodic (period > 0)."""
    if period > 0:
        i = i % period
    return i & 255


@numba.njit(cache=True)
def perlin3(x, y, z, p, px=0, py=0):
    """Improved noise at one point; `p` is the doubled (512,) permutation table. With `px`, `py` > 0 it
    repeats every px along x and py along y (the lattice wraps: tileable noise); 0 gives Perlin's own."""
    fx, fy, fz = np.floor(x), np.floor(y), np.floor(z)
    ix, iy, iz = int(fx), int(fy), int(fz)
    x0, x1 = _wrap(ix, px), _wrap(ix + 1, px)
    y0, y1 = _wrap(iy, py), _wrap(iy + 1, py)
    z0, z1 = iz & 255, (iz + 1) & 255
    x, y, z = x - fx, y - fy, z - fz
    u, v, w = _fade(x), _fade(y), _fade(z)
    # Corner hashes p[p[p[x] + y] + z]: Perlin's chain, written per corner so the lattice may wrap.
    a0, a1 = p[x0] + y0, p[x0] + y1
    b0, b1 = p[x1] + y0, p[x1] + y1
    aa, ab, ba, bb = p[a0], p[a1], p[b0], p[b1]
    return _lerp(
        w,
        _lerp(
            v,
            _lerp(u, _grad(p[aa + z0], x, y, z), _grad(p[ba + z0], x - 1, y, z)),
            _lerp(u, _grad(p[ab + z0], x, y - 1, z), _grad(p[bb + z0], x - 1, y - 1, z)),
        ),
        _lerp(
            v,
            _lerp(u, _grad(p[aa + z1], x, y, z - 1), _grad(p[ba + z1], x - 1, y, z - 1)),
            _lerp(u, _grad(p[ab + z1], x, y - 1, z - 1), _grad(p[bb + z1], x - 1, y - 1, z - 1)),
        ),
    )


@numba.njit(cache=True)
def perlin2(x, y, p):
    """Improved noise on the plane z = 0 (equal to perlin3(x, y, 0)), four corners only."""
    fx, fy = np.floor(x), np.floor(y)
    xi, yi = int(fx) & 255, int(fy) & 255
    x, y = x - fx, y - fy
    u, v = _fade(x), _fade(y)
    a = p[xi] + yi
    b = p[xi + 1] + yi
    aa, ab, ba, bb = p[a], p[a + 1], p[b], p[b + 1]
    return _lerp(
        v,
        _lerp(u, _grad(p[aa], x, y, 0.0), _grad(p[ba], x - 1, y, 0.0)),
        _lerp(u, _grad(p[ab], x, y - 1, 0.0), _grad(p[bb], x - 1, y - 1, 0.0)),
    )


# Value noise ------------------------------------------------------------------------


@numba.njit(cache=True, inline="always")
def _lattice(p, i, j, k):
    return p[(p[(p[i & 255] + j) & 255] + k) & 255] * (2.0 / 255.0) - 1.0


@numba.njit(cache=True, inline="always")
def _bspline(t, w):
    """Uniform cubic B-spline weights of the four lattice points around t in [0, 1), into w (4,)."""
    s = 1.0 - t
    w[0] = s * s * s / 6.0
    w[1] = (3.0 * t * t * t - 6.0 * t * t + 4.0) / 6.0
    w[2] = (-3.0 * t * t * t + 3.0 * t * t + 3.0 * t + 1.0) / 6.0
    w[3] = t * t * t / 6.0


# Cubic B-spline value noise narrows the lattice values' spread: scaled to the spread of Perlin noise (std 0.26).
_VALUE_GAIN = 1.35


@numba.njit(cache=True)
def value3(x, y, z, p, px=0, py=0):
    """Value noise: hashed lattice values smoothed by a cubic B-spline over the 4 x 4 x 4 lattice points
    around the point (C2, so no square plateaus at the lattice points, as a fade-curve interpolation
    has), scaled to about [-1, 1]. With `px`, `py` > 0 it repeats every px along x and py along y."""
    fx, fy, fz = np.floor(x), np.floor(y), np.floor(z)
    i, j, k = int(fx), int(fy), int(fz)
    wx, wy, wz = np.empty(4), np.empty(4), np.empty(4)
    _bspline(x - fx, wx)
    _bspline(y - fy, wy)
    _bspline(z - fz, wz)
    total = 0.0
    for c in range(4):
        kk = k - 1 + c
        for b in range(4):
            jj = _wrap(j - 1 + b, py)
            for a in range(4):
                total += wx[a] * wy[b] * wz[c] * _lattice(p, _wrap(i - 1 + a, px), jj, kk)
    return _VALUE_GAIN * total


@numba.njit(cache=True)
def value2(x, y, p):
    """Value noise on the plane z = 0."""
    return value3(x, y, 0.0, p)


# Simplex noise ----------------------------------------------------------------------

_F2, _G2 = 0.5 * (np.sqrt(3.0) - 1.0), (3.0 - np.sqrt(3.0)) / 6.0
_F3, _G3 = 1.0 / 3.0, 1.0 / 6.0


@numba.njit(cache=True, inline="always")
def _corner2(h, x, y):
    t = 0.5 - x * x - y * y
    if t < 0.0:
        return 0.0
    t *= t
    return t * t * _grad(h, x, y, 0.0)


@numba.njit(cache=True)
def simplex2(x, y, p):
    """2D simplex noise, scaled to about [-1, 1]."""
    s = (x + y) * _F2
    i, j = np.floor(x + s), np.floor(y + s)
    t = (i + j) * _G2
    x0, y0 = x - (i - t), y - (j - t)
    i1, j1 = (1, 0) if x0 > y0 else (0, 1)
    x1, y1 = x0 - i1 + _G2, y0 - j1 + _G2
    x2, y2 = x0 - 1.0 + 2.0 * _G2, y0 - 1.0 + 2.0 * _G2
    ii, jj = int(i) & 255, int(j) & 255
    n = _corner2(p[ii + p[jj]], x0, y0)
    n += _corner2(p[ii + i1 + p[jj + j1]], x1, y1)
    n += _corner2(p[ii + 1 + p[jj + 1]], x2, y2)
    return 70.0 * n


@numba.njit(cache=True, inline="always")
def _corner3(h, x, y, z):
    t = 0.6 - x * x - y * y - z * z
    if t < 0.0:
        return 0.0
    t *= t
    return t * t * _grad(h, x, y, z)


@numba.njit(cache=True)
def simplex3(x, y, z, p):
    """3D simplex noise, scaled to about [-1, 1]."""
    s = (x + y + z) * _F3
    i, j, k = np.floor(x + s), np.floor(y + s), np.floor(z + s)
    t = (i + j + k) * _G3
    x0, y0, z0 = x - (i - t), y - (j - t), z - (k - t)
    if x0 >= y0:
        if y0 >= z0:
            i1, j1, k1, i2, j2, k2 = 1, 0, 0, 1, 1, 0
        elif x0 >= z0:
            i1, j1, k1, i2, j2, k2 = 1, 0, 0, 1, 0, 1
        else:
            i1, j1, k1, i2, j2, k2 = 0, 0, 1, 1, 0, 1
    else:
        if y0 < z0:
            i1, j1, k1, i2, j2, k2 = 0, 0, 1, 0, 1, 1
        elif x0 < z0:
            i1, j1, k1, i2, j2, k2 = 0, 1, 0, 0, 1, 1
        else:
            i1, j1, k1, i2, j2, k2 = 0, 1, 0, 1, 1, 0
    ii, jj, kk = int(i) & 255, int(j) & 255, int(k) & 255
    n = _corner3(p[ii + p[jj + p[kk]]], x0, y0, z0)
    n += _corner3(p[ii + i1 + p[jj + j1 + p[kk + k1]]], x0 - i1 + _G3, y0 - j1 + _G3, z0 - k1 + _G3)
    n += _corner3(p[ii + i2 + p[jj + j2 + p[kk + k2]]], x0 - i2 + 2 * _G3, y0 - j2 + 2 * _G3, z0 - k2 + 2 * _G3)
    n += _corner3(p[ii + 1 + p[jj + 1 + p[kk + 1]]], x0 - 1 + 3 * _G3, y0 - 1 + 3 * _G3, z0 - 1 + 3 * _G3)
    return 32.0 * n


# Dispatch and fractal sums ------------------------------------------------------------


@numba.njit(cache=True, inline="always")
def _noise(basis, dims, x, y, z, p, px, py):
    if basis == 0:
        return perlin2(x, y, p) if dims == 2 and px == 0 and py == 0 else perlin3(x, y, z, p, px, py)
    if basis == 1:
        return value3(x, y, z, p, px, py)
    return simplex2(x, y, p) if dims == 2 else simplex3(x, y, z, p)


@numba.njit(cache=True, inline="always")
def band_weight(cycles_per_texel):
    """1 below 0.25 cycles per texel, 0 from 0.5 (Nyquist) on, smoothstep between."""
    if cycles_per_texel <= 0.25:
        return 1.0
    if cycles_per_texel >= 0.5:
        return 0.0
    t = (0.5 - cycles_per_texel) * 4.0
    return t * t * (3.0 - 2.0 * t)


@numba.njit(cache=True, parallel=True)
def _fractal(points, footprint, basis, octaves, lacunarity, gain, absolute, p, px, py, zslice, slice3, out):
    n, dims = points.shape
    constant = footprint.shape[0] == 1
    for k in numba.prange(n):
        fp = footprint[0] if constant else footprint[k]
        x = points[k, 0]
        y = points[k, 1]
        z = points[k, 2] if dims == 3 else zslice
        total = 0.0
        freq = 1.0
        amp = 1.0
        for _ in range(octaves):
            wgt = band_weight(freq * fp)
            if wgt == 0.0:
                break
            # A periodic noise keeps whole periods at every octave (the lacunarity is an integer then).
            qx = int(px * freq + 0.5) if px > 0 else 0
            qy = int(py * freq + 0.5) if py > 0 else 0
            v = _noise(basis, 3 if slice3 else dims, x * freq, y * freq, z * freq, p, qx, qy)
            total += wgt * amp * (abs(v) if absolute else v)
            freq *= lacunarity
            amp *= gain
        out[k] = total


def fractal(
    points: np.ndarray,
    footprint: np.ndarray | None = None,
    *,
    basis: str = "perlin",
    octaves: int = 1,
    lacunarity: float = 2.0,
    gain: float = 0.5,
    absolute: bool = False,
    seed: int = 0,
    period: tuple[int, int] | None = None,
    z: float | None = None,
) -> np.ndarray:
    """Sum of noise octaves at each point.

    Parameters
    ----------
    points : (N, 2) or (N, 3) float
        Noise-space coordinates (after the node's transform).
    footprint : (N,) or (1,) float, optional
        Size of one texel in noise-space units (one value for all points, or
        one per point); None disables band-limiting.
    basis : {'perlin', 'value', 'simplex'}
    octaves : int
        1 gives the plain noise.
    absolute : bool
        Sum |noise| (turbulence) instead of noise (fBm).
    period : (int, int), optional
        Repeat every period[0] along x and period[1] along y (tileable; perlin and value only). The
        lacunarity is rounded to an integer, so that every octave repeats too.
    z : float, optional
        2D points as 3D noise on the plane z (the 3D noise at (x, y, z), without making the (N, 3) array).

    Returns
    -------
    (N,) float64
    """
    pts = np.ascontiguousarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError(f"noise points must be (N, 2) or (N, 3), got {pts.shape}")
    fp = np.zeros(1) if footprint is None else np.ascontiguousarray(np.atleast_1d(footprint), dtype=np.float64)
    if len(fp) not in (1, len(pts)):
        raise ValueError(f"footprint must have 1 or {len(pts)} values, got {len(fp)}")
    px, py = (0, 0) if period is None else (max(1, int(round(period[0]))), max(1, int(round(period[1]))))
    if period is not None:
        if basis == "simplex":
            raise ValueError("simplex noise has no periodic form: use perlin or value for tileable noise")
        lacunarity = float(max(2, round(lacunarity)))
    out = np.empty(len(pts), dtype=np.float64)
    _fractal(
        pts,
        fp,
        BASES[basis],
        int(octaves),
        float(lacunarity),
        float(gain),
        bool(absolute),
        permutation(seed),
        px,
        py,
        0.0 if z is None else float(z),
        z is not None and pts.shape[1] == 2,
        out,
    )
    return out

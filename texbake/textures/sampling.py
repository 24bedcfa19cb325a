"""Image sampling kernels: filters, wrap modes, mip-mapped minification.

Conventions
-----------
- UV v = 0 is the bottom row; image row 0 is the top (v = 1).
- `cell` centers (default): texel (i, j) has its center at
  ((i + 0.5) / W, 1 - (j + 0.5) / H), as GPUs and OIIO do, so the continuous
  texel coordinate is x = u W - 0.5. `node` centers: samples sit on the grid
  corners, x = u (W - 1), the classic lecture formulation.
- Filters: `nearest`; `bilinear`; `bicubic` = Catmull-Rom, the interpolating
  cubic (passes through texel values, may overshoot; `clamp_overshoot` clamps
  to the 4x4 neighbourhood's range); `bspline` = the uniform cubic B-spline,
  approximating and smoother (what OIIO's interppixel_bicubic computes).
- Wrap per axis: repeat, mirror (period 2n: 0..n-1, n-1..0), clamp, border
  (samples outside take the border color, as OIIO's "black" wrap with black).
- Mipmaps: level k halves level k - 1 (OIIO box filter). The level of detail
  is log2 of the footprint in level-0 texels: `trilinear` takes the longer
  footprint axis and blends two levels; `anisotropic` takes the shorter axis
  (anisotropy at most `max_anisotropy`) and averages probes along the longer.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numba
import numpy as np

from texbake.textures.wrap import Wrap

FILTERS = {"nearest": 0, "bilinear": 1, "bicubic": 2, "bspline": 3}
WRAPS = {Wrap.REPEAT: 0, Wrap.MIRROR: 1, Wrap.CLAMP: 2, Wrap.BORDER: 3}
MIP_MODES = {"none": 0, "trilinear": 1, "anisotropic": 2}


class Centers(IntEnum):
    """Where texel samples sit: cell centers or grid nodes."""

    CELL = 0
    NODE = 1


@dataclass(frozen=True)
class MipChain:
    """Mip levels packed into one flat array for the kernels.

    Attributes
    ----------
    data : (total,) float32
        Level k's (H_k, W_k, C) pixels start at offsets[k].
    offsets, widths, heights : (L,) int64
    channels : int
    """

    data: np.ndarray
    offsets: np.ndarray
    widths: np.ndarray
    heights: np.ndarray
    channels: int

    @classmethod
    def single(cls, pixels: np.ndarray) -> MipChain:
        """Level 0 only."""
        h, w, c = pixels.shape
        return cls(
            np.ascontiguousarray(pixels, dtype=np.float32).ravel(),
            np.array([0]),
            np.array([w]),
            np.array([h]),
            c,
        )

    @classmethod
    def from_levels(cls, levels: list[np.ndarray]) -> MipChain:
        """From (H_k, W_k, C) levels, finest first."""
        sizes = [lv.size for lv in levels]
        return cls(
            np.concatenate([np.ascontiguousarray(lv, dtype=np.float32).ravel() for lv in levels]),
            np.concatenate([[0], np.cumsum(sizes[:-1])]).astype(np.int64),
            np.array([lv.shape[1] for lv in levels], dtype=np.int64),
            np.array([lv.shape[0] for lv in levels], dtype=np.int64),
            levels[0].shape[2],
        )

    @property
    def levels(self) -> int:
        return len(self.offsets)


# Kernels ----------------------------------------------------------------------------


@numba.njit(cache=True)
def _wrap(i, n, mode):
    """Index into [0, n), or -1 for a border sample."""
    if mode == 0:
        m = i % n
        return m + n if m < 0 else m
    if mode == 1:
        m = i % (2 * n)
        if m < 0:
            m += 2 * n
        return 2 * n - 1 - m if m >= n else m
    if mode == 2:
        return 0 if i < 0 else (n - 1 if i >= n else i)
    return i if 0 <= i < n else -1


@numba.njit(cache=True)
def _cubic_weights(t, bspline):
    t2 = t * t
    t3 = t2 * t
    if bspline:
        s = 1.0 - t
        return (
            s * s * s / 6.0,
            (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
            (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
            t3 / 6.0,
        )
    # Catmull-Rom
    return (
        0.5 * (-t3 + 2.0 * t2 - t),
        0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
        0.5 * (-3.0 * t3 + 4.0 * t2 + t),
        0.5 * (t3 - t2),
    )


@numba.njit(cache=True)
def _index(off, w, c, i, j):
    """Flat index of texel (i, j)'s first channel, or -1 for a border sample."""
    return -1 if (i < 0 or j < 0) else off + (j * w + i) * c


@numba.njit(cache=True)
def _value(data, index, ch, border):
    return border[ch] if index < 0 else data[index + ch]


@numba.njit(cache=True)
def _sample_level(data, off, w, h, c, u, v, filt, wrap_u, wrap_v, border, centers, clamp_over, acc, scale):
    """acc += scale * sample of one level at (u, v)."""
    if centers == 0:
        x = u * w - 0.5
        y = (1.0 - v) * h - 0.5
    else:
        x = u * (w - 1)
        y = (1.0 - v) * (h - 1)
    if filt == 0:
        t = _index(off, w, c, _wrap(int(np.floor(x + 0.5)), w, wrap_u), _wrap(int(np.floor(y + 0.5)), h, wrap_v))
        for ch in range(c):
            acc[ch] += scale * _value(data, t, ch, border)
        return
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = x - x0
    fy = y - y0
    ix = int(x0)
    iy = int(y0)
    if filt == 1:
        i0, i1 = _wrap(ix, w, wrap_u), _wrap(ix + 1, w, wrap_u)
        j0, j1 = _wrap(iy, h, wrap_v), _wrap(iy + 1, h, wrap_v)
        t00, t10 = _index(off, w, c, i0, j0), _index(off, w, c, i1, j0)
        t01, t11 = _index(off, w, c, i0, j1), _index(off, w, c, i1, j1)
        for ch in range(c):
            top = (1.0 - fx) * _value(data, t00, ch, border) + fx * _value(data, t10, ch, border)
            bot = (1.0 - fx) * _value(data, t01, ch, border) + fx * _value(data, t11, ch, border)
            acc[ch] += scale * ((1.0 - fy) * top + fy * bot)
        return
    wx = _cubic_weights(fx, filt == 3)
    wy = _cubic_weights(fy, filt == 3)
    cols = (_wrap(ix - 1, w, wrap_u), _wrap(ix, w, wrap_u), _wrap(ix + 1, w, wrap_u), _wrap(ix + 2, w, wrap_u))
    rows = (_wrap(iy - 1, h, wrap_v), _wrap(iy, h, wrap_v), _wrap(iy + 1, h, wrap_v), _wrap(iy + 2, h, wrap_v))
    for ch in range(c):
        total = 0.0
        lo = np.inf
        hi = -np.inf
        for b in range(4):
            row = 0.0
            for a in range(4):
                val = _value(data, _index(off, w, c, cols[a], rows[b]), ch, border)
                row += wx[a] * val
                lo = min(lo, val)
                hi = max(hi, val)
            total += wy[b] * row
        if clamp_over:
            total = min(max(total, lo), hi)
        acc[ch] += scale * total


@numba.njit(cache=True, parallel=True)
def _sample(
    data, offsets, widths, heights, c, uv, duv, filt, wrap_u, wrap_v, border, centers, clamp_over, mip, max_aniso, out
):
    # The parallel loop runs over blocks of samples and calls the sequential kernel per block: the
    # loop stays small for numba's parallel passes (compiling it whole took 20 s of a first bake).
    n = uv.shape[0]
    blocks = (n + _BLOCK - 1) // _BLOCK
    for b in numba.prange(blocks):
        _sample_block(
            data,
            offsets,
            widths,
            heights,
            c,
            uv,
            duv,
            filt,
            wrap_u,
            wrap_v,
            border,
            centers,
            clamp_over,
            mip,
            max_aniso,
            out,
            b * _BLOCK,
            min(n, (b + 1) * _BLOCK),
        )


# Samples per block of the parallel loop.
_BLOCK = 4096


@numba.njit(cache=True)
def _sample_block(
    data,
    offsets,
    widths,
    heights,
    c,
    uv,
    duv,
    filt,
    wrap_u,
    wrap_v,
    border,
    centers,
    clamp_over,
    mip,
    max_aniso,
    out,
    start,
    stop,
):
    """Samples start..stop-1 into `out` (see `sample_image`)."""
    levels = offsets.shape[0]
    w0 = widths[0]
    h0 = heights[0]
    for k in range(start, stop):
        acc = out[k]
        acc[:] = 0.0
        u = uv[k, 0]
        v = uv[k, 1]
        # Level of detail and probes along the footprint's major axis.
        probes = 1
        du = 0.0
        dv = 0.0
        lod = 0.0
        if mip != 0 and levels > 1:
            ax, ay = duv[k, 0] * w0, duv[k, 1] * h0
            bx, by = duv[k, 2] * w0, duv[k, 3] * h0
            la = np.sqrt(ax * ax + ay * ay)
            lb = np.sqrt(bx * bx + by * by)
            if mip == 1:
                width = max(la, lb)
            else:
                major, minor = (la, lb) if la >= lb else (lb, la)
                width = max(minor, major / max_aniso)
                probes = max(1, min(int(np.ceil(major / max(width, 1e-12))), int(max_aniso)))
                du, dv = (duv[k, 0], duv[k, 1]) if la >= lb else (duv[k, 2], duv[k, 3])
            lod = min(np.log2(width) if width > 1.0 else 0.0, levels - 1.0)
        l0 = int(np.floor(lod))
        t = lod - l0
        steps = 2 if t > 0.0 else 1
        # One call site, so the compiler inlines the level sampler once.
        for q in range(probes * steps):
            p = q // steps
            level = l0 + (q % steps)
            wgt = (t if (q % steps) == 1 else 1.0 - t) / probes
            s = (p + 0.5) / probes - 0.5
            _sample_level(
                data,
                offsets[level],
                widths[level],
                heights[level],
                c,
                u + s * du,
                v + s * dv,
                filt,
                wrap_u,
                wrap_v,
                border,
                centers,
                clamp_over,
                acc,
                wgt,
            )


def sample_image(
    chain: MipChain,
    uv: np.ndarray,
    *,
    filter: str = "bilinear",
    wrap: tuple[Wrap, Wrap] = (Wrap.REPEAT, Wrap.REPEAT),
    border_color: np.ndarray | None = None,
    centers: Centers = Centers.CELL,
    clamp_overshoot: bool = False,
    mipmap: str = "none",
    duv: np.ndarray | None = None,
    max_anisotropy: float = 16.0,
) -> np.ndarray:
    """Sample an image (or its mip chain) at UVs.

    Parameters
    ----------
    chain : MipChain
    uv : (N, 2) float
    filter : {'nearest', 'bilinear', 'bicubic', 'bspline'}
    wrap : (Wrap, Wrap)
        Along u and along v.
    border_color : (C,) float, for Wrap.BORDER (default 0).
    mipmap : {'none', 'trilinear', 'anisotropic'}
    duv : (N, 4) float
        UV footprint of each sample, (du/dx, dv/dx, du/dy, dv/dy); needed for mipmapping.

    Returns
    -------
    (N, C) float32
    """
    uv = np.ascontiguousarray(uv, dtype=np.float64)
    c = chain.channels
    border = np.zeros(c) if border_color is None else np.asarray(border_color, dtype=np.float64)
    mip = MIP_MODES[mipmap]
    if mip and duv is None:
        raise ValueError("mipmapped sampling needs the UV footprint (duv)")
    fp = np.zeros((1, 4)) if duv is None else np.ascontiguousarray(duv, dtype=np.float64)
    out = np.empty((len(uv), c), dtype=np.float32)
    _sample(
        chain.data,
        chain.offsets,
        chain.widths,
        chain.heights,
        c,
        uv,
        fp,
        FILTERS[filter],
        WRAPS[Wrap(wrap[0])],
        WRAPS[Wrap(wrap[1])],
        border,
        int(centers),
        bool(clamp_overshoot),
        mip,
        float(max_anisotropy),
        out,
    )
    return out


def build_mip_chain(pixels: np.ndarray) -> MipChain:
    """Mip levels down to 1x1, each the OIIO box-filtered half of the one above."""
    from texbake.io.images import downsample_half

    levels = [np.ascontiguousarray(pixels, dtype=np.float32)]
    while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
        levels.append(downsample_half(levels[-1]))
    return MipChain.from_levels(levels)

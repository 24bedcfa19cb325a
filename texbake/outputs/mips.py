"""MIP chains filtered the way each kind of data must be.

Rules (MapKind.mip_rule, or `--kind` of `texbake texture convert`):
- color: filtered in scene-linear light (callers decode sRGB first and encode each level after);
- normal: unit vectors filtered, then renormalized per level; the length the average lost is the
  normals' spread, which Toksvig's factor turns into extra roughness (`toksvig_roughness`);
- data: filtered as stored (heights, AO, masks, positions);
- nearest: point-sampled, never blended (IDs, where a mean of two IDs is a third, wrong one).

Every chain halves each side, rounding down, to 1x1 (the chain of OpenEXR, DDS, KTX2 and every GPU API).
A cut-out's alpha (`alpha_cutoff`) is scaled per level so the share of texels that pass the alpha test
stays what it is at level 0, as NVTT and KTX-Software do; otherwise foliage thins out with distance.
"""

from __future__ import annotations

import numpy as np

from texbake.io.images import resize

MIP_RULES = ("color", "normal", "data", "nearest")
"""How a map's levels are filtered."""

WRAPS = {"clamp": "edge", "repeat": "wrap", "mirror": "symmetric", "black": "constant"}
"""Wrap modes for filtering across a level's edges (maketx's names), as numpy padding modes."""

# Texels of padding that cover the filter's support at 2:1 (lanczos3: 3 texels of the smaller level).
_PAD = 8


def level_sizes(width: int, height: int, count: int | None = None) -> list[tuple[int, int]]:
    """(width, height) of every level, finest first: each side halved rounding down, at least 1."""
    sizes = [(width, height)]
    while max(sizes[-1]) > 1 and (count is None or len(sizes) < count):
        w, h = sizes[-1]
        sizes.append((max(1, w // 2), max(1, h // 2)))
    return sizes


def _halve(level: np.ndarray, size: tuple[int, int], filtername: str, wrap: str) -> np.ndarray:
    """A level filtered to `size` (w, h) (the next level, or any size), the image continued beyond its
    edges by `wrap`."""
    w, h = size
    if wrap == "clamp" or min(level.shape[:2]) < 2:
        return resize(level, w, h, filtername)
    # Pad by an even number of texels, filter, crop: the filter sees the wrapped neighbours.
    fy, fx = level.shape[0] / h, level.shape[1] / w
    py, px = (_PAD if h > 1 else 0), (_PAD if w > 1 else 0)
    padded = np.pad(level, ((py, py), (px, px), (0, 0)), mode=WRAPS[wrap])  # type: ignore[call-overload]
    big = resize(padded, round(w + 2 * px / fx), round(h + 2 * py / fy), filtername)
    cy, cx = round(py / fy), round(px / fx)
    return big[cy : cy + h, cx : cx + w]


def _nearest(level: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Point-sampled level: the texel at each new texel's centre (the top-left of each 2x2 block)."""
    w, h = size
    rows = (np.arange(h) * level.shape[0]) // h
    cols = (np.arange(w) * level.shape[1]) // w
    return level[rows][:, cols]


def resample(
    image: np.ndarray, size: tuple[int, int], rule: str, *, filtername: str = "lanczos3", wrap: str = "clamp"
) -> np.ndarray:
    """`image` (H, W, C) resized to `size` (w, h) by its rule: point-sampled for `nearest`, filtered
    otherwise, normals renormalized, color kept non-negative (values as `mip_chain` takes them)."""
    if rule == "nearest":
        return _nearest(image, size)
    out = _halve(np.asarray(image, np.float32), size, filtername, wrap)
    if rule == "normal":
        length = np.linalg.norm(out[..., :3], axis=-1, keepdims=True)
        out[..., :3] /= np.maximum(length, 1e-8)
    elif rule == "color":
        out = np.maximum(out, 0.0)
    return out


def _coverage(alpha: np.ndarray, cutoff: float) -> float:
    """Share of texels whose alpha passes the test (> cutoff)."""
    return float((alpha > cutoff).mean())


def _keep_coverage(alpha: np.ndarray, cutoff: float, target: float) -> np.ndarray:
    """`alpha` scaled (bisection on the scale, 0..4) so that the share above `cutoff` is `target`."""
    lo, hi = 0.0, 4.0
    for _ in range(24):
        mid = 0.5 * (lo + hi)
        if _coverage(np.minimum(alpha * mid, 1.0), cutoff) < target:
            lo = mid
        else:
            hi = mid
    return np.minimum(alpha * hi, 1.0)


def mip_chain(
    image: np.ndarray,
    rule: str,
    *,
    filtername: str = "lanczos3",
    wrap: str = "clamp",
    count: int | None = None,
    alpha_cutoff: float | None = None,
) -> tuple[list[np.ndarray], list[np.ndarray] | None]:
    """Every MIP level of `image`, finest first.

    Parameters
    ----------
    image : (H, W, C) float
        Level 0: linear color, unit normals (xyz), or data.
    rule : str
        One of MIP_RULES.
    count : int, optional
        Levels to make (default: down to 1x1).
    alpha_cutoff : float, optional
        Keep the alpha-test coverage of the last channel (2- or 4-channel images) at this cutoff.

    Returns
    -------
    levels : list of (h, w, C) float
    lengths : list of (h, w) float or None
        For normals: the length of each texel's averaged normal before renormalization (1 at level 0
        where the input is unit), for `toksvig_roughness`.
    """
    levels = [np.asarray(image, np.float32)]
    sizes = level_sizes(image.shape[1], image.shape[0], count)
    alpha = image.shape[2] in (2, 4) and alpha_cutoff is not None
    target = _coverage(levels[0][..., -1], alpha_cutoff) if alpha else 0.0  # type: ignore[arg-type]
    # Normals average as unnormalized vectors (so the spread accumulates); they are renormalized per level.
    raw = levels[0]
    lengths = [np.linalg.norm(raw[..., :3], axis=-1)] if rule == "normal" else None
    for size in sizes[1:]:
        if rule == "nearest":
            level = _nearest(levels[-1], size)
        elif rule == "normal":
            raw = _halve(raw, size, filtername, wrap)
            length = np.linalg.norm(raw[..., :3], axis=-1)
            lengths.append(np.minimum(length, 1.0))  # type: ignore[union-attr]
            level = raw.copy()
            level[..., :3] = raw[..., :3] / np.maximum(length, 1e-8)[..., None]
        else:
            level = _halve(levels[-1], size, filtername, wrap)
            if rule == "color":
                level = np.maximum(level, 0.0)  # the negative lobes of lanczos are not light
        if alpha:
            level[..., -1] = _keep_coverage(np.clip(level[..., -1], 0.0, 1.0), alpha_cutoff, target)  # type: ignore[arg-type]
        levels.append(level)
    return levels, lengths


def toksvig_roughness(lengths: list[np.ndarray], roughness: float | np.ndarray = 0.0) -> list[np.ndarray]:
    """Perceptual roughness per level widened by the spread of the averaged normals (Toksvig 2005).

    The normals' variance is s2 = (1 - |n|) / |n|; the GGX alpha (= roughness^2) grows to
    sqrt(alpha^2 + 2 s2), the form of Karis's and Jimenez's specular anti-aliasing.

    Parameters
    ----------
    lengths : list of (h, w) float
        `mip_chain`'s lengths.
    roughness : float or (H, W) float
        Level-0 perceptual roughness (a constant or a map), box-filtered down with the levels.
    """
    out = []
    base = np.broadcast_to(np.asarray(roughness, np.float32), lengths[0].shape).astype(np.float32)
    for length in lengths:
        h, w = length.shape
        r = base if base.shape == (h, w) else resize(base[..., None], w, h, "box")[..., 0]
        s2 = (1.0 - length) / np.maximum(length, 1e-4)
        alpha = np.sqrt(r.astype(np.float64) ** 4 + 2.0 * np.maximum(s2, 0.0))
        out.append(np.sqrt(np.minimum(alpha, 1.0)).astype(np.float32))
    return out

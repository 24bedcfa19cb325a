"""GPU block compression (BC1-BC7) through ISPCTextureCompressor (ispc_texcomp): the only place it is imported.

Levels come in as (H, W, C) float arrays of stored values (already encoded: sRGB for color, n * 0.5 + 0.5
for normals), row 0 at the top, and leave as the bytes of their 4x4 blocks, rows of blocks top first as
DDS, KTX2 and every GPU API store them. Sides that are not a multiple of 4 are padded by repeating the
last row and column (the padding is never sampled).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from texbake.errors import JobError


@dataclass(frozen=True)
class BlockCodec:
    """A BCn format.

    Attributes
    ----------
    name : str
        bc1, bc3, bc4, bc5, bc6h or bc7.
    block_bytes : int
        Bytes per 4x4 block (8 or 16).
    channels : int
        Channels it stores (BC4: R, BC5: RG, BC6H: RGB half float, others RGB(A)).
    hdr : bool
        Stores unsigned half floats (BC6H) rather than [0, 1] values.
    dxgi, dxgi_srgb : int
        DXGI_FORMAT of the linear and sRGB variants (0: none), for DDS.
    vk, vk_srgb : int
        VkFormat of the linear and sRGB variants (0: none), for KTX2.
    """

    name: str
    block_bytes: int
    channels: int
    hdr: bool
    dxgi: int
    dxgi_srgb: int
    vk: int
    vk_srgb: int


BLOCK_CODECS: dict[str, BlockCodec] = {
    codec.name: codec
    for codec in (
        BlockCodec("bc1", 8, 4, False, 71, 72, 133, 134),  # RGBA with 1-bit alpha
        BlockCodec("bc3", 16, 4, False, 77, 78, 137, 138),
        BlockCodec("bc4", 8, 1, False, 80, 0, 139, 0),
        BlockCodec("bc5", 16, 2, False, 83, 0, 141, 0),
        BlockCodec("bc6h", 16, 3, True, 95, 0, 143, 0),  # unsigned float
        BlockCodec("bc7", 16, 4, False, 98, 99, 145, 146),
    )
}
"""Every BCn codec by name."""


QUALITY = ("fast", "basic", "slow")
"""Encoder effort, fastest first."""

# ISPC's profile for each effort.
_PROFILES = {"fast": "veryfast", "basic": "basic", "slow": "slow"}


def _padded(level: np.ndarray) -> np.ndarray:
    """(H, W, C) -> (4 ceil(H / 4), 4 ceil(W / 4), C), edges repeated."""
    h, w = level.shape[:2]
    return np.pad(level, ((0, -h % 4), (0, -w % 4), (0, 0)), mode="edge")


def compress(level: np.ndarray, codec: str, quality: str = "basic") -> bytes:
    """One level's blocks.

    Parameters
    ----------
    level : (H, W, C) float
        Stored values: [0, 1] for the LDR codecs (missing channels are 0, alpha 1), linear half-float
        range for BC6H (negative values clamp to 0).
    codec : str
        A BLOCK_CODECS name.
    quality : str
        One of QUALITY.
    """
    h, w = level.shape[:2]
    size = -(-h // 4) * -(-w // 4) * BLOCK_CODECS[codec].block_bytes
    # ispc_texcomp's BC1 buffer is sized for 16-byte blocks; the blocks are its first half.
    return _compress(level, codec, quality)[:size]


def _compress(level: np.ndarray, codec: str, quality: str) -> bytes:
    """ISPC's blocks of one level (BC1's buffer twice its size)."""
    import ispc_texcomp as ispc

    spec = BLOCK_CODECS[codec]
    data = _padded(np.asarray(level, np.float32))
    h, w, c = data.shape
    if spec.hdr:
        rgba = np.zeros((h, w, 4), np.float16)
        rgba[..., :3] = np.clip(data[..., :3] if c >= 3 else data[..., :1], 0.0, 65504.0)
        rgba[..., 3] = 1.0
        surface = ispc.RGBASurface(rgba.tobytes(), w, h, w * 8)
        profile: Any = _PROFILES[quality]
        return bytes(ispc.compress_blocks_bc6h(surface, ispc.BC6HEncSettings.from_profile(profile)))
    quantized = (np.clip(data, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
    if spec.channels < 4:
        # BC4 and BC5 read one- and two-byte texels.
        plane = np.zeros((h, w, spec.channels), np.uint8)
        plane[..., : min(c, spec.channels)] = quantized[..., : spec.channels]
        surface = ispc.RGBASurface(np.ascontiguousarray(plane).tobytes(), w, h, w * spec.channels)
        encode: Any = ispc.compress_blocks_bc4 if codec == "bc4" else ispc.compress_blocks_bc5
        return bytes(encode(surface))
    # Gray and gray-alpha spread over RGB; a missing alpha is opaque.
    rgba8 = np.full((h, w, 4), 255, np.uint8)
    rgba8[..., :3] = quantized[..., :3] if c >= 3 else quantized[..., :1]
    if c in (2, 4):
        rgba8[..., 3] = quantized[..., c - 1]
    surface = ispc.RGBASurface(rgba8.tobytes(), w, h, w * 4)
    if codec == "bc1":
        return bytes(ispc.compress_blocks_bc1(surface))
    if codec == "bc3":
        return bytes(ispc.compress_blocks_bc3(surface))
    alpha = bool((rgba8[..., 3] < 255).any())
    name: Any = f"alpha_{_PROFILES[quality]}" if alpha else _PROFILES[quality]
    settings = ispc.BC7EncSettings.from_profile(name)
    return bytes(ispc.compress_blocks_bc7(surface, settings))


def compress_levels(levels: list[np.ndarray], codec: str, quality: str = "basic", threads: int = 2) -> list[bytes]:
    """Every level's blocks, levels compressed side by side on `threads` threads (ISPC releases the GIL)."""
    if codec not in BLOCK_CODECS:
        raise JobError(f"unknown block codec '{codec}' (choose from {', '.join(BLOCK_CODECS)})")
    if threads <= 1 or len(levels) == 1 and levels[0].shape[0] < 256:
        return [compress(level, codec, quality) for level in levels]
    from concurrent.futures import ThreadPoolExecutor

    # Level 0 holds 3/4 of the texels: split it into bands of whole block rows.
    first = levels[0]
    rows = max(4, -(-first.shape[0] // (4 * threads)) * 4)
    bands = [first[i : i + rows] for i in range(0, first.shape[0], rows)]
    with ThreadPoolExecutor(threads) as pool:
        parts = list(pool.map(lambda level: compress(level, codec, quality), bands + levels[1:]))
    return [b"".join(parts[: len(bands)]), *parts[len(bands) :]]

"""KTX2 files (Khronos KTX 2.0): BCn blocks in texbake's own container writer, Basis Universal (ETC1S,
UASTC) through alktx2, which wraps basisu (the only place alktx2 is imported).

Either way levels are given finest first, row 0 at the top (KTX2's default orientation, "rd": right,
down, which glTF's KHR_texture_basisu expects), and the file's transfer function says sRGB or linear.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from texbake.errors import JobError
from texbake.io.blocks import BLOCK_CODECS

IDENTIFIER = b"\xabKTX 20\xbb\r\n\x1a\n"

BASIS_CODECS = ("etc1s", "uastc")
"""Basis Universal codecs (transcoded by the engine to whatever its GPU reads)."""

# Khronos Data Format: color models of the BCn formats, and their samples (channel id, bit offset, bits).
_DF_MODEL = {"bc1": 128, "bc3": 130, "bc4": 131, "bc5": 132, "bc6h": 133, "bc7": 134}
_DF_SAMPLES = {
    "bc1": [(0, 0, 64)],
    "bc3": [(15, 0, 64), (0, 64, 64)],  # alpha block, then color
    "bc4": [(0, 0, 64)],
    "bc5": [(0, 0, 64), (1, 64, 64)],  # red, green
    "bc6h": [(0, 0, 128)],
    "bc7": [(0, 0, 128)],
}
_DF_PRIMARIES_UNSPECIFIED, _DF_PRIMARIES_BT709, _DF_TRANSFER_LINEAR, _DF_TRANSFER_SRGB = 0, 1, 1, 2
# Byte of the DFD's colorPrimaries: after dfdTotalSize (4) and the basic block's first two words (8), past colorModel.
_DFD_PRIMARIES_BYTE = 4 + 8 + 1
_DF_FLOAT = 0x80  # sample qualifier in the channel byte
_ONE_F32 = 0x3F800000


@dataclass(frozen=True)
class Ktx2Header:
    """What a KTX2 file's header and data format descriptor say.

    Attributes
    ----------
    vk_format : int
        0 for Basis Universal files.
    width, height, levels, faces : int
    supercompression : int
        0 none, 1 BasisLZ (ETC1S), 2 Zstandard.
    color_model : int
        The DFD's color model (163 ETC1S, 166 UASTC, 128-134 BC1-BC7).
    transfer : int
        1 linear, 2 sRGB.
    level_bytes : tuple of int
        Stored bytes of each level, finest first.
    """

    vk_format: int
    width: int
    height: int
    levels: int
    faces: int
    supercompression: int
    color_model: int
    transfer: int
    level_bytes: tuple[int, ...]


def read_header(data: bytes) -> Ktx2Header:
    """Parse a KTX2 file's header, level index and basic DFD block."""
    if data[:12] != IDENTIFIER or len(data) < 80:
        raise JobError("not a KTX2 file (its first 12 bytes are not the KTX 2.0 identifier)")
    vk, _type_size, w, h, _d, _layers, faces, levels, scheme = struct.unpack_from("<9I", data, 12)
    dfd_offset, _dfd_length = struct.unpack_from("<2I", data, 48)
    count = max(levels, 1)
    index = [struct.unpack_from("<3Q", data, 80 + 24 * i) for i in range(count)]
    word2 = struct.unpack_from("<I", data, dfd_offset + 4 + 8)[0]
    return Ktx2Header(vk, w, h, levels, faces, scheme, word2 & 0xFF, (word2 >> 16) & 0xFF, tuple(e[1] for e in index))


def primaries(color: bool) -> int:
    """The DFD colorPrimaries of a texture: BT.709 for color, unspecified for non-color data (normals,
    masks), as KHR_texture_basisu requires ("Color space information in the DFD MUST match the expected
    usage") and KTX-Software's `ktx validate --gltf-basisu` checks."""
    return _DF_PRIMARIES_BT709 if color else _DF_PRIMARIES_UNSPECIFIED


def _dfd(codec: str, srgb: bool, color: bool) -> bytes:
    """The data format descriptor of a BCn format: one basic block with its samples."""
    spec = BLOCK_CODECS[codec]
    samples = _DF_SAMPLES[codec]
    transfer = _DF_TRANSFER_SRGB if srgb else _DF_TRANSFER_LINEAR
    block = struct.pack(
        "<IHHBBBB4B8B",
        0,  # vendor 0 (Khronos), descriptor type 0 (basic)
        2,  # version 1.3
        24 + 16 * len(samples),
        _DF_MODEL[codec],
        primaries(color or srgb),
        transfer,
        0,  # flags: straight alpha
        3,
        3,
        0,
        0,  # texel block 4x4x1x1, each stored minus one
        spec.block_bytes,
        0,
        0,
        0,
        0,
        0,
        0,
        0,
    )
    for channel, offset, bits in samples:
        qualifiers = _DF_FLOAT if spec.hdr else 0
        upper = _ONE_F32 if spec.hdr else 0xFFFFFFFF
        block += struct.pack("<HBB4BII", offset, bits - 1, channel | qualifiers, 0, 0, 0, 0, 0, upper)
    return struct.pack("<I", 4 + len(block)) + block


def block_ktx2_bytes(
    levels: list[bytes], width: int, height: int, codec: str, srgb: bool, color: bool | None = None
) -> bytes:
    """A KTX2 file of BCn `levels` (finest first), without supercompression.

    `srgb` picks the _SRGB VkFormat (BC1, BC3 and BC7 have one) and the sRGB transfer function; `color`
    (default: `srgb`) says the texels are color (BT.709 primaries) rather than data (unspecified).
    """
    spec = BLOCK_CODECS[codec]
    srgb = srgb and spec.vk_srgb != 0
    vk = spec.vk_srgb if srgb else spec.vk
    dfd = _dfd(codec, srgb, srgb if color is None else color)
    # Levels aligned to lcm(block bytes, 4) (= the block size).
    return _container(vk, 1, width, height, 1, dfd, levels, spec.block_bytes)


def _container(
    vk: int, type_size: int, width: int, height: int, faces: int, dfd: bytes, levels: list[bytes], align: int
) -> bytes:
    """A KTX2 file without supercompression: header, level index, DFD, then the levels (finest first in
    `levels`, faces of a level together), stored smallest first, each aligned to `align` bytes."""
    n = len(levels)
    dfd_offset = 80 + 24 * n
    position = dfd_offset + len(dfd)
    offsets: list[int] = [0] * n
    body = b""
    for i in reversed(range(n)):
        pad = -position % align
        body += b"\x00" * pad
        position += pad
        offsets[i] = position
        body += levels[i]
        position += len(levels[i])
    header = IDENTIFIER + struct.pack("<9I", vk, type_size, width, height, 0, 0, faces, n, 0)
    header += struct.pack("<4I2Q", dfd_offset, len(dfd), 0, 0, 0, 0)
    index = b"".join(struct.pack("<3Q", offsets[i], len(levels[i]), len(levels[i])) for i in range(n))
    return header + index + dfd + body


# basisu's (quality, effort) per effort name. UASTC's quality below 100 turns on rate-distortion
# optimisation (smaller files, about 6 dB less): off here, Zstandard does the size. Measured on 1024^2:
# UASTC effort 1 / 3 / 6: 0.5 / 1.3 / 3.7 s, 54.3 / 54.7 / 55.9 dB on a smooth picture.
_BASIS_EFFORT = {
    "uastc": {"fast": (100, 1), "basic": (100, 3), "slow": (100, 6)},
    "etc1s": {"fast": (50, 1), "basic": (75, 3), "slow": (100, 5)},
}


BASIS_EXTRA = 'Basis Universal (etc1s, uastc) needs the basisu extra: pip install "texbake[basisu]"'


def basis_available() -> bool:
    """True when Basis Universal's encoder (PyPI alktx2, the `basisu` extra) is installed."""
    import importlib.util

    return importlib.util.find_spec("alktx2") is not None


def basis_ktx2_bytes(
    levels: list[np.ndarray], codec: str, srgb: bool, quality: str = "basic", zstd: int | None = 9, threads: int = 2
) -> bytes:
    """A KTX2 file of Basis Universal `levels` (finest first; (H, W, 4) uint8 stored values).

    Parameters
    ----------
    codec : {'etc1s', 'uastc'}
        ETC1S (BasisLZ-supercompressed, smallest) or UASTC (highest quality; `zstd` supercompresses it).
    quality : {'fast', 'basic', 'slow'}
        Encoder effort (and ETC1S's codebook size).
    zstd : int or None
        Zstandard level for UASTC (None: none).
    """
    try:
        import alktx2
    except ImportError:
        raise JobError(f"{BASIS_EXTRA} (or use a BCn codec: bc7, bc5, ...)") from None

    raw = [(np.ascontiguousarray(level, np.uint8).tobytes(), level.shape[1], level.shape[0]) for level in levels]
    alpha = bool(any((level[..., 3] < 255).any() for level in levels))
    basis_quality, effort = _BASIS_EFFORT[codec][quality]
    try:
        data = bytes(
            alktx2.encode_raw_mips_to_ktx2(
                raw,
                alpha,
                codec=codec,  # type: ignore[arg-type]  # codec: one of BASIS_CODECS
                quality=basis_quality,
                effort=effort,
                srgb=srgb,
                linear=not srgb,
                threads=threads,
                check_for_alpha=False,
                force_alpha=alpha,
                zstd_supercompression_level=zstd if codec == "uastc" else None,
            )
        )
    except RuntimeError as exc:
        raise JobError(f"Basis Universal ({codec}) encoding failed: {exc}") from None
    return _with_primaries(data, primaries(srgb))


def _with_primaries(data: bytes, value: int) -> bytes:
    """A KTX2 file with its DFD's colorPrimaries set (basisu writes BT.709 for linear data too)."""
    dfd_offset = struct.unpack_from("<I", data, 48)[0]
    out = bytearray(data)
    out[dfd_offset + _DFD_PRIMARIES_BYTE] = value
    return bytes(out)


# VK_FORMAT_R16G16B16A16_SFLOAT: the uncompressed HDR format glTF-IBL-Sampler writes its cubes in.
_VK_RGBA16F = 97


def _dfd_rgba16f() -> bytes:
    """The data format descriptor of R16G16B16A16_SFLOAT (as KTX-Software's `ktx create` writes it)."""
    block = struct.pack(
        "<IHHBBBB4B8B",
        0,  # vendor 0 (Khronos), descriptor type 0 (basic)
        2,  # version 1.3
        24 + 16 * 4,
        1,
        _DF_PRIMARIES_BT709,
        _DF_TRANSFER_LINEAR,
        0,  # RGBSDA, straight alpha
        0,
        0,
        0,
        0,  # texel block 1x1x1x1, each stored minus one
        8,
        0,
        0,
        0,
        0,
        0,
        0,
        0,
    )
    signed_float = 0xC0  # KHR_DF_SAMPLE_DATATYPE_SIGNED | KHR_DF_SAMPLE_DATATYPE_FLOAT
    for channel, offset in ((0, 0), (1, 16), (2, 32), (15, 48)):
        block += struct.pack("<HBB4BII", offset, 15, channel | signed_float, 0, 0, 0, 0, 0xBF800000, _ONE_F32)
    return struct.pack("<I", 4 + len(block)) + block


def cube_ktx2_bytes(levels: list[np.ndarray]) -> bytes:
    """A KTX2 cube map of half-float RGBA `levels` (finest first), each (6, h, w, C) linear values.

    Faces in KTX2's (and OpenGL's and Vulkan's) order +X, -X, +Y, -Y, +Z, -Z, rows top first; three
    channels get an opaque alpha. What glTF-Sample-Viewer loads for its specular (a GGX chain as the
    mips) and Lambertian cubes, as glTF-IBL-Sampler writes them.
    """
    width, height = levels[0].shape[2], levels[0].shape[1]
    data = []
    for level in levels:
        rgba = np.ones(level.shape[:3] + (4,), np.float16)
        rgba[..., : min(level.shape[3], 3)] = np.clip(level[..., :3], -65504, 65504)
        data.append(np.ascontiguousarray(rgba).tobytes())
    return _container(_VK_RGBA16F, 2, width, height, 6, _dfd_rgba16f(), data, 8)  # aligned to the 8-byte texel

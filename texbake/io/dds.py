"""DirectDraw Surface files of BCn blocks, with the DX10 header (the form D3D10+, Unreal, Unity and OIIO read).

Layout: "DDS ", the 124-byte DDS_HEADER, the 20-byte DDS_HEADER_DXT10, then every MIP level's blocks,
finest first. Row 0 is the top of the image.
"""

from __future__ import annotations

import struct

from texbake.io.blocks import BLOCK_CODECS

# DDS_HEADER flags: CAPS | HEIGHT | WIDTH | PIXELFORMAT | LINEARSIZE, + MIPMAPCOUNT with mips.
_FLAGS, _MIPMAPCOUNT = 0x1 | 0x2 | 0x4 | 0x1000 | 0x80000, 0x20000
# dwCaps: TEXTURE, + COMPLEX | MIPMAP with mips.
_CAPS_TEXTURE, _CAPS_MIPS = 0x1000, 0x8 | 0x400000
_DDPF_FOURCC = 0x4
_DIMENSION_TEXTURE2D = 3


def dds_bytes(levels: list[bytes], width: int, height: int, codec: str, srgb: bool) -> bytes:
    """A DDS file of BCn `levels` (finest first; each the blocks of a level half the last's size).

    `srgb` picks the _SRGB DXGI format (BC1, BC3 and BC7 have one; the others store data).
    """
    spec = BLOCK_CODECS[codec]
    dxgi = spec.dxgi_srgb if srgb and spec.dxgi_srgb else spec.dxgi
    mips = len(levels) > 1
    flags = _FLAGS | (_MIPMAPCOUNT if mips else 0)
    caps = _CAPS_TEXTURE | (_CAPS_MIPS if mips else 0)
    header = struct.pack("<4s7I44x", b"DDS ", 124, flags, height, width, len(levels[0]), 0, len(levels))
    pixel_format = struct.pack("<2I4s5I", 32, _DDPF_FOURCC, b"DX10", 0, 0, 0, 0, 0)
    header += pixel_format + struct.pack("<5I", caps, 0, 0, 0, 0)
    dx10 = struct.pack("<5I", dxgi, _DIMENSION_TEXTURE2D, 0, 1, 0)
    return header + dx10 + b"".join(levels)

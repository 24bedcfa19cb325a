"""What a map's values are, what a file can store, and how the one goes into the other.

Every map kind declares its value **domain** (a unit vector in tangent space or in object/world space,
signed data, data in [0, 1], color, HDR color, flat IDs); every file format and GPU codec is a
**storage** that declares what it holds (signed values, values above 1, exact values, how many
channels, metadata that says how to decode). `plan` puts the two together: the encoding every writer
applies, or the reason the combination would lose data, which `validate` reports before any work.

Encodings (stored -> value):
- unit vectors in an unsigned storage, and in float files by default, as Blender, Substance and
  Marmoset write them: n = 2 s - 1 ("n*0.5+0.5"); `raw` float files store n itself;
- signed data in an unsigned storage: value = stored * scale + offset, per channel, recorded in the
  file's `texbake:scale` and `texbake:offset` attributes (or fixed by the config, e.g. a height map's
  `range`); float files store it as it is;
- HDR color in an unsigned storage is clipped at 1 (after `exposure`); BC6H and float files keep it.

Imports nothing heavy: the config loader uses it.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path


class Domain(StrEnum):
    """The value domain of a map's main output."""

    COLOR = "color"
    """Color in [0, 1], color-managed (albedo)."""
    HDR = "hdr"
    """Scene-linear color >= 0, unbounded (light maps, emission)."""
    UNIT = "unit"
    """Data in [0, 1] (AO, cavity, thickness, masks)."""
    SIGNED = "signed"
    """Signed, unbounded data (heights, positions, curvature)."""
    TANGENT_VECTOR = "tangent_vector"
    """Unit vector in tangent space: z >= 0, so X and Y with a rebuilt Z (BC5) suffice."""
    VECTOR = "vector"
    """Unit vector in object or world space: any direction, all three components needed."""
    ID = "id"
    """Flat labels: exact values, point-sampled, never blended."""

    @property
    def is_vector(self) -> bool:
        return self in (Domain.TANGENT_VECTOR, Domain.VECTOR)

    @property
    def is_color(self) -> bool:
        return self in (Domain.COLOR, Domain.HDR, Domain.ID)


@dataclass(frozen=True)
class Storage:
    """What one kind of stored pixel holds.

    Attributes
    ----------
    name : str
        As messages name it (`uint8 PNG`, `BC5`, ...).
    signed : bool
        Holds negative values.
    hdr : bool
        Holds values above 1.
    lossless : bool
        Gives back the values written (up to its precision).
    metadata : bool
        Keeps texbake's decode attributes (`texbake:scale`, ...) beside the pixels.
    channels : int
        Channels it stores at most.
    rebuilds_z : bool
        Stores X and Y of a unit vector; readers rebuild Z = +sqrt(1 - x^2 - y^2) (BC5).
    """

    name: str
    signed: bool
    hdr: bool
    lossless: bool
    metadata: bool
    channels: int = 4
    rebuilds_z: bool = False

    @property
    def unsigned_unit(self) -> bool:
        """Holds [0, 1] only (integer files and the LDR GPU codecs)."""
        return not self.signed and not self.hdr


# Files whose readers give back OIIO's string attributes (TIFF and TX keep only TIFF's own tags; DDS and
# KTX2 keep none of texbake's).
_KEEPS_METADATA = (".png", ".exr")

CODEC_STORAGE: dict[str, Storage] = {
    "bc1": Storage("BC1", signed=False, hdr=False, lossless=False, metadata=False),
    "bc3": Storage("BC3", signed=False, hdr=False, lossless=False, metadata=False),
    "bc4": Storage("BC4", signed=False, hdr=False, lossless=False, metadata=False, channels=1),
    "bc5": Storage("BC5", signed=False, hdr=False, lossless=False, metadata=False, channels=2, rebuilds_z=True),
    # ISPC's encoder writes BC6H_UF16 only: negative values decode to 0.
    "bc6h": Storage("BC6H (unsigned)", signed=False, hdr=True, lossless=False, metadata=False, channels=3),
    "bc7": Storage("BC7", signed=False, hdr=False, lossless=False, metadata=False),
    "etc1s": Storage("Basis ETC1S", signed=False, hdr=False, lossless=False, metadata=False),
    "uastc": Storage("Basis UASTC", signed=False, hdr=False, lossless=False, metadata=False),
}
"""What each GPU codec stores."""

GPU_EXTENSIONS = (".dds", ".ktx2")
"""Files whose pixels are GPU blocks: their codec, not a pixel type, says what they hold."""


def file_storage(path: str | Path, pixel_type: str, codec: str | None = None) -> Storage:
    """What a file stores: its codec's storage for DDS/KTX2 (`codec` resolved), else its pixel type's."""
    ext = Path(path).suffix.lower()
    if ext in GPU_EXTENSIONS:
        assert codec is not None, "GPU files store by codec"
        return CODEC_STORAGE[codec]
    metadata = ext in _KEEPS_METADATA
    lossless = ext not in (".jpg", ".jpeg", ".webp")
    label = f"{pixel_type} {ext.lstrip('.').upper()}"
    if pixel_type in ("half", "float"):
        return Storage(label, signed=True, hdr=True, lossless=lossless, metadata=metadata)
    return Storage(label, signed=False, hdr=False, lossless=lossless, metadata=metadata)


def default_codec(ext: str, domain: Domain, channels: int) -> str:
    """The GPU codec a .dds / .ktx2 file gets when none is asked for.

    DDS: BC6H for HDR color, BC5 for tangent-space normals (and two channels), BC4 for one channel,
    else BC7. KTX2: BC6H for HDR color, else Basis UASTC (what KHR_texture_basisu viewers load).
    """
    if domain is Domain.HDR:
        return "bc6h"
    if ext == ".ktx2":
        return "uastc"
    if domain is Domain.TANGENT_VECTOR or channels == 2:
        return "bc5"
    return "bc4" if channels == 1 else "bc7"


def default_pixel_type(path: str | Path, domain: Domain | None = None) -> str:
    """half for EXR, and for .tx / .tif of HDR or signed values (they keep them); uint8 otherwise."""
    ext = Path(path).suffix.lower()
    if ext == ".exr":
        return "half"
    if ext in (".tx", ".tif", ".tiff") and domain in (Domain.HDR, Domain.SIGNED):
        return "half"
    return "uint8"


@dataclass(frozen=True)
class Encoding:
    """How a map's values go into one storage.

    Attributes
    ----------
    vectors : str
        Unit vectors: `n*0.5+0.5` or `raw`; "" for other domains.
    remap : bool
        Signed data is remapped into [0, 1] (value = stored * scale + offset).

    HDR color in an unsigned storage needs no encoding: it is clipped at 1 (after `exposure`).
    """

    vectors: str = ""
    remap: bool = False


UNORM = "n*0.5+0.5"
"""Unit vectors stored as n * 0.5 + 0.5."""


class StorageProblem(ValueError):
    """A map's values cannot go into a storage without losing data; the message says why and what fits."""


def plan(
    domain: Domain,
    storage: Storage,
    channels: int,
    *,
    float_vectors: str = UNORM,
    self_describing: bool = True,
) -> Encoding:
    """The encoding of a map of `domain` with `channels` channels in `storage`.

    Parameters
    ----------
    float_vectors : {'n*0.5+0.5', 'raw'}
        How float files store unit vectors (the engine target's, or the map's `float_encoding`).
    self_describing : bool
        The remap of signed data is fixed by the config (a height map's `range`) or not needed to read
        the map; False when the reader needs the file's scale/offset attributes.

    Raises
    ------
    StorageProblem
        When the combination loses data: object-space vectors in BC5, signed data in a storage that
        keeps neither sign nor its scale, IDs in a lossy codec, more channels than stored.
    """
    if channels > storage.channels and not (storage.rebuilds_z and domain is Domain.TANGENT_VECTOR):
        raise StorageProblem(f"{storage.name} stores {storage.channels} channel(s), the map has {channels}")
    if domain is Domain.VECTOR and storage.rebuilds_z:
        raise StorageProblem(
            f"{storage.name} keeps X and Y and readers rebuild Z >= 0, but object- and world-space normals point "
            "every way (use bc7 or uastc, or space: tangent)"
        )
    if domain.is_vector:
        return Encoding(vectors=UNORM if storage.unsigned_unit or not storage.signed else float_vectors)
    if domain is Domain.SIGNED and not storage.signed:
        if not storage.metadata and not self_describing:
            raise StorageProblem(
                f"{storage.name} holds no negative values and keeps no scale/offset to decode a remap "
                "(write .exr or a half .tx, or .png, which keeps texbake:scale and texbake:offset)"
            )
        return Encoding(remap=True)
    if domain is Domain.ID and not storage.lossless:
        raise StorageProblem(f"{storage.name} is lossy: ID colors must stay exact (write .png or .exr)")
    return Encoding()

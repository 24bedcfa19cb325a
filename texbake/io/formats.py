"""File formats texbake reads and writes, by extension (no imports: cheap for the CLI)."""

MESH_EXTENSIONS = (".obj", ".ply", ".stl", ".off", ".gltf", ".glb")
"""Mesh files read through trimesh."""

OUTPUT_IMAGE_EXTENSIONS = (".png", ".exr", ".tif", ".tiff")
"""Image files a map can be written to."""

TEXTURE_EXTENSIONS = (".png", ".exr", ".tif", ".tiff", ".tx", ".dds", ".ktx2", ".jpg", ".jpeg", ".tga")
"""Texture files `texbake texture convert` and a map's `encoding:` write (TX, DDS and KTX2 MIP-mapped)."""

_BLOCK_CODECS = ("bc1", "bc3", "bc4", "bc5", "bc6h", "bc7")
TEXTURE_CODECS = {".dds": _BLOCK_CODECS, ".ktx2": ("etc1s", "uastc", *_BLOCK_CODECS)}
"""GPU codecs each compressed texture format takes (the writers: texbake.outputs.containers)."""

OBJ_IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".tga", ".tif", ".tiff")
"""Images OBJ viewers open, and so an MTL may name."""


def obj_material_file(slot: str | None, path: str, pixel_type: str | None) -> bool:
    """True when a map of material `slot` written to `path` is one an OBJ's MTL names: the base color in
    any file (a readable one if there is one), normals and emission in 8/16-bit files OBJ viewers open."""
    if slot == "base_color":
        return True
    readable = path.lower().endswith(OBJ_IMAGE_EXTENSIONS) and (pixel_type or "uint8") in ("uint8", "uint16")
    return slot in ("normal", "emissive") and readable

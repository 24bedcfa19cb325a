"""The output stage: baked values to stored images (resolve, encode, fill, pad), files, and the mesh.

The job runner hands each map's values here; nothing here names a concrete map type: what a type
needs (color management, integer encoding, metadata, a material slot) comes from its MapKind.
"""

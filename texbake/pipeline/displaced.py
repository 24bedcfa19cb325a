"""Meshes with `displace:`: the displaced mesh is made once per content into the cache's folder and named
as the mesh's `source`, so transfer maps, cache keys and input checks see an ordinary high-poly file.

The file's name hashes everything its bytes depend on: texbake's code, the mesh file (or primitive), the
`displace` settings, the job's textures and the images they read. It is written under a temporary name
and renamed into place, so concurrent jobs never read half a file.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import replace
from pathlib import Path

import numpy as np

from texbake.config.loader import LoadedJob
from texbake.config.schema import MeshSpec
from texbake.errors import ConfigError
from texbake.io.cache import Cache


def with_displaced_sources(job: LoadedJob, cache: Cache) -> LoadedJob:
    """`job` with every `displace:` mesh's `source` set to its displaced mesh (made if not kept yet)."""
    if not any(m.displace is not None for m in job.spec.meshes):
        return job
    meshes = [
        m if m.displace is None else m.model_copy(update={"source": str(_made(job, i, m, cache))})
        for i, m in enumerate(job.spec.meshes)
    ]
    return replace(job, spec=job.spec.model_copy(update={"meshes": meshes}))


def _made(job: LoadedJob, index: int, mesh_spec: MeshSpec, cache: Cache) -> Path:
    """The displaced mesh's file (OBJ with the mesh's UVs), in the file's own coordinates."""
    from texbake.bake.displace import displace, too_many_faces, write_displaced
    from texbake.io.meshes import load_mesh, primitive_mesh
    from texbake.pipeline.cache import FileHashes, code_version

    spec = mesh_spec.displace
    assert spec is not None
    files = FileHashes(job, cache)
    textures = {name: node.model_dump(mode="json") for name, node in job.spec.textures.items()}
    inputs = {
        "code": code_version(),
        "mesh": sorted(files.of(mesh_spec.path).values()) if mesh_spec.path else mesh_spec.primitive,
        "displace": spec.model_dump(mode="json"),
        "textures": textures,
        "images": sorted(files.read_by(job.spec.textures).values()),
    }
    key = hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()
    path = cache.root / "displaced" / f"{key}.obj"
    if path.is_file():
        return path
    if mesh_spec.path is not None:
        mesh = load_mesh(job.resolve(mesh_spec.path), mesh_spec.label)
    else:
        assert mesh_spec.primitive is not None
        mesh = primitive_mesh(mesh_spec.primitive, mesh_spec.label)
    if problem := too_many_faces(mesh, spec.subdivide):
        raise ConfigError(
            f"{job.where(('meshes', index, 'displace', 'subdivide'))}: meshes[{index}].displace."
            f"subdivide: {spec.subdivide} makes {problem}"
        )
    moved = displace(
        mesh, job.spec.textures[spec.texture], spec.scale, spec.subdivide, dict(job.spec.textures), job.base_dir
    )
    if not np.isfinite(moved.positions).all():
        raise ConfigError(
            f"{job.where(('meshes', index, 'displace', 'texture'))}: meshes[{index}].displace: "
            f"the height '{spec.texture}' is not finite everywhere on {mesh_spec.label}"
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{key}.{os.getpid()}.obj")
    try:
        write_displaced(partial, moved)
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)
    return path

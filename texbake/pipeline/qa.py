"""The QA report's checks of a bake and the warnings they raise (texels inside geometry, ray misses,
non-finite values, nothing covered, unpaired parts)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from texbake.config.loader import LoadedJob
from texbake.config.maps import Transfer
from texbake.config.schema import MeshSpec

if TYPE_CHECKING:
    from texbake.config.maps import MapOutput
    from texbake.config.schema import QALimits
    from texbake.io.meshes import Mesh


def map_qa(
    mesh: str,
    index: int,
    map_spec: MapOutput,
    valid: np.ndarray | None,
    miss: np.ndarray | None,
    limits: QALimits,
    warnings: list[str],
) -> dict[str, Any]:
    """The QA entry of one map: shares of texels inside geometry and of transfer rays that met nothing;
    above `bake.qa`'s limits they are warnings too."""
    entry: dict[str, Any] = {"map": index, "type": map_spec.type}
    filled = getattr(map_spec, "misses", "nearest") == "fill"
    if valid is not None and filled and miss is not None:
        valid = valid | miss  # the misses' fill is reported as misses, not as texels inside geometry
    if valid is not None:
        entry["inside_geometry"] = float((~valid).mean()) if len(valid) else 0.0
        if not valid.all():
            warnings.append(
                f"{mesh}: {int((~valid).sum())} {map_spec.type} texels sit inside geometry; filled from neighbours"
            )
    if miss is not None:
        share = float(miss.mean()) if len(miss) else 0.0
        entry["ray_miss"] = share
        if share > limits.ray_miss:
            warnings.append(
                f"{mesh}: bake.maps[{index}] ({map_spec.type}): {share:.1%} of the transfer rays met no"
                f" high mesh ({'filled from the texels that hit' if filled else 'closest points used instead'};"
                f" bake.qa.ray_miss is {limits.ray_miss:.0%}); check front/back or the cage"
            )
    return entry


def finite(
    baked: dict[str, np.ndarray],
    qa: dict[str, Any],
    mesh: str,
    index: int,
    kind: str,
    limit: float,
    warnings: list[str],
) -> dict[str, np.ndarray]:
    """A baker's outputs with values that are not finite numbers replaced by 0; the count of texels that had
    one goes into the QA entry (`nan_texels`), and above `bake.qa.nan` into a warning."""
    bad_texels = 0
    clean = {}
    for key, values in baked.items():
        finite = np.isfinite(values)
        if finite.all():
            clean[key] = values
            continue
        bad = ~finite.reshape(len(values), -1).all(axis=1)
        bad_texels = max(bad_texels, int(bad.sum()))
        clean[key] = np.where(finite, values, np.float32(0)).astype(values.dtype)
    qa["nan_texels"] = bad_texels
    texels = max(1, len(next(iter(baked.values())))) if baked else 1
    if bad_texels and bad_texels / texels > limit:
        warnings.append(
            f"{mesh}: bake.maps[{index}] ({kind}): {bad_texels} texels were not finite numbers"
            " (NaN or infinity, replaced by 0)"
        )
    return clean


def nothing_covered(mesh: Mesh, job: LoadedJob, method: str, outside: int, size: tuple[int, int]) -> str:
    """Why a mesh's layout covers no texel center, and what to do."""
    where = f"{job.where(('uv', 'mode'))}: uv.mode: {method}"
    faces = len(mesh.faces)
    if outside == faces:
        return (
            f"{where}: all {faces} faces of {mesh.name} lie outside the unit UV square [0, 1]^2, so no texel"
            " is baked; use uv: {mode: unwrap} (or move the UVs into the square)"
        )
    return (
        f"{where}: the layout of {mesh.name} covers no texel center at {size[0]}x{size[1]}"
        f" ({outside} of {faces} faces outside [0, 1]^2); raise bake.resolution or use uv: {{mode: unwrap}}"
    )


def warn_unpaired(mesh: Mesh, mesh_spec: MeshSpec, maps: list[MapOutput], job: LoadedJob, warnings: list[str]) -> None:
    """Name `*_low` parts that find no `*_high` partner in a source (they see the whole high mesh)."""
    from texbake.bake.transfer import load_cached, pairing

    if not mesh_spec.pair_by_name:
        return
    sources = {m.source for m in maps if isinstance(m, Transfer) and m.source}
    for source in sorted(sources):
        pairs, unpaired = pairing(mesh, load_cached(job.resolve(source)))
        if pairs and unpaired:
            warnings.append(
                f"{mesh.name}: parts {', '.join(unpaired)} have no *_high partner in {source}; they see all of it"
            )

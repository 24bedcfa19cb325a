"""The job's impostor stage (`bake.impostors`): planned before work, run after the maps."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from texbake import targets
from texbake.config.impostors import ImpostorSpec
from texbake.config.loader import LoadedJob, Loc
from texbake.errors import ConfigError
from texbake.io.atomic import OutputSet
from texbake.process import raise_if_stopped


def atlases(spec: ImpostorSpec) -> list[str]:
    """The atlases a spec writes: its maps, depth riding in the normal atlas's alpha when both are listed."""
    return [m for m in spec.maps if not (m == "depth" and "normal" in spec.maps)]


def files(job: LoadedJob, i: int, root: Path) -> dict[str, tuple[str, Loc]]:
    """{atlas name, `metadata`, `mesh`: (path, config key)} of impostor `i`."""
    spec = job.spec.bake.impostors[i]
    loc: Loc = ("bake", "impostors", i)
    names = [m.label for m in job.spec.meshes]
    if spec.mesh is not None and spec.mesh not in names:
        raise ConfigError(
            f"{job.where((*loc, 'mesh'))}: bake.impostors[{i}].mesh: no mesh named '{spec.mesh}' "
            f"(the job's meshes: {', '.join(names)})"
        )
    mesh = spec.mesh or (names[0] if len(names) == 1 else "scene")

    def filled(template: str, key: str) -> str:
        try:
            return str(root / template.format(mesh=mesh, config=job.path.stem))
        except (KeyError, IndexError, ValueError) as exc:
            raise ConfigError(
                f"{job.where((*loc, key))}: bake.impostors[{i}].{key}: bad placeholder ({exc}); "
                "{map}, {mesh} and {config} are known"
            ) from None

    out = {name: (filled(spec.output.replace("{map}", name), "output"), (*loc, "output")) for name in atlases(spec)}
    meta = spec.metadata or str(Path(spec.output.replace("{map}", "impostor")).with_suffix(".json"))
    out["metadata"] = (filled(meta, "metadata"), (*loc, "metadata"))
    if spec.mesh_output is not None:
        out["mesh"] = (filled(spec.mesh_output, "mesh_output"), (*loc, "mesh_output"))
    for name, (path, key) in out.items():
        suffix = Path(path).suffix.lower()
        valid = (".json",) if name == "metadata" else (".glb",) if name == "mesh" else (".png", ".exr", ".tif", ".tiff")
        if suffix not in valid:
            raise ConfigError(f"{job.where(key)}: {path}: unsupported format '{suffix}' (valid: {', '.join(valid)})")
    return out


def planned(job: LoadedJob, root: Path) -> list[tuple[str, Loc]]:
    """(path, config key) of every file the impostor stage writes."""
    return [entry for i in range(len(job.spec.bake.impostors)) for entry in files(job, i, root).values()]


def run_impostors(job: LoadedJob, root: Path, meshes: list[Any], outputs: OutputSet) -> list[dict[str, Any]]:
    """Bake and write every impostor; a report per impostor (its files, frames, bounds)."""
    from texbake.bake.impostors import bake_impostor
    from texbake.bake.lightmap import SceneShading, ShadedMesh
    from texbake.outputs.impostors import write_atlas, write_billboard_glb, write_metadata
    from texbake.raytrace.scene import RayScene

    spec = job.spec
    reports = []
    for i, imp in enumerate(spec.bake.impostors):
        raise_if_stopped()
        chosen = [(m, ms) for m, ms in zip(meshes, spec.meshes) if imp.mesh is None or ms.label == imp.mesh]
        with RayScene([m for m, _ in chosen]) as scene:
            shaded = [ShadedMesh(m, ms.albedo, ms.emission, ms.emission_strength) for m, ms in chosen]
            shading = SceneShading(
                shaded, scene, dict(spec.textures), job.base_dir, spec.color.working_space, spec.color.config
            )
            atlas = bake_impostor(
                scene,
                shading,
                [m for m, _ in chosen],
                layout=imp.layout,
                frames=imp.frames,
                frame_size=imp.frame_size,
                supersample=imp.supersample,
                maps=list(imp.maps),
                normal_space=imp.normal_space,
                billboard_views=imp.billboard_views,
                ao_samples=imp.ao_samples,
                seed=imp.seed,
                placement=imp.frame_placement or targets.value("impostor_frames", spec.target),
            )
        raise_if_stopped()
        paths = files(job, i, root)
        for name in atlases(imp):
            write_atlas(name, atlas.maps[name], paths[name][0], outputs, spec.color.working_space, spec.color.config)
        write_metadata(atlas, imp.layout, {n: paths[n][0] for n in atlases(imp)}, paths["metadata"][0], outputs)
        if "mesh" in paths:
            write_billboard_glb(atlas, paths["mesh"][0], outputs, spec.color.working_space, spec.color.config)
        reports.append(
            {
                "step": f"bake.impostors[{i}]",
                "files": [p for p, _ in paths.values()],
                "grid": list(atlas.grid),
                "frame_size": atlas.frame_size,
                "center": [float(x) for x in atlas.center],
                "radius": atlas.radius,
            }
        )
    return reports

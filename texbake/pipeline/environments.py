"""The job's environment stages: `bake.envmaps` (files converted and filtered) and `bake.probes`
(environment maps ray-traced from the scene), planned before work and run after the maps."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from texbake import targets
from texbake.config.envmaps import EnvOutputSpec
from texbake.config.loader import LoadedJob, Loc
from texbake.envmap.projections import frame
from texbake.envmap.tasks import EnvOutput, load, planned_files, process
from texbake.errors import ConfigError
from texbake.io.atomic import OutputSet
from texbake.process import raise_if_stopped

_FIELDS = {f.name for f in dataclasses.fields(EnvOutput)}


def env_output(spec: EnvOutputSpec, root: Path, target: str = "gltf") -> EnvOutput:
    """The envmap engine's record of a config output (paths made absolute under `root`; conventions the
    config leaves open from the engine `target`, texbake.targets)."""
    values = {k: v for k, v in spec.model_dump().items() if k in _FIELDS}
    values["roughness_mapping"] = spec.roughness_mapping or targets.value("roughness_lod", target)
    values["irradiance_units"] = targets.value("irradiance", target)
    values["convention"] = spec.convention or cube_convention(spec.output, spec.ggx_output, target=target)
    values["latlong"] = spec.latlong or targets.value("latlong", target)
    values["filters"] = tuple(values["filters"])
    values["output"] = str(root / spec.output)
    if spec.ggx_output is not None:
        values["ggx_output"] = str(root / spec.ggx_output)
    return EnvOutput(**values)


def cube_convention(*outputs: str | None, target: str = "gltf") -> str:
    """The cube convention of outputs the config leaves open: OpenGL's where one is a KTX2 cube (the KTX2
    spec's face table), else the target's."""
    if any(o is not None and o.lower().endswith(".ktx2") for o in outputs):
        return "opengl"
    return targets.value("cube_faces", target)


def steps(job: LoadedJob) -> list[tuple[Loc, EnvOutputSpec]]:
    """(config key, spec) of every envmap step and probe, in the order they run."""
    bake = job.spec.bake
    return [(("bake", "envmaps", i), s) for i, s in enumerate(bake.envmaps)] + [
        (("bake", "probes", i), s) for i, s in enumerate(bake.probes)
    ]


def planned(job: LoadedJob, root: Path) -> list[tuple[str, Loc]]:
    """(path, config key) of every file the environment stages write."""
    out = []
    for loc, spec in steps(job):
        try:
            files = planned_files(env_output(spec, root, job.spec.target))
        except ConfigError as exc:
            raise ConfigError(f"{job.where((*loc, 'output'))}: {exc}") from None
        out += [(f, (*loc, "output")) for f in files]
    return out


def run_environments(job: LoadedJob, root: Path, scene: Any, shading: Any, outputs: OutputSet) -> list[dict[str, Any]]:
    """Run every envmap step and probe into `outputs`; a report per step."""
    spec = job.spec
    reports = []
    for i, step in enumerate(spec.bake.envmaps):
        raise_if_stopped()
        src = step.input
        env = load(
            str(job.base_dir / src.path),
            src.projection,
            None if src.layout == "faces" else src.layout,
            src.up,
            src.rotation,
            src.convention,
            src.colorspace,
            spec.color.config,
            latlong=src.latlong or targets.value("latlong", spec.target),
        )
        reports.append(
            {
                "step": f"bake.envmaps[{i}]",
                **process(env, env_output(step, root, spec.target), outputs, spec.color.config),
            }
        )
    if spec.bake.probes:
        from texbake.bake.probes import bake_probe

        for i, probe in enumerate(spec.bake.probes):
            raise_if_stopped()
            out = env_output(probe, root, spec.target)
            env = bake_probe(
                probe,
                scene,
                shading,
                list(spec.lights),
                job.base_dir,
                spec.color.working_space,
                spec.color.config,
                frame("y", 0.0, out.convention, out.projection, out.latlong),
            )
            reports.append({"step": f"bake.probes[{i}]", **process(env, out, outputs, spec.color.config)})
    return reports

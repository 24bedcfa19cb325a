"""The work behind texbake's one-off commands, as functions: `unwrap`, `displace`, `preview` and the GGX
prefilter of `envmap prefilter`. The CLI parses options, calls these and prints what they return; a
script calls them the same way:

    import texbake
    report = texbake.unwrap_mesh("crate.obj", "crate_uv.obj", {"mode": "unwrap", "padding": 4}, 2048)

Each refuses an output that would overwrite one of its inputs and writes its files whole or not at all.
`labels` names a parameter in error messages as the caller knows it (the CLI passes its option names).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from texbake.errors import ConfigError

if TYPE_CHECKING:
    from texbake.config.schema import UVSpec
    from texbake.envmap.image import EnvMap
    from texbake.io.meshes import Mesh


def _label(labels: Mapping[str, str], name: str) -> str:
    return labels.get(name, name)


def unwrap_mesh(
    mesh: str | Path,
    output: str | Path,
    uv: UVSpec | Mapping[str, Any],
    resolution: int = 1024,
    preview: str | Path | None = None,
    labels: Mapping[str, str] = {},
) -> dict[str, Any]:
    """Lay out new UVs for a mesh file and write it with them (and a picture of the layout).

    Parameters
    ----------
    mesh, output : the mesh file read, and the one written (.obj, .glb, .ply)
    uv : a UVSpec, or a mapping of the config's `uv:` keys (a projection's own keys left out are fitted
        to the mesh's bounds)
    resolution : texels the layout is packed and measured for
    preview : optional PNG of the layout

    Returns
    -------
    dict
        The report: method, seconds, layout metrics (texbake.uv.metrics), outside_faces, warnings.
    """
    from texbake.config.loader import padding_problem
    from texbake.config.schema import UVSpec
    from texbake.io.atomic import OutputSet
    from texbake.io.formats import OUTPUT_IMAGE_EXTENSIONS
    from texbake.io.meshes import load_mesh, write_layout_mesh
    from texbake.pipeline.plan import check_command_output
    from texbake.uv import make_layout
    from texbake.uv.metrics import layout_metrics

    padding = uv.padding if isinstance(uv, UVSpec) else int(uv.get("padding", UVSpec.model_fields["padding"].default))
    if problem := padding_problem(padding, resolution):
        raise ConfigError(f"{_label(labels, 'padding')} {padding}: {problem}")
    mesh, output = str(mesh), str(output)
    out = check_command_output(_label(labels, "output"), output, [mesh], (".obj", ".glb", ".ply"))
    picture_path = None
    if preview is not None:
        picture_path = check_command_output(
            _label(labels, "preview"), str(preview), [mesh, output], OUTPUT_IMAGE_EXTENSIONS
        )
    warnings: list[str] = []
    source = load_mesh(mesh)
    spec = uv if isinstance(uv, UVSpec) else _fitted_uv(source, uv, _label(labels, "uv"))
    start = time.perf_counter()
    layout = make_layout(source, spec, resolution, warn=warnings.append)
    corner_uv = layout.uv[layout.faces]
    outside = int(((corner_uv < 0.0) | (corner_uv > 1.0)).any(axis=(1, 2)).sum())
    if outside:
        warnings.append(f"{mesh}: {outside} of {len(layout.faces)} faces reach outside the unit UV square")
    seconds = time.perf_counter() - start
    metrics = layout_metrics(source, layout, resolution)
    # The mesh and its preview are one set: both appear, or neither.
    with OutputSet() as outputs:
        write_layout_mesh(outputs.path(out), source, layout)
        if picture_path is not None:
            from texbake.io.color import SRGB
            from texbake.io.images import write_image
            from texbake.uv.preview import layout_preview

            picture = layout_preview(source, layout, min(resolution, 2048))
            write_image(outputs.path(picture_path), picture, pixel_type="uint8", colorspace=SRGB)
    return {
        "mesh": mesh,
        "output": output,
        "method": layout.method,
        "seconds": seconds,
        **metrics.to_dict(),
        "outside_faces": outside,
        "warnings": warnings,
    }


def _fitted_uv(mesh: Mesh, keys: Mapping[str, Any], label: str) -> UVSpec:
    """The UVSpec of the config's `uv:` keys, a projection's keys they leave out fitted to the mesh's bounds."""
    from pydantic import ValidationError

    from texbake.config.schema import UVSpec
    from texbake.uv.projections import fitted_parameters

    data = dict(keys)
    mode = str(data.get("mode", "unwrap"))
    params = {**fitted_parameters(mesh, mode), **(data.get(mode) or {})}
    if params:
        data[mode] = params
    try:
        return UVSpec.model_validate(data)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        where = ".".join(str(p) for p in err["loc"][1:]) or mode
        raise ConfigError(f"{label} {where}: {err['msg']}") from None


def displace_mesh(
    mesh: str | Path,
    output: str | Path,
    texture_file: str | Path,
    scale: float,
    subdivide: int = 3,
    labels: Mapping[str, str] = {},
) -> dict[str, Any]:
    """Subdivide a mesh file `subdivide` times and move every vertex along its normal by `scale` times the
    height texture of `texture_file` (texbake.config.loader.load_texture_file), then write it.

    Returns
    -------
    dict
        mesh, output, faces and vertices of the written mesh.
    """
    import numpy as np

    from texbake.bake.displace import displace, too_many_faces, write_displaced
    from texbake.config.loader import load_texture_file
    from texbake.io.atomic import OutputSet
    from texbake.io.meshes import load_mesh
    from texbake.pipeline.plan import check_command_output

    if not np.isfinite(scale):
        raise ConfigError(f"{_label(labels, 'scale')} {scale}: must be a finite number")
    mesh, output = str(mesh), str(output)
    tex = load_texture_file(texture_file)
    reads = [mesh, str(texture_file), *map(str, tex.image_paths())]
    out = check_command_output(_label(labels, "output"), output, reads, (".obj", ".glb", ".ply"))
    source = load_mesh(mesh)
    if problem := too_many_faces(source, subdivide):
        raise ConfigError(f"{_label(labels, 'subdivide')} {subdivide}: {problem}")
    moved = displace(source, tex.node, scale, subdivide, tex.named, tex.base_dir)
    with OutputSet() as outputs:
        write_displaced(outputs.path(out), moved)
    return {"mesh": mesh, "output": output, "faces": len(moved.faces), "vertices": len(moved.positions)}


def preview_jobs(
    configs: Sequence[str | Path],
    output: str,
    views: Sequence[str] | None = None,
    turntable: int | None = None,
    size: int = 512,
    out_dir: str | Path | None = None,
    labels: Mapping[str, str] = {},
) -> list[dict[str, Any]]:
    """A contact sheet PNG per baked job (texbake.pipeline.preview): `output`, with `{config}` for each
    config's stem when there are several. Never over a file a job reads or baked.

    Returns
    -------
    list of dict
        Per config: config, output, and the RMS of each view from its source render.
    """
    from texbake._version import __version__
    from texbake.config.loader import load_job
    from texbake.io.atomic import OutputSet
    from texbake.io.color import SRGB
    from texbake.io.images import write_image
    from texbake.pipeline.plan import check_command_output, input_files, planned_outputs
    from texbake.pipeline.preview import preview

    where = _label(labels, "output")
    if len(configs) > 1 and "{config}" not in output:
        raise ConfigError(f"{where} '{output}': several configs need {{config}} in the name (one sheet each)")
    jobs = [load_job(c) for c in configs]
    names = [output.replace("{config}", Path(c).stem) for c in configs]
    if len(set(names)) != len(names):
        raise ConfigError(f"{where} '{output}': two configs share a name: {{config}} must tell them apart")
    baked_in = Path(out_dir) if out_dir else None
    # Never over a file a job reads (its config, meshes, textures) nor one it baked (a map the sheet shows).
    reads = [*map(str, configs), *(str(p) for job in jobs for p, _, _ in input_files(job))]
    reads += [str(o.path) for job in jobs for o in planned_outputs(job, baked_in)]
    targets = [check_command_output(where, n, reads, (".png",)) for n in names]
    reports: list[dict[str, Any]] = []
    with OutputSet() as outputs:
        for job, name, target in zip(jobs, names, targets):
            result = preview(job, baked_in, list(views) if views else None, turntable, size)
            write_image(
                outputs.path(target),
                result.sheet,
                pixel_type="uint8",
                colorspace=SRGB,
                metadata={"Software": f"texbake {__version__}"},
            )
            reports.append({"config": str(job.path), "output": name, "rms": result.rms})
    return reports


def convert_envmap(
    env: EnvMap,
    output: str,
    projection: str = "cube",
    size: int | None = None,
    *,
    layout: str | None = None,
    filters: Sequence[str] = (),
    target: str = "gltf",
    convention: str | None = None,
    latlong: str | None = None,
    samples: int = 1024,
    irradiance_method: str = "sh9",
    clamp: float | None = None,
    sun_threshold: float | None = None,
    reads: Sequence[str] = (),
    labels: Mapping[str, str] = {},
) -> dict[str, Any]:
    """Write an EnvMap (texbake.envmap.tasks.load) in `projection` at face size `size` (default: about
    its texel density), with the maps `filters` name beside it (`irradiance`, `sh9`, `ggx`); the
    conventions left open are `target`'s (texbake.targets). `reads`: the files `env` came from.

    Returns
    -------
    dict
        files, and sh9 / sun where asked for (texbake.envmap.tasks.process).
    """
    import math

    from texbake import targets
    from texbake.envmap.projections import PROJECTIONS
    from texbake.envmap.tasks import EXTENSIONS, EnvOutput, check_memory, planned_files, process
    from texbake.io.atomic import OutputSet
    from texbake.pipeline.budget import available_memory
    from texbake.pipeline.environments import cube_convention
    from texbake.pipeline.plan import check_command_output

    if layout not in (None, "faces") and projection != "cube":
        raise ConfigError(f"{_label(labels, 'layout')} {layout}: lays out cube faces; the projection is {projection}")
    if size is None:
        proj = PROJECTIONS[projection]
        texels = env.faces.shape[0] * env.faces.shape[1] * env.faces.shape[2]
        size = max(1, int(round(math.sqrt(texels / (proj.faces * proj.aspect)))))
    spec = EnvOutput(
        output,
        projection,
        size,
        layout if projection == "cube" else None,
        convention or cube_convention(output, target=target),
        tuple(filters),
        ggx_samples=samples,
        irradiance_method=irradiance_method,
        clamp=clamp,
        sun_threshold=sun_threshold,
        roughness_mapping=targets.value("roughness_lod", target),
        irradiance_units=targets.value("irradiance", target),
        latlong=latlong or targets.value("latlong", target),
    )
    check_memory(spec, _label(labels, "size"), available_memory())  # before any work
    for path in planned_files(spec):
        check_command_output(_label(labels, "output"), path, list(reads), (*EXTENSIONS, ".json"))
    with OutputSet() as outputs:
        return process(env, spec, outputs)


def prefilter_envmap(
    env: EnvMap,
    output: str,
    size: int = 256,
    samples: int = 1024,
    roughness_mapping: str = "linear",
    layout: str | None = None,
    convention: str = "opengl",
    reads: Sequence[str] = (),
    labels: Mapping[str, str] = {},
) -> dict[str, Any]:
    """The GGX-prefiltered cube mips of an EnvMap (texbake.envmap.tasks.load) for split-sum IBL: one
    MIP-mapped .exr or .ktx2 cube, or with `{level}` in `output` one file set per level. `reads`: the
    files `env` came from (never overwritten).

    Returns
    -------
    dict
        files, levels, the roughness of each level, samples.
    """
    import numpy as np

    from texbake.envmap import filters
    from texbake.envmap.files import output_paths
    from texbake.envmap.image import EnvMap
    from texbake.envmap.projections import frame
    from texbake.envmap.tasks import EXTENSIONS, write_ggx_chain
    from texbake.io.atomic import OutputSet
    from texbake.pipeline.plan import check_command_output

    where = _label(labels, "output")
    levels = int(size).bit_length()
    if "{level}" in output:
        probe = EnvMap("cube", np.zeros((6, 1, 1, 1), np.float32))
        names = [n for lv in range(levels) for n in output_paths(probe, output.replace("{level}", str(lv)), layout)]
    elif output.lower().endswith((".exr", ".ktx2")):
        names = [output]
    else:
        raise ConfigError(
            f"{where} '{output}': a MIP-mapped chain is an .exr or a .ktx2 cube; name levels with {{level}} otherwise"
        )
    for name in names:
        check_command_output(where, name, list(reads), EXTENSIONS)
    chain = filters.ggx_chain(env.convert("cube", size, frame("y", 0.0, convention)), size, samples, roughness_mapping)
    roughness = [filters.roughness_of(i, len(chain), roughness_mapping) for i in range(len(chain))]
    with OutputSet() as outputs:
        files = write_ggx_chain(chain, output, outputs, layout, convention, roughness_mapping)
    return {"files": files, "levels": len(chain), "roughness": roughness, "samples": samples}

"""`texbake unwrap MESH -o OUT`: lay out UVs, write the mesh, report layout quality."""

from __future__ import annotations

import json
from typing import Any

import click

from texbake.cli.options import handle_errors, json_option, quiet_option


@click.command()
@click.argument("mesh", type=click.Path(exists=True, dir_okay=False, path_type=str))
@click.option("-o", "--output", required=True, help="Output mesh (.obj, .glb, .ply) with the new UVs.")
@click.option("--method", type=click.Choice(["unwrap", "xatlas", "planar", "cylindrical", "spherical", "projective", "box"]),
              default="unwrap", show_default=True,
              help="The config's uv.mode names; xatlas is another name for unwrap.")  # fmt: skip
@click.option("--preset", type=click.Choice(["texture", "lightmap"]), default=None, help="xatlas preset.")
@click.option("--resolution", type=click.IntRange(16, 16384), default=1024, show_default=True,
              help="Texels the layout is packed and measured for.")  # fmt: skip
@click.option("--padding", type=click.IntRange(0, 256), default=4, show_default=True, help="Texels between charts.")
@click.option("--param", "params", multiple=True, metavar="KEY=VALUE",
              help="A projection parameter (as in a config's uv.<method> keys), e.g. axis=0,1,0; repeatable."
                   " Projections fit the mesh's bounds by default.")  # fmt: skip
@click.option("--preview", type=click.Path(dir_okay=False), default=None, help="PNG picture of the layout.")
@json_option
@quiet_option
@handle_errors
def unwrap(mesh: str, output: str, method: str, preset: str | None, resolution: int, padding: int,
           params: tuple[str, ...], preview: str | None, as_json: bool, quiet: bool) -> None:  # fmt: skip
    """Lay out new UVs for MESH and write it to OUTPUT, with layout-quality numbers.

    Projections (planar, cylindrical, spherical, projective) are fitted to the
    mesh's bounds unless --param sets their keys; faces left outside the unit
    square are reported.
    """
    import time

    from texbake.config.loader import padding_problem
    from texbake.errors import ConfigError
    from texbake.io.atomic import OutputSet
    from texbake.io.formats import OUTPUT_IMAGE_EXTENSIONS
    from texbake.io.meshes import load_mesh, write_layout_mesh
    from texbake.pipeline.plan import check_command_output
    from texbake.uv import make_layout
    from texbake.uv.metrics import layout_metrics

    problem = padding_problem(padding, resolution)
    if problem:
        raise ConfigError(f"--padding {padding}: {problem}")
    out = check_command_output("--output", output, [mesh], (".obj", ".glb", ".ply"))
    preview_path = (
        check_command_output("--preview", preview, [mesh, output], OUTPUT_IMAGE_EXTENSIONS) if preview else None
    )
    warnings: list[str] = []
    source = load_mesh(mesh)
    start = time.perf_counter()
    spec = _uv_spec(source, method, padding, preset, params)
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
        if preview_path:
            from texbake.io.color import SRGB
            from texbake.io.images import write_image
            from texbake.uv.preview import layout_preview

            picture = layout_preview(source, layout, min(resolution, 2048))
            write_image(outputs.path(preview_path), picture, pixel_type="uint8", colorspace=SRGB)
    report = {"mesh": mesh, "output": output, "method": layout.method, "seconds": seconds, **metrics.to_dict(),
              "outside_faces": outside, "warnings": warnings}  # fmt: skip
    if as_json:
        click.echo(json.dumps(report, indent=2))
    elif not quiet:
        for w in warnings:
            click.echo(f"texbake: warning: {w}", err=True)
        click.echo(f"{output}: {layout.method}, {metrics.charts} charts, {seconds:.2f} s")
        click.echo(f"  utilization {metrics.utilization:.1%} at {resolution}^2, stretch L2 {metrics.stretch_l2:.3f}"
                   f" (max {metrics.stretch_linf:.2f}), angle distortion {metrics.angle_distortion:.3f},"
                   f" area distortion {metrics.area_distortion:.3f}")  # fmt: skip
        click.echo(f"  texel density spread (p95/p5) {metrics.texel_density_spread:.2f},"
                   f" overlapping faces {metrics.overlapping_faces}, flipped faces {metrics.flipped_faces}")  # fmt: skip


def _uv_spec(mesh: Any, method: str, padding: int, preset: str | None, params: tuple[str, ...]) -> Any:
    """The UVSpec of the command line: a projection fitted to the mesh, then `--param` keys on top."""
    from pydantic import ValidationError

    from texbake.config.schema import UVSpec
    from texbake.errors import ConfigError
    from texbake.uv.projections import fitted_parameters

    mode = "unwrap" if method == "xatlas" else method
    keys: dict[str, Any] = dict(fitted_parameters(mesh, mode))
    for item in params:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise click.BadParameter(f"'{item}' is not KEY=VALUE", param_hint="--param")
        if mode not in ("planar", "cylindrical", "spherical", "projective"):
            raise click.BadParameter(f"--method {method} takes no projection parameters", param_hint="--param")
        parts = [p.strip() for p in value.split(",")]
        try:
            numbers: Any = [float(p) for p in parts]
        except ValueError:
            numbers = value
        keys[key.strip()] = numbers[0] if isinstance(numbers, list) and len(numbers) == 1 else numbers
    try:
        return UVSpec.model_validate(
            {"mode": mode, "padding": padding, "preset": preset, **({mode: keys} if keys else {})}
        )
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        where = ".".join(str(p) for p in err["loc"][1:]) or mode
        raise ConfigError(f"--param {where}: {err['msg']}") from None

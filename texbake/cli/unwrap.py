"""`texbake unwrap MESH -o OUT`: lay out UVs, write the mesh, report layout quality."""

from __future__ import annotations

import json

import click

from texbake.cli.options import handle_errors, json_option, quiet_option


@click.command()
@click.argument("mesh", type=click.Path(exists=True, dir_okay=False, path_type=str))
@click.option("-o", "--output", required=True, help="Output mesh (.obj, .glb, .ply) with the new UVs.")
@click.option("--method", type=click.Choice(["xatlas", "planar", "cylindrical", "spherical", "projective", "box"]),
              default="xatlas", show_default=True)  # fmt: skip
@click.option("--preset", type=click.Choice(["texture", "lightmap"]), default=None, help="xatlas preset.")
@click.option("--resolution", type=click.IntRange(16, 16384), default=1024, show_default=True,
              help="Texels the layout is packed and measured for.")  # fmt: skip
@click.option("--padding", type=click.IntRange(0, 256), default=4, show_default=True, help="Texels between charts.")
@click.option("--preview", type=click.Path(dir_okay=False), default=None, help="PNG picture of the layout.")
@json_option
@quiet_option
@handle_errors
def unwrap(mesh: str, output: str, method: str, preset: str | None, resolution: int, padding: int,
           preview: str | None, as_json: bool, quiet: bool) -> None:  # fmt: skip
    """Lay out new UVs for MESH and write it to OUTPUT, with layout-quality numbers.

    Projections take their default parameters here; use a job config's `uv:`
    keys to set them.
    """
    import time
    from pathlib import Path

    from texbake.config.schema import UVSpec
    from texbake.errors import ConfigError
    from texbake.io.meshes import load_mesh, write_layout_mesh
    from texbake.uv import make_layout
    from texbake.uv.metrics import layout_metrics

    out = Path(output)
    if out.suffix.lower() not in (".obj", ".glb", ".ply"):
        raise ConfigError(f"--output '{output}': unsupported mesh format (valid: .obj, .glb, .ply)")
    warnings: list[str] = []
    source = load_mesh(mesh)
    start = time.perf_counter()
    spec = UVSpec(mode="unwrap" if method == "xatlas" else method, padding=padding, preset=preset)
    layout = make_layout(source, spec, resolution, warn=warnings.append)
    seconds = time.perf_counter() - start
    metrics = layout_metrics(source, layout, resolution)
    write_layout_mesh(out, source, layout)
    if preview:
        from texbake.io.color import SRGB
        from texbake.io.images import write_image
        from texbake.uv.preview import layout_preview

        write_image(Path(preview), layout_preview(source, layout, min(resolution, 2048)), pixel_type="uint8", colorspace=SRGB)
    report = {"mesh": mesh, "output": output, "method": layout.method, "seconds": seconds, **metrics.to_dict(),
              "warnings": warnings}  # fmt: skip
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

"""`texbake unwrap MESH -o OUT`: lay out UVs, write the mesh, report layout quality."""

from __future__ import annotations

import json
from typing import Any

import click

from texbake.cli.options import LazyChoice, handle_errors, json_option, quiet_option


def _methods() -> list[str]:
    """The config's uv.mode names (less `existing`: the mesh keeps its UVs), and xatlas, unwrap's other name."""
    from texbake.uv import UV_METHODS

    return [m for m in UV_METHODS if m != "existing"] + ["xatlas"]


@click.command()
@click.argument("mesh", type=click.Path(exists=True, dir_okay=False, path_type=str))
@click.option("-o", "--output", required=True, help="Output mesh (.obj, .glb, .ply) with the new UVs.")
@click.option(
    "--method",
    type=LazyChoice(_methods),
    default="unwrap",
    show_default=True,
    help="The config's uv.mode names; xatlas is another name for unwrap.",
)
@click.option("--preset", type=click.Choice(["texture", "lightmap"]), default=None, help="xatlas preset.")
@click.option(
    "--resolution",
    type=click.IntRange(16, 16384),
    default=1024,
    show_default=True,
    help="Texels the layout is packed and measured for.",
)
@click.option("--padding", type=click.IntRange(0, 256), default=4, show_default=True, help="Texels between charts.")
@click.option(
    "--param",
    "params",
    multiple=True,
    metavar="KEY=VALUE",
    help="A projection parameter (as in a config's uv.<method> keys), e.g. axis=0,1,0; repeatable."
    " Projections fit the mesh's bounds by default.",
)
@click.option("--preview", type=click.Path(dir_okay=False), default=None, help="PNG picture of the layout.")
@json_option
@quiet_option
@handle_errors
def unwrap(
    mesh: str,
    output: str,
    method: str,
    preset: str | None,
    resolution: int,
    padding: int,
    params: tuple[str, ...],
    preview: str | None,
    as_json: bool,
    quiet: bool,
) -> None:
    """Lay out new UVs for MESH and write it to OUTPUT, with layout-quality numbers.

    Projections (planar, cylindrical, spherical, projective) are fitted to the
    mesh's bounds unless --param sets their keys; faces left outside the unit
    square are reported.
    """
    from texbake.pipeline.tools import unwrap_mesh

    labels = {"output": "--output", "preview": "--preview", "padding": "--padding", "uv": "--param"}
    report = unwrap_mesh(mesh, output, _uv_keys(method, padding, preset, params), resolution, preview, labels)
    warnings = report["warnings"]
    if as_json:
        click.echo(json.dumps(report, indent=2))
    elif not quiet:
        for w in warnings:
            click.echo(f"texbake: warning: {w}", err=True)
        r = report
        click.echo(f"{output}: {r['method']}, {r['charts']} charts, {r['seconds']:.2f} s")
        click.echo(
            f"  utilization {r['utilization']:.1%} at {resolution}^2, stretch L2 {r['stretch_l2']:.3f}"
            f" (max {r['stretch_linf']:.2f}), angle distortion {r['angle_distortion']:.3f},"
            f" area distortion {r['area_distortion']:.3f}"
        )
        click.echo(
            f"  texel density spread (p95/p5) {r['texel_density_spread']:.2f},"
            f" overlapping faces {r['overlapping_faces']}, flipped faces {r['flipped_faces']}"
        )


def _uv_keys(method: str, padding: int, preset: str | None, params: tuple[str, ...]) -> dict[str, Any]:
    """The `uv:` keys of the command line: the method, padding, preset and each `--param KEY=VALUE`
    (numbers and comma-separated vectors parsed); texbake fits what they leave out to the mesh."""
    from texbake.uv.projections import POINT_PROJECTIONS

    mode = "unwrap" if method == "xatlas" else method
    keys: dict[str, Any] = {}
    for item in params:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise click.BadParameter(f"'{item}' is not KEY=VALUE", param_hint="--param")
        if mode not in POINT_PROJECTIONS:
            raise click.BadParameter(f"--method {method} takes no projection parameters", param_hint="--param")
        parts = [p.strip() for p in value.split(",")]
        try:
            numbers: Any = [float(p) for p in parts]
        except ValueError:
            numbers = value
        keys[key.strip()] = numbers[0] if isinstance(numbers, list) and len(numbers) == 1 else numbers
    return {"mode": mode, "padding": padding, "preset": preset, **({mode: keys} if keys else {})}

"""`texbake displace MESH --texture H.yaml -o OUT`: a subdivided mesh moved along its normals by a height."""

from __future__ import annotations

import json

import click

from texbake.cli.options import FINITE, handle_errors, json_option, quiet_option


@click.command()
@click.argument("mesh", type=click.Path(exists=True, dir_okay=False, path_type=str))
@click.option("-o", "--output", required=True, help="Output mesh (.obj, .glb, .ply).")
@click.option(
    "--texture",
    "texture_file",
    required=True,
    type=click.Path(exists=True, dir_okay=False, path_type=str),
    help="The height: a texture file (one node with `type:`, or `textures:` and `render:`).",
)
@click.option("--scale", type=FINITE, required=True, help="Mesh units per unit of height: P' = P + scale h N.")
@click.option(
    "--subdivide",
    type=click.IntRange(0, 8),
    default=3,
    show_default=True,
    help="Times each triangle is split into four before it moves.",
)
@json_option
@quiet_option
@handle_errors
def displace(
    mesh: str, output: str, texture_file: str, scale: float, subdivide: int, as_json: bool, quiet: bool
) -> None:
    """Subdivide MESH and move every vertex along its normal by SCALE times the height texture (read at
    its UVs, positions and normals), then write it: a high-poly `source` for normal, height and AO bakes
    onto MESH, so procedural surface detail becomes a normal map.
    """
    from texbake.pipeline.tools import displace_mesh

    labels = {"output": "--output", "scale": "--scale", "subdivide": "--subdivide"}
    report = displace_mesh(mesh, output, texture_file, scale, subdivide, labels=labels)
    if as_json:
        click.echo(json.dumps(report, indent=2))
    elif not quiet:
        click.echo(f"{output}: {report['faces']} faces, {report['vertices']} vertices")

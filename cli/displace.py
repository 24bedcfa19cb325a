"""`texbake displace MESH --texture H.yaml -o OUT`: a subdivided mesh moved along its normals by a height."""

from __future__ import annotations

import json

import click

from texbake.cli.options import FINITE, handle_errors, json_option, quiet_option


@click.command()
@click.argument("mesh", type=click.Path(exists=True, dir_okay=False, path_type=str))
@click.option("-o", "--output", required=True, help="Output mesh (.obj, .glb, .ply).")
@click.option("--texture", "texture_file", required=True, type=click.Path(exists=True, dir_okay=False, path_type=str),
              help="The height: a texture file (one node with `type:`, or `textures:` and `render:`).")  # fmt: skip
@click.option("--scale", type=FINITE, required=True, help="Mesh units per unit of height: P' = P + scale h N.")
@click.option("--subdivide", type=click.IntRange(0, 8), default=3, show_default=True,
              help="Times each triangle is split into four before it moves.")  # fmt: skip
@json_option
@quiet_option
@handle_errors
def displace(mesh: str, output: str, texture_file: str, scale: float, subdivide: int, as_json: bool,
             quiet: bool) -> None:  # fmt: skip
    """Subdivide MESH and move every vertex along its normal by SCALE times the height texture (read at
    its UVs, positions and normals), then write it: a high-poly `source` for normal, height and AO bakes
    onto MESH, so procedural surface detail becomes a normal map.
    """
    import numpy as np

    from texbake.bake.displace import displace as run
    from texbake.bake.displace import too_many_faces, write_displaced
    from texbake.config.loader import load_texture_file
    from texbake.errors import ConfigError
    from texbake.io.atomic import OutputSet
    from texbake.io.meshes import load_mesh
    from texbake.pipeline.plan import check_command_output

    if not np.isfinite(scale):
        raise ConfigError(f"--scale {scale}: must be a finite number")
    tex = load_texture_file(texture_file)
    out = check_command_output("--output", output, [mesh, texture_file, *map(str, tex.image_paths())],
                               (".obj", ".glb", ".ply"))  # fmt: skip
    source = load_mesh(mesh)
    if problem := too_many_faces(source, subdivide):
        raise ConfigError(f"--subdivide {subdivide}: {problem}")
    moved = run(source, tex.node, scale, subdivide, tex.named, tex.base_dir)
    with OutputSet() as outputs:
        write_displaced(outputs.path(out), moved)
    report = {"mesh": mesh, "output": output, "faces": len(moved.faces), "vertices": len(moved.positions)}
    if as_json:
        click.echo(json.dumps(report, indent=2))
    elif not quiet:
        click.echo(f"{output}: {report['faces']} faces, {report['vertices']} vertices")

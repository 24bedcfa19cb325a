"""`texbake info FILE`: facts about a mesh or an image."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from texbake.cli.options import handle_errors, json_option
from texbake.io.formats import MESH_EXTENSIONS


@click.command()
@click.argument("path", type=click.Path(exists=True, dir_okay=False, path_type=str))
@json_option
@handle_errors
def info(path: str, as_json: bool) -> None:
    """Describe a mesh (faces, bounds, UVs, parts, materials, watertight) or an image (size, channels, color space)."""
    facts: dict[str, Any]
    if Path(path).suffix.lower() in MESH_EXTENSIONS:
        from texbake.io.meshes import mesh_facts

        facts = {"kind": "mesh", **mesh_facts(path)}
    else:
        from texbake.io.images import read_info

        i = read_info(path)
        facts = {
            "kind": "image",
            "path": path,
            "format": i.format_name,
            "width": i.width,
            "height": i.height,
            "channels": i.channels,
            "channel_names": list(i.channel_names),
            "pixel_type": i.pixel_type,
            "colorspace": i.colorspace,
            "metadata": {k: _plain(v) for k, v in i.metadata.items()},
        }
    if as_json:
        click.echo(json.dumps(facts, indent=2))
        return
    for key, value in facts.items():
        if isinstance(value, dict):
            click.echo(f"{key}:")
            for k, v in value.items():
                click.echo(f"  {k}: {v}")
        elif key == "uv_sets":
            sets = ", ".join(
                f"{s['name']} u[{s['min'][0]:.3g}, {s['max'][0]:.3g}] v[{s['min'][1]:.3g}, {s['max'][1]:.3g}]"
                for s in value
            )
            click.echo(f"uv_sets: {sets or 'none'}")
        elif key in ("parts", "materials"):
            click.echo(f"{key}: {', '.join(value) or 'none'}")
        elif key == "bounds":
            click.echo(f"bounds: min {_vec(value[0])} max {_vec(value[1])}")
        else:
            click.echo(f"{key}: {value}")


def _vec(v: list[float]) -> str:
    return "(" + ", ".join(f"{x:.6g}" for x in v) + ")"


def _plain(value: Any) -> Any:
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    return str(value)

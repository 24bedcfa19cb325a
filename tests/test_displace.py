"""Displacement: a subdivided mesh moved along its normals by a height texture, used as a bake's high mesh;
its normal map equals the bump-mapped one of the same height."""

from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner

from texbake.cli.main import cli
from texbake.io.images import read_image
from texbake.io.meshes import load_mesh

PLANE = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n"
HEIGHT = "type: remap\ninput: {type: perlin, transform: {scale: 3}}\nfrom_range: [-1, 1]\nto_range: [0, 1]\n"


def test_displaced_plane_moves_along_its_normal(tmp_path):
    (tmp_path / "plane.obj").write_text(PLANE)
    (tmp_path / "h.yaml").write_text(HEIGHT)
    result = CliRunner().invoke(
        cli,
        [
            "displace",
            str(tmp_path / "plane.obj"),
            "--texture",
            str(tmp_path / "h.yaml"),
            "--scale",
            "0.05",
            "--subdivide",
            "4",
            "-o",
            str(tmp_path / "high.obj"),
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["faces"] == 2 * 4**4
    high = load_mesh(tmp_path / "high.obj")
    import yaml

    from texbake.textures import evaluate_texture

    h = evaluate_texture(yaml.safe_load(HEIGHT), uv=high.positions[:, :2], position=high.positions)[:, 0]
    # x, y stay (the normal is +z); z is 0.05 h at the vertex.
    np.testing.assert_allclose(high.positions[:, 2], 0.05 * h, atol=1e-9)
    assert high.positions[:, 2].max() > 0.02 and (high.normals[:, 2] > 0.8).all()


def test_a_displaced_high_mesh_bakes_the_bump_mapped_normal_map(tmp_path):
    (tmp_path / "plane.obj").write_text(PLANE)
    (tmp_path / "h.yaml").write_text(HEIGHT)
    result = CliRunner().invoke(
        cli,
        [
            "displace",
            str(tmp_path / "plane.obj"),
            "--texture",
            str(tmp_path / "h.yaml"),
            "--scale",
            "0.05",
            "--subdivide",
            "6",
            "-o",
            str(tmp_path / "high.obj"),
            "-q",
        ],
    )
    assert result.exit_code == 0, result.output
    (tmp_path / "job.yaml").write_text(
        "version: 1\nmeshes: [{path: plane.obj}]\nuv: {mode: existing}\n"
        "textures:\n  h: {type: remap, input: {type: perlin, transform: {scale: 3}}, from_range: [-1, 1],"
        " to_range: [0, 1]}\n"
        "bake:\n  resolution: 64\n  margin: 0\n  mesh_output: null\n  maps:\n"
        "    - {type: normal, space: object, source: high.obj, front: 0.1, back: 0.1, output: transfer.exr,"
        " pixel_type: float}\n"
        "    - {type: normal, space: object, bump: h, strength: 0.05, output: bump.exr, pixel_type: float}\n"
    )
    result = CliRunner().invoke(cli, ["bake", str(tmp_path / "job.yaml"), "-q", "--no-cache"])
    assert result.exit_code == 0, result.output
    transfer, _ = read_image(tmp_path / "transfer.exr")
    bump, _ = read_image(tmp_path / "bump.exr")
    inner = (slice(4, -4), slice(4, -4))  # away from the plane's border
    cos = (transfer[inner] * bump[inner]).sum(axis=-1)
    angle = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    tilt = np.degrees(np.arccos(np.clip(bump[inner][..., 2], -1, 1)))
    assert tilt.mean() > 2.0  # the height does tilt the normals
    assert angle.mean() < 0.1 * tilt.mean() + 0.2 and np.percentile(angle, 95) < 1.0, (angle.mean(), tilt.mean())


JOB = (
    "version: 1\nmeshes: [{path: plane.obj, displace: {texture: h, scale: 0.05, subdivide: 6}, front: 0.1, back: 0.1}]\n"
    "uv: {mode: existing}\n"
    "textures:\n  h: {type: remap, input: {type: perlin, transform: {scale: 3}}, from_range: [-1, 1],"
    " to_range: [0, 1]}\n"
    "bake:\n  resolution: 64\n  margin: 0\n  mesh_output: null\n  maps:\n"
    "    - {type: normal, space: object, output: transfer.exr, pixel_type: float}\n"
)
# The same plane bump-mapped by the same height, in a job of its own (a mesh's source reaches all its maps).
BUMP = JOB.replace("displace: {texture: h, scale: 0.05, subdivide: 6}, front: 0.1, back: 0.1", "").replace(
    "output: transfer.exr", "bump: h, strength: 0.05, output: bump.exr"
)


def test_displace_on_a_mesh_is_its_source(tmp_path):
    # The config form of the test above: `displace:` on the mesh makes the high mesh its maps transfer from.
    (tmp_path / "plane.obj").write_text(PLANE)
    (tmp_path / "job.yaml").write_text(JOB)
    cache = tmp_path / "cache"
    for _ in range(2):  # the second run restores from the cache, the displaced mesh kept in it
        result = CliRunner().invoke(cli, ["bake", str(tmp_path / "job.yaml"), "-q", "--cache", str(cache)])
        assert result.exit_code == 0, result.output
    assert len(list((cache / "displaced").glob("*.obj"))) == 1
    # A copy of the project elsewhere finds the same entries (the displaced mesh is named within the cache).
    copy = tmp_path / "copy"
    copy.mkdir()
    for name in ("plane.obj", "job.yaml"):
        (copy / name).write_bytes((tmp_path / name).read_bytes())
    result = CliRunner().invoke(cli, ["bake", str(copy / "job.yaml"), "--json", "--cache", str(cache)])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["cache"]["baked"] == 0, result.stdout
    (tmp_path / "bump.yaml").write_text(BUMP)
    assert CliRunner().invoke(cli, ["bake", str(tmp_path / "bump.yaml"), "-q", "--no-cache"]).exit_code == 0
    transfer, _ = read_image(tmp_path / "transfer.exr")
    bump, _ = read_image(tmp_path / "bump.exr")
    inner = (slice(4, -4), slice(4, -4))
    angle = np.degrees(np.arccos(np.clip((transfer[inner] * bump[inner]).sum(axis=-1), -1, 1)))
    tilt = np.degrees(np.arccos(np.clip(bump[inner][..., 2], -1, 1)))
    assert tilt.mean() > 2.0
    assert angle.mean() < 0.1 * tilt.mean() + 0.2 and np.percentile(angle, 95) < 1.0, (angle.mean(), tilt.mean())
    # Without a cache the same bytes come out of a displaced mesh kept for the job only.
    first = (tmp_path / "transfer.exr").read_bytes()
    result = CliRunner().invoke(cli, ["bake", str(tmp_path / "job.yaml"), "-q", "--no-cache"])
    assert result.exit_code == 0 and (tmp_path / "transfer.exr").read_bytes() == first


def test_displace_is_checked_before_work(tmp_path):
    (tmp_path / "plane.obj").write_text(PLANE)
    for change, message in (
        (("texture: h,", "texture: hh,"), "meshes[0].displace.texture: no texture named 'hh'"),
        (("front: 0.1", "source: plane.obj, front: 0.1"), "give 'displace' or 'source', not both"),
        (("subdivide: 6", "subdivide: 9"), "subdivide"),
    ):
        (tmp_path / "bad.yaml").write_text(JOB.replace(*change))
        result = CliRunner().invoke(cli, ["validate", str(tmp_path / "bad.yaml")])
        assert result.exit_code == 2 and message in result.output, result.output

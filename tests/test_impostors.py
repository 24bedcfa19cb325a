"""Impostors and billboards: frame directions, an analytic sphere, reconstruction between frames, and the job
step's files (atlases, JSON, billboard GLB)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import shared_mesh
from PIL import Image

from texbake.bake.impostors import (
    bake_impostor,
    frame_camera,
    frame_directions,
    hemi_octahedral_direction,
    octahedral_direction,
    reconstruct,
)
from texbake.bake.render import render_view
from texbake.cli.main import cli
from texbake.envmap import _kernels as K
from texbake.io.meshes import load_mesh, primitive_mesh
from texbake.raytrace.scene import RayScene


def test_frame_directions_follow_the_octahedral_mapping():
    n = 6
    dirs, grid = frame_directions("octahedral", n)
    assert grid == (n, n) and dirs.shape == (n * n, 3)
    np.testing.assert_allclose(np.linalg.norm(dirs, axis=1), 1.0, atol=1e-12)
    # Frames on the grid's vertices (Amplify Impostors, UE's ImpostorBaker): the first looks from -Y (the
    # square's corner), the middle of an odd grid from +Y.
    for k, d in enumerate(dirs):
        j, i = divmod(k, n)
        np.testing.assert_allclose(d, octahedral_direction(i / (n - 1), j / (n - 1)), atol=1e-12)
    np.testing.assert_allclose(dirs[0], [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(frame_directions("octahedral", 5)[0][12], [0, 1, 0], atol=1e-12)
    centers, _ = frame_directions("octahedral", n, placement="centers")
    for k, d in enumerate(centers):
        j, i = divmod(k, n)
        _, s, t = K.from_direction(K.OCTAHEDRAL, *d)
        assert (s, t) == pytest.approx(((i + 0.5) / n, (j + 0.5) / n), abs=1e-9)
    # Octahedral: the formula of Cigolle et al. with the pole on +Y at a few points.
    np.testing.assert_allclose(octahedral_direction(0.5, 0.5), [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(octahedral_direction(1.0, 0.5), [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(octahedral_direction(0.0, 0.0), [0, -1, 0], atol=1e-12)
    # Hemi-octahedral: the upper hemisphere only, +Y in the middle, the square's corners on the horizon.
    hemi, _ = frame_directions("hemi_octahedral", n)
    assert (hemi[:, 1] >= 0).all() and np.isclose(hemi[:, 1], 0).sum() == 4 * (n - 1)  # the horizon: the edge
    np.testing.assert_allclose(hemi_octahedral_direction(0.5, 0.5), [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(hemi_octahedral_direction(1.0, 0.5), np.array([1, 0, 1]) / 2**0.5, atol=1e-12)
    sides, grid = frame_directions("billboard", 0)
    assert grid == (3, 3) and np.allclose(sides[2], [1, 0, 0]) and np.allclose(sides[8], [0, 1, 0])


def test_sphere_impostor_has_its_analytic_normals_and_depth():
    sphere = primitive_mesh("sphere")  # radius 0.5, centered
    f = 64
    with RayScene([sphere]) as scene:
        atlas = bake_impostor(
            scene,
            None,
            [sphere],
            layout="octahedral",
            frames=4,
            frame_size=f,
            supersample=1,
            maps=["albedo", "normal", "depth"],
        )
    r = atlas.radius
    j, i = np.mgrid[0:f, 0:f]
    x, y = ((i + 0.5) / f * 2 - 1) * r, (1 - (j + 0.5) / f * 2) * r
    rho = np.hypot(x, y)
    inside = rho < 0.45
    z = np.sqrt(np.maximum(0.25 - rho**2, 0))
    for k in range(16):
        row, col = divmod(k, 4)
        right, up, forward = atlas.bases[k]
        frame = atlas.maps["normal"][row * f : (row + 1) * f, col * f : (col + 1) * f]
        analytic = (x[..., None] * right + y[..., None] * up - z[..., None] * forward) / 0.5
        got = frame[..., :3] * 2 - 1
        angle = np.degrees(np.arccos(np.clip((analytic * got).sum(-1), -1, 1)))
        assert angle[inside].max() < 2.0, k
        depth = (r - z) / (2 * r)  # the camera's near plane is the bounding sphere's front
        assert np.abs(frame[..., 3] - depth)[inside].max() < 1.0 / f, k
        alpha = atlas.maps["albedo"][row * f : (row + 1) * f, col * f : (col + 1) * f, 3]
        assert alpha.mean() == pytest.approx(np.pi * 0.25 / (2 * r) ** 2, rel=0.03)


@pytest.mark.slow
def test_reconstruction_between_frames_is_closer_than_the_nearest_frame():
    """The blend of the 3 frames around a direction (as an impostor shader does it, without parallax)
    against a direct render of that view: its coverage RMS beats the nearest frame's."""
    bunny = load_mesh(shared_mesh("stanford-bunny.obj"))
    n, f = 12, 96
    with RayScene([bunny]) as scene:
        atlas = bake_impostor(
            scene, None, [bunny], layout="octahedral", frames=n, frame_size=f, supersample=2, maps=["albedo"]
        )
        for s, t in ((0.37, 0.41), (0.6, 0.3)):
            d = octahedral_direction(s, t)
            direct = render_view(
                scene, None, frame_camera(d, atlas.center, atlas.radius), f, f, 2, albedo=False, normals=bunny.normals
            )
            blended = reconstruct(atlas, "albedo", d)[..., 3]
            i, j = round(s * (n - 1)), round(t * (n - 1))  # frames on the grid's vertices
            nearest = atlas.maps["albedo"][j * f : (j + 1) * f, i * f : (i + 1) * f, 3]
            rms = np.sqrt(((blended - direct.alpha) ** 2).mean())
            assert rms < np.sqrt(((nearest - direct.alpha) ** 2).mean())
            assert rms < 0.2


def test_impostor_and_billboard_job_writes_atlases_metadata_and_a_glb(tmp_path, write_config):
    import trimesh

    config = write_config(
        """
        version: 1
        meshes: [{primitive: torus, name: ring, albedo: [0.8, 0.2, 0.1]}]
        bake:
          impostors:
            - {mesh: ring, frames: 3, frame_size: 32, maps: [albedo, normal, depth], output: 'out/{mesh}_{map}.png'}
            - {layout: billboard, frame_size: 32, maps: [albedo], output: out/bb.png, mesh_output: out/bb.glb}
        """
    )
    r = CliRunner().invoke(cli, ["bake", str(config), "--json"])
    assert r.exit_code == 0, r.output
    out = tmp_path / "out"
    assert sorted(p.name for p in out.iterdir()) == [
        "bb.glb",
        "bb.json",
        "bb.png",
        "ring_albedo.png",
        "ring_impostor.json",
        "ring_normal.png",
    ]
    meta = json.loads((out / "ring_impostor.json").read_text())
    assert meta["grid"] == [3, 3] and len(meta["frames"]) == 9 and meta["atlases"]["normal"] == "ring_normal.png"
    np.testing.assert_allclose(meta["frames"][4]["direction"], [0, 1, 0], atol=1e-12)  # the middle frame looks down
    rgba = np.asarray(Image.open(out / "ring_albedo.png"))
    assert rgba.shape == (96, 96, 4)
    covered = rgba[..., 3] > 0
    assert 0.1 < covered.mean() < 0.9
    # Transparent texels carry the nearest covered color (no black halo in mips); covered ones the albedo.
    assert (rgba[~covered][:, :3].astype(int).sum(axis=1) > 0).all()
    assert np.abs(rgba[rgba[..., 3] == 255][:, :3].astype(int) - [231, 124, 89]).max() <= 2  # sRGB of 0.8, 0.2, 0.1
    glb = trimesh.load(out / "bb.glb")
    geometry = list(glb.geometry.values())[0]
    assert len(geometry.faces) == 18 and geometry.visual.material.alphaMode == "MASK"
    uv = geometry.visual.uv
    assert uv.min() >= 0 and uv.max() <= 1


@pytest.mark.parametrize(
    "impostor, words",
    [
        ("{mesh: nope, output: 'o_{map}.png'}", ["bake.impostors[0].mesh", "nope"]),
        ("{maps: [albedo, ao], output: o.png}", ["{map}"]),
        ("{mesh_output: o.glb, output: 'o_{map}.png'}", ["billboard"]),
        ("{output: 'o_{map}.jpg'}", ["unsupported format"]),
    ],
)
def test_bad_impostors_are_refused_before_work(tmp_path, write_config, impostor, words):
    config = write_config(f"version: 1\nmeshes: [{{primitive: box, name: box}}]\nbake:\n  impostors: [{impostor}]\n")
    r = CliRunner().invoke(cli, ["validate", str(config)])
    assert r.exit_code == 2, r.output
    line = r.output.strip()
    assert "\n" not in line and "Traceback" not in line
    for w in words:
        assert w in line, line


@pytest.mark.slow
def test_preview_renders_a_baked_job_and_refuses_an_unbaked_one(tmp_path, write_config):
    config = write_config(
        """
        version: 1
        meshes: [{primitive: torus, name: ring}]
        uv: {mode: unwrap, padding: 2}
        textures: {chk: {type: checker, scale: [8, 8]}}
        bake:
          resolution: 64
          maps:
            - {type: albedo, texture: chk, output: 'out/{mesh}_albedo.png'}
            - {type: ao, samples: 8, output: 'out/{mesh}_ao.png'}
        """
    )
    run = CliRunner()
    r = run.invoke(cli, ["preview", str(config), "-o", str(tmp_path / "p.png")])
    assert r.exit_code == 1 and "bake the job first" in r.output and "\n" not in r.output.strip()
    assert not (tmp_path / "p.png").exists()
    assert run.invoke(cli, ["bake", str(config), "-q"]).exit_code == 0
    r = run.invoke(cli, ["preview", str(config), "-o", str(tmp_path / "p.png"), "--turntable", "3", "--size", "64"])
    assert r.exit_code == 0, r.output
    sheet = np.asarray(Image.open(tmp_path / "p.png"))
    assert sheet.shape[1] > 2 * 64 and sheet.shape[0] > 3 * 64  # 3 views x (plain, baked maps)
    r = run.invoke(cli, ["preview", str(config), "-o", str(tmp_path / "q.png"), "--views", "nope"])
    assert r.exit_code == 2 and "unknown view 'nope'" in r.output


def test_perspective_camera_rays_follow_the_field_of_view():
    from texbake.raytrace.camera import Camera

    cam = Camera(position=(0.0, 0.0, 0.0), target=(0.0, 0.0, -1.0), projection="perspective", fov=90.0)
    origins, directions = cam.rays(2, 2)
    assert np.allclose(origins, 0)
    # 90 degrees: the pixel centers sit at +-1/2 of the unit image plane at distance 1, row 0 on top.
    expected = np.array([[-0.5, 0.5, -1], [0.5, 0.5, -1], [-0.5, -0.5, -1], [0.5, -0.5, -1]])
    np.testing.assert_allclose(directions, expected / np.linalg.norm(expected, axis=1, keepdims=True), atol=1e-6)
    ortho = Camera(position=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), extent=2.0)
    o, d = ortho.rays(2, 2, supersample=2)
    assert o.shape == (16, 3) and np.allclose(d, [0, 0, -1])
    np.testing.assert_allclose(o[0], [-1.5, 1.5, 5.0], atol=1e-6)  # first sample of the top-left pixel
    with pytest.raises(Exception, match="parallel"):
        Camera(position=(0.0, 0.0, 0.0), target=(0.0, 1.0, 0.0)).basis()


def test_views_filter_textures_by_the_pixel_footprint(tmp_path):
    """A 1-texel checker image on a plane seen whole in 16 x 16 pixels: with the rays' footprints every
    pixel averages many texels (mip-mapped), so the view is an even gray instead of point-sampled noise."""
    from texbake.bake.lightmap import SceneShading, ShadedMesh
    from texbake.io.images import write_image
    from texbake.raytrace.camera import Camera

    checker = (np.indices((256, 256)).sum(axis=0) % 2).astype(np.float32)[..., None].repeat(3, axis=2)
    write_image(tmp_path / "fine.png", checker, pixel_type="uint8")
    (tmp_path / "plane.obj").write_text(
        "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n"
    )
    plane = load_mesh(tmp_path / "plane.obj")
    from texbake.config.textures import Image as ImageNode

    node = ImageNode(type="image", path="fine.png", colorspace="Raw")
    with RayScene([plane]) as scene:
        shading = SceneShading([ShadedMesh(plane, node, None, 1.0)], scene, {}, tmp_path, "lin_rec709", None)
        view = render_view(scene, shading, Camera(position=(0, 0, 3), target=(0, 0, 0), extent=1.0), 16, 16)
    assert view.alpha.min() == 1.0
    assert np.abs(view.albedo - 0.5).max() < 0.05


BG = 0.4620  # the preview's background, 0.18 linear, in sRGB


@pytest.mark.slow
def test_preview_applies_each_map_in_its_own_space_and_shows_impostors(tmp_path, write_config):
    """An object-space normal map of a flat-shaded box shades it as its plain render does (decoded as object
    space, not as tangent space); every albedo gets its panel; an impostor-only job previews its impostor
    beside the mesh, and the two agree where both cover."""
    from texbake.config.loader import load_job
    from texbake.pipeline.preview import preview

    config = write_config(
        """
        version: 1
        meshes: [{primitive: box, name: crate}]
        uv: {mode: unwrap, padding: 2}
        textures: {chk: {type: checker, scale: [4, 4]}, gray: {type: mix, a: 0.5, b: 0.5}}
        bake:
          resolution: 128
          maps:
            - {type: albedo, texture: chk, output: 'out/{mesh}_chk.png'}
            - {type: albedo, texture: gray, output: 'out/{mesh}_gray.png'}
            - {type: normal, space: object, output: 'out/{mesh}_n.exr'}
        """
    )
    assert CliRunner().invoke(cli, ["bake", str(config), "-q"]).exit_code == 0
    result = preview(load_job(config), views=["three_quarter"], size=64)
    sheet = result.sheet
    # One row: plain, two albedos, the normal map, all maps.
    cell = 64 + 8
    panels = [sheet[8 : 8 + 64, 8 + k * cell : 8 + k * cell + 64] for k in range(5)]
    assert sheet.shape[1] == 8 + 5 * cell
    plain, chk, gray, normal, _ = panels
    # Object space, as the box's own normals (but at the edges, where lookups blend two faces' texels).
    assert (np.abs(normal - plain).max(axis=2) < 2 / 255).mean() > 0.95
    assert np.abs(chk - gray).max() > 0.2  # each albedo shows its own texture

    impostor = write_config(
        """
        version: 1
        meshes: [{primitive: sphere, name: ball}]
        bake:
          impostors:
            - {layout: hemi_octahedral, frames: 6, frame_size: 48, maps: [albedo, normal], output: 'out/{mesh}_{map}.png'}
        """,
        "imp.yaml",
    )
    assert CliRunner().invoke(cli, ["bake", str(impostor), "-q"]).exit_code == 0
    result = preview(load_job(impostor), views=["three_quarter"], size=48)
    mesh_panel = result.sheet[8 : 8 + 48, 8 : 8 + 48]
    impostor_panel = result.sheet[8 : 8 + 48, 8 + 56 : 8 + 56 + 48]
    both = (np.abs(mesh_panel - BG).max(axis=2) > 0.05) & (np.abs(impostor_panel - BG).max(axis=2) > 0.05)
    assert both.mean() > 0.3
    assert np.abs(mesh_panel[both] - impostor_panel[both]).mean() < 0.08

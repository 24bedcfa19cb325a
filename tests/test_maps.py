"""Maps beyond albedo and AO: id, wireframe, thickness."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner
from conftest import bake_cli, job_config

from texbake.cli.main import cli
from texbake.io.images import read_image

PLANE = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n"


def bake(tmp_path, write_config, maps: str, meshes: str = "[{path: plane.obj}]", res: int = 16):
    (tmp_path / "plane.obj").write_text(PLANE)
    bake_cli(job_config(write_config, maps, meshes, res))


def test_wireframe_marks_the_edges(tmp_path, write_config):
    bake(tmp_path, write_config, "[{type: wireframe, width: 1, output: w.exr, pixel_type: float}]", res=8)
    w, _ = read_image(tmp_path / "w.exr")
    w = w[..., 0]
    # The diagonal (u = v) runs through the texel centers (i, 7 - i): distance 0 there, full weight.
    assert all(w[7 - i, i] == 1.0 for i in range(8))
    # Texel centers half a texel from the square's border sit on the line's anti-aliased rim (half-width 0.5).
    assert w[0, 3] == 0.5 and w[4, 0] == 0.5
    # Far from every edge: 0.
    assert w[2, 2] == 0.0


def test_id_colors_meshes_apart(tmp_path, write_config):
    (tmp_path / "b.obj").write_text(PLANE.replace("v 1 ", "v 2 "))
    bake(tmp_path, write_config, '[{type: id, output: "{mesh}_id.png"}]', meshes="[{path: plane.obj}, {path: b.obj}]")
    a, _ = read_image(tmp_path / "plane_id.png")
    b, _ = read_image(tmp_path / "b_id.png")
    assert len(np.unique(a.reshape(-1, 3), axis=0)) == 1 and not np.allclose(a[0, 0], b[0, 0])


def test_thickness_of_a_slab(tmp_path, write_config):
    # A 10 x 10 slab 0.5 thick, rays capped at R = 1: for cosine-weighted rays into an infinite slab
    # of thickness h, E[min(h / cos, R)] = 2h - h^2 / R, so the map holds (2h - h^2 / R) / R = 0.75.
    slab = trimesh.creation.box(extents=(10, 10, 0.5))
    slab.export(tmp_path / "slab.obj")
    config = write_config(
        """
        version: 1
        meshes: [{path: slab.obj}]
        uv: {mode: box}
        bake:
          resolution: 128
          margin: 0
          maps: [{type: thickness, samples: 256, max_distance: 1.0, output: t.exr, pixel_type: float}]
          mesh_output: obj
        """.replace("mesh_output: obj", "mesh_formats: [obj]")
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "-q"])
    assert result.exit_code == 0, result.output
    t, _ = read_image(tmp_path / "t.exr")
    from texbake.bake.rasterize import rasterize
    from texbake.io.meshes import load_mesh
    from texbake.uv.layout import existing_layout

    out = load_mesh(tmp_path / "slab_baked.obj")
    surface, _ = rasterize(out, existing_layout(out), 128, 128)
    top_center = (surface.position[:, 2] > 0.2) & (np.abs(surface.position[:, :2]) < 2).all(axis=1)
    values = t[surface.pixel[top_center, 1], surface.pixel[top_center, 0], 0]
    assert values.mean() == pytest.approx(0.75, abs=0.02)


@pytest.mark.slow
def test_curvature_of_a_sphere_is_one_over_r(tmp_path, write_config):
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.25)
    sphere.export(tmp_path / "ball.obj")
    config = write_config(
        """
        version: 1
        meshes: [{path: ball.obj}]
        bake:
          resolution: 128
          margin: 0
          maps:
            - {type: curvature, output: k.exr, pixel_type: float}
            - {type: curvature, output: k.png}
          mesh_output: null
        """
    )
    assert CliRunner().invoke(cli, ["bake", str(config), "-q"]).exit_code == 0
    k, _ = read_image(tmp_path / "k.exr")
    inside = k[..., 0][k[..., 0] != 0]
    assert np.median(inside) == pytest.approx(4.0, rel=0.01)
    png, _ = read_image(tmp_path / "k.png")
    # Integer files: 0.5 + 0.5 * clamp(k * diagonal / 20); diagonal = 0.5 * sqrt(3) for the sphere's box.
    expect = 0.5 + 0.5 * min(4.0 * 0.5 * np.sqrt(3) / 20, 1.0)
    assert np.median(png[..., 0][png[..., 0] > 0]) == pytest.approx(expect, abs=1 / 255 + 0.01)


def test_supersampling_averages_subtexel_detail(tmp_path, write_config):
    (tmp_path / "plane.obj").write_text(PLANE)
    config = write_config(
        """
        version: 1
        meshes: [{path: plane.obj}]
        uv: {mode: existing}
        textures: {c: {type: checker, scale: [3, 3], colors: [[0, 0, 0], [1, 1, 1]]}}
        bake:
          resolution: 4
          margin: 0
          supersample: 4
          maps: [{type: albedo, texture: c, output: a.exr, pixel_type: float}]
          mesh_output: null
        """
    )
    assert CliRunner().invoke(cli, ["bake", str(config), "-q"]).exit_code == 0
    got, _ = read_image(tmp_path / "a.exr")
    # Each texel is the mean of the checker at its 4 x 4 sub-texel centers, each box-filtered over its
    # sub-texel's footprint (1/16 of the square).
    from texbake.textures import evaluate_texture

    s = (np.arange(16) + 0.5) / 16
    uu, vv = np.meshgrid(s, 1 - s)
    fine = evaluate_texture(
        {"type": "checker", "scale": [3, 3], "colors": [[0, 0, 0], [1, 1, 1]]},
        uv=np.column_stack([uu.ravel(), vv.ravel()]),
        duv=np.array([[1 / 16, 0, 0, -1 / 16]]),
    )[:, 0].reshape(16, 16)
    np.testing.assert_allclose(got[..., 0], fine.reshape(4, 4, 4, 4).mean(axis=(1, 3)), atol=1e-6)
    assert ((got[..., 0] > 0) & (got[..., 0] < 1)).any()  # cell edges cross texels: some are mixtures


def test_flat_tangent_normal_map_and_an_analytic_bump(tmp_path, write_config):
    from texbake.io.images import write_image

    # Height h = a u, sampled from a gradient image (exactly linear under bilinear filtering inside).
    a = 0.5
    ramp = ((np.arange(64) + 0.5) / 64 * a).astype(np.float32)
    write_image(tmp_path / "h.exr", np.tile(ramp, (64, 1))[..., None], pixel_type="float")
    bake(
        tmp_path,
        write_config,
        "[{type: normal, float_encoding: raw, space: tangent, output: flat.exr, pixel_type: float},"
        " {type: normal, float_encoding: raw, space: tangent, bump: {type: image, path: h.exr, wrap: clamp, mipmap: none}, output: b.exr, pixel_type: float},"
        " {type: normal, float_encoding: raw, space: tangent, normal_convention: directx, bump: {type: image, path: h.exr, wrap: clamp, mipmap: none, transform: {rotate: 90, offset: [1, 0]}}, output: dx.exr, pixel_type: float}]",
        res=32,
    )
    flat = read_image(tmp_path / "flat.exr")[0][..., :3]  # RGB; A is the coverage
    np.testing.assert_allclose(flat[4:-4, 4:-4].reshape(-1, 3), np.tile([0, 0, 1.0], (576, 1)), atol=1e-6)
    b = read_image(tmp_path / "b.exr")[0][..., :3]  # RGB; A is the coverage
    # The plane z = a u tilts its normal against u: (-a, 0, 1) / sqrt(1 + a^2), in the tangent frame too.
    expect = np.array([-a, 0, 1]) / np.sqrt(1 + a * a)
    np.testing.assert_allclose(b[4:-4, 4:-4].reshape(-1, 3), np.tile(expect, (576, 1)), atol=1e-4)
    # Rotated 90 degrees and shifted, the image is read at (1 - v, u): h = a (1 - v) falls with v, so the
    # normal leans toward +v: (0, a, 1) in OpenGL, green flipped to (0, -a, 1) in DirectX.
    dx = read_image(tmp_path / "dx.exr")[0][..., :3]  # RGB; A is the coverage
    np.testing.assert_allclose(
        dx[4:-4, 4:-4].reshape(-1, 3), np.tile([0, -a, 1] / np.sqrt(1 + a * a), (576, 1)), atol=1e-4
    )


def transfer_job(tmp_path, write_config, low, high, maps):
    low.export(tmp_path / "low.obj")
    high.export(tmp_path / "high.obj")
    config = write_config(
        f"""
        version: 1
        meshes: [{{path: low.obj}}]
        bake:
          resolution: 128
          margin: 0
          maps: {maps}
          mesh_formats: [obj]
        """
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "-q"])
    assert result.exit_code == 0, result.output


@pytest.mark.slow
def test_transfer_from_itself_is_flat(tmp_path, write_config):
    ball = trimesh.creation.icosphere(subdivisions=2)
    transfer_job(
        tmp_path,
        write_config,
        ball,
        ball,
        "[{type: normal, float_encoding: raw, space: tangent, source: high.obj, output: n.exr, pixel_type: float},"
        " {type: height, source: high.obj, output: h.exr, pixel_type: float}]",
    )
    n = read_image(tmp_path / "n.exr")[0][..., :3]
    h, _ = read_image(tmp_path / "h.exr")
    covered = np.abs(n).sum(axis=2) > 0
    np.testing.assert_allclose(n[covered], np.tile([0, 0, 1.0], (covered.sum(), 1)), atol=1e-4)
    assert np.abs(h[covered]).max() < 1e-4


@pytest.mark.slow
def test_height_to_a_finer_sphere_is_analytic(tmp_path, write_config):
    from texbake.bake.rasterize import rasterize
    from texbake.io.meshes import load_mesh
    from texbake.uv.layout import existing_layout

    transfer_job(
        tmp_path,
        write_config,
        trimesh.creation.icosphere(subdivisions=1),
        trimesh.creation.icosphere(subdivisions=6),
        "[{type: height, source: high.obj, output: h.exr, pixel_type: float, ray_miss: miss.png}]",
    )
    h, _ = read_image(tmp_path / "h.exr")
    low = load_mesh(tmp_path / "low_baked.obj")
    surface, _ = rasterize(low, existing_layout(low), 128, 128)
    p, n = surface.position.astype(float), surface.normal.astype(float)
    pn = (p * n).sum(axis=1)
    expect = -pn + np.sqrt(pn**2 - (p * p).sum(axis=1) + 1)  # |p + s n| = 1
    got = h[surface.pixel[:, 1], surface.pixel[:, 0], 0]
    assert np.abs(got - expect).max() < 2e-3 and expect.max() > 0.05
    miss, _ = read_image(tmp_path / "miss.png")
    assert miss.max() == 0.0


@pytest.mark.slow
def test_ray_misses_are_masked(tmp_path, write_config):
    transfer_job(
        tmp_path,
        write_config,
        trimesh.creation.icosphere(subdivisions=2),
        trimesh.creation.icosphere(radius=0.5),
        "[{type: normal, float_encoding: raw, source: high.obj, front: 0.05, output: n.exr, pixel_type: float, ray_miss: miss.exr}]",
    )
    miss, _ = read_image(tmp_path / "miss.exr")
    n = read_image(tmp_path / "n.exr")[0][..., :3]
    covered = np.abs(n).sum(axis=2) > 0
    assert (miss[covered] == 1.0).all()  # the high sphere lies 0.5 inside: beyond front + back


def test_ao_transferred_from_a_high_mesh(tmp_path, write_config):
    # Low: a plane. High: the same plane with a wall standing on it. The low mesh alone is open (AO 1);
    # transferred, texels next to the wall see it.
    plane = trimesh.Trimesh([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], [[0, 1, 2], [0, 2, 3]], process=False)
    wall = trimesh.creation.box(extents=(0.1, 2, 1))
    wall.apply_translation([0, 0, 0.5])
    plane.visual = trimesh.visual.TextureVisuals(uv=[[0, 0], [1, 0], [1, 1], [0, 1]])
    plane.export(tmp_path / "low.obj")
    trimesh.util.concatenate([plane, wall]).export(tmp_path / "high.obj")
    config = write_config(
        """
        version: 1
        meshes: [{path: low.obj}]
        uv: {mode: existing}
        bake:
          resolution: 32
          margin: 0
          maps:
            - {type: ao, samples: 64, output: own.exr, pixel_type: float}
            - {type: ao, samples: 64, source: high.obj, front: 0.05, output: high.exr, pixel_type: float}
          mesh_output: null
        """
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "-q"])
    assert result.exit_code == 0, result.output
    own, _ = read_image(tmp_path / "own.exr")
    high, _ = read_image(tmp_path / "high.exr")
    assert (own == 1.0).all()
    near_wall = high[:, 13, 0]  # u just left of the wall (x = -0.16)
    far = high[:, 1, 0]
    assert near_wall.mean() < 0.8 and far.mean() > near_wall.mean() + 0.1


def test_albedo_transferred_from_vertex_colors_and_textures(tmp_path, write_config):
    from texbake.io.images import write_image

    (tmp_path / "plane.obj").write_text(PLANE)
    high = trimesh.Trimesh(
        [[-1, -1, 0.01], [2, -1, 0.01], [2, 2, 0.01], [-1, 2, 0.01]], [[0, 1, 2], [0, 2, 3]], process=False
    )
    high.visual = trimesh.visual.ColorVisuals(high, vertex_colors=np.tile([255, 0, 0, 255], (4, 1)))
    high.export(tmp_path / "high.ply")
    # A textured high: the plane itself with a texture half black, half white along u.
    tex = np.zeros((4, 4, 3), np.float32)
    tex[:, 2:] = 1.0
    write_image(tmp_path / "t.png", tex, pixel_type="uint8")
    bake(
        tmp_path,
        write_config,
        "[{type: albedo, source: high.ply, output: c.exr, pixel_type: float, ray_miss: miss.exr},"
        " {type: albedo, source: plane.obj, source_texture: t.png, output: t.exr, pixel_type: float}]",
        res=8,
    )
    c, _ = read_image(tmp_path / "c.exr")
    np.testing.assert_allclose(c.reshape(-1, 3), np.tile([1.0, 0, 0], (64, 1)), atol=1e-3)  # sRGB red is linear red
    assert read_image(tmp_path / "miss.exr")[0].max() == 0.0
    t, _ = read_image(tmp_path / "t.exr")
    # Bilinear, repeating: texels 1-2 see only black, 5-6 only white; the border columns blend across the wrap.
    assert (
        (t[:, 1:3, 0] == 0).all()
        and np.allclose(t[:, 5:7, 0], 1, atol=1e-4)
        and t[0, 0, 0] == pytest.approx(0.25, abs=1e-4)
    )


def seam_points(mesh, t=(0.2, 0.4, 0.6, 0.8)):
    """Points on UV seams seen from both sides: per side (face, barycentrics, uv), inside the unit square.

    A seam edge: two faces share the 3D edge (welded positions) but not its UVs.
    """
    t = np.asarray(t)
    key = {tuple(np.round(p, 6)): i for i, p in enumerate(mesh.positions)}
    weld = np.array([key[tuple(np.round(p, 6))] for p in mesh.positions])
    edges = {}
    for f, tri in enumerate(mesh.faces):
        for a, b in ((0, 1), (1, 2), (2, 0)):
            edges.setdefault(tuple(sorted((weld[tri[a]], weld[tri[b]]))), []).append((f, a, b))
    sides = ([], [], []), ([], [], [])
    for (wa, _), pair in edges.items():
        if len(pair) != 2:
            continue
        ends = []
        for f, a, b in pair:
            # Corners of this face at the welded endpoints wa and wb, in that order.
            ca, cb = (a, b) if weld[mesh.faces[f, a]] == wa else (b, a)
            ends.append((f, ca, cb))
        uvs = [(mesh.uv[mesh.faces[f, ca]], mesh.uv[mesh.faces[f, cb]]) for f, ca, cb in ends]
        if np.allclose(uvs[0][0], uvs[1][0]) and np.allclose(uvs[0][1], uvs[1][1]):
            continue
        for (f, ca, cb), (ua, ub), (faces, bary, uv) in zip(ends, uvs, sides):
            w = np.zeros((len(t), 3))
            w[:, ca], w[:, cb] = 1 - t, t
            faces.append(np.full(len(t), f))
            bary.append(w)
            uv.append((1 - t)[:, None] * ua + t[:, None] * ub)
    out = [tuple(np.concatenate(x) for x in side) for side in sides]
    inside = np.ones(len(out[0][2]), bool)
    for _, _, uv in out:
        inside &= (uv > 0.01).all(axis=1) & (uv < 0.99).all(axis=1)
    return [tuple(x[inside] for x in side) for side in out]


@pytest.mark.slow
def test_maps_are_continuous_across_uv_seams(tmp_path, write_config):
    """The same surface point seen from the two charts of a seam reads the same value (within filtering)."""
    from conftest import shared_mesh

    from texbake.bake.tangents import from_tangent_space, object_tangents, tangent_basis
    from texbake.io.meshes import load_mesh
    from texbake.textures import evaluate_texture
    from texbake.uv.layout import existing_layout

    spot = shared_mesh("spot.obj")
    # A high mesh that differs from the low one: spot subdivided and smoothed.
    high = trimesh.load(spot, force="mesh", process=False)
    high = trimesh.Trimesh(high.vertices, high.faces)
    high = high.subdivide_loop(1)
    high.export(tmp_path / "high.obj")
    config = write_config(
        f"""
        version: 1
        meshes: [{{path: {spot}}}]
        uv: {{mode: existing}}
        bake:
          resolution: 1024
          margin: 8
          maps:
            - {{type: position, output: p.exr, pixel_type: float}}
            - {{type: normal, float_encoding: raw, output: n.exr, pixel_type: float}}
            - {{type: normal, float_encoding: raw, space: tangent, source: high.obj, output: tn.exr, pixel_type: float}}
            - {{type: normal, float_encoding: raw, space: tangent, output: bump.exr, pixel_type: float,
               bump: {{type: perlin, coords: position, transform: {{scale: 8}}}}, strength: 0.02}}
            - {{type: height, source: high.obj, output: h.exr, pixel_type: float}}
          mesh_output: null
        """
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "-q"])
    assert result.exit_code == 0, result.output
    mesh = load_mesh(spot)
    side1, side2 = seam_points(mesh)
    assert len(side1[0]) > 200
    # Tangent-space maps decode with each side's own MikkTSpace basis.
    layout = existing_layout(mesh)
    frames, normals = object_tangents(mesh, layout)

    def read(name, side):
        img = {"type": "image", "path": str(tmp_path / name), "mipmap": "none", "wrap": "clamp"}
        values = evaluate_texture(img, uv=side[2]).astype(np.float64)[:, :3]  # normals' A is coverage
        if name in ("tn.exr", "bump.exr"):
            values = from_tangent_space(values, *tangent_basis(frames, normals, side[0], side[1].astype(np.float32)))
        return values

    # Filtering error: bilinear lookups on a seam mix the edge texel with its padding, about one texel
    # of surface (spot: 5.7 units^2 over ~515k texels at 1024^2, so ~0.0033 units a texel).
    texel = np.sqrt(5.71 / 515_000)
    for name, median_tol, p95_tol in (
        ("p.exr", 2 * texel, 6 * texel),
        ("n.exr", 0.05, 0.15),
        ("tn.exr", 0.015, 0.06),
        ("bump.exr", 0.05, 0.15),
        ("h.exr", 5e-4, 2e-3),
    ):
        a, b = read(name, side1), read(name, side2)
        diff = np.linalg.norm(a - b, axis=1)
        assert np.median(diff) < median_tol and np.quantile(diff, 0.95) < p95_tol, (
            name,
            np.median(diff),
            np.quantile(diff, 0.95),
        )


def test_proximity_under_a_parallel_plane(tmp_path, write_config):
    """1 - d / max_distance under a plane at height d (nearest of 64 cosine rays: the one closest to the normal)."""
    job = """
        version: 1
        meshes:
          - {primitive: plane, name: floor}
          %s
        uv: {mode: planar, planar: {offset: [0.5, 0.5]}}
        bake:
          resolution: 8
          margin: 0
          maps: [{type: proximity, samples: 64, max_distance: 1.0, output: "%s.exr", pixel_type: float}]
          mesh_output: null
        """
    lid = "- {primitive: plane, name: lid, shadow_only: true, transform: {scale: 20, translate: [0, 0, 0.25]}}"
    bake_cli(write_config(job % (lid, "under"), "under.yaml"))
    bake_cli(write_config(job % ("", "open"), "open.yaml"))
    under, _ = read_image(tmp_path / "under.exr")
    np.testing.assert_allclose(under[..., 0], 0.75, atol=0.01)
    # No ray is shorter than d, less the offset rays start at (a fraction of the scene's diagonal).
    from texbake.raytrace.scene import EPSILON_FRACTION

    epsilon = EPSILON_FRACTION * float(np.linalg.norm([20.0, 20.0, 0.25]))
    assert (under[..., 0] <= 0.75 + epsilon * 1.001).all()
    open_sky, _ = read_image(tmp_path / "open.exr")
    assert (open_sky[..., 0] == 0.0).all()


def test_id_by_chart_gives_one_color_per_chart(tmp_path, write_config):
    config = write_config(
        """
        version: 1
        meshes: [{primitive: box}]
        uv: {mode: unwrap, padding: 4}
        bake:
          resolution: 128
          margin: 0
          maps: [{type: id, by: chart, output: id.png}]
          mesh_output: null
        """
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "--json"])
    assert result.exit_code == 0, result.output
    (mesh,) = json.loads(result.stdout)["meshes"]
    ids, _ = read_image(tmp_path / "id.png")
    covered = ids.max(axis=2) > 0
    colors = np.unique(ids[covered].round(3), axis=0)
    assert len(colors) == mesh["charts"] == 6  # a box unwraps into its six sides

"""High-to-low transfer: closest-point fallback, cages, pairing by name, mesh-level sources, placement;
and the maps added with it (cavity, world_normal, id by material and part, curvature from a source)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner
from conftest import bake_cli, job_config

from texbake.cli.main import cli
from texbake.io.images import read_image
from texbake.io.meshes import Mesh, load_mesh
from texbake.raytrace.closest import ClosestPoints


def run(config, *args):
    return bake_cli(config, *args, ok=False)


def bake_ok(config, *args):
    return bake_cli(config, *args)


def plane_obj(
    z: float,
    x0: float = 0.0,
    x1: float = 1.0,
    u0: float = 0.0,
    u1: float = 1.0,
    name: str | None = None,
    first: int = 1,
) -> str:
    """An OBJ square at height z over [x0, x1] x [0, 1], UVs [u0, u1] x [0, 1]; vertex numbering from `first`."""
    v = first
    head = f"o {name}\n" if name else ""
    return (
        head
        + f"v {x0} 0 {z}\nv {x1} 0 {z}\nv {x1} 1 {z}\nv {x0} 1 {z}\n"
        + f"vt {u0} 0\nvt {u1} 0\nvt {u1} 1\nvt {u0} 1\n"
        + f"f {v}/{v} {v + 1}/{v + 1} {v + 2}/{v + 2}\nf {v}/{v} {v + 2}/{v + 2} {v + 3}/{v + 3}\n"
    )


def job(write_config, maps: str, meshes: str = "[{path: low.obj}]", res: int = 16):
    return job_config(write_config, maps, meshes, res)


# Closest points -------------------------------------------------------------------


def test_closest_points_are_exact():
    # A fine sphere plus one huge triangle far from it (its box spans most of the BVH).
    ball = trimesh.creation.icosphere(subdivisions=4)
    p = np.concatenate([ball.vertices, [[5, -50, -50], [5, 50, -50], [5, 0, 80]]])
    f = np.concatenate([ball.faces, [[len(ball.vertices), len(ball.vertices) + 1, len(ball.vertices) + 2]]])
    mesh = Mesh("m", p, f, np.tile([0, 0, 1.0], (len(p), 1)))
    rng = np.random.default_rng(0)
    q = rng.uniform(-6, 8, size=(400, 3))
    got = ClosestPoints(mesh).query(q)
    tri = p[f]
    brute = np.array(
        [np.linalg.norm(trimesh.triangles.closest_point(tri, np.tile(x, (len(tri), 1))) - x, axis=1).min() for x in q]
    )
    np.testing.assert_allclose(got.distance, brute, atol=1e-12)
    np.testing.assert_allclose((got.bary[:, :, None] * tri[got.face]).sum(axis=1), got.point, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(got.point - q, axis=1), got.distance, atol=1e-12)
    assert (got.face == len(f) - 1).any()  # the big triangle wins somewhere


def test_closest_point_ties_go_to_the_lowest_face_whatever_the_tree():
    """Points exactly on shared vertices of a sphere and beyond them and its edges (several faces equally
    near): the index answers what a search of every face answers, with the same per-face solve: the
    nearest, and of equals the lowest face."""
    from texbake.raytrace.closest import _on_triangle

    sphere = trimesh.creation.icosphere(subdivisions=1)
    p, f = np.asarray(sphere.vertices), np.asarray(sphere.faces)
    mesh = Mesh("m", p, f, np.asarray(sphere.vertex_normals))
    q = np.concatenate([p, p * 1.5, (p[f[:, 0]] + p[f[:, 1]]) / 2 * 1.2])
    got = ClosestPoints(mesh).query(q)
    tri = p[f]
    ties = 0
    for i, x in enumerate(q):
        d = np.array([np.sqrt(((np.dot(_on_triangle(x, *t), t) - x) ** 2).sum()) for t in tri])
        tied = np.flatnonzero(d == d.min())
        ties += len(tied) > 1
        assert got.distance[i] == d.min() and got.face[i] == tied.min(), (i, got.face[i], tied)
    assert ties > len(p)  # every vertex is shared by 5 or 6 faces


@pytest.mark.slow
def test_misses_fall_back_to_the_closest_surface(tmp_path, write_config):
    # The high sphere (r = 0.5) lies beyond every ray's reach: each texel takes the closest high point,
    # whose signed distance along the low normal is about -(|p| - 0.5), and whose normal is radial.
    trimesh.creation.icosphere(subdivisions=2).export(tmp_path / "low.obj")
    trimesh.creation.icosphere(subdivisions=5, radius=0.5).export(tmp_path / "high.obj")
    config = write_config(
        """
        version: 1
        meshes: [{path: low.obj}]
        uv: {mode: unwrap}
        bake:
          resolution: 64
          margin: 0
          maps:
            - {type: height, source: high.obj, front: 0.05, output: h.exr, pixel_type: float, ray_miss: miss.exr}
            - {type: position, output: p.exr, pixel_type: float}
            - {type: normal, float_encoding: raw, source: high.obj, front: 0.05, output: n.exr, pixel_type: float}
          mesh_output: null
        """
    )
    bake_ok(config)
    h, p, n = (read_image(tmp_path / f)[0][..., :3] for f in ("h.exr", "p.exr", "n.exr"))
    miss = read_image(tmp_path / "miss.exr")[0][..., 0]
    covered = np.abs(p).sum(axis=2) > 0
    assert (miss[covered] == 1).all()
    r = np.linalg.norm(p[covered], axis=1)
    np.testing.assert_allclose(h[covered][:, 0], -(r - 0.5), atol=3e-3)
    radial = p[covered] / r[:, None]
    assert np.median((n[covered] * radial).sum(axis=1)) > 0.999


# Cages ----------------------------------------------------------------------------


def test_an_offset_cage_closes_the_gaps_split_normals_leave_at_hard_edges(tmp_path, write_config):
    """A hard-edged box baked from a sphere that its corners poke out of: rays along the box's split face
    normals run past the sphere near every edge and corner (they fall back to the closest point); rays
    from `cage: {offset}`, the box pushed out along averaged normals, converge toward its center and hit
    it. Where they hit, the normal is the sphere's: radial."""
    box = trimesh.creation.box()
    box.unmerge_vertices()  # split at every edge: a hard-edged low mesh, as exported
    box.export(tmp_path / "low.obj")
    trimesh.creation.icosphere(subdivisions=5, radius=0.6).export(tmp_path / "high.obj")
    import yaml

    common = {"type": "normal", "source": "high.obj", "back": 0.3, "float_encoding": "raw", "pixel_type": "float"}
    rays = {"split": {"front": 0.3}, "cage": {"cage": {"offset": 0.3}}, "fill": {"front": 0.3, "misses": "fill"}}
    maps = [{**common, **keys, "output": f"{name}.exr", "ray_miss": f"{name}_miss.exr"} for name, keys in rays.items()]
    maps.append({"type": "position", "output": "p.exr", "pixel_type": "float"})
    job = {"version": 1, "meshes": [{"path": "low.obj"}], "uv": {"mode": "unwrap"}}
    job["bake"] = {"resolution": 64, "margin": 0, "mesh_output": None, "maps": maps}
    config = tmp_path / "job.yaml"
    config.write_text(yaml.safe_dump(job))
    bake_ok(config)
    p = read_image(tmp_path / "p.exr")[0][..., :3]
    covered = np.abs(p).sum(axis=2) > 0
    split_miss, cage_miss = (
        read_image(tmp_path / f"{n}_miss.exr")[0][..., 0][covered].mean() for n in ("split", "cage")
    )
    # Along -x from a face at x = 0.5 a ray meets the sphere within `back` (at x >= 0.2) where y^2 + z^2 <=
    # 0.6^2 - 0.2^2: the share of the face outside that disc misses.
    face = np.stack(np.meshgrid(*[np.arange(1000) / 1000 - 0.4995] * 2), axis=-1)
    assert split_miss == pytest.approx(((face**2).sum(axis=-1) > 0.32).mean(), abs=0.02)
    assert cage_miss == 0.0
    n = read_image(tmp_path / "cage.exr")[0][..., :3][covered]
    assert (np.linalg.norm(n, axis=1) > 0.99).all()
    # `misses: fill`: texels that hit keep their values exactly; the misses take the hits' around them
    # (spread as the margin is) instead of the closest point's.
    miss = read_image(tmp_path / "split_miss.exr")[0][..., 0][covered] > 0.5
    split, fill = (read_image(tmp_path / f"{n}.exr")[0][..., :3][covered] for n in ("split", "fill"))
    np.testing.assert_array_equal(split[~miss], fill[~miss])
    assert (np.abs(split[miss] - fill[miss]).max(axis=1) > 1e-3).mean() > 0.5
    assert (np.linalg.norm(fill, axis=1) > 0.99).all()


def test_rays_start_on_the_cage_and_run_toward_the_low_surface(tmp_path, write_config):
    (tmp_path / "low.obj").write_text(plane_obj(0.0))
    (tmp_path / "high.obj").write_text(plane_obj(0.1, -5, 6))
    (tmp_path / "cage.obj").write_text(plane_obj(0.3))
    # A cage pushed sideways as well as up: rays run diagonally, and the height is measured along them.
    (tmp_path / "slant.obj").write_text(plane_obj(0.3, 0.3, 1.3))
    config = job(
        write_config,
        "[{type: height, source: high.obj, front: 0.05, output: no_cage.exr, pixel_type: float, ray_miss: m0.exr},"
        " {type: height, source: high.obj, cage: cage.obj, output: cage.exr, pixel_type: float, ray_miss: m1.exr},"
        " {type: height, source: high.obj, cage: slant.obj, output: slant.exr, pixel_type: float}]",
    )
    bake_ok(config)
    # Without a cage the high plane (0.1 up) is beyond front = 0.05: misses, closest point 0.1 up.
    assert (read_image(tmp_path / "m0.exr")[0] == 1).all()
    assert (read_image(tmp_path / "m1.exr")[0] == 0).all()
    np.testing.assert_allclose(read_image(tmp_path / "cage.exr")[0], 0.1, atol=1e-5)
    np.testing.assert_allclose(read_image(tmp_path / "slant.exr")[0], 0.1 * np.sqrt(2), atol=1e-5)


def test_a_cage_must_match_the_low_mesh(tmp_path, write_config):
    (tmp_path / "low.obj").write_text(plane_obj(0.0))
    (tmp_path / "high.obj").write_text(plane_obj(0.1))
    trimesh.creation.box().export(tmp_path / "cage.obj")
    result = run(job(write_config, "[{type: height, source: high.obj, cage: cage.obj, output: h.exr}]"))
    assert result.exit_code != 0 and "Traceback" not in result.output
    assert "cage.obj: a cage must be the low mesh with moved vertices" in result.output
    assert not (tmp_path / "h.exr").exists()


# Pairing by name and mesh-level sources -------------------------------------------------


def test_parts_pair_by_name(tmp_path, write_config):
    # Two low parts on top of each other; B's high part lies between them, in reach of A's rays.
    # Paired by name, A only sees A_high (0.04 above it); unpaired, it would find B_high first (0.2).
    low = plane_obj(0.0, u0=0.0, u1=0.5, name="A_low") + plane_obj(0.5, u0=0.5, u1=1.0, name="B_low", first=5)
    high = plane_obj(0.04, name="A_high") + plane_obj(0.2, name="B_high", first=5)
    (tmp_path / "low.obj").write_text(low)
    (tmp_path / "high.obj").write_text(high)
    maps = "[{type: height, source: high.obj, front: 0.35, back: 0.35, output: h.exr, pixel_type: float}]"
    bake_ok(job(write_config, maps))
    h = read_image(tmp_path / "h.exr")[0][..., 0]
    np.testing.assert_allclose(h[:, :8], 0.04, atol=1e-5)
    np.testing.assert_allclose(h[:, 8:], -0.3, atol=1e-5)
    bake_ok(job(write_config, maps, meshes="[{path: low.obj, pair_by_name: false}]"))
    h = read_image(tmp_path / "h.exr")[0][..., 0]
    np.testing.assert_allclose(h[:, :8], 0.2, atol=1e-5)


def test_separate_low_meshes_pair_by_their_names(tmp_path, write_config):
    # One low file per part (named by file stem or `name`), one high file with both parts.
    (tmp_path / "A_low.obj").write_text(plane_obj(0.0))
    (tmp_path / "b.obj").write_text(plane_obj(0.5))
    (tmp_path / "high.obj").write_text(plane_obj(0.04, name="A_high") + plane_obj(0.2, name="B_high", first=5))
    maps = "[{type: height, front: 0.35, back: 0.35, output: '{mesh}_h.exr', pixel_type: float}]"
    meshes = "[{path: A_low.obj, source: high.obj}, {path: b.obj, name: B_low, source: high.obj}]"
    bake_ok(job(write_config, maps, meshes=meshes))
    np.testing.assert_allclose(read_image(tmp_path / "A_low_h.exr")[0], 0.04, atol=1e-5)
    np.testing.assert_allclose(read_image(tmp_path / "B_low_h.exr")[0], -0.3, atol=1e-5)


def test_unpaired_low_parts_are_named_in_a_warning(tmp_path, write_config):
    (tmp_path / "low.obj").write_text(
        plane_obj(0.0, u1=0.5, name="A_low") + plane_obj(0.5, u0=0.5, name="C_low", first=5)
    )
    (tmp_path / "high.obj").write_text(plane_obj(0.04, name="A_high") + plane_obj(0.45, name="B_high", first=5))
    config = job(write_config, "[{type: height, source: high.obj, output: h.exr, pixel_type: float}]")
    result = CliRunner().invoke(cli, ["bake", str(config), "--json"])
    assert result.exit_code == 0, result.output
    assert "parts C_low have no *_high partner in high.obj" in result.output


@pytest.mark.slow
def test_a_mesh_source_serves_all_its_maps(tmp_path, write_config):
    trimesh.creation.icosphere(subdivisions=2).export(tmp_path / "low.obj")
    trimesh.creation.icosphere(subdivisions=4, radius=0.97).export(tmp_path / "high.obj")
    maps = (
        "[{type: normal, space: tangent, output: '{config}_n.exr', pixel_type: float},"
        " {type: height, output: '{config}_h.exr', pixel_type: float}]"
    )
    on_map = maps.replace("space: tangent,", "space: tangent, source: high.obj, back: 0.1,").replace(
        "type: height,", "type: height, source: high.obj, back: 0.1,"
    )
    config = write_config(
        f"""
        version: 1
        meshes: [{{path: low.obj, source: high.obj, back: 0.1}}]
        uv: {{mode: unwrap}}
        bake: {{resolution: 64, margin: 0, maps: {maps}, mesh_output: null}}
        """,
        name="mesh.yaml",
    )
    bake_ok(config)
    config = write_config(
        f"""
        version: 1
        meshes: [{{path: low.obj}}]
        uv: {{mode: unwrap}}
        bake: {{resolution: 64, margin: 0, maps: {on_map}, mesh_output: null}}
        """,
        name="map.yaml",
    )
    bake_ok(config)
    for kind in ("n", "h"):
        a, b = read_image(tmp_path / f"mesh_{kind}.exr")[0], read_image(tmp_path / f"map_{kind}.exr")[0]
        assert np.array_equal(a, b)
    h = read_image(tmp_path / "mesh_h.exr")[0]
    assert h.min() < -0.02  # the high sphere really is inside


@pytest.mark.parametrize(
    ("maps", "message"),
    [
        ("[{type: height, output: h.exr}]", "bake.maps[0]: height needs a 'source' mesh, on the map or on mesh low"),
        (
            "[{type: albedo, output: a.png}]",
            "bake.maps[0]: albedo needs 'texture' or a 'source' mesh, on the map or on mesh low",
        ),
        ("[{type: normal, source: nowhere.obj, output: n.exr}]", "bake.maps[0].source: file not found: nowhere.obj"),
    ],
)
def test_transfer_config_errors(tmp_path, write_config, maps, message):
    (tmp_path / "low.obj").write_text(plane_obj(0.0))
    result = CliRunner().invoke(cli, ["validate", str(job(write_config, maps))])
    assert result.exit_code == 2 and message in result.output, result.output


# Placement: object and world spaces --------------------------------------------------------


def test_placed_meshes_bake_world_and_object_spaces(tmp_path, write_config):
    (tmp_path / "low.obj").write_text(plane_obj(0.0))
    maps = (
        "[{type: normal, float_encoding: raw, output: '{mesh}_n.exr', pixel_type: float}, {type: world_normal, float_encoding: raw, output: '{mesh}_wn.exr', pixel_type: float},"
        " {type: position, output: '{mesh}_p.exr', pixel_type: float},"
        " {type: position, space: world, output: '{mesh}_wp.exr', pixel_type: float},"
        " {type: albedo, texture: solid, output: '{mesh}_t.exr', pixel_type: float}]"
    )
    config = write_config(
        f"""
        version: 1
        meshes:
          - {{path: low.obj, name: placed, transform: {{rotate: [90, 0, 0], translate: [0, 0, 2], scale: 2}}}}
          - {{path: low.obj, name: still}}
        uv: {{mode: existing}}
        textures: {{solid: {{type: perlin, coords: position, transform: {{scale: 3}}}}}}
        bake: {{resolution: 8, margin: 0, maps: {maps}, mesh_output: "{{mesh}}_baked", mesh_formats: [obj]}}
        """
    )
    bake_ok(config)
    n, wn, p, wp = (read_image(tmp_path / f"placed_{f}.exr")[0][..., :3] for f in ("n", "wn", "p", "wp"))
    np.testing.assert_allclose(n, np.broadcast_to([0, 0, 1.0], n.shape), atol=1e-6)
    # Rotated 90 degrees about X: +z turns to -y; scaled 2 and lifted 2.
    np.testing.assert_allclose(wn, np.broadcast_to([0, -1.0, 0], wn.shape), atol=1e-6)
    np.testing.assert_allclose(wp[..., 0], 2 * p[..., 0], atol=1e-5)
    np.testing.assert_allclose(wp[..., 1], -2 * p[..., 2], atol=1e-5)
    np.testing.assert_allclose(wp[..., 2], 2 * p[..., 1] + 2, atol=1e-5)
    # Object-space maps and solid textures do not move with the mesh.
    for kind in ("n", "p", "t"):
        np.testing.assert_allclose(
            read_image(tmp_path / f"still_{kind}.exr")[0], read_image(tmp_path / f"placed_{kind}.exr")[0], atol=1e-6
        )
    assert np.ptp(read_image(tmp_path / "still_t.exr")[0]) > 0.1
    # The output mesh keeps the file's coordinates.
    baked = load_mesh(tmp_path / "placed_baked.obj")
    assert np.abs(baked.positions[:, 2]).max() == 0.0


def test_placement_moves_a_mesh_in_the_scene(tmp_path, write_config):
    # A box placed over the plane shadows it; without the placement the box sits elsewhere.
    (tmp_path / "low.obj").write_text(plane_obj(0.0))
    trimesh.creation.box(extents=(0.5, 0.5, 0.5)).export(tmp_path / "box.obj")
    for name, where in (("near", "[0.5, 0.5, 0.4]"), ("far", "[50, 50, 0.4]")):
        config = write_config(
            f"""
            version: 1
            meshes: [{{path: low.obj}}, {{path: box.obj, shadow_only: true, transform: {{translate: {where}}}}}]
            uv: {{mode: existing}}
            bake: {{resolution: 8, margin: 0, maps: [{{type: ao, samples: 64, output: {name}.exr, pixel_type: float}}], mesh_output: null}}
            """,
            name=f"{name}.yaml",
        )
        bake_ok(config)
    near, far = read_image(tmp_path / "near.exr")[0], read_image(tmp_path / "far.exr")[0]
    assert (far == 1).all() and near[3:5, 3:5].max() < 0.3


@pytest.mark.parametrize(
    ("transform", "message"),
    [
        ("{scale: [1, 0, 1]}", "scale must not be 0"),
        ("{matrix: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]}", "last row must be [0, 0, 0, 1]"),
        ("{matrix: [[1, 0, 0, 0]], translate: [1, 0, 0]}", "give 'matrix' or translate/rotate/scale, not both"),
    ],
)
def test_bad_placements(tmp_path, write_config, transform, message):
    (tmp_path / "low.obj").write_text(plane_obj(0.0))
    config = job(
        write_config, "[{type: position, output: p.exr}]", meshes=f"[{{path: low.obj, transform: {transform}}}]"
    )
    result = CliRunner().invoke(cli, ["validate", str(config)])
    assert result.exit_code == 2 and message in result.output, result.output


# Cavity, id by material and part, curvature from a source ------------------------------------


def test_cavity_inside_a_sphere_is_analytic(tmp_path, write_config):
    # Seen from inside a sphere of radius R the surface is concave: depth r^2 / (4 R) at radius r,
    # so cavity 1 - contrast * r / (4 R). Outside, convex: 1.
    ball = trimesh.creation.icosphere(subdivisions=5, radius=2.0)
    ball.export(tmp_path / "outside.obj")
    trimesh.Trimesh(ball.vertices, ball.faces[:, ::-1], process=False).export(tmp_path / "inside.obj")
    config = write_config(
        """
        version: 1
        meshes: [{path: inside.obj}, {path: outside.obj}]
        uv: {mode: spherical}
        bake:
          resolution: 64
          margin: 0
          maps: [{type: cavity, radius: 0.4, contrast: 4, output: "{mesh}_c.exr", pixel_type: float}]
          mesh_output: null
        """
    )
    bake_ok(config)
    inside, outside = read_image(tmp_path / "inside_c.exr")[0], read_image(tmp_path / "outside_c.exr")[0]
    covered = inside[..., 0] > 0
    assert covered.mean() > 0.5
    np.testing.assert_allclose(np.median(inside[covered]), 1 - 4 * 0.4 / 8, atol=0.01)
    np.testing.assert_allclose(outside[covered], 1, atol=1e-6)


def test_id_by_material_and_part(tmp_path, write_config):
    text = (
        "mtllib none.mtl\n"
        + plane_obj(0.0, u1=0.5, name="left").replace("f ", "usemtl red\nf ", 1)
        + plane_obj(0.0, 1, 2, u0=0.5, name="right", first=5).replace("f ", "usemtl blue\nf ", 1)
    )
    (tmp_path / "low.obj").write_text(text)
    bake_ok(job(write_config, "[{type: id, by: material, output: m.png}, {type: id, by: part, output: p.png}]"))
    for name in ("m.png", "p.png"):
        img = read_image(tmp_path / name)[0]
        assert len(np.unique(img[:, :8].reshape(-1, 3), axis=0)) == 1
        assert len(np.unique(img[:, 8:].reshape(-1, 3), axis=0)) == 1
        assert not np.array_equal(img[0, 0], img[0, 15])
    assert load_mesh(tmp_path / "low.obj").labels("material").names == ("red", "blue")


def test_curvature_from_a_source_is_the_high_mesh_curvature(tmp_path, write_config):
    trimesh.creation.icosphere(subdivisions=2).export(tmp_path / "low.obj")
    trimesh.creation.icosphere(subdivisions=4, radius=0.8).export(tmp_path / "high.obj")
    config = write_config(
        """
        version: 1
        meshes: [{path: low.obj}]
        uv: {mode: spherical}
        bake:
          resolution: 64
          margin: 0
          maps:
            - {type: curvature, output: own.exr, pixel_type: float}
            - {type: curvature, source: high.obj, back: 0.3, output: high.exr, pixel_type: float}
          mesh_output: null
        """
    )
    bake_ok(config)
    own, high = read_image(tmp_path / "own.exr")[0], read_image(tmp_path / "high.exr")[0]
    covered = own[..., 0] != 0
    np.testing.assert_allclose(np.median(own[covered]), 1.0, rtol=0.02)
    np.testing.assert_allclose(np.median(high[covered]), 1 / 0.8, rtol=0.02)


@pytest.mark.slow
def test_tangent_space_transfer_decodes_to_the_object_space_transfer(tmp_path, write_config):
    # Round trip: the tangent-space map, decoded with MikkTSpace frames of the output mesh (as an
    # engine does), gives the object-space map of the same bake.
    from texbake.bake.rasterize import rasterize
    from texbake.bake.tangents import from_tangent_space, object_tangents, tangent_basis
    from texbake.uv.layout import existing_layout

    trimesh.creation.icosphere(subdivisions=2).export(tmp_path / "low.obj")
    high = trimesh.creation.icosphere(subdivisions=5)
    v = high.vertices
    high.vertices = v * (1 + 0.03 * np.sin(7 * v[:, :1]) * np.cos(5 * v[:, 1:2]))
    high.export(tmp_path / "high.obj")
    config = write_config(
        """
        version: 1
        meshes: [{path: low.obj, source: high.obj}]
        uv: {mode: unwrap}
        bake:
          resolution: 128
          margin: 0
          maps:
            - {type: normal, float_encoding: raw, output: object.exr, pixel_type: float}
            - {type: normal, float_encoding: raw, space: tangent, output: tangent.exr, pixel_type: float}
          mesh_formats: [obj]
        """
    )
    bake_ok(config)
    baked = load_mesh(tmp_path / "low_baked.obj")
    layout = existing_layout(baked)
    surface, _ = rasterize(baked, layout, 128, 128)
    tangent, obj = (read_image(tmp_path / f)[0][..., :3] for f in ("tangent.exr", "object.exr"))
    at = surface.pixel[:, 1], surface.pixel[:, 0]
    basis = tangent_basis(*object_tangents(baked, layout), surface.face, surface.bary)
    decoded = from_tangent_space(tangent[at].astype(np.float64), *basis)
    assert np.abs(tangent[at][:, :2]).max() > 0.1  # the high mesh really is bumpy
    np.testing.assert_allclose(decoded, obj[at], atol=2e-3)

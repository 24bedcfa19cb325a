"""Ambient occlusion: analytic cases, the sampler's distribution, determinism, the CLI."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner

from texbake.bake.ao import bake_ao, geometric_normals
from texbake.bake.rasterize import rasterize
from texbake.cli.main import cli
from texbake.io.images import read_image
from texbake.io.meshes import Mesh, primitive_mesh
from texbake.raytrace.sampling import base_pattern, cosine_directions, hemisphere_rays
from texbake.raytrace.scene import RayScene
from texbake.uv.layout import UVLayout


def png_chunks(path) -> set[str]:
    data = path.read_bytes()
    chunks, i = set(), 8
    while i < len(data):
        n = int.from_bytes(data[i : i + 4], "big")
        chunks.add(data[i + 4 : i + 8].decode())
        i += 12 + n
    return chunks


def planar_mesh(tm: trimesh.Trimesh, name: str) -> Mesh:
    """A mesh whose UVs are its x, y mapped onto the unit square (for planes and discs)."""
    p = np.asarray(tm.vertices, float)
    lo, hi = p[:, :2].min(axis=0), p[:, :2].max(axis=0)
    uv = (p[:, :2] - lo) / (hi - lo)
    normals = np.asarray(tm.vertex_normals, float)
    return Mesh(name, p, np.asarray(tm.faces, np.int64), normals, uv)


def ground(size=2.0) -> Mesh:
    tm = trimesh.Trimesh(
        vertices=[[-size, -size, 0], [size, -size, 0], [size, size, 0], [-size, size, 0]],
        faces=[[0, 1, 2], [0, 2, 3]],
        process=False,
    )
    return planar_mesh(tm, "ground")


def surface_of(mesh: Mesh, res: int):
    layout = UVLayout(mesh.uv, mesh.faces, np.arange(len(mesh.uv)), "existing")
    return rasterize(mesh, layout, res, res)[0]


@pytest.mark.slow
def test_unoccluded_plane_has_ao_exactly_one():
    plane = ground()
    surface = surface_of(plane, 32)
    with RayScene([plane]) as scene:
        result = bake_ao(surface, scene, geometric_normals(plane.positions, plane.faces), samples=64, bent_normal=True)
    assert (result.ao == 1.0).all()
    # The bent normal is the mean open direction: the normal, up to the sample pattern's imbalance.
    assert result.bent_normal[:, 2].min() > 0.998


def test_inside_a_closed_box_ao_is_zero():
    outside = trimesh.creation.box(extents=(1, 1, 1))
    box = trimesh.Trimesh(outside.vertices, outside.faces[:, ::-1], process=False)  # wound inward
    mesh = Mesh(
        "inside",
        np.asarray(box.vertices, float),
        np.asarray(box.faces, np.int64),
        np.asarray(box.vertex_normals, float),
        None,
    )
    assert (mesh.normals @ [0, 0, 1])[mesh.positions[:, 2] > 0].max() < 0  # top corners point down
    from texbake.uv import unwrap

    layout = unwrap(mesh, 64, 2)
    surface, _ = rasterize(mesh, layout, 64, 64)
    with RayScene([mesh]) as scene:
        ao = bake_ao(surface, scene, geometric_normals(mesh.positions, mesh.faces), samples=32, max_distance=10).ao
    assert len(ao) > 1000 and ao.max() == 0.0


@pytest.mark.parametrize("radius, height", [(1.0, 0.5), (0.5, 1.0)])
def test_disc_above_a_point_blocks_its_form_factor(radius, height):
    # A coaxial disc of radius R at height h blocks R^2 / (R^2 + h^2) of a point's cosine-weighted hemisphere.
    plane = ground(size=0.02)  # a tiny receiver under the disc's center
    disc = trimesh.creation.cylinder(radius=radius, height=1e-3, sections=256)
    disc.apply_translation([0, 0, height])
    occluder = Mesh(
        "disc",
        np.asarray(disc.vertices, float),
        np.asarray(disc.faces, np.int64),
        np.asarray(disc.vertex_normals, float),
        None,
    )
    surface = surface_of(plane, 8)
    with RayScene([plane, occluder]) as scene:
        ao = bake_ao(surface, scene, geometric_normals(plane.positions, plane.faces), samples=4096).ao
    expect = 1 - radius**2 / (radius**2 + height**2)
    assert ao.mean() == pytest.approx(expect, abs=0.01)


def test_falloff_and_max_distance_reduce_occlusion():
    plane = ground(size=0.02)
    disc = trimesh.creation.cylinder(radius=1.0, height=1e-3, sections=128)
    disc.apply_translation([0, 0, 0.5])
    occluder = Mesh(
        "disc",
        np.asarray(disc.vertices, float),
        np.asarray(disc.faces, np.int64),
        np.asarray(disc.vertex_normals, float),
        None,
    )
    surface = surface_of(plane, 4)
    fn = geometric_normals(plane.positions, plane.faces)
    with RayScene([plane, occluder]) as scene:
        full = bake_ao(surface, scene, fn, samples=1024).ao.mean()
        linear = bake_ao(surface, scene, fn, samples=1024, max_distance=2.0, falloff="linear").ao.mean()
        short = bake_ao(surface, scene, fn, samples=1024, max_distance=0.4).ao.mean()
    assert full < linear < 1.0
    assert short == 1.0  # the disc is 0.5 away: out of reach


@pytest.mark.slow
def test_same_result_for_any_thread_count():
    mesh = primitive_mesh("torus")
    from texbake.uv import unwrap

    surface, _ = rasterize(mesh, unwrap(mesh, 128, 2), 128, 128)
    fn = geometric_normals(mesh.positions, mesh.faces)
    with RayScene([mesh], threads=1) as one, RayScene([mesh], threads=2) as two:
        a = bake_ao(surface, one, fn, samples=16).ao
        b = bake_ao(surface, two, fn, samples=16).ao
    assert np.array_equal(a, b)
    assert 0.3 < a.mean() < 0.95  # a torus occludes itself on its inner side


def test_cosine_sampler_passes_chi_square():
    from scipy.stats import chisquare

    # The bake's own ray generator, one texel around +z, with random points.
    n = 1 << 16
    origins, directions = np.empty((n, 3), np.float32), np.empty((n, 3), np.float32)
    up = np.array([[0, 0, 1]], np.float32)
    hemisphere_rays(
        np.zeros((1, 3), np.float32),
        up,
        up,
        np.zeros(1, np.int64),
        base_pattern(n, "random", seed=3),
        np.uint64(0),
        np.float32(0),
        origins,
        directions,
    )
    d = directions.astype(np.float64)
    # Cosine-weighted: cos^2(theta) is uniform on [0, 1], phi uniform on [0, 2 pi).
    cos2 = d[:, 2] ** 2
    phi = np.mod(np.arctan2(d[:, 1], d[:, 0]), 2 * np.pi)
    counts, _, _ = np.histogram2d(cos2, phi, bins=[10, 8], range=[[0, 1], [0, 2 * np.pi]])
    assert chisquare(counts.ravel()).pvalue > 0.01
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1, atol=1e-6)
    # The light maps' bounces use the same mapping.
    np.testing.assert_allclose(
        cosine_directions(np.array([[0.25, 0.25], [0.0, 0.5]])), [[0, 0.5, 0.75**0.5], [0, 0, 1]], atol=1e-12
    )


def test_world_rays_follow_the_normal_and_leave_the_surface():
    rng = np.random.default_rng(0)
    normal = rng.normal(size=(200, 3))
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    position = rng.normal(size=(200, 3)).astype(np.float32)
    samples = 64
    origins = np.empty((200 * samples, 3), np.float32)
    directions = np.empty_like(origins)
    hemisphere_rays(
        position,
        normal.astype(np.float32),
        normal.astype(np.float32),
        np.arange(200),
        base_pattern(samples),
        np.uint64(0),
        np.float32(1e-3),
        origins,
        directions,
    )
    cos = (directions.reshape(200, samples, 3) * normal[:, None]).sum(axis=2)
    assert cos.min() >= 0 and abs(cos.mean() - 2 / 3) < 0.02  # E[cos] = 2/3 under cosine weighting
    np.testing.assert_allclose(origins.reshape(200, samples, 3)[:, 0], position + 1e-3 * normal, atol=1e-6)


@pytest.mark.slow
def test_ao_map_through_the_cli(tmp_path, write_config):
    config = write_config(
        """
        version: 1
        meshes:
          - {primitive: torus}
          - {primitive: plane, shadow_only: true}
        bake:
          resolution: 64
          margin: 2
          maps:
            - {type: ao, samples: 16, output: "{mesh}_ao.png", bent_normal: "{mesh}_bent.exr"}
          mesh_output: null
        """
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "-q"])
    assert result.exit_code == 0, result.output
    ao, info = read_image(tmp_path / "torus_ao.png")
    assert info.channels == 1
    assert png_chunks(tmp_path / "torus_ao.png").isdisjoint({"sRGB", "gAMA", "iCCP"})  # data: no color tags
    assert ao.min() < 0.5 and ao.max() == 1.0  # background and open texels are white
    bent, bent_info = read_image(tmp_path / "torus_bent.exr")
    assert bent_info.metadata["texbake:normal_encoding"] == "n*0.5+0.5"  # float files too, as Blender bakes
    stored = bent.reshape(-1, 3)
    lengths = np.linalg.norm(stored[stored.any(axis=1)] * 2 - 1, axis=1)  # background texels hold 0
    assert len(lengths) > 100 and np.allclose(lengths, 1, atol=1e-2)
    assert not (tmp_path / "plane_ao.png").exists()  # shadow-only meshes get no maps

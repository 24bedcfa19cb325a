"""Light maps: analytic irradiance for each light type, furnace tests, leaks, determinism."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner

from texbake.bake.ao import geometric_normals, offset_normals
from texbake.bake.lightmap import SceneShading, ShadedMesh, bake_lightmap
from texbake.bake.rasterize import rasterize
from texbake.cli.main import cli
from texbake.io.images import read_image, write_image
from texbake.io.meshes import Mesh
from texbake.raytrace.kinds.disk import DiskLight
from texbake.raytrace.kinds.point import PointLight
from texbake.raytrace.kinds.rect import RectLight
from texbake.raytrace.kinds.sky import SkyLight
from texbake.raytrace.kinds.spot import SpotLight
from texbake.raytrace.kinds.sun import SunLight
from texbake.raytrace.scene import RayScene
from texbake.uv.layout import UVLayout


def plane(size=1.0, z=0.0) -> Mesh:
    p = np.array([[-size, -size, z], [size, -size, z], [size, size, z], [-size, size, z]], float)
    uv = (p[:, :2] + size) / (2 * size)
    return Mesh("plane", p, np.array([[0, 1, 2], [0, 2, 3]]), np.tile([0, 0, 1.0], (4, 1)), uv)


def from_trimesh(tm: trimesh.Trimesh, name: str) -> Mesh:
    return Mesh(
        name, np.asarray(tm.vertices, float), np.asarray(tm.faces, np.int64), np.asarray(tm.vertex_normals, float), None
    )


def irradiance(receiver: Mesh, lights, others=(), res=8, albedo=0.8, emission=None, **kw):
    """Bake the receiver (UVs = its own) with `others` in the scene; (surface, irradiance, valid)."""
    surface, r = lightmap(receiver, lights, others, res, albedo, emission, **kw)
    return surface, r.irradiance, r.valid


def lightmap(receiver: Mesh, lights, others=(), res=8, albedo=0.8, emission=None, **kw):
    """Bake the receiver (UVs = its own) with `others` in the scene; (surface, LightmapResult)."""
    layout = UVLayout(receiver.uv, receiver.faces, np.arange(len(receiver.uv)), "existing")
    surface, _ = rasterize(receiver, layout, res, res)
    meshes = [receiver, *[m for m, _, _ in others]]
    shaded = [ShadedMesh(receiver, albedo, None, 1.0)] + [ShadedMesh(m, a, e, 1.0) for m, a, e in others]
    base_dir = kw.pop("base_dir", Path("."))
    with RayScene(meshes, threads=kw.pop("threads", None)) as scene:
        shading = SceneShading(shaded, scene, {}, base_dir, "lin_rec709", None)
        r = bake_lightmap(
            surface,
            scene,
            shading,
            offset_normals(surface, geometric_normals(receiver.positions, receiver.faces)),
            lights,
            base_dir=base_dir,
            **kw,
        )
    return surface, r


@pytest.mark.parametrize("theta", [0.0, 30.0, 60.0, 85.0])
def test_sun_on_a_plane_gives_e_cos_theta(theta):
    t = np.radians(theta)
    sun = SunLight(type="sun", direction=(0.0, -np.sin(t), -np.cos(t)), irradiance=3.0, color=(1.0, 0.5, 0.25))
    _, e, _ = irradiance(plane(), [sun], samples=4, bounces=0)
    np.testing.assert_allclose(e, np.tile(3.0 * np.cos(t) * np.array([1, 0.5, 0.25]), (len(e), 1)), rtol=1e-5)


def test_soft_sun_keeps_its_irradiance():
    sun = SunLight(type="sun", direction=(0.0, 0.0, -1.0), irradiance=1.0, angle=10.0)
    _, e, _ = irradiance(plane(), [sun], samples=64, bounces=0)
    # Mean cos over a cone of half-angle 5 degrees: (1 + cos 5) / 2.
    assert e[:, 0].mean() == pytest.approx((1 + np.cos(np.radians(5))) / 2, rel=1e-3)


def test_a_small_spheres_shadow_falls_where_geometry_says():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.2)
    sphere.apply_translation([0.0, 0.0, 0.5])
    d = np.array([0.3, 0.0, -1.0])
    sun = SunLight(type="sun", direction=tuple(d), irradiance=1.0)
    surface, e, _ = irradiance(
        plane(), [sun], others=[(from_trimesh(sphere, "ball"), 0.5, None)], res=64, samples=1, bounces=0
    )
    # The shadow's center: the sphere's center projected along d onto z = 0.
    center = np.array([0.0, 0.0, 0.5]) - d * (0.5 / d[2])
    r = np.linalg.norm(surface.position[:, :2] - center[:2], axis=1)
    lit = np.cos(np.arctan(0.3))
    assert e[r < 0.15, 0].max() == 0.0  # inside the shadow (radius 0.2, a little stretched)
    np.testing.assert_allclose(e[r > 0.3, 0], lit, rtol=1e-5)


def test_point_light_inverse_square():
    light = PointLight(type="point", position=(0.0, 0.0, 2.0), intensity=8.0)
    surface, e, _ = irradiance(plane(), [light], samples=1, bounces=0)
    p = surface.position.astype(float)
    d2 = ((p - [0, 0, 2]) ** 2).sum(axis=1)
    np.testing.assert_allclose(e[:, 0], 8.0 * 2.0 / np.sqrt(d2) / d2, rtol=1e-5)


def test_spot_light_cone():
    spot = SpotLight(type="spot", position=(0.0, 0.0, 1.0), direction=(0, 0, -1), intensity=1.0, angle=60.0, blend=0.0)
    surface, e, _ = irradiance(plane(), [spot], res=32, samples=1, bounces=0)
    r = np.linalg.norm(surface.position[:, :2], axis=1)
    edge = np.tan(np.radians(30))
    assert (e[r > edge * 1.05, 0] == 0).all() and (e[r < edge * 0.95, 0] > 0).all()


@pytest.mark.parametrize("kind", ["disk", "rect"])
def test_area_light_form_factor(kind):
    # A point under a coaxial disc (radius R, height h, radiance Le) receives pi Le R^2 / (R^2 + h^2).
    small = plane(size=0.01)
    if kind == "disk":
        light = DiskLight(type="disk", center=(0, 0, 1.0), normal=(0, 0, -1), radius=0.5, radiance=2.0)
        expect = np.pi * 2.0 * 0.25 / 1.25
    else:
        # Square of side 2a at height h: E = 4 Le [ a/sqrt(a^2+h^2) atan(a/sqrt(a^2+h^2)) ] (unit-square form factor, doubled).
        light = RectLight(type="rect", center=(0, 0, 1.0), edge_u=(1.0, 0, 0), edge_v=(0, -1.0, 0), radiance=2.0)
        a, h = 0.5, 1.0
        s = a / np.sqrt(a * a + h * h)
        expect = 2.0 * 4 * s * np.arctan(s)
    _, e, _ = irradiance(small, [light], res=4, samples=4096, bounces=0)
    assert e[:, 0].mean() == pytest.approx(expect, rel=0.01)


def furnace(albedo, bounces, samples=2048):
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=1.0)
    inside = trimesh.Trimesh(sphere.vertices, sphere.faces[:, ::-1], process=False)  # facing inward
    shell = from_trimesh(inside, "shell")
    _, e, valid = irradiance(
        plane(size=0.01),
        [],
        others=[(shell, albedo, (1.0, 1.0, 1.0))],
        res=2,
        samples=samples,
        bounces=bounces,
        russian_roulette=3,
    )
    assert valid.all()
    return e[:, 0].mean()


def test_furnace_emission_only():
    # Inside a closed sphere of uniform radiance L = 1 and albedo 0: E = pi L, whatever the bounces.
    assert furnace(albedo=0.0, bounces=0) == pytest.approx(np.pi, rel=0.01)
    assert furnace(albedo=0.0, bounces=3) == pytest.approx(np.pi, rel=0.01)


def test_furnace_converges_with_bounces():
    # With albedo rho, light bounces forever: E = pi L / (1 - rho).
    assert furnace(albedo=0.5, bounces=48) == pytest.approx(np.pi / 0.5, rel=0.01)
    one_bounce = furnace(albedo=0.5, bounces=1)
    assert one_bounce == pytest.approx(np.pi * 1.5, rel=0.01)  # pi L (1 + rho)


def test_sky_gradient_and_hdr_image(tmp_path):
    up = (0.0, 0.0, 1.0)
    sky = SkyLight(type="sky", color=(1.0, 1.0, 1.0), horizon=(0.25, 0.25, 0.25), up=up)
    _, e, _ = irradiance(plane(), [sky], samples=2048, bounces=0)
    # L(theta) = h + (z - h) cos(theta): E = pi h + 2 pi (z - h) / 3.
    assert e[:, 0].mean() == pytest.approx(np.pi * 0.25 + 2 * np.pi * 0.75 / 3, rel=0.01)
    # A constant HDR image, importance-sampled: E = pi L.
    write_image(tmp_path / "sky.exr", np.full((16, 32, 3), 2.0, np.float32), pixel_type="float")
    hdr = SkyLight(type="sky", image="sky.exr", up=up)
    _, e, _ = irradiance(plane(), [hdr], samples=1024, bounces=0, base_dir=tmp_path)
    assert e[:, 0].mean() == pytest.approx(2.0 * np.pi, rel=0.01)


def test_hdr_sky_importance_sampling_finds_a_small_bright_patch(tmp_path):
    img = np.zeros((64, 128, 3), np.float32)
    img[:4] = 1000.0  # a bright cap around the zenith (theta < 11.25 degrees)
    write_image(tmp_path / "cap.exr", img, pixel_type="float")
    hdr = SkyLight(type="sky", image="cap.exr", up=(0.0, 0.0, 1.0))
    _, e, _ = irradiance(plane(), [hdr], samples=64, bounces=0, base_dir=tmp_path)
    # E = 2 pi L integral_0^theta0 cos sin = pi L sin^2(theta0).
    expect = np.pi * 1000.0 * np.sin(np.radians(11.25)) ** 2
    assert e[:, 0].mean() == pytest.approx(expect, rel=0.02)
    assert e[:, 0].std() / expect < 0.05  # importance sampling: low noise even at 64 samples


def test_texels_under_a_box_are_leaks():
    box = trimesh.creation.box(extents=(0.5, 0.5, 0.5))
    box.apply_translation([0.0, 0.0, 0.25])  # resting on the plane
    sun = SunLight(type="sun", direction=(0, 0, -1.0), irradiance=1.0)
    surface, e, valid = irradiance(
        plane(), [sun], others=[(from_trimesh(box, "box"), 0.5, None)], res=32, samples=16, bounces=1
    )
    under = (np.abs(surface.position[:, :2]) < 0.2).all(axis=1)
    outside = (np.abs(surface.position[:, :2]) > 0.3).any(axis=1)
    assert not valid[under].any() and valid[outside].all()


def test_an_emitter_seen_from_behind_is_a_light_not_a_leak():
    # A large emitting quad above the plane, its front facing up: the plane sees only its back faces.
    # Emission is two-sided, so E = pi L (the quad nearly fills the hemisphere), and no texel is a leak.
    big = plane(size=100.0, z=0.5)
    _, e, valid = irradiance(plane(size=0.4), [], others=[(big, 0.0, (2.0, 2.0, 2.0))], res=8, samples=64, bounces=0)
    assert valid.all()
    assert e[:, 0].mean() == pytest.approx(np.pi * 2.0, rel=0.01)


def test_same_lightmap_for_any_thread_count(monkeypatch):
    sun = SunLight(type="sun", direction=(0.2, 0.1, -1.0), irradiance=1.0, angle=5.0)
    sky = SkyLight(type="sky", color=(0.3, 0.4, 0.6), up=(0.0, 0.0, 1.0))
    ball = trimesh.creation.icosphere(subdivisions=2, radius=0.3)
    ball.apply_translation([0, 0, 0.4])
    args = dict(others=[(from_trimesh(ball, "ball"), 0.7, None)], res=16, samples=8, bounces=2)
    _, a, _ = irradiance(plane(), [sun, sky], threads=1, **args)
    _, b, _ = irradiance(plane(), [sun, sky], threads=2, **args)
    assert np.array_equal(a, b)
    # Starts spread over the texels too, in batches of 32 texels on the scene's threads.
    monkeypatch.setattr("texbake.bake.lightmap.PATHS_PER_BATCH", 256)
    receiver = plane()
    _, a, _ = irradiance(receiver, [sun, sky], threads=1, mesh=receiver, **args)
    _, b, _ = irradiance(receiver, [sun, sky], threads=2, mesh=receiver, **args)
    assert np.array_equal(a, b)


def test_lightmap_through_the_cli(tmp_path, write_config):
    config = write_config(
        """
        version: 1
        meshes:
          - {primitive: plane, albedo: [0.5, 0.5, 0.5]}
          - {primitive: sphere, shadow_only: true}
        lights:
          - {type: sun, direction: [0, 0, -1], irradiance: 2}
        bake:
          resolution: 32
          maps:
            - {type: lightmap, samples: 4, bounces: 1, output: "{mesh}_e.exr", preview: "{mesh}_preview.png"}
            - {type: lightmap, samples: 4, bounces: 0, output_quantity: radiosity, output: "{mesh}_b.exr", pixel_type: float}
          mesh_output: null
        """
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "--json"])
    assert result.exit_code == 0, result.output
    e, info = read_image(tmp_path / "plane_e.exr")
    assert info.pixel_type == "half" and e.shape == (32, 32, 3)
    b, _ = read_image(tmp_path / "plane_b.exr")
    assert b.max() == pytest.approx(1.0, rel=1e-5)  # albedo 0.5 x E = 2 where unshadowed
    preview, info = read_image(tmp_path / "plane_preview.png")
    assert info.pixel_type == "uint8" and preview.max() == 1.0


@pytest.mark.slow
def test_denoising_brings_a_noisy_bake_toward_the_converged_one():
    pytest.importorskip("pyoidn")
    from texbake.bake.denoise import denoise_lightmap

    sun = SunLight(type="sun", direction=(0.3, 0.1, -1.0), irradiance=1.0, angle=8.0)
    sky = SkyLight(type="sky", color=(0.2, 0.3, 0.5), up=(0.0, 0.0, 1.0))
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.3)
    ball.apply_translation([0, 0, 0.35])
    args = dict(others=[(from_trimesh(ball, "ball"), 0.7, None)], res=64, bounces=1)
    surface, noisy, valid = irradiance(plane(), [sun, sky], samples=4, **args)
    _, reference, _ = irradiance(plane(), [sun, sky], samples=1024, **args)
    denoised = denoise_lightmap(noisy, surface, valid)

    def rms(a):
        return float(np.sqrt(np.mean((a - reference) ** 2)))

    assert rms(denoised) < rms(noisy) / 3


def test_composite_multiplies_the_base_texture(tmp_path, write_config):
    config = write_config(
        """
        version: 1
        meshes: [{primitive: plane}]
        lights: [{type: sun, direction: [0, 0, -1], irradiance: 2}]
        textures:
          base: {type: checker, scale: [2, 2], colors: [[0.25, 0.25, 0.25], [1, 1, 1]]}
        bake:
          resolution: 16
          margin: 0
          maps:
            - {type: lightmap, samples: 1, bounces: 0, composite: base, output: c.exr, pixel_type: float}
          mesh_output: null
        """
    )
    assert CliRunner().invoke(cli, ["bake", str(config), "-q"]).exit_code == 0
    c, _ = read_image(tmp_path / "c.exr")
    covered = c[..., 0][c[..., 0] > 0]
    assert set(np.round(np.unique(covered), 5)) == {0.5, 2.0}  # 2 W/m^2 times 0.25 and 1


def test_sky_rotation_turns_the_image_about_up(tmp_path):
    """rotation r: the radiance from d is the unrotated image's from d turned by +r about `up`."""
    from texbake.raytrace.kinds.sky import Sky, SkyLight
    from texbake.raytrace.lights import light_record
    from texbake.rotation import euler_xyz

    img = np.repeat(np.arange(64, dtype=np.float32)[None, :, None], 32, axis=0).repeat(3, axis=2)  # u -> column
    write_image(tmp_path / "cols.exr", img, pixel_type="float")
    plain = Sky(light_record(SkyLight(type="sky", image="cols.exr", up=(0.0, 0.0, 1.0))), tmp_path)
    turned = Sky(light_record(SkyLight(type="sky", image="cols.exr", up=(0.0, 0.0, 1.0), rotation=90.0)), tmp_path)
    d = np.random.default_rng(3).normal(size=(2000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    spun = d @ euler_xyz((0.0, 0.0, 90.0)).T
    same = (turned.radiance(d)[:, 0] == plain.radiance(spun)[:, 0]).mean()
    assert same > 0.99  # (directions on a column border may round to either side)
    assert (turned.radiance(d)[:, 0] == plain.radiance(d)[:, 0]).mean() < 0.1


def test_exposure_scales_by_powers_of_two(tmp_path, write_config):
    config = write_config(
        """
        version: 1
        meshes: [{primitive: plane}]
        lights: [{type: sun, direction: [0.3, 0, -1], irradiance: 2}]
        bake:
          resolution: 8
          maps:
            - {type: lightmap, samples: 2, bounces: 0, output: e0.exr, pixel_type: float}
            - {type: lightmap, samples: 2, bounces: 0, exposure: 1.5, output: e1.exr, pixel_type: float}
          mesh_output: null
        """
    )
    assert CliRunner().invoke(cli, ["bake", str(config), "-q"]).exit_code == 0
    e0, _ = read_image(tmp_path / "e0.exr")
    e1, _ = read_image(tmp_path / "e1.exr")
    assert e0.max() > 0
    np.testing.assert_allclose(e1, e0 * 2**1.5, rtol=1e-6)


def test_variants_of_one_light_transport_share_one_trace(tmp_path, write_config, monkeypatch):
    import texbake.bake.lightmap as lightmap
    from texbake.pipeline.api import bake_job

    calls = []
    real = lightmap.bake_lightmap

    def counted(*args, **kwargs):
        calls.append(kwargs["samples"])
        return real(*args, **kwargs)

    monkeypatch.setattr(lightmap, "bake_lightmap", counted)
    config = write_config(
        """
        version: 1
        meshes: [{primitive: plane, albedo: [0.5, 0.5, 0.5]}, {primitive: sphere, shadow_only: true}]
        lights: [{type: sun, direction: [0.3, 0, -1], irradiance: 2}]
        bake:
          resolution: 16
          mesh_output: null
          maps:
            - {type: lightmap, samples: 8, output: a.exr, pixel_type: float}
            - {type: lightmap, samples: 8, exposure: 1, output: b.exr, pixel_type: float}
            - {type: lightmap, samples: 8, output_quantity: radiosity, output: c.exr, pixel_type: float}
            - {type: lightmap, samples: 16, output: d.exr, pixel_type: float}
        """
    )
    bake_job(config)
    assert calls == [8, 16]  # three entries of one transport, one of another
    a, _ = read_image(tmp_path / "a.exr")
    b, _ = read_image(tmp_path / "b.exr")
    np.testing.assert_allclose(b, 2 * a, rtol=1e-6)


def _disk(radius: float, z: float, segments: int = 96) -> Mesh:
    """A flat disk (a triangle fan) at height z, facing +z."""
    a = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    p = np.vstack([[0, 0, z], np.column_stack([radius * np.cos(a), radius * np.sin(a), np.full(segments, z)])])
    faces = np.array([[0, 1 + i, 1 + (i + 1) % segments] for i in range(segments)])
    return Mesh("disk", p, faces, np.tile([0, 0, 1.0], (len(p), 1)), None)


def test_emissive_meshes_are_sampled_directly():
    # A disk of radius R at height h above a point: E = pi L R^2 / (h^2 + R^2). Bounce rays alone find it
    # with 8% of their samples; sampled directly (with MIS) 16 paths per texel give it within 2%.
    radius, height, radiance = 0.3, 1.0, 5.0
    receiver = plane(size=0.02)
    _, e, valid = irradiance(
        receiver, [], others=[(_disk(radius, height), 0.0, (radiance,) * 3)], res=8, samples=16, bounces=0
    )
    expect = np.pi * radiance * radius**2 / (height**2 + radius**2)
    assert valid.all()
    assert e[:, 0].mean() == pytest.approx(expect, rel=0.02)
    assert e[:, 0].std() / expect < 0.08  # per texel, 16 paths


def test_emitter_sampling_agrees_with_bounce_rays_in_a_closed_room():
    # Furnace: inside a closed emissive box, E = pi L everywhere whatever the mix of strategies.
    box = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    inside = from_trimesh(box, "room")
    _, e, _ = irradiance(plane(size=0.5), [], others=[(inside, 0.0, (1.0, 1.0, 1.0))], res=8, samples=32, bounces=0)
    assert e[:, 0].mean() == pytest.approx(np.pi, rel=0.01)


def test_directional_lightmap_points_at_the_light():
    # A sun alone: all light from one direction, directionality 1. A uniform sky alone: the cosine-weighted
    # mean direction is the normal with length 2/3.
    d = np.array([0.3, -0.2, -1.0])
    sun = SunLight(type="sun", direction=tuple(d), irradiance=2.0)
    sky = SkyLight(type="sky", color=(0.5, 0.5, 0.5), up=(0.0, 0.0, 1.0))
    for lights, toward, directionality in (([sun], -d / np.linalg.norm(d), 1.0), ([sky], np.array([0, 0, 1.0]), 2 / 3)):
        _, r = lightmap(plane(), lights, samples=256, bounces=0, directions=True)
        np.testing.assert_allclose(r.direction[:, :3], np.tile(toward, (len(r.direction), 1)), atol=0.02)
        assert r.direction[:, 3].mean() == pytest.approx(directionality, rel=0.02)


def test_directional_lightmap_through_the_cli(tmp_path, write_config):
    config = write_config(
        """
        version: 1
        meshes: [{primitive: plane}]
        lights: [{type: sun, direction: [0, 0.5, -1], irradiance: 2}]
        bake:
          resolution: 16
          mesh_output: null
          maps: [{type: lightmap, samples: 4, bounces: 0, output_quantity: directional, output: e.exr,
                  direction: dir.png}]
        """
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "-q", "--no-cache"])
    assert result.exit_code == 0, result.output
    d, info = read_image(tmp_path / "dir.png")
    assert info.channels == 4
    toward = -np.array([0, 0.5, -1]) / np.linalg.norm([0, 0.5, -1])
    covered = d[..., 3] > 0.5
    np.testing.assert_allclose(d[covered][:, :3] * 2 - 1, np.tile(toward, (covered.sum(), 1)), atol=0.02)
    bad = write_config(str(config.read_text()).replace("direction: dir.png", "pixel_type: float"), "bad.yaml")
    result = CliRunner().invoke(cli, ["bake", str(bad)])
    assert result.exit_code == 2 and "needs `direction:`" in result.output


def test_animated_lights_bake_a_numbered_sequence(tmp_path, write_config):
    # A 2 x 2 plane whose UVs follow x and y: column i of the map is x = (i + 0.5) / 16 - 1.
    (tmp_path / "plane.obj").write_text(
        "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n"
    )
    config = write_config(
        """
        version: 1
        meshes: [{path: plane.obj}]
        uv: {mode: existing}
        lights:
          - type: point
            position: [-1, 0, 1]
            intensity: 2
            animate: [{frame: 1, position: [-0.8, 0, 1], intensity: 2}, {frame: 3, position: [0.8, 0, 1], intensity: 4}]
        bake:
          resolution: 32
          mesh_output: null
          maps: [{type: lightmap, samples: 1, bounces: 0, output: "e_{frame:02d}.exr", pixel_type: float}]
        """
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "--frames", "1-3", "--no-cache", "--json"])
    assert result.exit_code == 0, result.output
    peaks = []
    for frame in (1, 2, 3):
        e, _ = read_image(tmp_path / f"e_{frame:02d}.exr")
        row = e[16, :, 0]
        peaks.append(int(np.argmax(row)))
    # The light moves left to right (the plane spans [-1, 1]): at frame 2 it is above the middle, at
    # position (0, 0, 1) with intensity 3 (halfway between its keys).
    assert peaks[0] < peaks[1] < peaks[2] and abs(peaks[1] - 15.5) <= 1
    e2, _ = read_image(tmp_path / "e_02.exr")
    assert e2.max() == pytest.approx(3.0 / 1.0**2, rel=0.01)
    # Frames that would write one file are refused before any work.
    flat = write_config(config.read_text().replace("e_{frame:02d}.exr", "e.exr"), "flat.yaml")
    result = CliRunner().invoke(cli, ["bake", str(flat), "--frames", "1-2", "--no-cache"])
    assert result.exit_code == 2 and "two jobs of the batch, one file" in result.output


def test_animate_keys_are_checked():
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="is not a value of a point light"):
        PointLight(type="point", position=(0, 0, 1), animate=[{"frame": 1, "radiance": 2}])
    with pytest.raises(ValidationError, match="needs a `frame` number"):
        PointLight(type="point", position=(0, 0, 1), animate=[{"position": [0, 0, 2]}])
    light = SunLight(
        type="sun",
        direction=(0, 0, -1),
        animate=[{"frame": 0, "direction": [0, 0, -1]}, {"frame": 10, "direction": [1, 0, 0]}],
    )
    mid = light.at(5).direction
    assert np.linalg.norm(mid) == pytest.approx(1.0) and mid[0] == pytest.approx(mid[2] * -1)


def test_denoise_without_the_denoiser_is_found_before_work(tmp_path, write_config, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "pyoidn" else real(name, *a))
    config = write_config(
        """
        version: 1
        meshes: [{primitive: plane}]
        lights: [{type: sun, direction: [0, 0, -1]}]
        bake: {resolution: 8, mesh_output: null, maps: [{type: lightmap, denoise: true, output: e.exr}]}
        """
    )
    for command in ("validate", "bake"):
        result = CliRunner().invoke(
            cli, [command, str(config), "--no-cache"] if command == "bake" else [command, str(config)]
        )
        assert result.exit_code == 2, result.output
        assert "bake.maps[0].denoise: needs Intel Open Image Denoise" in result.output
    assert not (tmp_path / "e.exr").exists()


def test_a_shadow_edge_across_a_texel_is_averaged_over_its_area():
    # 8 texels across [-1, 1]: column 3 spans x in [-0.25, 0]. A blocker's hard shadow ends at x = -0.1875,
    # a quarter into it: paths spread over the texel see 3/4 of it lit; its center alone would say all.
    edge = -0.1875
    p = np.array([[-3.0, -3.0, 0.5], [edge, -3.0, 0.5], [edge, 3.0, 0.5], [-3.0, 3.0, 0.5]])
    blocker = Mesh("blocker", p, np.array([[0, 1, 2], [0, 2, 3]]), np.tile([0, 0, 1.0], (4, 1)), None)
    sun = SunLight(type="sun", direction=(0.0, 0.0, -1.0), irradiance=1.0)
    receiver = plane()
    surface, e, _ = irradiance(
        receiver, [sun], others=[(blocker, 0.0, None)], res=8, samples=64, bounces=0, mesh=receiver
    )
    column = surface.pixel[:, 0]
    # Texels away from the quad's diagonal (footprints crossing it are mirrored back into their triangle).
    away = np.abs(surface.position[:, 0] - surface.position[:, 1]) > 0.2
    assert (away & (column == 3)).sum() == 7
    np.testing.assert_allclose(e[away & (column == 3), 0], 0.75, atol=1.5 / 64)  # 64 stratified paths: 48 +- 1
    assert (e[away & (column < 3), 0] == 0).all() and (e[away & (column > 3), 0] == 1).all()
    _, centers, _ = irradiance(receiver, [sun], others=[(blocker, 0.0, None)], res=8, samples=64, bounces=0)
    assert (centers[column == 3, 0] == 1).all()


def test_texel_footprints_start_at_the_center_and_stay_on_the_face():
    from texbake.bake.lightmap import TexelFootprints, _mirror_into_triangle

    # A hemisphere's worth of faces seen from above: UVs are x, y (the back half overlaps; harmless here).
    tm = trimesh.creation.icosphere(subdivisions=1)
    uv = np.column_stack([0.5 + 0.45 * tm.vertices[:, 0], 0.5 + 0.45 * tm.vertices[:, 1]])
    mesh = Mesh(
        "ball", np.asarray(tm.vertices, float), np.asarray(tm.faces, np.int64), np.asarray(tm.vertex_normals, float), uv
    )
    surface, _ = rasterize(mesh, UVLayout(uv, mesh.faces, np.arange(len(uv)), "existing"), 64, 64)
    fp = TexelFootprints.of(surface, mesh)
    texels = np.arange(len(surface))
    x, n = fp.at(texels, np.full((len(texels), 2), 0.5))
    np.testing.assert_allclose(x, surface.position, atol=1e-6)
    np.testing.assert_allclose(n, surface.normal, atol=1e-6)
    # Barycentrics pushed outside fold back inside the triangle.
    b = _mirror_into_triangle(np.array([[-0.2, 0.3], [0.9, 0.4], [0.2, 0.2], [3.0, -2.0]]))
    assert (b >= 0).all() and (b.sum(axis=1) <= 1 + 1e-12).all()
    np.testing.assert_allclose(b[:3], [[0.2, 0.3], [0.6, 0.1], [0.2, 0.2]])


def test_sh_l1_terms_of_a_sun_and_of_a_uniform_sky():
    # E(n) = E0 + E1 . n with E0 = pi Y00 L00, E1 = (2 pi / 3) Y1 L1. A sun of irradiance I from w: L00 = I Y00,
    # L1 = I Y1 w, so E0 = I / 4 and E1 = I w / 2 exactly. A uniform sky of radiance L over the upper
    # hemisphere: L00 = 2 pi L Y00 and L1 = pi L Y1 z, so E0 = pi L / 2 and E1 = (pi L / 2) z, and the
    # irradiance E0 + E1 . n is exact for n = z (pi L), for a tangent (pi L / 2) and for -z (0).
    d = np.array([0.3, -0.2, -1.0])
    w = -d / np.linalg.norm(d)
    sun = SunLight(type="sun", direction=tuple(d), irradiance=2.0)
    sky = SkyLight(type="sky", color=(0.5, 0.5, 0.5), up=(0.0, 0.0, 1.0))
    cases = (([sun], 0.5, w, 2.0 * w[2], 1e-6), ([sky], np.pi / 4, np.array([0, 0, np.pi / 4]), np.pi / 2, 0.03))
    for lights, e0, e1, e, atol in cases:
        _, r = lightmap(plane(), lights, samples=256, bounces=0, sh=True)
        np.testing.assert_allclose(r.sh[:, 0].mean(axis=0), e0, atol=atol)
        np.testing.assert_allclose(r.sh[:, 1:, 0].mean(axis=0), e1, atol=atol)
        # The irradiance itself stays right under the first bounce's mixed density (L1 cannot hold the
        # sun's delta: for it E0 + E1 . z is 1.44, not 1.88, as expected of SH at band 1).
        np.testing.assert_allclose(r.irradiance[:, 0].mean(), e, rtol=0.02 if atol > 0.01 else 1e-5)
    # Per texel, the sky's terms are stratified estimates: each within a few percent.
    assert np.abs(r.sh[:, 0, 0] / (np.pi / 4) - 1).max() < 0.08


def test_sh_l1_lightmap_through_the_cli(tmp_path, write_config):
    config = write_config(
        """
        version: 1
        meshes: [{primitive: plane}]
        lights: [{type: sky, color: [1, 1, 1], up: [0, 0, 1]}]
        bake:
          resolution: 16
          mesh_output: null
          maps: [{type: lightmap, samples: 256, bounces: 0, output_quantity: sh_l1, output: e0.exr,
                  sh_l1x: l1x.exr, sh_l1y: l1y.exr, sh_l1z: l1z.exr}]
        """
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "-q", "--no-cache"])
    assert result.exit_code == 0, result.output
    e0 = read_image(tmp_path / "e0.exr")[0]
    l1 = np.stack([read_image(tmp_path / f"l1{a}.exr")[0] for a in "xyz"], axis=-1)  # (H, W, 3 RGB, 3 axes)
    # The plane faces +z: irradiance for its own normal is pi, for a normal tipped to the horizon pi / 2.
    np.testing.assert_allclose((e0 + l1[..., 2]).mean(axis=(0, 1)), np.pi, rtol=0.02)
    np.testing.assert_allclose((e0 + l1[..., 0]).mean(axis=(0, 1)), np.pi / 2, rtol=0.03)
    text = config.read_text()
    for change, message in (
        (("sh_l1z: l1z.exr", "pixel_type: float"), "needs sh_l1z"),
        (("l1z.exr", "l1z.png"), "write it as .exr"),
    ):
        bad = write_config(text.replace(*change), "bad.yaml")
        result = CliRunner().invoke(cli, ["bake", str(bad)])
        assert result.exit_code == 2 and message in result.output, result.output


def test_the_part_of_a_texel_under_a_box_does_not_darken_it():
    # A box resting on the plane covers the inner eighth of the texels around its footprint: their starts
    # behind its walls move back to the centers, so under a vertical sun every texel whose center is
    # outside the box sees E = 1 (the mean over the part of it that can be seen), not 7/8.
    box = trimesh.creation.box(extents=(0.5625, 0.5625, 0.5))
    box.apply_translation([0.0, 0.0, 0.25])
    sun = SunLight(type="sun", direction=(0.0, 0.0, -1.0), irradiance=1.0)
    receiver = plane()
    surface, e, valid = irradiance(
        receiver, [sun], others=[(from_trimesh(box, "box"), 0.5, None)], res=8, samples=64, bounces=0, mesh=receiver
    )
    outside = (np.abs(surface.position[:, :2]) > 0.29).any(axis=1)
    ring = outside & (np.abs(surface.position[:, :2]) < 0.5).all(axis=1)
    assert ring.sum() == 12
    assert (e[outside, 0] == 1.0).all() and valid[outside].all()


def test_every_lightmap_setting_outside_presentation_keys_its_own_trace():
    """A setting of the light transport that the trace key left out would reuse another entry's trace:
    changing any field not in PRESENTATION changes the key; changing a presentation field does not."""
    from texbake.bake.kinds.lightmap import LightmapMap

    base = LightmapMap(type="lightmap", output="a.exr")
    changed = {
        "target": "vertices",
        "samples": 9,
        "bounces": 1,
        "russian_roulette": 5,
        "leak_threshold": 0.25,
        "seed": 7,
        "output_quantity": "radiosity",
        "composite": "wood",
        "exposure": 1.0,
        "preview": "p.png",
        "direction": "d.exr",
        "sh_l1x": "x.exr",
        "sh_l1y": "y.exr",
        "sh_l1z": "z.exr",
        "denoise": True,
        "output": "b.exr",
        "pixel_type": "float",
        "compression": "piz",
        "encoding": {"codec": "bc6h"},
    }
    fields = set(LightmapMap.model_fields) - {"type"}
    assert fields <= set(changed), f"give the new settings a changed value here: {sorted(fields - set(changed))}"
    for name in sorted(fields):
        other = LightmapMap.model_validate({"type": "lightmap", "output": "a.exr", name: changed[name]})
        same = other.transport_key() == base.transport_key()
        # Writing direction or SH terms records more of each path: those change the trace too.
        trace = name not in LightmapMap.PRESENTATION or name in ("direction", "sh_l1x", "sh_l1y", "sh_l1z")
        assert same != trace, name

"""Environment maps: every projection's mapping, conversions, orientation, filters (SH9, irradiance,
GGX, BRDF LUT), the CLI and the job steps, against analytic values, brute force and OIIO."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from texbake.cli.main import cli
from texbake.envmap import _kernels as K
from texbake.envmap import filters as F
from texbake.envmap.files import pack_cube, unpack_cube
from texbake.envmap.image import EnvMap, constant, file_frame, from_function
from texbake.envmap.projections import PROJECTIONS, frame, to_image, to_world
from texbake.io.images import read_image, write_image

RNG = np.random.default_rng(7)
DIRS = RNG.normal(size=(4000, 3))
DIRS /= np.linalg.norm(DIRS, axis=1, keepdims=True)


def smooth(d: np.ndarray) -> np.ndarray:
    """A smooth RGB environment (degree <= 2 in the direction)."""
    return np.stack([0.5 + 0.5 * d[:, 0], 0.5 + 0.5 * d[:, 1], 0.5 + 0.25 * d[:, 2] * d[:, 0] + 0.25 * d[:, 1]], 1)


# Mappings ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(PROJECTIONS))
def test_direction_texel_direction_is_exact(name):
    proj = PROJECTIONS[name]
    face, s, t = to_image(proj, DIRS)
    back, on_map = to_world(proj, face, s, t)
    assert on_map.all()
    assert np.abs(back - DIRS).max() < 1e-6
    assert (s >= 0).all() and (s <= 1).all() and (t >= 0).all() and (t <= 1).all()
    # And texel centers -> direction -> texel centers.
    f, h, w = proj.faces, 16, 16 * proj.aspect
    ff, jj, ii = np.meshgrid(np.arange(f), np.arange(h), np.arange(w), indexing="ij")
    d, ok = to_world(proj, ff.ravel(), (ii.ravel() + 0.5) / w, (jj.ravel() + 0.5) / h)
    g, s2, t2 = to_image(proj, d[ok])
    assert (g == ff.ravel()[ok]).all()
    assert np.abs(s2 - (ii.ravel()[ok] + 0.5) / w).max() < 1e-6 and np.abs(t2 - (jj.ravel()[ok] + 0.5) / h).max() < 1e-6


@pytest.mark.parametrize("name", list(PROJECTIONS))
def test_texel_solid_angles_cover_the_sphere(name):
    env = constant(name, 64, [1.0])
    # Disc projections count the texels whose centers fall in the disc: the rim is exact to a texel's width.
    disc = PROJECTIONS[name].disc or name == "dualparaboloid"
    assert env.solid_angles().sum() == pytest.approx(4 * np.pi, rel=1e-2 if disc else 3e-3)


# Where each projection and convention puts +X, +Y, +Z: (face, s, t).
AXES = {
    "latlong": {"+x": (0, 0.25, 0.5), "+y": (0, None, 0.0), "+z": (0, 0.5, 0.5), "-x": (0, 0.75, 0.5)},
    "cube": {"+x": (0, 0.5, 0.5), "+y": (2, 0.5, 0.5), "+z": (4, 0.5, 0.5), "-x": (1, 0.5, 0.5), "-z": (5, 0.5, 0.5)},
    "mirrorball": {"+z": (0, 0.5, 0.5), "+x": (0, 0.5 + 0.5 / 2**0.5, 0.5), "+y": (0, 0.5, 0.5 - 0.5 / 2**0.5)},
    "angular": {"-z": (0, 0.5, 0.5), "+x": (0, 0.75, 0.5), "+y": (0, 0.5, 0.25)},
    "dualparaboloid": {"+z": (0, 0.5, 0.5), "-z": (1, 0.5, 0.5), "+y": (0, 0.5, 0.0)},
    "octahedral": {"+y": (0, 0.5, 0.5), "+x": (0, 1.0, 0.5), "+z": (0, 0.5, 1.0), "-x": (0, 0.0, 0.5)},
    "octahedral_equal_area": {"+y": (0, 0.5, 0.5), "+x": (0, 1.0, 0.5), "+z": (0, 0.5, 1.0)},
}
VECTORS = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "+z": (0, 0, 1), "-z": (0, 0, -1)}


@pytest.mark.parametrize("name", list(AXES))
def test_where_each_projection_puts_the_axes(name):
    for axis, (face, s, t) in AXES[name].items():
        f, s2, t2 = to_image(PROJECTIONS[name], np.array([VECTORS[axis]], float))
        assert f[0] == face, (name, axis)
        if s is not None:
            assert s2[0] == pytest.approx(s, abs=1e-9), (name, axis)
        assert t2[0] == pytest.approx(t, abs=1e-9), (name, axis)


@pytest.mark.parametrize(
    "convention, world, face",
    [
        ("opengl", (1, 0, 0), 0),
        ("opengl", (0, 0, 1), 4),
        ("gltf", (1, 0, 0), 0),
        ("gltf", (0, 0, 1), 4),
        ("threejs", (1, 0, 0), 1),
        ("threejs", (0, 0, 1), 4),
        ("directx", (0, 0, 1), 5),
        ("unity", (0, 0, -1), 4),
        ("unreal", (0, 0, 1), 0),
        ("unreal", (0, 1, 0), 4),
        ("unreal", (1, 0, 0), 3),
    ],
)
def test_cube_conventions_put_a_color_on_the_face_they_name(convention, world, face):
    """A red spot in world direction `world`, converted to a cube of the convention, lands on `face`."""
    w = np.asarray(world, float)
    spot = from_function("latlong", 64, lambda d: (d @ w > 0.95)[:, None] * np.array([1.0, 0.0, 0.0]))
    cube = spot.convert("cube", 16, frame("y", 0.0, convention))
    red = cube.faces[..., 0].sum(axis=(1, 2))
    assert red.argmax() == face
    assert red[face] > 0.95 * red.sum()
    # Reading it back with the same convention gives the world direction again.
    assert cube.lookup(w[None])[0, 0] > 0.9


def test_cube_layouts_pack_and_unpack():
    faces = RNG.random((6, 8, 8, 3)).astype(np.float32)
    for layout in ("hcross", "vcross", "strip", "vstrip", "envcube"):
        assert np.array_equal(unpack_cube(pack_cube(faces, layout), layout), faces), layout


@pytest.mark.parametrize("layout", ["hcross", "vcross"])
def test_cross_layouts_are_continuous_across_every_edge_they_show(layout):
    """Neighbouring faces of a cross meet seamlessly: the texels either side of a shared edge are close."""
    cube = from_function("cube", 64, smooth)
    img = pack_cube(cube.faces, layout)
    (cols, rows), _ = {"hcross": ((4, 3), 0), "vcross": ((3, 4), 0)}[layout]
    jumps = []
    for r in range(rows):
        for c in range(cols - 1):
            a, b = img[r * 64 : (r + 1) * 64, c * 64 + 63], img[r * 64 : (r + 1) * 64, c * 64 + 64]
            if a.any() and b.any():
                jumps.append(np.abs(a - b).max())
    for c in range(cols):
        for r in range(rows - 1):
            a, b = img[r * 64 + 63, c * 64 : (c + 1) * 64], img[r * 64 + 64, c * 64 : (c + 1) * 64]
            if a.any() and b.any():
                jumps.append(np.abs(a - b).max())
    assert len(jumps) == 5 and max(jumps) < 0.05


# Lookups and conversions ------------------------------------------------------------------


def test_latlong_lookup_equals_oiio_environment(tmp_path):
    """A maketx lat-long read by texbake in OIIO's orientation and by OIIO's TextureSystem.environment()
    (bilinear, no MIP)."""
    import OpenImageIO as oiio

    img = RNG.random((32, 64, 3)).astype(np.float32)
    path = str(tmp_path / "env.exr")
    assert oiio.ImageBufAlgo.make_texture(oiio.MakeTxEnvLatl, oiio.ImageBuf(img), path, oiio.ImageSpec())
    from texbake.envmap.tasks import load

    env = load(path, latlong="oiio")
    assert env.border  # maketx samples the border: texbake reads it as OIIO does
    ts = oiio.TextureSystem()
    opt = oiio.TextureOpt()
    opt.interpmode, opt.mipmode = oiio.InterpMode.Bilinear, oiio.MipMode.NoMIP
    # Within 8 degrees of the poles OIIO widens its filter (its s footprint grows as 1 / sin theta).
    d = DIRS[np.abs(DIRS[:, 1]) < 0.99][:1500]
    theirs = np.array([ts.environment(path, opt, tuple(v), (0, 0, 0), (0, 0, 0), 3) for v in d])
    assert np.abs(env.lookup(d) - theirs).max() < 1e-4


@pytest.mark.parametrize("latlong", ["khronos", "oiio"])
def test_latlong_orientations_read_and_write_as_their_consumers_do(tmp_path, latlong):
    """Each texel of a lat-long file is read at the direction its consumer's formula gives (khronos:
    glTF-IBL-Sampler's `dirToUV`, three.js's `equirectUv`; oiio: TextureSystem.environment), and a map
    written in that orientation puts each direction at that texel."""
    from texbake.envmap.files import write_envmap
    from texbake.envmap.tasks import load
    from texbake.io.atomic import OutputSet

    h, w = 16, 32
    uu, tt = np.meshgrid((np.arange(w) + 0.5) / w, (np.arange(h) + 0.5) / h)
    # Smooth in every channel (a cube round trip keeps it), none symmetric under a quarter turn.
    img = (
        0.5
        + 0.4 * np.stack([np.cos(2 * np.pi * uu), np.sin(2 * np.pi * uu) * np.sin(np.pi * tt), np.cos(np.pi * tt)], -1)
    ).astype(np.float32)
    path = tmp_path / "env.exr"
    write_image(path, img, pixel_type="float")
    env = load(str(path), latlong=latlong)
    # Texel centers' directions by the consumer's own formula (u across, row 0 at the zenith).
    u = (np.arange(w) + 0.5) / w
    theta = (np.arange(h) + 0.5) / h * np.pi
    phi = (u - 0.5) * 2 * np.pi  # khronos: u = 0.5 + atan2(z, x) / 2 pi; oiio: u = 0.5 - atan2(x, z) / 2 pi
    if latlong == "khronos":
        x, z = np.cos(phi), np.sin(phi)
    else:
        x, z = -np.sin(phi), np.cos(phi)
    d = np.stack(
        np.broadcast_arrays(np.sin(theta)[:, None] * x, np.cos(theta)[:, None], np.sin(theta)[:, None] * z), -1
    )
    assert np.abs(env.lookup(d.reshape(-1, 3)) - img.reshape(-1, 3)).max() < 1e-5
    if latlong == "khronos":  # the image center looks along +X, u = 0.75 along +Z
        assert np.allclose(d[h // 2, w // 2], [1, 0, 0], atol=0.2) and np.allclose(
            d[h // 2, 3 * w // 4], [0, 0, 1], atol=0.2
        )
    # Written back in the same orientation from a cube: the same texels.
    cube = env.convert("cube", 64)
    with OutputSet() as outputs:
        out = tmp_path / "back.exr"
        spec = frame("y", 0.0, "opengl", "latlong", latlong)
        write_envmap(cube.convert("latlong", h, spec), str(out), outputs)
    assert np.abs(read_image(out)[0] - img).mean() < 0.01
    other = frame("y", 0.0, "opengl", "latlong", "oiio" if latlong == "khronos" else "khronos")
    with OutputSet() as outputs:
        write_envmap(cube.convert("latlong", h, other), str(tmp_path / "o.exr"), outputs)
    assert np.abs(read_image(tmp_path / "o.exr")[0] - img).mean() > 0.15  # the other orientation: a quarter turn


@pytest.mark.parametrize("name", list(PROJECTIONS))
def test_every_projection_round_trips_through_latlong(name):
    src = from_function("latlong", 128, smooth)
    back = src.convert(name, 96, file_frame(name)).convert("latlong", 128)
    d, _ = back.directions(0)
    err = np.abs(back.faces[0] - smooth(d.reshape(-1, 3)).reshape(d.shape))
    # The mirror ball squeezes the whole back hemisphere's rim into its edge: judged away from -Z.
    keep = d[..., 2] > -0.9 if name == "mirrorball" else np.ones(d.shape[:2], bool)
    assert err[keep].max() < 0.015, name
    assert err[keep].mean() < 1e-3, name


@pytest.mark.parametrize(
    "pair",
    [
        ("cube", "octahedral"),
        ("dualparaboloid", "cube"),
        ("angular", "octahedral_equal_area"),
        ("octahedral", "dualparaboloid"),
        ("cube", "angular"),
    ],
)
def test_conversions_between_projections_keep_the_map(pair):
    a = from_function(pair[0], 96, smooth)
    b = a.convert(pair[1], 96)
    assert np.abs(b.lookup(DIRS) - smooth(DIRS))[DIRS[:, 2] > -0.9].max() < 0.015


def test_cube_lookups_are_seamless_at_edges_and_corners():
    cube = from_function("cube", 32, smooth)
    # Directions on and next to every edge and corner of the cube.
    edges = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 0.3, 1)], float)
    edges = np.concatenate([edges, edges[:, [1, 2, 0]], edges[:, [2, 0, 1]]])
    edges += RNG.normal(scale=1e-3, size=edges.shape)
    edges /= np.linalg.norm(edges, axis=1, keepdims=True)
    assert np.abs(cube.lookup(edges) - smooth(edges)).max() < 2e-3


def test_shrinking_integrates_instead_of_point_sampling():
    """A fine checker (64 x 32 cells) shrunk to a 4-texel cube: every texel is its mean, not a sample."""
    fine = from_function("latlong", 512, lambda d: np.ones((len(d), 1)))
    rows, cols = np.mgrid[0:512, 0:1024]
    checker = ((rows // 8 + cols // 8) % 2).astype(np.float32)[None, ..., None]
    small = EnvMap("latlong", checker, fine.frame).convert("cube", 4)
    assert np.abs(small.faces - 0.5).max() < 0.06


# Filters ----------------------------------------------------------------------------------


def test_sh9_of_a_constant_environment_gives_pi_l():
    env = constant("latlong", 256, [1.0, 2.0, 0.5])
    e = F.sh9_irradiance(F.sh9(env), DIRS[:50])
    np.testing.assert_allclose(e, np.pi * np.array([[1.0, 2.0, 0.5]]).repeat(50, 0), rtol=1e-4)
    # Brute force counts each texel by its center: texels across n's horizon are whole or absent.
    assert np.abs(F.irradiance_exact(constant("cube", 16, [1.0]), DIRS[:20]) - np.pi).max() < 3e-3


def test_irradiance_of_a_small_cap_is_analytic():
    """A cap of radiance 1 and half-angle a centered on c: E(n) = pi sin^2(a) (n . c) while it is above n's horizon."""
    c = np.array([0.3, 0.8, 0.2])
    c /= np.linalg.norm(c)
    a = np.radians(10)
    cap = from_function("latlong", 512, lambda d: (d @ c > np.cos(a))[:, None] * np.ones(3))
    n = np.array([c, [0, 1, 0], [1, 0, 0], [0.0, 0.6, 0.8]])
    expected = np.pi * np.sin(a) ** 2 * (n @ c)
    np.testing.assert_allclose(F.irradiance_exact(cap, n)[:, 0], expected, rtol=0.01)
    exact_map = F.irradiance_map(cap, "cube", 8, "exact")
    np.testing.assert_allclose(exact_map.lookup(n[:1])[0, 0], expected[0], rtol=0.01)


def test_sh9_irradiance_matches_brute_force_within_one_percent():
    sky = from_function("latlong", 256, lambda d: np.stack([1 + d[:, 1], 1 + 0.5 * d[:, 0], 0.5 + 0 * d[:, 0]], 1))
    ref = F.irradiance_exact(sky, DIRS[:300])
    assert np.abs(F.sh9_irradiance(F.sh9(sky), DIRS[:300]) / ref - 1).max() < 0.01
    irr = F.irradiance_map(sky, "cube", 32)
    assert np.abs(irr.lookup(DIRS[:300]) / ref - 1).max() < 0.01


def test_ggx_chain_of_a_constant_is_constant_and_halves():
    chain = F.ggx_chain(constant("cube", 32, [0.25, 0.5, 1.0]), 32, samples=64)
    assert [c.size for c in chain] == [32, 16, 8, 4, 2, 1]
    for c in chain:
        np.testing.assert_allclose(c.faces, np.broadcast_to([0.25, 0.5, 1.0], c.faces.shape), rtol=1e-5)


def test_ggx_levels_match_brute_force_within_two_percent():
    env = from_function("cube", 64, smooth)
    chain = F.ggx_chain(env, 64, samples=1024)
    for level in (1, 3, 5):
        d, _ = chain[level].directions(RNG.integers(6))
        d = d.reshape(-1, 3)[:: max(1, len(d.reshape(-1, 3)) // 25)]
        ref = F.ggx_reference(env, F.roughness_of(level, len(chain)), d)
        assert np.abs(chain[level].lookup(d) / ref - 1).max() < 0.02, level


def test_ggx_filter_of_a_bright_sun_has_no_fireflies():
    """An HDR sun of 20,000 over a dim sky (the sun holds 10x the sky's energy): with source-mip selection
    no texel of a level rises above the true peak of the filtered sun, and every level keeps the energy."""
    sun = np.array([0.3, 0.6, 0.74])
    sun /= np.linalg.norm(sun)
    env = from_function("cube", 64, lambda d: 0.5 + 20000.0 * ((d @ sun) > 0.9995)[:, None] * np.ones(3))
    energy = (env.faces[..., 0] * env.solid_angles()).sum()
    chain = F.ggx_chain(env, 64, samples=1024)
    for level in (1, 2, 3, 4):
        peak = F.ggx_reference(env, F.roughness_of(level, len(chain)), sun[None])[0, 0]
        assert chain[level].faces.max() < 1.05 * peak, level
        kept = (chain[level].faces[..., 0] * chain[level].solid_angles()).sum() / energy
        assert abs(kept - 1) < 0.03, level


def test_brdf_lut_is_the_fresnel_split_at_zero_roughness_and_matches_quadrature():
    lut = F.brdf_lut(16, 512, rows="roughness_up")
    assert np.array_equal(F.brdf_lut(16, 512), lut[::-1])  # glTF's orientation: row 0 is roughness 0
    nv = (np.arange(16) + 0.5) / 16
    smooth_row = lut[-1]  # roughness 1/32: nearly a mirror
    np.testing.assert_allclose(smooth_row.sum(axis=1), 1.0, atol=0.02)
    np.testing.assert_allclose(smooth_row[:, 1], (1 - nv) ** 5, atol=0.02)
    # A middle entry against a dense quadrature of D * Vis * (n . l) over the hemisphere (F = 1: A + B).
    j, i = 8, 8
    rough, c = 1 - (j + 0.5) / 16, nv[i]
    a2 = rough**4
    th, ph = np.meshgrid(
        (np.arange(600) + 0.5) / 600 * np.pi / 2, (np.arange(1200) + 0.5) / 1200 * 2 * np.pi, indexing="ij"
    )
    lx, ly, lz = np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)
    v = np.array([np.sqrt(1 - c * c), 0, c])
    hx, hy, hz = lx + v[0], ly, lz + v[2]
    hz = hz / np.sqrt(hx**2 + hy**2 + hz**2)
    d = a2 / (np.pi * ((a2 - 1) * hz**2 + 1) ** 2)
    vis = 0.5 / (lz * np.sqrt(c * c * (1 - a2) + a2) + c * np.sqrt(lz * lz * (1 - a2) + a2))
    total = (d * vis * lz * np.sin(th)).sum() * (np.pi / 2 / 600) * (2 * np.pi / 1200)
    assert lut[j, i].sum() == pytest.approx(total, rel=0.02)


def test_sun_extraction_keeps_the_energy():
    sun = np.array([0.0, 0.6, 0.8])
    env = from_function("latlong", 256, lambda d: 0.2 + 500.0 * ((d @ sun) > 0.999)[:, None] * np.ones(3))
    clamped, found = F.extract_sun(env, 10.0)
    assert found is not None and np.dot(found.direction, sun) > 0.9999
    assert clamped.faces.max() <= 10.0 + 1e-4
    n = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    e_sun = np.maximum(n @ np.asarray(found.direction), 0)[:, None] * np.asarray(found.irradiance)
    np.testing.assert_allclose(F.irradiance_exact(clamped, n) + e_sun, F.irradiance_exact(env, n), rtol=5e-3)


# CLI ----------------------------------------------------------------------------------------


def _sky(tmp_path, name="sky.exr", h=64):
    env = from_function("latlong", h, smooth)
    write_image(tmp_path / name, env.faces[0], pixel_type="float")
    return tmp_path / name


def test_cli_converts_to_every_layout_and_back(tmp_path):
    sky = _sky(tmp_path)
    run = CliRunner()
    for layout in ("hcross", "vcross", "strip", "vstrip", "envcube"):
        out = tmp_path / f"{layout}.exr"
        r = run.invoke(
            cli, ["envmap", "convert", str(sky), "--to", "cube", "--size", "32", "--layout", layout, "-o", str(out)]
        )
        assert r.exit_code == 0, r.output
        back = tmp_path / f"{layout}_back.exr"
        # Read back without naming the layout: the aspect ratio (or texbake's metadata) tells it.
        r = run.invoke(cli, ["envmap", "convert", str(out), "--to", "latlong", "--size", "64", "-o", str(back)])
        assert r.exit_code == 0, r.output
        img, _ = read_image(back)
        d, _ = from_function("latlong", 64, smooth).directions(0)
        assert np.abs(img - smooth(d.reshape(-1, 3)).reshape(d.shape)).max() < 0.01, layout
    r = run.invoke(
        cli, ["envmap", "convert", str(sky), "--to", "cube", "--size", "8", "-o", str(tmp_path / "f_{face}.png")]
    )
    assert r.exit_code == 0 and all((tmp_path / f"f_{f}.png").is_file() for f in ("px", "nx", "py", "ny", "pz", "nz"))


def test_cli_filters_write_irradiance_sh9_and_a_mipmapped_ggx_chain(tmp_path):
    import OpenImageIO as oiio

    sky = _sky(tmp_path)
    out = tmp_path / "env.exr"
    r = CliRunner().invoke(
        cli,
        [
            "envmap",
            "convert",
            str(sky),
            "--to",
            "cube",
            "--size",
            "16",
            "--layout",
            "strip",
            "--filter",
            "irradiance",
            "--filter",
            "sh9",
            "--filter",
            "ggx",
            "--samples",
            "32",
            "-o",
            str(out),
            "--json",
        ],
    )
    assert r.exit_code == 0, r.output
    report = json.loads(r.output)
    assert sorted(report["files"]) == sorted(
        str(tmp_path / n) for n in ("env.exr", "env_irradiance.exr", "env_sh9.json", "env_ggx.exr")
    )
    sh = json.loads((tmp_path / "env_sh9.json").read_text())
    np.testing.assert_allclose(sh["radiance"], F.sh9(from_function("latlong", 64, smooth)), rtol=1e-5, atol=1e-7)
    inp = oiio.ImageInput.open(str(tmp_path / "env_ggx.exr"))
    sizes = []
    while inp.seek_subimage(0, len(sizes)):
        sizes.append((inp.spec().width, inp.spec().height))
    inp.close()
    assert sizes == [(96, 16), (48, 8), (24, 4), (12, 2), (6, 1), (3, 1), (1, 1)]


def test_cli_prefilter_per_level_files_and_lut(tmp_path):
    sky = _sky(tmp_path)
    r = CliRunner().invoke(
        cli,
        [
            "envmap",
            "prefilter",
            str(sky),
            "--size",
            "8",
            "--samples",
            "16",
            "-o",
            str(tmp_path / "ggx_{level}_{face}.exr"),
        ],
    )
    assert r.exit_code == 0, r.output
    assert read_image(tmp_path / "ggx_3_pz.exr")[0].shape == (1, 1, 3)
    r = CliRunner().invoke(
        cli, ["envmap", "brdf-lut", "--size", "8", "--samples", "64", "-o", str(tmp_path / "lut.exr")]
    )
    assert r.exit_code == 0 and read_image(tmp_path / "lut.exr")[0].shape == (8, 8, 3)


def test_first_commands_work_with_their_defaults(tmp_path):
    """`envmap convert sky.exr -o c.exr` and `envmap irradiance sky.exr -o irr.exr` need no layout option: one
    file without {face} is a horizontal cross. Under the glTF target a constant sky of radiance L gives a
    Lambertian map of L (E / pi, as glTF-Sample-Viewer reads it), and the JSON names its units."""
    write_image(tmp_path / "sky.exr", np.full((16, 32, 3), 2.0, np.float32), pixel_type="float")
    runner = CliRunner()
    r = runner.invoke(
        cli, ["envmap", "convert", str(tmp_path / "sky.exr"), "--size", "8", "-o", str(tmp_path / "c.exr")]
    )
    assert r.exit_code == 0, r.output
    assert read_image(tmp_path / "c.exr")[0].shape == (24, 32, 3)  # hcross: 4 x 3 faces of 8
    r = runner.invoke(
        cli, ["envmap", "irradiance", str(tmp_path / "sky.exr"), "--size", "4", "-o", str(tmp_path / "i.exr")]
    )
    assert r.exit_code == 0, r.output
    np.testing.assert_allclose(read_image(tmp_path / "i.exr")[0][4:8], 2.0, rtol=2e-3)  # the cross's middle row
    r = runner.invoke(
        cli,
        [
            "envmap",
            "irradiance",
            str(tmp_path / "sky.exr"),
            "--target",
            "gltf",
            "--json",
            "-o",
            str(tmp_path / "sh.json"),
        ],
    )
    doc = json.loads((tmp_path / "sh.json").read_text())
    assert r.exit_code == 0 and doc["irradiance_units"] == "E/pi" and set(doc) >= {"basis", "frame", "radiance"}
    # Band 0: E/pi = Y00 * (pi L00) / pi, and Y00 L00 = L for a constant sky.
    assert doc["irradiance"][0][0] * 0.2820948 == pytest.approx(2.0, rel=1e-3)


def test_ggx_chain_roughness_follows_the_target():
    """Filament reads roughness r at lod (L - 1) r (2 - r), Unity at (L - 1) r (1.7 - 0.7 r): each level's
    roughness, put through the engine's own formula, lands on that level."""
    for mapping, lod in (
        ("filament", lambda r: r * (2 - r)),
        ("unity", lambda r: r * (1.7 - 0.7 * r)),
        ("linear", lambda r: r),
    ):
        for level in range(8):
            assert lod(F.roughness_of(level, 8, mapping)) * 7 == pytest.approx(level, abs=1e-9), (mapping, level)


@pytest.mark.parametrize(
    "args, code, words",
    [
        (["convert", "{sq}", "--to", "cube", "--layout", "hcross", "-o", "{o}"], 2, ["square", "name its projection"]),
        (["convert", "{missing}", "-o", "{o}"], 2, ["missing.exr", "no such"]),
        (["convert", "{sky}", "--to", "cube", "--layout", "faces", "-o", "{o}"], 2, ["{face}"]),
        (["convert", "{sky}", "--to", "latlong", "-o", "{sky}"], 2, ["overwrite an input"]),
        (["convert", "{sky}", "--to", "latlong", "--layout", "hcross", "-o", "{o}"], 2, ["--layout"]),
        (["prefilter", "{sky}", "-o", "{png}"], 2, ["MIP"]),
        (["prefilter", "{sky}", "--size", "100", "-o", "{o}"], 2, ["power-of-two"]),
    ],
)
def test_cli_refuses_bad_input_in_one_line(tmp_path, args, code, words):
    sky = _sky(tmp_path)
    write_image(tmp_path / "sq.exr", np.ones((8, 8, 3), np.float32), pixel_type="float")
    names = {
        "sky": str(sky),
        "sq": str(tmp_path / "sq.exr"),
        "missing": str(tmp_path / "missing.exr"),
        "o": str(tmp_path / "out.exr"),
        "png": str(tmp_path / "out.png"),
    }
    before = sky.read_bytes()
    r = CliRunner().invoke(
        cli, ["envmap", *[a.format(**names) if a.startswith("{") and a != "{face}" else a for a in args]]
    )
    assert r.exit_code == code, r.output
    line = r.output.strip()
    assert "\n" not in line and "Traceback" not in line
    for w in words:
        assert w in line, line
    assert sky.read_bytes() == before and not (tmp_path / "out.exr").exists()


# Job steps ----------------------------------------------------------------------------------


def test_probe_of_a_sky_over_a_white_ground_is_analytic(tmp_path, write_config):
    """Sky radiance 1 above a large ground of albedo 0.6: the probe sees 1 above and exactly 0.6 below
    (the ground's irradiance is pi, its radiance 0.6 / pi * pi), noise-free since every bounce misses."""
    config = write_config(
        """
        version: 1
        meshes: [{primitive: plane, albedo: [0.6, 0.6, 0.6], transform: {rotate: [-90, 0, 0], scale: [1000, 1000, 1000]}}]
        lights: [{type: sky, color: [1, 1, 1]}]
        bake:
          probes:
            - {at: [0, 1, 0], projection: cube, size: 8, samples: 4, bounces: 2, output: 'probe_{face}.exr', filters: [sh9]}
        """
    )
    result = CliRunner().invoke(cli, ["bake", str(config), "--json"])
    assert result.exit_code == 0, result.output
    top, _ = read_image(tmp_path / "probe_py.exr")
    bottom, _ = read_image(tmp_path / "probe_ny.exr")
    np.testing.assert_allclose(top, 1.0, atol=1e-3)
    np.testing.assert_allclose(bottom, 0.6, atol=1e-3)
    summary = json.loads(result.output)
    assert summary["environments"][0]["step"] == "bake.probes[0]"
    assert (tmp_path / "probe_sh9.json").is_file()


def test_envmap_step_and_validate(tmp_path, write_config):
    _sky(tmp_path)
    config = write_config(
        """
        version: 1
        meshes: [{primitive: sphere}]
        bake:
          envmaps:
            - {input: sky.exr, projection: octahedral, size: 32, output: out/oct.exr, filters: [irradiance]}
        """
    )
    assert CliRunner().invoke(cli, ["validate", str(config)]).exit_code == 0
    result = CliRunner().invoke(cli, ["bake", str(config), "-q"])
    assert result.exit_code == 0, result.output
    oct_, _ = read_image(tmp_path / "out" / "oct.exr")
    assert oct_.shape == (32, 32, 3)
    assert (tmp_path / "out" / "oct_irradiance.exr").is_file()
    # A square input without its projection: validate says so, naming the key, before any work.
    write_image(tmp_path / "sq.exr", np.ones((8, 8, 3), np.float32), pixel_type="float")
    bad = write_config(config.read_text().replace("input: sky.exr", "input: sq.exr"), "bad.yaml")
    result = CliRunner().invoke(cli, ["validate", str(bad)])
    assert result.exit_code == 2 and "bake.envmaps[0].input" in result.output and "square" in result.output


def test_sky_light_reads_any_projection(tmp_path):
    """The same sky as a lat-long and as a cross: the light sees the same radiance and samples it alike."""
    from texbake.raytrace.kinds.sky import Sky, SkyLight
    from texbake.raytrace.lights import light_record

    env = from_function("latlong", 64, lambda d: 0.5 + 4.0 * np.maximum(d[:, 1:2], 0) ** 8 * np.ones(3))
    write_image(tmp_path / "ll.exr", env.faces[0], pixel_type="float")
    write_image(tmp_path / "cross.exr", pack_cube(env.convert("cube", 32).faces, "hcross"), pixel_type="float")
    a = Sky(light_record(SkyLight(type="sky", image="ll.exr")), tmp_path)
    b = Sky(light_record(SkyLight(type="sky", image="cross.exr", projection="cube", layout="hcross")), tmp_path)
    np.testing.assert_allclose(a.radiance(DIRS), b.radiance(DIRS), rtol=0.015, atol=0.01)
    n = np.tile([[0.0, 1.0, 0.0]], (20000, 1))
    u = RNG.random((20000, 2))
    ea = a.sample(n, n, u).irradiance.mean(0)
    eb = b.sample(n, n, u).irradiance.mean(0)
    np.testing.assert_allclose(ea, eb, rtol=0.03)


def test_environment_node_reads_by_normal_and_by_reflection(tmp_path):
    from texbake.config.textures import Environment
    from texbake.textures.graph import Samples, evaluate
    from texbake.textures.nodes import record

    _sky(tmp_path, h=128)
    n = DIRS[:200]
    by_normal = evaluate(record(Environment(type="environment", path="sky.exr")), Samples(normal=n, base_dir=tmp_path))
    np.testing.assert_allclose(by_normal, smooth(n), atol=0.01)
    node = Environment(type="environment", path="sky.exr", direction="reflect", view=(0.0, 0.0, -1.0), strength=2.0)
    facing = np.tile([[0.0, 0.0, 1.0]], (3, 1))  # a surface facing the camera reflects the camera's direction back
    got = evaluate(record(node), Samples(normal=facing, base_dir=tmp_path))
    np.testing.assert_allclose(got, 2.0 * smooth(np.array([[0.0, 0.0, 1.0]] * 3)), atol=0.02)


def test_kernels_pad_latlong_across_the_poles():
    """The row above row 0 is row 0 half a turn away: a lookup at the pole sees one value from every side."""
    env = from_function("latlong", 32, smooth)
    pole = np.array([[0.0, 1.0, 0.0]])
    tilted = np.array([[1e-4, 1.0, 0.0], [-1e-4, 1.0, 0.0], [0.0, 1.0, 1e-4]])
    tilted /= np.linalg.norm(tilted, axis=1, keepdims=True)
    values = env.lookup(np.concatenate([pole, tilted]))
    assert np.abs(values - values[0]).max() < 0.02
    assert K.LATLONG == PROJECTIONS["latlong"].kernel


@pytest.mark.parametrize(
    "step, code, words",
    [
        ("{input: sky.exr, size: 0, layout: hcross, output: c.exr}", 2, ["bake.envmaps[0].size"]),
        ("{input: sky.exr, output: c.exr, layout: faces}", 2, ["{face}"]),
        ("{input: sky.exr, projection: latlong, output: sky.exr}", 2, ["overwrite an input"]),
        ("{input: sky.exr, projection: latlong, layout: strip, output: l.exr}", 2, ["lays out cube faces"]),
        ("{input: broken.exr, projection: latlong, output: l.exr}", 2, ["broken.exr"]),
        ("{input: {path: sky.exr, projection: cube}, projection: latlong, output: l.exr}", 2, ["cube", "sky.exr"]),
        ("{input: sky.exr, size: 48, layout: strip, output: c.exr, filters: [ggx]}", 2, ["power-of-two"]),
        ("{input: sky.exr, layout: strip, output: c.jpg}", 2, ["unsupported format"]),
    ],
)
def test_bad_envmap_steps_are_refused_before_work(tmp_path, write_config, step, code, words):
    sky = _sky(tmp_path)
    (tmp_path / "broken.exr").write_bytes(sky.read_bytes()[:200])
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    config = write_config(f"version: 1\nmeshes: [{{primitive: sphere}}]\nbake:\n  envmaps: [{step}]\n")
    for command in ("validate", "bake"):
        r = CliRunner().invoke(cli, [command, str(config)])
        assert r.exit_code == code, (command, r.output)
        line = r.output.strip()
        assert "\n" not in line and "Traceback" not in line and "internal error" not in line, line
        for w in words:
            assert w in line, line
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.name != "job.yaml"} == before


def test_two_probes_on_one_file_are_refused(tmp_path, write_config):
    config = write_config(
        """
        version: 1
        meshes: [{primitive: sphere}]
        bake:
          probes:
            - {at: [0, 2, 0], size: 4, layout: strip, output: p.exr}
            - {at: [0, 3, 0], size: 4, layout: strip, output: p.exr}
        """
    )
    r = CliRunner().invoke(cli, ["validate", str(config)])
    assert r.exit_code == 2 and "bake.probes[1].output" in r.output and "the same file" in r.output


def _ktx2_cube_levels(path) -> list[np.ndarray]:
    """Every level (6, h, w, 4) of an RGBA16F KTX2 cube, read from its level index (KTX 2.0 spec 3.9)."""
    import struct

    data = path.read_bytes()
    vk, _, w, h, _, _, faces, levels = struct.unpack_from("<8I", data, 12)
    assert (vk, faces) == (97, 6)  # VK_FORMAT_R16G16B16A16_SFLOAT, a cube
    out = []
    for i in range(levels):
        offset, length, _ = struct.unpack_from("<3Q", data, 80 + 24 * i)
        side = max(w >> i, 1)
        out.append(np.frombuffer(data[offset : offset + length], np.float16).reshape(6, side, side, 4))
    return out


@pytest.mark.external
def test_ktx2_cubes_follow_the_opengl_face_table(tmp_path):
    """A GGX chain and a Lambertian cube as KTX2 cubes (what glTF-Sample-Viewer loads): six faces +X..-Z,
    the chain as mips; faces oriented by OpenGL's cube-map table (4.6 spec, table 8.19): on +X, row 0
    looks up (+Y), column 0 toward +Z; on +Y, row 0 toward -Z. KTX-Software validates them where it is."""
    from conftest import ktx_validate

    env = from_function("latlong", 32, lambda d: np.maximum(d, 0.0) + 0.01)
    write_image(tmp_path / "sky.exr", env.faces[0], pixel_type="float")
    runner = CliRunner()
    sky = str(tmp_path / "sky.exr")
    r = runner.invoke(
        cli, ["envmap", "prefilter", sky, "--size", "16", "--samples", "16", "-o", str(tmp_path / "g.ktx2")]
    )
    assert r.exit_code == 0, r.output
    r = runner.invoke(
        cli, ["envmap", "convert", sky, "--size", "16", "-o", str(tmp_path / "c.ktx2"), "--filter", "irradiance"]
    )
    assert r.exit_code == 0, r.output
    chain = _ktx2_cube_levels(tmp_path / "g.ktx2")
    assert [lv.shape[1] for lv in chain] == [16, 8, 4, 2, 1]
    cube = _ktx2_cube_levels(tmp_path / "c.ktx2")[0].astype(np.float32)
    px, py = cube[0], cube[2]
    assert px[0, :, 1].mean() > px[-1, :, 1].mean() + 0.3  # +X: top row toward +Y
    assert px[:, 0, 2].mean() > px[:, -1, 2].mean() + 0.3  # +X: first column toward +Z
    assert py[-1, :, 2].mean() > py[0, :, 2].mean() + 0.3  # +Y: bottom row toward +Z (top toward -Z)
    assert px[8, 8, 0] > 0.9 and py[8, 8, 1] > 0.9  # face centres look along their axes
    assert (tmp_path / "c_irradiance.ktx2").is_file()
    for name in ("g.ktx2", "c.ktx2", "c_irradiance.ktx2"):
        assert ktx_validate(tmp_path / name) is None
    r = runner.invoke(cli, ["envmap", "convert", sky, "--convention", "directx", "-o", str(tmp_path / "d.ktx2")])
    assert r.exit_code == 2 and "OpenGL" in r.output


def test_the_target_sets_the_latlong_orientation_of_files_and_of_lights(tmp_path, write_config):
    """Godot reads lat-longs as OIIO does (+Z at the center): `--target godot` writes that orientation,
    and a godot job reads its HDRI so, unless a key says otherwise."""
    from texbake.config.loader import load_job

    sky = _sky(tmp_path)
    run = CliRunner()
    for name, args in (("godot", ["--target", "godot"]), ("oiio", ["--latlong", "oiio"]), ("gltf", [])):
        r = run.invoke(
            cli,
            [
                "envmap",
                "convert",
                str(sky),
                "--to",
                "latlong",
                "--size",
                "32",
                "-o",
                str(tmp_path / f"{name}.exr"),
                *args,
            ],
        )
        assert r.exit_code == 0, r.output
    godot, oiio, gltf = (read_image(tmp_path / f"{n}.exr")[0] for n in ("godot", "oiio", "gltf"))
    assert np.array_equal(godot, oiio) and np.abs(godot - gltf).max() > 0.05
    # A quarter turn: OIIO's column of +Z (the center) is glTF's column at u = 0.75.
    np.testing.assert_allclose(oiio[:, 32], gltf[:, 48], atol=0.02)
    config = write_config(
        """
        version: 1
        target: godot
        meshes: [{primitive: plane}]
        lights: [{type: sky, image: sky.exr}, {type: sky, image: sky.exr, latlong: khronos}]
        bake: {resolution: 8, maps: [{type: lightmap, samples: 1, output: l.exr}]}
        """
    )
    lights = load_job(config).spec.lights
    assert [light.latlong for light in lights] == ["oiio", "khronos"]

"""Noise: Ken Perlin's reference values, statistics, spectra and band-limiting."""

from __future__ import annotations

import math

import numpy as np
import pytest

from texbake.textures import evaluate_texture
from texbake.textures.noise import PERLIN_PERMUTATION, band_weight, fractal, perlin2, perlin3, permutation

# Ken Perlin's "Improved Noise" reference implementation (2002), transcribed line by line.
P = list(PERLIN_PERMUTATION) * 2


def _fade(t):
    return t * t * t * (t * (t * 6 - 15) + 10)


def _lerp(t, a, b):
    return a + t * (b - a)


def _grad(hash_, x, y, z):
    h = hash_ & 15
    u = x if h < 8 else y
    v = y if h < 4 else (x if h == 12 or h == 14 else z)
    return (u if (h & 1) == 0 else -u) + (v if (h & 2) == 0 else -v)


def reference_noise(x, y, z):
    X, Y, Z = int(math.floor(x)) & 255, int(math.floor(y)) & 255, int(math.floor(z)) & 255
    x -= math.floor(x)
    y -= math.floor(y)
    z -= math.floor(z)
    u, v, w = _fade(x), _fade(y), _fade(z)
    A = P[X] + Y
    AA = P[A] + Z
    AB = P[A + 1] + Z
    B = P[X + 1] + Y
    BA = P[B] + Z
    BB = P[B + 1] + Z
    return _lerp(
        w,
        _lerp(
            v,
            _lerp(u, _grad(P[AA], x, y, z), _grad(P[BA], x - 1, y, z)),
            _lerp(u, _grad(P[AB], x, y - 1, z), _grad(P[BB], x - 1, y - 1, z)),
        ),
        _lerp(
            v,
            _lerp(u, _grad(P[AA + 1], x, y, z - 1), _grad(P[BA + 1], x - 1, y, z - 1)),
            _lerp(u, _grad(P[AB + 1], x, y - 1, z - 1), _grad(P[BB + 1], x - 1, y - 1, z - 1)),
        ),
    )


@pytest.fixture(scope="module")
def points():
    return np.random.default_rng(0).uniform(-300, 300, size=(500, 3))


def test_published_value():
    assert reference_noise(3.14, 42, 7) == 0.13691995878400012
    assert perlin3(3.14, 42.0, 7.0, permutation(0)) == pytest.approx(0.13691995878400012, abs=1e-15)


def test_evaluate_texture_equals_the_reference(points):
    got = evaluate_texture({"type": "perlin", "coords": "position"}, position=points)[:, 0]
    expect = np.array([reference_noise(*p) for p in points])
    np.testing.assert_allclose(got, expect, rtol=0, atol=1e-9)
    assert got.dtype == np.float64


def test_2d_noise_is_the_z0_plane(points):
    p = permutation(0)
    for x, y, _ in points[:50]:
        assert perlin2(x, y, p) == pytest.approx(reference_noise(x, y, 0.0), abs=1e-12)


def test_seed_permutes_and_is_deterministic(points):
    a = fractal(points, seed=0)
    b = fractal(points, seed=1)
    assert not np.allclose(a, b)
    np.testing.assert_array_equal(b, fractal(points, seed=1))
    assert sorted(permutation(7)[:256]) == list(range(256))


@pytest.mark.parametrize("basis, lo, hi", [("perlin", -1.0, 1.0), ("value", -1.0, 1.0), ("simplex", -1.0, 1.0)])
def test_noise_statistics(basis, lo, hi):
    pts = np.random.default_rng(1).uniform(-100, 100, size=(200_000, 3))
    v = fractal(pts, basis=basis)
    assert lo <= v.min() and v.max() <= hi
    assert abs(v.mean()) < 0.01
    assert 0.15 < v.std() < 0.5
    assert v.max() - v.min() > 1.4  # uses most of its range
    # Zero at every lattice point (gradient noises only).
    if basis == "perlin":
        assert np.abs(fractal(np.round(pts))).max() < 1e-12


def test_turbulence_and_fbm_are_their_sums(points):
    p = permutation(0)
    expect_fbm = sum(0.5**i * np.array([perlin3(*(q * 2.0**i), p) for q in points]) for i in range(4))
    expect_turb = sum(0.5**i * np.abs([perlin3(*(q * 2.0**i), p) for q in points]) for i in range(4))
    np.testing.assert_allclose(fractal(points, octaves=4), expect_fbm, atol=1e-12)
    np.testing.assert_allclose(fractal(points, octaves=4, absolute=True), expect_turb, atol=1e-12)
    node = {"type": "turbulence", "coords": "position", "octaves": 4, "bandlimit": False}
    np.testing.assert_allclose(evaluate_texture(node, position=points)[:, 0], expect_turb, atol=1e-9)


def test_lacunarity_and_persistence(points):
    expect = sum(3.0**-i * fractal(points * 3.0**i) for i in range(3))
    got = evaluate_texture(
        {"type": "fbm", "coords": "position", "octaves": 3, "lacunarity": 3, "persistence": 3, "bandlimit": False},
        position=points,
    )[:, 0]
    np.testing.assert_allclose(got, expect, atol=1e-9)


def render_fbm(size, octaves, footprint=True):
    u = (np.arange(size) + 0.5) / size
    uv = np.stack(np.meshgrid(u, u), -1).reshape(-1, 2) * 8  # 8 noise cells across
    fp = np.full(len(uv), 8.0 / size) if footprint else None
    return fractal(uv, fp, octaves=octaves).reshape(size, size)


def band_energy(img):
    """Spectral energy per octave band [2^k, 2^(k+1)) cycles across the image."""
    spec = np.abs(np.fft.fft2(img - img.mean())) ** 2
    f = np.fft.fftfreq(img.shape[0]) * img.shape[0]
    radius = np.hypot(*np.meshgrid(f, f))
    return np.array(
        [spec[(radius >= 2**k) & (radius < 2 ** (k + 1))].sum() for k in range(int(np.log2(img.shape[0] // 2)))]
    )


def test_spectrum_falls_off_per_octave():
    # Octave i of fBm has frequency 2^i and amplitude 2^-i: its energy is a quarter of the one before.
    energy = band_energy(render_fbm(512, 6, footprint=False))
    # Octave i sits at 8 * 2^i cycles across the image: band 3 + i.
    ratios = energy[3:7] / energy[4:8]
    assert np.all((ratios > 2.0) & (ratios < 8.0)), ratios


def test_band_limit_drops_octaves_above_nyquist():
    # 256 texels over 8 noise cells: octave i has 8 * 2^i / 256 cycles per texel. Octaves 0..3
    # are below 0.25 (full weight), octave 4 is at 0.5 (Nyquist: dropped), so 4 and 12 octaves agree.
    np.testing.assert_array_equal(render_fbm(256, 12), render_fbm(256, 4))
    assert not np.array_equal(render_fbm(256, 12, footprint=False), render_fbm(256, 4, footprint=False))


def test_band_weight_is_smooth_and_bounded():
    t = np.linspace(0, 1, 101)
    w = np.array([band_weight(x) for x in t])
    assert w[t <= 0.25].min() == 1 and w[t >= 0.5].max() == 0
    assert np.all(np.diff(w) <= 0)


def test_time_animates_noise():
    uv = np.random.default_rng(3).random((100, 2))
    a = evaluate_texture({"type": "perlin", "transform": {"scale": 8}}, uv=uv)
    b = evaluate_texture({"type": "perlin", "transform": {"scale": 8}, "time": 0.3}, uv=uv)
    assert not np.allclose(a, b)
    # Time moves the third axis of 2D coordinates, from the slice z = NOISE_SLICE off the lattice plane.
    from texbake.textures.graph import NOISE_SLICE

    p = permutation(0)
    np.testing.assert_allclose(b[:, 0], [perlin3(u * 8, v * 8, NOISE_SLICE + 0.3, p) for u, v in uv], atol=1e-12)


def test_2d_points_on_a_slice_are_the_3d_noise_there_exactly():
    """fractal(p, z=c) evaluates the 3D noise at (x, y, c) without making the (N, 3) array: bit-identical."""
    from texbake.textures.noise import fractal

    p = np.random.default_rng(4).uniform(-8, 8, (5000, 2))
    for kw in ({"octaves": 5}, {"octaves": 3, "absolute": True, "basis": "value"}, {"period": (4, 4), "octaves": 2}):
        sliced = fractal(p, np.full(1, 1e-3), z=7.25, **kw)
        whole = fractal(np.column_stack([p, np.full(len(p), 7.25)]), np.full(1, 1e-3), **kw)
        np.testing.assert_array_equal(sliced, whole)
        assert not np.array_equal(sliced, fractal(p, np.full(1, 1e-3), **kw))  # not the 2D noise

"""Procedural patterns measured from renders: counts, widths, periods and spectra that a broken formula
would change (the exact pixels may change as the patterns get better; these properties must not)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from texbake.textures import parse_node
from texbake.textures.render import render

SIZE = 512


def picture(spec: dict, size: int = SIZE) -> np.ndarray:
    """(size, size) first channel of a node rendered over the unit square (row 0 at the top: v = 1)."""
    return render(parse_node(spec), size, size)[..., 0]


def spectrum_peak(signal: np.ndarray) -> int:
    """The strongest frequency (cycles across the signal), DC excluded."""
    magnitude = np.abs(np.fft.rfft(signal - signal.mean()))
    return int(np.argmax(magnitude[1:]) + 1)


def runs(line: np.ndarray) -> list[int]:
    """Lengths of the runs of True in a 1D bool array (inner ones: not touching the ends)."""
    edges = np.flatnonzero(np.diff(np.r_[False, line, False].astype(np.int8)))
    starts, stops = edges[::2], edges[1::2]
    return [int(b - a) for a, b in zip(starts, stops) if a > 0 and b < len(line)]


def test_bricks_count_and_mortar_width():
    spec = {"type": "bricks", "scale": [4, 8], "mortar": 0.1, "shift": 0.5, "brick_color": 1.0, "mortar_color": 0.0}
    brick = picture(spec) > 0.5
    _, count = ndimage.label(brick)
    # 8 rows: even rows hold 4 bricks, odd rows (shifted half a brick) 3 whole ones and 2 halves.
    assert count == 4 * 4 + 4 * 5
    # Mortar is 0.1 of a brick's height (64 texels) on both axes: 6.4 texels.
    across_rows = runs(~brick[:, SIZE // 2 + 20])
    within_row = runs(~brick[SIZE // 16, :])
    assert across_rows and within_row
    assert all(abs(w - 6.4) <= 1 for w in across_rows + within_row), (across_rows, within_row)


def test_tiles_count():
    tile = picture({"type": "tiles", "scale": [5, 3], "mortar": 0.1, "tile_color": 1.0, "mortar_color": 0.0}) > 0.5
    assert ndimage.label(tile)[1] == 15


def test_marble_period_follows_frequency():
    for frequency in (3, 5):
        p = picture({"type": "marble", "frequency": frequency, "colors": [[0, [0, 0, 0]], [1, [1, 1, 1]]]})
        assert spectrum_peak(p.mean(axis=0)) == frequency  # veins across u, `frequency` per unit


def test_wood_ring_spacing():
    center = [0.5, -0.5]
    spec = {
        "type": "wood",
        "rings": 12,
        "center": center,
        "light": [1, 1, 1],
        "dark": [0, 0, 0],
        "turbulence": {"amplitude": 0.0},
    }
    column = picture(spec)[::-1, SIZE // 2]  # bottom to top: radius = v + 0.5 along u = 0.5
    # A ring ends where dark snaps back to light: radius n / rings.
    jumps = np.flatnonzero(np.diff(column) < -0.5)
    spacing = np.diff(jumps)
    np.testing.assert_allclose(spacing, SIZE / 12, atol=1.5)
    radius = (jumps + 1) / SIZE + 0.5  # texel centers sit half a texel above each jump
    np.testing.assert_allclose(radius * 12 % 1, 0, atol=1.5 * 12 / SIZE)


@pytest.mark.parametrize("node", ["granite", "clouds"])
def test_noise_patterns_scale_with_frequency(node):
    """Doubling `frequency` doubles the pattern's spectral centroid (within 25%)."""

    def centroid(frequency: float) -> float:
        p = picture({"type": node, "frequency": frequency}, 256)
        power = np.abs(np.fft.rfft2(p - p.mean())) ** 2
        fy = np.abs(np.fft.fftfreq(256))[:, None] * 256
        fx = np.fft.rfftfreq(256)[None, :] * 256
        return float((np.hypot(fx, fy) * power).sum() / power.sum())

    low, high = {"granite": (10.0, 20.0), "clouds": (2.0, 4.0)}[node]
    assert 1.5 < centroid(high) / centroid(low) < 2.5


def test_clouds_cover_the_share_asked_for():
    def cloudy(coverage: float) -> float:
        p = picture({"type": "clouds", "coverage": coverage, "sky": [0, 0, 0], "cloud": [1, 1, 1]}, 256)
        return float((p > 0.5).mean())

    shares = [cloudy(c) for c in (0.2, 0.5, 0.8)]
    assert shares[0] < shares[1] < shares[2], shares
    assert 0.25 < shares[1] < 0.75, shares


def test_bark_furrows_run_along_v():
    p = picture({"type": "bark", "frequency": 10, "light": [1, 1, 1], "dark": [0, 0, 0]})
    along_u = np.abs(np.diff(p, axis=1)).mean()
    along_v = np.abs(np.diff(p, axis=0)).mean()
    assert along_u > 3 * along_v, (along_u, along_v)
    # About `frequency` furrows across u: dark runs along each row (they wander, so the column mean is
    # not periodic).
    runs = (np.diff((p < 0.35).astype(int), axis=1) == 1).sum(axis=1)
    assert abs(np.median(runs) - 10) <= 2

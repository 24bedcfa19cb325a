"""What procedural pictures look like: box-filtered edges, tileable textures, per-element variation, the 2D
noise slice off Perlin's lattice plane; checked against analytic coverage and periodicity."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from texbake.cli.main import cli
from texbake.textures import evaluate_texture
from texbake.textures.procedural import filtered_pulse
from texbake.textures.render import render

WHITE, BLACK = (1.0, 1.0, 1.0), (0.0, 0.0, 0.0)


def _render(spec: dict, size: int, **kw) -> np.ndarray:
    from texbake.textures import parse_node

    return render(parse_node(spec), size, size, **kw)


def test_filtered_pulse_is_the_covered_share():
    # Pulse 1 on [0, 0.5) of each period; a box [0.35, 0.55] covers 0.15 of its 0.2 with the pulse.
    got = filtered_pulse(np.array([0.45, 0.25, 0.75, 1.45]), 0.5, np.array([0.2, 0.2, 0.2, 0.2]))
    np.testing.assert_allclose(got, [0.75, 1.0, 0.0, 0.75], atol=1e-12)
    # A box of whole periods covers the duty cycle, wherever it sits.
    np.testing.assert_allclose(filtered_pulse(np.linspace(0, 3, 7), 0.1, np.full(7, 2.0)), 0.1, atol=1e-12)
    # No footprint: a point sample.
    assert filtered_pulse(np.array([0.05, 0.2]), 0.1, None).tolist() == [1.0, 0.0]


def test_thin_mortar_keeps_its_area_at_160_texels():
    # Mortar 0.02 of a tile, 8 tiles over 160 texels: lines 0.4 texel wide. Point sampling draws each
    # line fully or not at all; filtered, every line keeps its share of every texel it crosses.
    spec = {
        "type": "tiles",
        "scale": [8, 8],
        "mortar": 0.02,
        "tile_color": WHITE,
        "mortar_color": BLACK,
        "color_variation": 0,
    }
    image = _render(spec, 160)[..., 0]
    mortar = 1.0 - image
    analytic = 1.0 - (1.0 - 0.02) ** 2
    assert mortar.mean() == pytest.approx(analytic, rel=1e-6)
    # Each of the 8 vertical lines has the same ink: column sums over a row of tiles, line by line.
    columns = mortar[5:15].sum(axis=0)  # a band inside one row of tiles: only vertical lines cross it
    columns = np.roll(columns, 1)  # line 0 straddles u = 0: half of it is in the last column
    lines = [columns[20 * k : 20 * k + 2].sum() for k in range(8)]
    np.testing.assert_allclose(lines, 10 * 0.02 * 20, rtol=1e-6)


def test_a_filtered_checker_edge_is_half_gray():
    # 2 cells over 5 texels: texel 2 straddles the edge (u = 0.5) in its middle.
    image = _render({"type": "checker", "scale": [2, 1], "colors": [BLACK, WHITE]}, 5)[..., 0]
    np.testing.assert_allclose(image[0], [0, 0, 0.5, 1, 1], atol=1e-6)


def test_supersample_averages_sub_texels():
    spec = {"type": "circular_tiles", "scale": [3, 3], "radius": 0.4}
    one = _render(spec, 48)
    four = _render(spec, 48, supersample=4)
    assert np.abs(one - four).max() < 0.2 and np.abs(one - four).mean() < 0.01  # both filter the edges
    np.testing.assert_array_equal(four, _render(spec, 48, supersample=4))  # deterministic


@pytest.mark.parametrize(
    "spec",
    [
        {"type": "fbm", "transform": {"scale": 5.3}},
        {"type": "turbulence", "basis": "value", "transform": {"scale": [3, 7]}},
        {"type": "perlin", "transform": {"scale": 4}},
        {"type": "marble", "frequency": 2.6},
        {"type": "granite", "frequency": 13.7},
        {"type": "clouds"},
        {"type": "bark"},
        {"type": "bricks", "scale": [3.3, 7]},
        {"type": "checker", "scale": [5, 5]},
        {"type": "tiles", "scale": [2.5, 3.5]},
        {"type": "octagonal_tiles"},
        {"type": "mix", "a": {"type": "fbm", "transform": {"scale": 3}}, "b": {"type": "checker"}, "factor": 0.5},
    ],
    ids=lambda spec: spec["type"],
)
def test_tileable_textures_repeat_over_the_unit_square(spec):
    uv = np.random.default_rng(4).random((500, 2))
    tiled = {**spec, "tileable": True}
    a = evaluate_texture(tiled, uv=uv)
    for shift in ([1.0, 0.0], [0.0, 1.0], [-2.0, 3.0]):
        np.testing.assert_allclose(evaluate_texture(tiled, uv=uv + shift), a, atol=1e-9)


def test_tileable_edges_meet_and_untiled_ones_do_not():
    # Opposite edges of a render: the step across the seam (last column to first) is like any step.
    for tileable, seam_over_step in ((True, (0.5, 2.0)), (False, (3.0, np.inf))):
        image = _render({"type": "fbm", "transform": {"scale": 4}, "tileable": tileable}, 128)[..., 0]
        step = np.abs(np.diff(image, axis=1)).mean()
        seam = np.abs(image[:, 0] - image[:, -1]).mean()
        lo, hi = seam_over_step
        assert lo < seam / step < hi, (tileable, seam / step)


def test_tileable_needs_uv_and_no_rotation():
    from texbake.errors import TexbakeError

    uv = np.random.default_rng(0).random((10, 2))
    with pytest.raises(TexbakeError, match="cannot be rotated"):
        evaluate_texture({"type": "fbm", "tileable": True, "transform": {"rotate": 30}}, uv=uv)
    with pytest.raises(TexbakeError, match="wood rings are not periodic"):
        evaluate_texture({"type": "wood", "tileable": True}, uv=uv)


def test_bricks_vary_between_bricks_and_not_within_one():
    spec = {
        "type": "bricks",
        "scale": [4, 8],
        "mortar": 0.05,
        "brick_color": (0.5, 0.5, 0.5),
        "mortar_color": (0.9, 0.9, 0.9),
        "color_variation": 0.3,
        "seed": 3,
    }
    # Nine points inside each brick of rows 0 and 2 (unshifted): a brick is 1/4 wide and 1/8 high.
    within, means = [], []
    for row in (0, 2):
        for column in range(4):
            du, dv = np.meshgrid([-0.3, 0.0, 0.3], [-0.3, 0.0, 0.3])
            uv = np.stack([(column + 0.5 + du.ravel()) / 4, (row + 0.5 + dv.ravel()) / 8], axis=1)
            values = evaluate_texture(spec, uv=uv)[:, 0]
            within.append(values.std())
            means.append(values.mean())
    assert max(within) < 1e-12  # one brick, one color
    assert np.std(means) > 0.05 and min(means) >= 0.5 * 0.7 and max(means) <= 0.5 * 1.3
    # The mortar keeps its own color.
    assert evaluate_texture(spec, uv=np.array([[0.3, 0.0], [0.25, 0.06]]))[:, 0].tolist() == [0.9, 0.9]


def test_element_offset_moves_each_bricks_texture():
    spec = {
        "type": "bricks",
        "scale": [4, 8],
        "color_variation": 0,
        "element_offset": True,
        "brick_color": {"type": "fbm", "transform": {"scale": 8}},
    }
    plain = {**spec, "element_offset": False}
    uv = np.array([[0.1, 0.06], [0.35, 0.06]])  # the same spot of two neighbouring bricks, one brick apart
    a = evaluate_texture(spec, uv=uv)
    b = evaluate_texture(plain, uv=uv)
    assert not np.allclose(a, b)


def test_2d_noise_is_not_evaluated_on_the_lattice_plane():
    # On Perlin's lattice plane z = 0 the noise is zero at every lattice point (the streaks of a 2D
    # slice); on texbake's slice it is not.
    lattice = np.stack(np.meshgrid(np.arange(16), np.arange(16)), -1).reshape(-1, 2) / 16.0
    values = evaluate_texture({"type": "perlin", "transform": {"scale": 16}}, uv=lattice)
    assert values.std() > 0.1


def test_texture_render_supersample_option(tmp_path):
    spec = tmp_path / "t.yaml"
    spec.write_text("type: bricks\n")
    result = CliRunner().invoke(
        cli,
        ["texture", "render", str(spec), "-o", str(tmp_path / "b.png"), "--size", "64", "--supersample", "3", "--json"],
    )
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)[0]["width"] == 64
    bad = CliRunner().invoke(cli, ["texture", "render", str(spec), "-o", str(tmp_path / "c.png"), "--supersample", "0"])
    assert bad.exit_code == 2

"""Margins: continued across UV seams (`adjacent_faces`), extended, pull-push fill beyond them, `auto` widths."""

from __future__ import annotations

import numpy as np
from click.testing import CliRunner

from texbake.bake.padding import neighbours_of, pull_push
from texbake.cli.main import cli
from texbake.io.images import read_image

# A flat quad (z = 0) of two triangles whose UVs are two separate charts: the diagonal is a UV seam.
# Triangle A (0, 1, 2) keeps x, y / 2 in the left half; triangle B (0, 2, 3) sits in the right half,
# moved right by 0.5 (and rotated 180 degrees), so the texels beyond A's diagonal are B's surface.
SPLIT_QUAD = """\
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vt 0.05 0.05
vt 0.45 0.05
vt 0.45 0.45
vt 0.95 0.95
vt 0.55 0.55
vt 0.95 0.55
f 1/1 2/2 3/3
f 1/4 3/5 4/6
"""


def test_neighbours_across_each_edge():
    corners = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6]])
    n = neighbours_of(corners)
    # Face 0's edge opposite corner 1 is (2, 0): shared with face 1, whose edge opposite corner 2 is (0, 2).
    assert n[0].tolist() == [-1, 1, -1] and n[1].tolist() == [-1, -1, 0] and (n[2] == -1).all()


def _bake_quad(folder, bake: str) -> np.ndarray:
    """The split quad's object-space position map with bake settings `bake` (YAML flow keys)."""
    (folder / "quad.obj").write_text(SPLIT_QUAD)
    (folder / "job.yaml").write_text(
        "version: 1\nmeshes: [{path: quad.obj}]\nuv: {mode: existing}\n"
        f"bake: {{{bake}, mesh_output: null,\n"
        "       maps: [{type: position, space: object, output: p.exr, pixel_type: float}]}\n"
    )
    result = CliRunner().invoke(cli, ["bake", str(folder / "job.yaml"), "-q", "--no-cache"])
    assert result.exit_code == 0, result.output
    return read_image(folder / "p.exr")[0]


def test_adjacent_faces_continue_the_surface_across_the_seam(tmp_path):
    errors = {}
    for mode in ("extend", "adjacent_faces"):
        p = _bake_quad(tmp_path, f"resolution: 128, margin: 6, margin_mode: {mode}")
        # Margin texels just past A's diagonal edge (u - v = 0 in A's chart, v up to 0.45): the position
        # A's parametrization gives them, continued: x = (u - 0.05) / 0.4, y = (v - 0.05) / 0.4.
        h = w = 128
        ys, xs = np.mgrid[0:h, 0:w]
        u, v = (xs + 0.5) / w, 1 - (ys + 0.5) / h
        band = (v - u > 0.01) & (v - u < 0.04) & (u > 0.1) & (v < 0.42)
        expect_x = (u - 0.05) / 0.4
        expect_y = (v - 0.05) / 0.4
        errors[mode] = float(np.abs(p[band, 0] - expect_x[band]).mean() + np.abs(p[band, 1] - expect_y[band]).mean())
    # Continued, the margin holds the surface it stands for (bilinear reads: within a texel's worth);
    # extended, it repeats the edge's values.
    assert errors["adjacent_faces"] < 0.01 < errors["extend"], errors


def test_pull_push_fills_smoothly_and_keeps_valid_texels():
    rng = np.random.default_rng(2)
    image = rng.random((37, 53, 2)).astype(np.float32)
    valid = rng.random((37, 53)) < 0.1
    out = pull_push(image, valid)
    np.testing.assert_array_equal(out[valid], image[valid])
    lo, hi = image[valid].min(axis=0), image[valid].max(axis=0)
    assert (out >= lo - 1e-6).all() and (out <= hi + 1e-6).all()  # means of valid texels
    constant = pull_push(np.full((16, 16, 1), 0.25, np.float32) * valid[:16, :16, None] + 0.0, valid[:16, :16])
    if valid[:16, :16].any():
        np.testing.assert_allclose(constant, 0.25, atol=1e-6)


def test_auto_margin_and_mode():
    from texbake.bake.maps import MAP_KINDS
    from texbake.config.schema import BakeSpec
    from texbake.outputs.encode import DENOISE_WINDOW, margin_mode, margin_texels

    bake = BakeSpec.model_construct(margin="auto", margin_mips=5, margin_mode="auto")
    assert margin_texels(bake) == 16
    lightmap = type("Spec", (), {"denoise": True})()
    assert margin_texels(bake, MAP_KINDS["lightmap"], lightmap) == 16 + DENOISE_WINDOW
    assert margin_texels(BakeSpec.model_construct(margin=3)) == 3
    ao, tangent, obj = (type("S", (), {"space": s})() for s in (None, "tangent", "object"))
    assert margin_mode(bake, MAP_KINDS["ao"], ao, "output") == "adjacent_faces"
    assert margin_mode(bake, MAP_KINDS["normal"], tangent, "output") == "extend"  # frames differ across seams
    assert margin_mode(bake, MAP_KINDS["normal"], obj, "output") == "adjacent_faces"
    assert margin_mode(bake, MAP_KINDS["albedo"], ao, "output") == "extend"
    assert (
        margin_mode(BakeSpec.model_construct(margin_mode="adjacent_faces"), MAP_KINDS["albedo"], ao, "output")
        == "adjacent_faces"
    )


def test_pull_push_fill_reaches_every_texel(tmp_path):
    p = _bake_quad(tmp_path, "resolution: 64, margin: 2, fill: pull_push")
    # The far corner of the square (no chart near) holds values inside the charts' range, not background.
    assert 0.0 <= p[0, 0, 0] <= 1.0 and 0.0 < p[0, 0, 1] <= 1.0 and p[0, 0, 1] > 0.2

"""The UV rasterizer: exact coverage on hand-built layouts, against a plain reference."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from texbake.bake.rasterize import rasterize
from texbake.io.meshes import Mesh
from texbake.texel_cover import rasterize_texels
from texbake.uv.layout import UVLayout


def layout_mesh(uv, faces) -> tuple[Mesh, UVLayout]:
    """A flat mesh whose positions are its UVs (z = 0)."""
    uv = np.asarray(uv, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    positions = np.column_stack([uv, np.zeros(len(uv))])
    normals = np.tile([0.0, 0.0, 1.0], (len(uv), 1))
    mesh = Mesh("flat", positions, faces, normals, uv)
    return mesh, UVLayout(uv, faces, np.arange(len(uv)), "existing")


def reference_cover(uv, faces, width, height):
    """Per-texel list of covering faces, by exact rational arithmetic and the same tie rule."""
    cover = {}
    for f, tri in enumerate(faces):
        pts = [(Fraction(uv[k][0]) * width, (1 - Fraction(uv[k][1])) * height) for k in tri]

        def cross(a, b, p):
            return (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])

        area = cross(pts[0], pts[1], pts[2])
        if area == 0:
            continue
        s = 1 if area > 0 else -1
        for j in range(height):
            for i in range(width):
                p = (Fraction(2 * i + 1, 2), Fraction(2 * j + 1, 2))
                inside = True
                for a, b in ((pts[1], pts[2]), (pts[2], pts[0]), (pts[0], pts[1])):
                    o = s * cross(a, b, p)
                    # Nudge by (-delta, +eps): on the edge, inside iff cross(b - a, (-delta, 1)) agrees.
                    tie = (1 if b[0] > a[0] else -1) if b[0] != a[0] else (1 if b[1] > a[1] else -1)
                    if not (o > 0 or (o == 0 and s * tie > 0)):
                        inside = False
                        break
                if inside:
                    cover.setdefault((i, j), []).append(f)
    return cover


def covered_pairs(uv, faces, width, height):
    pixel, face, _ = rasterize_texels(np.asarray(uv, float), np.asarray(faces), width, height)
    out = {}
    for (i, j), f in zip(pixel.tolist(), face.tolist()):
        out.setdefault((i, j), []).append(f)
    return out


SQUARE_UV = [[0, 0], [1, 0], [1, 1], [0, 1]]


def test_square_split_on_diagonal_covers_each_texel_once():
    # The diagonal u = v runs through 4 texel centers of a 4x4 target; the
    # nudged point (-delta, +eps) in pixel space (y down) lies in the triangle
    # (0,0)-(1,0)-(1,1), so that one owns them: 6 + 4 texels.
    faces = [[0, 1, 2], [0, 2, 3]]
    cover = covered_pairs(SQUARE_UV, faces, 4, 4)
    assert sorted(cover) == [(i, j) for i in range(4) for j in range(4)]
    assert all(len(v) == 1 for v in cover.values())
    owned = [sum(v == [f] for v in cover.values()) for f in (0, 1)]
    assert owned == [10, 6]
    for k in range(4):
        assert cover[(k, 3 - k)] == [0]  # texel centers on the diagonal


def test_winding_does_not_change_coverage():
    a = covered_pairs(SQUARE_UV, [[0, 1, 2], [0, 2, 3]], 4, 4)
    b = covered_pairs(SQUARE_UV, [[0, 2, 1], [0, 3, 2]], 4, 4)
    assert a == b


def test_vertex_on_a_texel_center_is_counted_once():
    # Four triangles fanned around the center of texel (1, 1) of a 4x4 target.
    c = [1.5 / 4, 1 - 1.5 / 4]
    uv = [c, [0, 0], [1, 0], [1, 1], [0, 1]]
    faces = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]]
    cover = covered_pairs(uv, faces, 4, 4)
    assert len(cover) == 16 and all(len(v) == 1 for v in cover.values())
    assert cover == reference_cover(uv, faces, 4, 4)


def test_texel_centers_decide_coverage():
    # Left half of the square: u < 0.5 covers columns 0 and 1 of 4 (centers 0.125, 0.375).
    uv = [[0, 0], [0.5, 0], [0.5, 1], [0, 1]]
    cover = covered_pairs(uv, [[0, 1, 2], [0, 2, 3]], 4, 4)
    assert sorted({i for i, _ in cover}) == [0, 1]
    # A triangle smaller than a texel that misses every center covers nothing.
    tiny = [[0.01, 0.01], [0.1, 0.01], [0.01, 0.1]]
    assert covered_pairs(tiny, [[0, 1, 2]], 4, 4) == {}


def test_zero_area_triangles_cover_nothing():
    uv = [[0, 0], [1, 1], [0.5, 0.5], [0, 1], [0, 1]]
    mesh, layout = layout_mesh(uv, [[0, 1, 2], [0, 3, 4]])  # collinear; two equal corners
    surface, stats = rasterize(mesh, layout, 4, 4)
    assert len(surface) == 0 and stats.degenerate_faces == 2


def test_overlaps_are_reported_and_kept_once():
    uv = SQUARE_UV + [[0, 0], [1, 0], [1, 1]]
    faces = [[0, 1, 2], [0, 2, 3], [4, 5, 6]]  # face 2 repeats face 0
    mesh, layout = layout_mesh(uv, faces)
    surface, stats = rasterize(mesh, layout, 4, 4)
    assert len(surface) == 16
    assert stats.overlap_texels == 10
    assert stats.overlap_faces.tolist() == [0, 2]
    assert set(map(tuple, stats.overlap_pixels.tolist())) == {(i, j) for i in range(4) for j in range(4) if i + j >= 3}
    assert set(surface.face.tolist()) == {0, 1}  # the lower face index keeps the texel


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_triangulation_matches_exact_reference(seed):
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(seed)
    size = 16
    # Points on texel centers and texel corners make many exact ties.
    grid = (rng.integers(0, 2 * size + 1, (40, 2)) / (2 * size)).astype(float)
    pts = np.unique(np.vstack([SQUARE_UV, grid, rng.random((20, 2))]), axis=0)
    faces = Delaunay(pts).simplices
    got = covered_pairs(pts, faces, size, size)
    assert got == reference_cover(pts, faces, size, size)
    assert len(got) == size * size and all(len(v) == 1 for v in got.values())


def test_surface_fields_at_texel_centers():
    uv = [[0, 0], [1, 0], [1, 1], [0, 1]]
    mesh, layout = layout_mesh(uv, [[0, 1, 2], [0, 2, 3]])
    surface, _ = rasterize(mesh, layout, 8, 4)
    i, j = surface.pixel[:, 0], surface.pixel[:, 1]
    np.testing.assert_allclose(surface.uv[:, 0], (i + 0.5) / 8)
    np.testing.assert_allclose(surface.uv[:, 1], 1 - (j + 0.5) / 4)
    # Positions are the UVs here: barycentric interpolation must land on the texel center.
    np.testing.assert_allclose(surface.position[:, :2], surface.uv, atol=1e-6)
    np.testing.assert_allclose(surface.bary.sum(axis=1), 1, atol=1e-6)
    np.testing.assert_allclose(surface.normal, np.tile([0, 0, 1], (32, 1)))
    # Row 0 is the top of the image: v near 1.
    assert surface.uv[j == 0, 1].min() > 0.85


def test_surface_slicing_keeps_fields_together():
    mesh, layout = layout_mesh(SQUARE_UV, [[0, 1, 2], [0, 2, 3]])
    surface, _ = rasterize(mesh, layout, 4, 4)
    part = surface[surface.face == 1]
    assert len(part) == 6 and (part.face == 1).all() and part.position.shape == (6, 3)
    assert sum(len(c) for c in surface.chunks(5)) == 16
    image = surface.to_image(surface.face[:, None] + 1.0)
    assert image.shape == (4, 4, 1) and (image > 0).all()


def test_faces_outside_the_unit_square_are_counted_not_wrapped():
    uv = [[0, 0], [1, 0], [1, 1], [1.5, 0.5], [2, 1]]
    mesh, layout = layout_mesh(uv, [[0, 1, 2], [1, 3, 2], [3, 4, 2]])
    surface, stats = rasterize(mesh, layout, 4, 4)
    assert stats.outside_faces == 2
    assert len(surface) == 10 and set(surface.face.tolist()) == {0}

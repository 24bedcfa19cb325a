"""Layout quality: numbers that say how good a UV layout is.

- charts: connected components of faces sharing UV vertices.
- utilization: share of texels covered at the target resolution.
- overlapping_faces: faces covering a texel another face covers.
- flipped_faces: faces whose UV winding is opposite to their chart's
  majority (folds); whole mirrored charts are not flips.
- stretch_l2: Sander et al. 2001's L2 stretch of the UV -> surface map,
  normalized so that 1 is an isometry up to a global scale (>= 1).
- stretch_linf: the worst per-face stretch (largest singular value, normalized).
- angle_distortion: area-weighted mean of sigma_max / sigma_min (1: conformal).
- area_distortion: area-weighted mean of max(r, 1/r), r = (UV area / surface
  area) relative to the global ratio (1: equal-area).
- texel_density_spread: p95 / p5 of texels per unit length over faces (by area).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from texbake.io.meshes import Mesh
from texbake.uv.layout import UVLayout


@dataclass(frozen=True)
class LayoutMetrics:
    """The numbers above, for one layout at one resolution."""

    charts: int
    utilization: float
    overlapping_faces: int
    flipped_faces: int
    stretch_l2: float
    stretch_linf: float
    angle_distortion: float
    area_distortion: float
    texel_density_spread: float

    def to_dict(self) -> dict:
        return asdict(self)


def chart_labels(layout: UVLayout) -> tuple[int, np.ndarray]:
    """(count, (F,) chart index): faces connected through shared UV vertices."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    f = layout.faces
    n_v = len(layout.uv)
    rows = np.repeat(np.arange(len(f)), 3)
    graph = sp.coo_matrix((np.ones(f.size), (rows, f.ravel())), shape=(len(f), n_v)).tocsr()
    adjacency = graph @ graph.T  # faces sharing a vertex
    return connected_components(adjacency, directed=False)


def singular_values(mesh: Mesh, layout: UVLayout) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per face: (sigma_max, sigma_min) of the UV -> surface Jacobian, the UV area (signed) and the surface area."""
    p = mesh.positions[layout.vertex_map[layout.faces]]  # (F, 3, 3)
    q = layout.uv[layout.faces]  # (F, 3, 2)
    q1, q2 = q[:, 1] - q[:, 0], q[:, 2] - q[:, 0]
    uv_area = 0.5 * (q1[:, 0] * q2[:, 1] - q1[:, 1] * q2[:, 0])
    denom = np.where(uv_area != 0, 2 * uv_area, np.inf)
    # Sander et al. 2001: S_s and S_t, the surface's change per unit s and t.
    ss = (
        p[:, 0] * (q[:, 1, 1] - q[:, 2, 1])[:, None]
        + p[:, 1] * (q[:, 2, 1] - q[:, 0, 1])[:, None]
        + p[:, 2] * (q[:, 0, 1] - q[:, 1, 1])[:, None]
    ) / denom[:, None]
    st = (
        p[:, 0] * (q[:, 2, 0] - q[:, 1, 0])[:, None]
        + p[:, 1] * (q[:, 0, 0] - q[:, 2, 0])[:, None]
        + p[:, 2] * (q[:, 1, 0] - q[:, 0, 0])[:, None]
    ) / denom[:, None]
    a, b, c = (ss * ss).sum(1), (ss * st).sum(1), (st * st).sum(1)
    root = np.sqrt(np.maximum((a - c) ** 2 + 4 * b * b, 0))
    big = np.sqrt(np.maximum(0.5 * (a + c + root), 0))
    small = np.sqrt(np.maximum(0.5 * (a + c - root), 0))
    surf_area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    return big, small, uv_area, surf_area


def layout_metrics(mesh: Mesh, layout: UVLayout, resolution: int = 1024, stats=None) -> LayoutMetrics:
    """All the numbers for `layout` at `resolution` x `resolution` texels.

    `stats` (RasterStats of a bake at that resolution) saves rasterizing again.
    """
    from texbake.texel_cover import cover

    if stats is None:
        *_, stats = cover(layout.uv, layout.faces, resolution, resolution, layout.face_rank)
    n_charts, label = chart_labels(layout)
    big, small, uv_area, surf_area = singular_values(mesh, layout)
    ok = (np.abs(uv_area) > 0) & (surf_area > 0)
    # Folds: faces wound against their chart's area-weighted majority.
    chart_sign = np.sign(np.bincount(label, weights=uv_area, minlength=n_charts))
    flipped = int(np.count_nonzero((np.sign(uv_area) != chart_sign[label]) & (uv_area != 0)))

    w = surf_area[ok]
    total_uv, total_surf = np.abs(uv_area[ok]).sum(), w.sum()
    scale = np.sqrt(total_uv / total_surf) if total_surf > 0 else 1.0  # normalizes stretch to 1 for isometries
    l2 = np.sqrt((big[ok] ** 2 + small[ok] ** 2) / 2)
    stretch_l2 = float(np.sqrt((w * l2**2).sum() / total_surf) * scale) if total_surf > 0 else float("inf")
    stretch_linf = float(big[ok].max() * scale) if ok.any() else float("inf")
    angle = float((w * big[ok] / np.maximum(small[ok], 1e-300)).sum() / total_surf) if ok.any() else float("inf")
    ratio = (np.abs(uv_area[ok]) / surf_area[ok]) / (total_uv / total_surf) if ok.any() else np.ones(0)
    area = (
        float((w * np.maximum(ratio, 1 / np.maximum(ratio, 1e-300))).sum() / total_surf) if ok.any() else float("inf")
    )
    density = np.sqrt(np.abs(uv_area[ok]) / surf_area[ok]) * resolution
    spread = (
        float(_weighted_quantile(density, w, 0.95) / max(_weighted_quantile(density, w, 0.05), 1e-300))
        if ok.any()
        else float("inf")
    )
    return LayoutMetrics(
        charts=int(n_charts),
        utilization=stats.covered / (stats.width * stats.height),
        overlapping_faces=int(len(stats.overlap_faces)),
        flipped_faces=flipped,
        stretch_l2=stretch_l2,
        stretch_linf=stretch_linf,
        angle_distortion=angle,
        area_distortion=area,
        texel_density_spread=spread,
    )


def _weighted_quantile(values: np.ndarray, weights: np.ndarray, q: float) -> float:
    order = np.argsort(values)
    cum = np.cumsum(weights[order])
    return float(values[order][np.searchsorted(cum, q * cum[-1])])

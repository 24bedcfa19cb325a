"""Impostors and billboards: orthographic views of meshes from many directions, packed into atlases.

Frames: an octahedral impostor has N x N frames, frame (i, j) (column i, row j from the top) looking
at the mesh from the octahedral map's direction at s = i / (N - 1), t = j / (N - 1) (placement
`vertices`, as Amplify Impostors and UE's ImpostorBaker place them; `centers`: s = (i + 1/2) / N)
(Cigolle et al. 2014 with the pole on +Y, texbake.envmap's `octahedral` projection); a hemi-octahedral one covers
the upper hemisphere with the square rotated 45 degrees (x = (a + b) / 2, z = (a - b) / 2 for
a = 2s - 1, b = 2t - 1, y = 1 - |x| - |z|). A billboard has 8 side views around +Y (every 45 degrees,
frame k from direction (sin 45k, 0, cos 45k)) and a top view, or one or two views.

Every frame is an orthographic view of the bounding sphere (center c, radius R) from c + 2R d toward
c, its up the world's +Y projected (+Z seen from straight above or below), its extent R. Depth is the
distance along the view from the sphere's near plane over 2R, so 0 is the front of the sphere.
Transparent texels of each frame are filled from the nearest covered texel of the same frame, so
mip levels never bleed black (alpha stays coverage).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from texbake.bake.padding import dilate
from texbake.bake.render import View, _vertex_normals, render_view
from texbake.envmap import _kernels as K
from texbake.raytrace.camera import Camera


def octahedral_direction(s: float, t: float) -> np.ndarray:
    """Unit direction of point (s, t) of the octahedral square (pole +Y)."""
    x, y, z, _ = K.to_direction(K.OCTAHEDRAL, 0, s, t)
    return np.array([x, y, z])


def hemi_octahedral_direction(s: float, t: float) -> np.ndarray:
    """Unit direction of point (s, t) of the hemi-octahedral square (upper hemisphere)."""
    a, b = 2 * s - 1, 2 * t - 1
    x, z = (a + b) / 2, (a - b) / 2
    d = np.array([x, max(1 - abs(x) - abs(z), 0.0), z])  # the square's edge is the horizon, y = 0 exactly
    return d / np.linalg.norm(d)


def frame_coordinate(i: int, frames: int, placement: str = "vertices") -> float:
    """The octahedral square's coordinate of frame column (or row) i of `frames`."""
    return i / (frames - 1) if placement == "vertices" else (i + 0.5) / frames


def frame_directions(
    layout: str, frames: int, billboard_views: str = "sides", placement: str = "vertices"
) -> tuple[np.ndarray, tuple[int, int]]:
    """(K, 3) unit directions toward the camera of every frame, row-major, and the atlas grid (cols, rows)."""
    if layout == "billboard":
        if billboard_views == "single":
            return np.array([[0.0, 0.0, 1.0]]), (1, 1)
        if billboard_views == "crossed":
            return np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]), (2, 1)
        sides = [[np.sin(np.pi / 4 * k), 0.0, np.cos(np.pi / 4 * k)] for k in range(8)]
        return np.array([*sides, [0.0, 1.0, 0.0]]), (3, 3)
    fn = octahedral_direction if layout == "octahedral" else hemi_octahedral_direction
    st = [frame_coordinate(i, frames, placement) for i in range(frames)]
    dirs = [fn(st[i], st[j]) for j in range(frames) for i in range(frames)]
    return np.array(dirs), (frames, frames)


def frame_camera(direction: np.ndarray, center: np.ndarray, radius: float) -> Camera:
    """The orthographic camera of a frame looking at the bounding sphere from `direction`."""
    up = (0.0, 1.0, 0.0) if abs(direction[1]) < 0.999 else (0.0, 0.0, -1.0 if direction[1] > 0 else 1.0)
    return Camera(
        position=tuple(center + 2 * radius * direction),
        target=tuple(center),
        up=up,
        projection="orthographic",
        extent=radius,
    )


@dataclass
class ImpostorAtlas:
    """The baked atlases (each (rows * F, cols * F, C) float32) and what a shader needs to read them."""

    grid: tuple[int, int]
    frame_size: int
    directions: np.ndarray
    center: np.ndarray
    radius: float
    maps: dict[str, np.ndarray] = field(default_factory=dict)
    bases: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=list)
    placement: str = "vertices"
    normal_alpha: str = "coverage"
    normal_space: str = "world"
    """Normals in `world` space or in each frame's `view` space (x right, y up, z toward the camera)."""
    """What the normal atlas's alpha holds: `depth` (when depth is baked too) or `coverage`."""

    def _st(self, k: int, layout: str) -> dict:
        """A frame's point (s, t) on the octahedral square (t from the top row), for octahedral layouts."""
        if layout == "billboard":
            return {}
        n = self.grid[0]
        return {"st": [frame_coordinate(k % n, n, self.placement), frame_coordinate(k // n, n, self.placement)]}

    def metadata(self, layout: str) -> dict:
        """JSON-ready description: frame directions and bases, bounds, depth scale, conventions."""
        if self.normal_alpha == "depth" and "normal" in self.maps:
            where_depth = "alpha of the normal atlas: distance from the bounding sphere's near plane / depth_scale"
        elif "depth" in self.maps:
            where_depth = "the depth atlas: distance from the bounding sphere's near plane / depth_scale"
        else:
            where_depth = "not baked"
        return {
            "layout": layout,
            "grid": list(self.grid),
            "frame_placement": self.placement if layout != "billboard" else "",
            "frame_size": self.frame_size,
            "center": [float(x) for x in self.center],
            "radius": float(self.radius),
            "depth_scale": 2 * float(self.radius),
            "depth": where_depth,
            "normal": "n * 0.5 + 0.5",
            "normal_alpha": self.normal_alpha,
            "normal_space": self.normal_space,
            "frames": [
                {
                    "index": k,
                    "column": k % self.grid[0],
                    "row": k // self.grid[0],
                    **self._st(k, layout),
                    "direction": [float(x) for x in d],
                    "right": [float(x) for x in b[0]],
                    "up": [float(x) for x in b[1]],
                }
                for k, (d, b) in enumerate(zip(self.directions, self.bases))
            ],
        }


def bake_impostor(
    scene,
    shading,
    meshes: list,
    *,
    layout: str,
    frames: int,
    frame_size: int,
    supersample: int,
    maps: list[str],
    normal_space: str = "world",
    billboard_views: str = "sides",
    ao_samples: int = 32,
    seed: int = 0,
    placement: str = "vertices",
) -> ImpostorAtlas:
    """Render every frame and pack the atlases.

    Parameters
    ----------
    scene : RayScene holding (at least) the meshes viewed
    shading : SceneShading for albedo lookups (or None)
    meshes : the meshes whose bounding sphere the frames fit
    """
    points = np.concatenate([np.asarray(m.positions, np.float64) for m in meshes])
    lo, hi = points.min(axis=0), points.max(axis=0)
    center = (lo + hi) / 2
    radius = float(np.linalg.norm(points - center, axis=1).max()) * 1.001
    directions, (cols, rows) = frame_directions(layout, frames, billboard_views, placement)
    f = frame_size
    # With both listed, depth rides in the normal atlas's alpha: one atlas fewer.
    atlases = [m for m in maps if not (m == "depth" and "normal" in maps)]
    out = {
        name: np.zeros((rows * f, cols * f, 4 if name in ("albedo", "normal") else 1), np.float32) for name in atlases
    }
    atlas = ImpostorAtlas(
        (cols, rows),
        f,
        directions,
        center,
        radius,
        out,
        placement=placement,
        normal_alpha="depth" if "depth" in maps else "coverage",
        normal_space=normal_space,
    )
    normals = np.ascontiguousarray(shading.normals if shading is not None else _vertex_normals(scene), np.float32)
    for k, d in enumerate(directions):
        cam = frame_camera(d, center, radius)
        view = render_view(
            scene, shading, cam, f, f, supersample, albedo="albedo" in maps, normals=normals, adaptive=True
        )
        atlas.bases.append(cam.basis())
        r, c = divmod(k, cols)
        values = [
            _frame_map(name, view, cam, radius, normal_space, "depth" in maps, scene, ao_samples, seed + k)
            for name in atlases
        ]
        # Transparent texels of every map are filled from the nearest covered texel, in one pass.
        stacked = np.concatenate(values, axis=2)
        covered = view.alpha > 0
        if covered.any():
            stacked = dilate(stacked, covered, f)
        start = 0
        for name, v in zip(atlases, values):
            block = stacked[..., start : start + v.shape[2]]
            start += v.shape[2]
            if name == "albedo":
                block[..., 3] = view.alpha  # alpha stays coverage
            out[name][r * f : (r + 1) * f, c * f : (c + 1) * f] = block
    return atlas


def _frame_map(
    name: str,
    view: View,
    cam: Camera,
    radius: float,
    normal_space: str,
    with_depth: bool,
    scene,
    ao_samples: int,
    seed: int,
) -> np.ndarray:
    """One frame of one atlas, (F, F, C) float32, before its transparent texels are filled."""
    depth = np.clip((view.depth - radius) / (2 * radius), 0.0, 1.0)  # camera 2R from the center: near plane at R
    if name == "albedo":
        return np.concatenate([view.albedo, view.alpha[..., None]], axis=2)
    if name == "normal":
        n = view.normal
        if normal_space == "view":
            right, up, forward = cam.basis()
            n = np.stack([n @ right, n @ up, -(n @ forward)], axis=-1)
        last = depth if with_depth else view.alpha
        return np.concatenate([n * 0.5 + 0.5, last[..., None]], axis=2).astype(np.float32)
    if name == "depth":
        return depth[..., None].astype(np.float32)
    return _ambient_occlusion(view, scene, ao_samples, seed, 2 * radius / view.alpha.shape[0])[..., None]


def _ambient_occlusion(view: View, scene, samples: int, seed: int, pixel: float) -> np.ndarray:
    """(H, W) AO at the frame's hits (cosine-weighted, texbake.bake.ao), 1 where nothing was hit.

    A pixel's position is the mean of its samples' hits, which on a curved surface lies below it: rays
    start half a pixel out along the normal."""
    from texbake.bake.ao import bake_ao
    from texbake.bake.surface import Surface

    h, w = view.alpha.shape
    # Only wholly covered pixels: a partly covered one's mean position may lie off the surface (between an
    # ear and the body behind it); they take their nearest whole neighbour's AO.
    whole = view.alpha >= 1.0
    covered = np.flatnonzero(whole.ravel())
    out = np.ones(h * w, np.float32)
    if len(covered) == 0:
        return out.reshape(h, w)
    rows, cols = np.divmod(covered, w)
    normal = view.normal.reshape(-1, 3)[covered]
    # One "face" per hit: its ray offset is along the hit's own (camera-facing) normal.
    surface = Surface(
        width=w,
        height=h,
        pixel=np.column_stack([cols, rows]).astype(np.int32),
        face=np.arange(len(covered), dtype=np.int32),
        bary=np.zeros((len(covered), 2), np.float32),
        position=view.position.reshape(-1, 3)[covered] + 0.5 * pixel * normal,
        normal=normal,
    )
    result = bake_ao(surface, scene, normal, samples=samples, seed=seed)
    out[covered] = result.ao
    return dilate(out.reshape(h, w, 1), whole, max(h, w))[..., 0]


def reconstruct(atlas: ImpostorAtlas, name: str, direction: np.ndarray) -> np.ndarray:
    """(F, F, C) the view from `direction` as an impostor shader makes it without parallax: the three
    frames around the direction's point on the octahedral grid, blended by its barycentric weights.

    For layout `octahedral` atlases; frames beyond the grid's edge are clamped to it.
    """
    n = atlas.grid[0]
    d = np.asarray(direction, np.float64) / np.linalg.norm(direction)
    _, s, t = K.from_direction(K.OCTAHEDRAL, d[0], d[1], d[2])
    # The frames' grid coordinates of the direction's point (texbake.bake.impostors.frame_coordinate).
    x, y = (s * (n - 1), t * (n - 1)) if atlas.placement == "vertices" else (s * n - 0.5, t * n - 0.5)
    i0, j0 = int(np.floor(x)), int(np.floor(y))
    fx, fy = x - i0, y - j0
    # The grid cell's two triangles: (0,0) (1,0) (0,1) below the diagonal, (1,1) (0,1) (1,0) above it.
    if fx + fy <= 1:
        corners = [((0, 0), 1 - fx - fy), ((1, 0), fx), ((0, 1), fy)]
    else:
        corners = [((1, 1), fx + fy - 1), ((0, 1), 1 - fx), ((1, 0), 1 - fy)]
    f = atlas.frame_size
    image = atlas.maps[name]
    out = np.zeros((f, f, image.shape[2]))
    for (di, dj), w in corners:
        i, j = min(max(i0 + di, 0), n - 1), min(max(j0 + dj, 0), n - 1)
        out += w * image[j * f : (j + 1) * f, i * f : (i + 1) * f]
    return out.astype(np.float32)

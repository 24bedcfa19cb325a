"""Evaluate texture node graphs on arrays of samples.

`Samples` carries what a node may read: UVs, positions, normals and their
footprints (screen-space derivatives per texel). `evaluate(node, samples)`
returns (N, C) float64: one channel for scalar nodes, three for colors.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numba
import numpy as np

from texbake.config import textures as T
from texbake.errors import TexbakeError
from texbake.io.color import LINEAR
from texbake.rotation import euler_xyz
from texbake.textures import procedural as P
from texbake.textures.image import texture_chain
from texbake.textures.nodes import record_type
from texbake.textures.noise import fractal
from texbake.textures.sampling import Centers, sample_image
from texbake.textures.wrap import Wrap

Node = Any
"""A texture node record (texbake.textures.nodes.record of a config node)."""


@dataclass
class Samples:
    """Where a texture is evaluated: N samples and what nodes may read there.

    Attributes
    ----------
    uv : (N, 2) float or None
        Texture coordinates (v up).
    position : (N, 3) float or None
        Object-space positions.
    normal : (N, 3) float or None
        Unit normals.
    duv : (N, 4) or (1, 4) float or None
        UV footprint of each sample: (du/dx, dv/dx, du/dy, dv/dy) per texel step;
        one row when it is the same for all.
    dposition : (N, 6) or (1, 6) float or None
        Position footprint: (dP/dx, dP/dy) per texel step.
    base_dir : Path
        Folder relative image paths are resolved against.
    named : dict
        Nodes that `Value` strings refer to.
    """

    uv: np.ndarray | None = None
    position: np.ndarray | None = None
    normal: np.ndarray | None = None
    duv: np.ndarray | None = None
    dposition: np.ndarray | None = None
    uv_input: np.ndarray | None = None
    """(N, 2) the mesh's own UVs at the samples (`uv_set: input`), when it has any."""
    duv_input: np.ndarray | None = None
    """(N, 4) footprint of `uv_input`, like `duv`."""
    material: np.ndarray | None = None
    """(N,) int64 the material of each sample's face, an index into `material_names`; None: no mesh."""
    material_names: tuple[str, ...] = ()
    base_dir: Path = Path(".")
    named: dict[str, object] = field(default_factory=dict)
    working_space: str = LINEAR
    ocio_config: str | None = None
    time: float = 0.0
    """Added to every noise node's `time` (animation frames)."""
    tileable: bool = False
    """Evaluate so that the result repeats over the unit UV square (a `tileable: true` node above)."""
    _cache: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        for a in (self.uv, self.position, self.normal):
            if a is not None:
                return len(a)
        return 0


# Coordinates --------------------------------------------------------------------


def _vec(value: float | tuple[float, ...], dims: int, fill: float) -> np.ndarray:
    v = np.atleast_1d(np.asarray(value, dtype=np.float64))
    if v.size == 1:
        return np.full(dims, v[0])
    return np.concatenate([v, np.full(max(dims - v.size, 0), fill)])[:dims]


def _rotation(rotate: float | tuple[float, ...], dims: int) -> np.ndarray:
    """Rotation matrix: one angle (degrees, CCW) in 2D; XYZ Euler angles in 3D (one angle: about z)."""
    r = np.radians(np.atleast_1d(np.asarray(rotate, dtype=np.float64)))
    if dims == 2:
        a = r[0] if r.size == 1 else r[-1]
        return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return euler_xyz(np.degrees((0.0, 0.0, r[0]) if r.size == 1 else _vec(tuple(r.tolist()), 3, 0.0)))


@numba.njit(cache=True, parallel=True)
def _affine(points, m, offset):
    """points @ m.T + offset, row by row (numpy's matmul is slow for (N, 2) x (2, 2))."""
    n, d = points.shape
    out = np.empty((n, d))
    for k in numba.prange(n):
        for i in range(d):
            acc = offset[i]
            for j in range(d):
                acc += m[i, j] * points[k, j]
            out[k, i] = acc
    return out


def coordinates(node: Node, s: Samples) -> tuple[np.ndarray, np.ndarray | None]:
    """The node's points after its transform, and their footprint.

    Returns
    -------
    points : (N, D) float64, D = 2 for UVs, 3 otherwise.
    deriv : (N, 2, D) or (1, 2, D) float64 or None
        Derivatives of the points along the two texel axes.
    """
    if node.coords in T.PROJECTED:
        projected, pd = _projected(node, s)
        return _transformed(node, s, projected, pd)
    source = {"uv": (s.uv, s.duv), "position": (s.position, s.dposition), "normal": (s.normal, None)}
    if node.uv_set == "input":
        if s.uv_input is None:
            raise TexbakeError(
                f"{type(node).__name__.lower()} texture reads the mesh's own UVs (uv_set: input); the mesh has none"
            )
        source["uv"] = (s.uv_input, s.duv_input)
    points, d = source[node.coords]
    if points is None:
        raise TexbakeError(
            f"{type(node).__name__.lower()} texture reads '{node.coords}' coordinates, which are not available here"
        )
    points = np.asarray(points, dtype=np.float64)
    # Footprints may be one row for all samples (a constant texel step).
    deriv = None if d is None else np.asarray(d, dtype=np.float64).reshape(-1, 2, points.shape[1])
    return _transformed(node, s, points, deriv)


def _transformed(
    node: Node, s: Samples, points: np.ndarray, deriv: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray | None]:
    """Points and their (N|1, 2, D) derivatives through the node's transform."""
    dims = points.shape[1]
    t = node.transform
    if s.tileable:
        _check_tileable(node, dims)
    if t is not None:
        scale = _tile_counts(t.scale, dims) if s.tileable else _vec(t.scale, dims, 1.0)
        m = _rotation(t.rotate, dims) * scale[None, :]  # R @ diag(scale)
        points = _affine(points, m, _vec(t.offset, dims, 0.0))
        if deriv is not None:
            deriv = deriv @ m.T
    return points, deriv


def _projected(node: Node, s: Samples) -> tuple[np.ndarray, np.ndarray | None]:
    """(N, 2) UVs a projection gives the samples' positions (texbake.uv.projections, point by point), and
    their (N, 2, 2) derivatives along the two texel axes (finite differences over the position's
    footprint; a step across a cylinder's or sphere's seam is taken the short way round)."""
    from texbake.uv import projections as proj

    if s.position is None or (node.coords == "box" and s.normal is None):
        raise TexbakeError(
            f"{node.type} texture: coords: {node.coords} projects the positions, which are not available here"
        )
    p = np.asarray(s.position, dtype=np.float64)
    period = None  # the u period of a projection that wraps around
    project: Callable[[np.ndarray], np.ndarray]
    if node.coords == "box":
        normals = np.asarray(s.normal, dtype=np.float64)
        project = lambda q: proj.box_uv(q, normals)  # noqa: E731
    else:
        projection = proj.POINT_PROJECTIONS[node.coords]
        c: Any = getattr(node, node.coords) or projection.spec()
        period = projection.period(c)
        project = lambda q: projection.uv(q, c)  # noqa: E731
    uv = project(p)
    if s.dposition is None:
        return uv, None
    dp = np.asarray(s.dposition, dtype=np.float64).reshape(-1, 2, 3)
    steps = []
    for k in range(2):
        step = project(p + dp[:, k]) - uv
        if period is not None:
            step[:, 0] -= period * np.round(step[:, 0] / period)
        steps.append(step)
    return uv, np.stack(steps, axis=1)


# Tileable textures: every lattice and pattern repeats a whole number of times over the unit square ---


def _check_tileable(node: Node, dims: int) -> None:
    if node.coords != "uv" or dims != 2:
        raise TexbakeError(f"a tileable {node.type} texture needs coords: uv (it repeats over the unit UV square)")
    if node.transform is not None and np.any(np.asarray(node.transform.rotate, dtype=np.float64) != 0):
        raise TexbakeError(f"a tileable {node.type} texture cannot be rotated (its period would not be whole)")


def _tile_counts(scale: Any, dims: int) -> np.ndarray:
    """A transform's scale rounded to whole repeats per axis (at least 1)."""
    return np.maximum(1.0, np.round(_vec(scale, dims, 1.0)))


def tile_period(node: Node, s: Samples) -> np.ndarray | None:
    """With `s.tileable`: (2,) the period of the node's points along u and v (its transform's whole
    scale); else None."""
    if not s.tileable:
        return None
    return _tile_counts(node.transform.scale, 2) if node.transform is not None else np.ones(2)


def periodic(multiplier: Any, period: np.ndarray | None, even: bool = False) -> tuple[np.ndarray, Any]:
    """A pattern's cells-per-unit `multiplier` (scalar or per axis) fitted to `period`: (the (2,)
    multiplier rounded so that whole cells (an even number with `even`) fit one period, their count as
    the pattern's period). Without a period: the multiplier as it is, and None."""
    mult = np.broadcast_to(np.asarray(multiplier, dtype=np.float64), (2,)).copy()
    if period is None:
        return mult, None
    counts = np.maximum(2.0 if even else 1.0, np.round(mult * period / (2.0 if even else 1.0)) * (2.0 if even else 1.0))
    return counts / period, counts


def footprint(deriv: np.ndarray | None, n: int) -> np.ndarray | None:
    """(N,) or (1,) length of the longer footprint axis, or None when unknown."""
    if deriv is None:
        return None
    return np.sqrt(np.maximum((deriv[:, 0] ** 2).sum(axis=1), (deriv[:, 1] ** 2).sum(axis=1)))


# Values and channel matching -----------------------------------------------------


def value(v: Any, s: Samples) -> np.ndarray:
    """A node parameter as (N, C) or (1, C): constants stay (1, C) and broadcast."""
    if isinstance(v, (int, float)):
        return np.array([[float(v)]])
    if isinstance(v, tuple) and all(isinstance(x, (int, float)) for x in v):
        return np.array([v], dtype=np.float64)
    if isinstance(v, str):
        if v not in s._cache:
            if v not in s.named:
                raise TexbakeError(f"no texture named '{v}'")
            s._cache[v] = evaluate_node(s.named[v], s)
        return s._cache[v]
    return evaluate_node(v, s)


def _match(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Make channel counts agree: 1 broadcasts; RGB meets RGBA with alpha 1."""
    ca, cb = a.shape[1], b.shape[1]
    if ca == cb or ca == 1 or cb == 1:
        return a, b
    if {ca, cb} == {3, 4}:
        pad = lambda x: np.concatenate([x, np.ones((len(x), 1))], axis=1) if x.shape[1] == 3 else x  # noqa: E731
        return pad(a), pad(b)
    raise TexbakeError(f"cannot combine a {ca}-channel and a {cb}-channel texture")


def _lerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    a, b = _match(a, b)
    return a * (1 - t) + b * t


def _stops(stops: tuple[Any, ...]) -> tuple[np.ndarray, np.ndarray]:
    order = sorted(stops, key=lambda st: st[0])
    return np.array([p for p, _ in order]), np.array([c for _, c in order])


# Nodes ----------------------------------------------------------------------------

Evaluator = Callable[[Node, Samples], np.ndarray]
EVALUATORS: dict[type, Evaluator] = {}
"""The evaluator of every node record type (texbake.textures.nodes)."""


def node_evaluator(*types: type) -> Callable[[Evaluator], Evaluator]:
    """Register the evaluator of one or more node types (config models; it evaluates their records)."""

    def register(fn: Evaluator) -> Evaluator:
        for t in types:
            EVALUATORS[record_type(t)] = fn
        return fn

    return register


# The z of 2D noise: off Perlin's lattice plane z = 0, where only four corners count and the noise streaks
# along the axes (a slice through the middle of the lattice cells looks like the noise should).
NOISE_SLICE = 0.3183


def _noise_points(node: Node, points: np.ndarray, s: Samples) -> np.ndarray:
    """2D points as 3D noise points on the slice z = NOISE_SLICE + time; 3D points moved by the time."""
    time = node.time + s.time
    if points.shape[1] == 2:
        return np.column_stack([points, np.full(len(points), NOISE_SLICE + time)])
    return points + time


def _noise_slice(node: Node, points: np.ndarray, s: Samples) -> tuple[np.ndarray, float | None]:
    """`_noise_points` without making the 3D array: 2D points and their slice z, or 3D points and None."""
    time = node.time + s.time
    return (points, NOISE_SLICE + time) if points.shape[1] == 2 else (points + time, None)


def _scaled(p: np.ndarray, mult: np.ndarray) -> np.ndarray:
    """Noise points with x and y scaled per axis (z by their mean: the slice keeps its spacing)."""
    if (mult == 1.0).all():
        return p  # x * 1 is x: no copy
    out = p * mult.mean()
    out[:, 0] = p[:, 0] * mult[0]
    out[:, 1] = p[:, 1] * mult[1]
    return out


def _noise_at(
    p: np.ndarray,
    fp: np.ndarray | None,
    multiplier: Any,
    period: np.ndarray | None,
    z: float | None = None,
    **kw: Any,
) -> np.ndarray:
    """`fractal` of points p scaled by `multiplier` (fitted to whole periods when tileable); with `z`, 2D
    points on that slice (scaled as `_scaled` scales the third coordinate)."""
    mult, counts = periodic(multiplier, period)
    scaled_fp = None if fp is None else fp * float(mult.max())
    per = None if counts is None else (int(counts[0]), int(counts[1]))
    if z is not None and p.shape[1] == 2:
        return fractal(_scaled(p, mult), scaled_fp, period=per, z=z * float(mult.mean()), **kw)
    return fractal(_scaled(p, mult), scaled_fp, period=per, **kw)


def _turbulence(
    p: np.ndarray, fp: np.ndarray | None, t: Any, seed: int, period: np.ndarray | None = None, absolute: bool = True
) -> np.ndarray:
    return _noise_at(p, fp, t.scale, period, octaves=t.octaves, absolute=absolute, seed=seed)


def _widths(deriv: np.ndarray | None, scale: np.ndarray, dims: int) -> np.ndarray | None:
    """(N|1, dims) footprint of a texel along each pattern axis, in cells: the texel square's extent,
    |dp/dx| + |dp/dy|, times the cells per unit. None when the footprint is unknown."""
    if deriv is None:
        return None
    return (np.abs(deriv[:, 0, :dims]) + np.abs(deriv[:, 1, :dims])) * np.asarray(scale, dtype=np.float64)[:dims]


def _weighted(weights: list[np.ndarray], choices: list[np.ndarray]) -> np.ndarray:
    """Sum of (N|1, C) choices times their (N,) weights (channel counts matched)."""
    total: np.ndarray | None = None
    for w, c in zip(weights, choices):
        part = c * w[:, None]
        if total is None:
            total = part
        else:
            total, part = _match(total, part)
            total = total + part
    assert total is not None
    return total


@node_evaluator(T.Checker, T.Checker3D)
def _checker(node, s):
    points, deriv = coordinates(node, s)
    planar = type(node) is record_type(T.Checker)  # checker3d scales per axis of its 3D points
    # The planar checker reads the first two coordinates of 3D points (position, normal), as tiles do.
    pts = points[:, :2] if planar else points
    scale = np.asarray(node.scale if planar else _vec(node.scale, points.shape[1], 1.0), dtype=np.float64)
    if s.tileable:
        scale, _ = periodic(scale[:2], tile_period(node, s), even=True)  # parity repeats every two cells
    t = P.checker(pts, scale, _widths(deriv, scale, pts.shape[1]))
    return _lerp(value(node.colors[0], s), value(node.colors[1], s), t[:, None])


def _element_color(node: Node, color: Any, column: np.ndarray, row: np.ndarray, s: Samples) -> np.ndarray:
    """A tile's or brick's color with its per-element variation: a random brightness (`color_variation`)
    and, with `element_offset`, its texture read at a random UV offset per element."""
    if node.element_offset and not isinstance(color, (int, float, tuple)):
        shift = np.stack([P.element_hash(column, row, node.seed + 1), P.element_hash(column, row, node.seed + 2)], 1)
        moved = dataclasses.replace(s, uv=None if s.uv is None else s.uv + shift, _cache={})
        base = value(color, moved)
    else:
        base = value(color, s)
    if not node.color_variation:
        return base
    jitter = 1.0 + node.color_variation * (2.0 * P.element_hash(column, row, node.seed) - 1.0)
    rgb = base[:, :3] * jitter[:, None]
    return np.concatenate([rgb, base[:, 3:]], axis=1) if base.shape[1] == 4 else rgb


def _cell_scale(node: Node, s: Samples, even_rows: bool = False) -> np.ndarray:
    """A tile pattern's cells per unit: as set, or fitted to whole periods when tileable (an even row
    count with `even_rows`: running bond repeats every two rows)."""
    scale = np.asarray(node.scale, dtype=np.float64)
    if not s.tileable:
        return scale
    period = tile_period(node, s)
    assert period is not None
    cols, _ = periodic(scale[0], period)
    rows, _ = periodic(scale[1], period, even=even_rows)
    return np.array([cols[0], rows[1]])


def _wrapped(
    cells: tuple[np.ndarray, np.ndarray], scale: np.ndarray, node: Node, s: Samples
) -> tuple[np.ndarray, np.ndarray]:
    """Element (column, row) indices; when tileable, modulo the elements per period (the same element,
    and so the same random values, on both sides of the seam)."""
    if not s.tileable:
        return cells
    period = tile_period(node, s)
    assert period is not None
    counts = np.maximum(1, np.round(scale * period)).astype(np.int64)
    return cells[0] % counts[0], cells[1] % counts[1]


@node_evaluator(T.Tiles)
def _tiles(node, s):
    points, deriv = coordinates(node, s)
    scale = _cell_scale(node, s)
    mortar = P.tiles(points, scale, node.mortar, _widths(deriv, scale, 2))
    column, row = _wrapped(P.tile_cells(points, scale), scale, node, s)
    tile = _element_color(node, node.tile_color, column, row, s)
    return _lerp(tile, value(node.mortar_color, s), mortar[:, None])


@node_evaluator(T.Bricks)
def _bricks(node, s):
    points, deriv = coordinates(node, s)
    scale = _cell_scale(node, s, even_rows=node.shift != 0)
    mortar = P.bricks(points, scale, node.mortar, node.shift, _widths(deriv, scale, 2))
    column, row = _wrapped(P.brick_cells(points, scale, node.shift), scale, node, s)
    brick = _element_color(node, node.brick_color, column, row, s)
    return _lerp(brick, value(node.mortar_color, s), mortar[:, None])


@node_evaluator(T.CircularTiles)
def _circular(node, s):
    points, deriv = coordinates(node, s)
    scale = _cell_scale(node, s)
    inside = P.circular_tiles(points, scale, node.radius, _widths(deriv, scale, 2))
    return _lerp(value(node.mortar_color, s), value(node.tile_color, s), inside[:, None])


@node_evaluator(T.OctagonalTiles)
def _octagonal(node, s):
    points, deriv = coordinates(node, s)
    scale = _cell_scale(node, s)
    cover = P.octagonal_tiles(points, scale, node.corner, node.mortar, _widths(deriv, scale, 2))
    colors = [value(node.tile_color, s), value(node.square_color, s), value(node.mortar_color, s)]
    return _weighted([cover[:, 0], cover[:, 1], cover[:, 2]], colors)


@node_evaluator(T.Noise)
def _noise(node, s):
    points, _ = coordinates(node, s)
    basis = {"perlin": "perlin", "value_noise": "value", "simplex": "simplex"}[node.type]
    p, z = _noise_slice(node, points, s)
    return _noise_at(p, None, 1.0, tile_period(node, s), z, basis=basis, seed=node.seed)[:, None]


@node_evaluator(T.Fractal)
def _fractal(node, s):
    points, deriv = coordinates(node, s)
    fp = footprint(deriv, len(points)) if node.bandlimit else None
    gain = node.gain if node.gain is not None else 1.0 / node.persistence
    p, z = _noise_slice(node, points, s)
    out = _noise_at(
        p,
        fp,
        1.0,
        tile_period(node, s),
        z,
        basis=node.basis,
        octaves=node.octaves,
        lacunarity=node.lacunarity,
        gain=gain,
        absolute=node.type == "turbulence",
        seed=node.seed,
    )
    return out[:, None]


@node_evaluator(T.Marble)
def _marble(node, s):
    # Perlin's marble: a sine of x perturbed by turbulence, through a ramp whose dark stops are narrow,
    # so that thin veins wander through light stone.
    points, deriv = coordinates(node, s)
    p, fp, period = _noise_points(node, points, s), footprint(deriv, len(points)), tile_period(node, s)
    frequency, _ = periodic(node.frequency, period)
    turbulence = _turbulence(p, fp, node.turbulence, node.seed, period)
    phase = frequency[0] * p[:, 0] + node.turbulence.amplitude * turbulence
    return P.ramp(0.5 + 0.5 * np.sin(2 * np.pi * phase), *_stops(node.colors), "smooth")


@node_evaluator(T.Wood)
def _wood(node, s):
    # Rings of the distance to the pith, its radius perturbed by smooth (signed) noise, with fine grain
    # streaks along the rings.
    if s.tileable:
        raise TexbakeError("wood rings are not periodic: a wood texture cannot be tileable")
    points, deriv = coordinates(node, s)
    p, fp = _noise_points(node, points, s), footprint(deriv, len(points))
    radius = np.hypot(points[:, 0] - node.center[0], points[:, 1] - node.center[1])
    wobble = _turbulence(p, fp, node.turbulence, node.seed, absolute=False)
    k = node.rings * (radius + node.turbulence.amplitude * wobble)
    # Early wood fades gradually into a sharp dark ring: frac(k)^4, box-filtered over the texel.
    late = P.filtered_power_saw(k, 4.0, None if fp is None else node.rings * fp)
    grain = _noise_at(p, fp, (node.grain_scale / 12.0, node.grain_scale), None, octaves=3, seed=node.seed + 7)
    shade = np.clip(late + node.grain * grain, 0.0, 1.0)
    return _lerp(np.array([node.light]), np.array([node.dark]), shade[:, None])


@node_evaluator(T.Granite)
def _granite(node, s):
    points, deriv = coordinates(node, s)
    p, fp = _noise_points(node, points, s), footprint(deriv, len(points))
    n = _noise_at(p, fp, node.frequency, tile_period(node, s), octaves=6, seed=node.seed)
    return P.ramp(np.clip(0.5 + 0.9 * n, 0, 1), *_stops(node.colors), "linear")


@node_evaluator(T.Clouds)
def _clouds(node, s):
    points, deriv = coordinates(node, s)
    p, fp, period = _noise_points(node, points, s), footprint(deriv, len(points)), tile_period(node, s)
    frequency, _ = periodic(node.frequency, period)
    density = 0.5 + 0.7 * _noise_at(p, fp, frequency, period, octaves=6, seed=node.seed)
    edge = 0.35 * _noise_at(p, fp, frequency * 4.0, period, octaves=4, absolute=True, seed=node.seed + 1)
    threshold = 1.0 - node.coverage
    alpha = P.smoothstep(threshold - node.softness / 2, threshold + node.softness / 2, density + edge - 0.15)
    return _lerp(np.array([node.sky]), np.array([node.cloud]), alpha[:, None])


@node_evaluator(T.Bark)
def _bark(node, s):
    # Plates split by a network of narrow furrows: the zero crossings of two octaves of noise stretched
    # along v (the trunk) and bent by turbulence; |noise| small is a furrow. The plates carry fine fibres
    # along v and a broad shading.
    points, deriv = coordinates(node, s)
    p, fp, period = _noise_points(node, points, s), footprint(deriv, len(points)), tile_period(node, s)
    mult, _ = periodic((node.frequency, node.frequency / node.stretch), period)
    warp = _turbulence(p, fp, node.turbulence, node.seed, period, absolute=False)
    q = p.copy()
    q[:, 0] = q[:, 0] + node.turbulence.amplitude * warp / node.frequency
    ridge = np.abs(_noise_at(q, fp, mult, period, octaves=2, seed=node.seed + 3))
    plate = P.smoothstep(0.0, node.furrow_width, ridge) ** 0.7  # 0 in a furrow's middle, 1 on the plates
    fibres = _noise_at(q, fp, mult * np.array([6.0, 1.5]), period, octaves=3, seed=node.seed + 5)
    face = np.clip(0.85 + 0.35 * fibres, 0.4, 1.2) * (0.75 + 0.25 * plate)
    color = np.array([node.light]) * face[:, None]
    return _lerp(np.array([node.dark]), color, plate[:, None])


@node_evaluator(T.Ramp)
def _ramp(node, s):
    x = value(node.input, s)[:, 0]
    return P.ramp(np.broadcast_to(x, (len(s),)), *_stops(node.stops), node.interpolation)


@node_evaluator(T.Mix)
def _mix(node, s):
    return _lerp(value(node.a, s), value(node.b, s), value(node.factor, s)[:, :1])


@node_evaluator(T.Multiply)
def _multiply(node, s):
    a, b = _match(value(node.a, s), value(node.b, s))
    return a * b


@node_evaluator(T.Add)
def _add(node, s):
    a, b = _match(value(node.a, s), value(node.b, s))
    return a + b


@node_evaluator(T.ByMaterial)
def _by_material(node, s):
    # Each listed material's input where its faces are (only those present are evaluated).
    out = value(node.default, s)
    if s.material is None:
        return out
    present = set(np.unique(s.material).tolist())
    for name, item in node.materials.items():
        if name not in s.material_names or s.material_names.index(name) not in present:
            continue
        got = value(item, s)
        out, got = _match(out, got)
        out = np.where((s.material == s.material_names.index(name))[:, None], got, out)
    return out


@node_evaluator(T.Remap)
def _remap(node, s):
    (a, b), (c, d) = node.from_range, node.to_range
    x = value(node.input, s)
    out = c + (x - a) * (d - c) / ((b - a) or 1.0)
    return np.clip(out, min(c, d), max(c, d)) if node.clamp else out


@node_evaluator(T.Slope)
def _slope(node, s):
    if s.normal is None:
        raise TexbakeError("slope texture needs normals, which are not available here")
    w = np.asarray(node.direction, dtype=np.float64)
    w = w / (np.linalg.norm(w) or 1.0)
    alpha = np.clip(np.asarray(s.normal, dtype=np.float64) @ w, 0.0, 1.0) ** node.exponent
    return _lerp(value(node.slope, s), value(node.flat, s), alpha[:, None])


@node_evaluator(T.Image)
def _image(node, s):
    points, deriv = coordinates(node, s)
    if points.shape[1] != 2:
        raise TexbakeError("image textures need 2D coordinates (coords: uv)")
    mips = node.mipmap != "none"
    chain = texture_chain(s.base_dir / node.path, node.colorspace, s.working_space, s.ocio_config, mips, node.channels)
    wrap = (node.wrap, node.wrap) if isinstance(node.wrap, str) else node.wrap
    border = _fit_channels(np.asarray(node.border_color), chain.channels)
    duv = None if deriv is None else np.broadcast_to(deriv.reshape(-1, 4), (len(points), 4))
    return sample_image(
        chain,
        points,
        filter=node.filter,
        wrap=(Wrap(wrap[0]), Wrap(wrap[1])),
        border_color=border,
        centers=Centers.CELL if node.sample_centers == "cell" else Centers.NODE,
        clamp_overshoot=node.clamp_overshoot,
        mipmap=node.mipmap if duv is not None else "none",
        duv=duv,
        max_anisotropy=node.max_anisotropy,
    )


@node_evaluator(T.Environment)
def _environment(node, s):
    if s.normal is None:
        raise TexbakeError("environment textures need normals, which are not available here")
    n = np.asarray(s.normal, dtype=np.float64)
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
    d = n
    if node.direction == "reflect":
        v = np.asarray(node.view, dtype=np.float64)
        v = v / np.linalg.norm(v)
        d = v - 2.0 * (n @ v)[:, None] * n
    path = s.base_dir / node.path
    mtime = path.stat().st_mtime_ns if path.is_file() else 0
    latlong = node.latlong or "khronos"  # a job fills in its target's; a texture file has none
    env = _environment_map(
        str(path),
        mtime,
        node.projection,
        node.layout,
        node.convention,
        node.up,
        node.rotation,
        node.colorspace,
        s.working_space,
        s.ocio_config,
        latlong,
    )
    return env.lookup(d).astype(np.float64) * node.strength


@functools.lru_cache(maxsize=8)
def _environment_map(
    path: str,
    mtime_ns: int,
    projection: str | None,
    layout: str | None,
    convention: str,
    up: str,
    rotation: float,
    colorspace: str | None,
    working: str,
    ocio: str | None,
    latlong: str = "khronos",
):
    """An environment file, read once per process (in the working space)."""
    from texbake.envmap.tasks import load

    return load(
        path,
        projection,
        None if layout == "faces" else layout,
        up,
        rotation,
        convention,
        colorspace,
        ocio,
        working,
        latlong,
    )


def _fit_channels(rgb: np.ndarray, channels: int) -> np.ndarray:
    """An RGB color for an image of 1-4 channels (gray is the mean; alpha 0)."""
    base = rgb if channels >= 3 else np.array([rgb.mean()])
    return np.concatenate([base, np.zeros(max(channels - len(base), 0))])[:channels]


def _triplanar(node: Node, s: Samples) -> np.ndarray:
    """Blend of the node evaluated on the position's yz, zx and xy planes, weighted by |n|^sharpness."""
    if s.position is None or s.normal is None:
        raise TexbakeError("triplanar coordinates need positions and normals, which are not available here")
    p = np.asarray(s.position, dtype=np.float64)
    w = np.abs(np.asarray(s.normal, dtype=np.float64)) ** node.triplanar_sharpness
    w /= np.maximum(w.sum(axis=1, keepdims=True), 1e-30)
    flat = dataclasses.replace(node, coords="uv")
    dp = None if s.dposition is None else np.asarray(s.dposition, dtype=np.float64).reshape(-1, 2, 3)
    total = None
    for axis, (a, b) in enumerate(((1, 2), (2, 0), (0, 1))):
        duv = None if dp is None else dp[:, :, [a, b]].reshape(-1, 4)
        # Named inputs differ per plane: each plane has a cache of its own.
        plane = Samples(
            uv=p[:, [a, b]],
            position=s.position,
            normal=s.normal,
            duv=duv,
            dposition=s.dposition,
            base_dir=s.base_dir,
            named=s.named,
            working_space=s.working_space,
            ocio_config=s.ocio_config,
            time=s.time,
            _cache={},
        )
        part = evaluate_node(flat, plane) * w[:, axis : axis + 1]
        if total is None:
            total = part
        else:
            total, part = _match(total, part)
            total = total + part
    assert total is not None  # three planes
    return total


def evaluate_node(node: Node, s: Samples) -> np.ndarray:
    """(N, C) float64 values of one node (constants broadcast to N rows)."""
    if getattr(node, "tileable", False) and not s.tileable:
        s = dataclasses.replace(s, tileable=True, _cache={})  # the node and everything below it repeat
    if node.coords == "triplanar":
        return _triplanar(node, s)
    out = EVALUATORS[type(node)](node, s)
    out = np.asarray(out, dtype=np.float64)
    if out.ndim == 1:
        out = out[:, None]
    return np.broadcast_to(out, (len(s), out.shape[1]))


def evaluate(node: Node, s: Samples) -> np.ndarray:
    """(N, C) float64, contiguous: the node's values at every sample."""
    return np.ascontiguousarray(evaluate_node(node, s), dtype=np.float64)

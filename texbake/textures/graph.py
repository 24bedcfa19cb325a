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
    base_dir: Path = Path(".")
    named: dict[str, object] = field(default_factory=dict)
    working_space: str = LINEAR
    ocio_config: str | None = None
    time: float = 0.0
    """Added to every noise node's `time` (animation frames)."""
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
    dims = points.shape[1]
    # Footprints may be one row for all samples (a constant texel step).
    deriv = None if d is None else np.asarray(d, dtype=np.float64).reshape(-1, 2, dims)
    t = node.transform
    if t is not None:
        m = _rotation(t.rotate, dims) * _vec(t.scale, dims, 1.0)[None, :]  # R @ diag(scale)
        points = _affine(points, m, _vec(t.offset, dims, 0.0))
        if deriv is not None:
            deriv = deriv @ m.T
    return points, deriv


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


def _select(mask: np.ndarray, choices: list[np.ndarray]) -> np.ndarray:
    """Per-sample choice among (N|1, C) arrays by an (N,) integer mask."""
    channels = max(c.shape[1] for c in choices)
    out = np.zeros((len(mask), channels))
    for k, c in enumerate(choices):
        if c.shape[1] not in (1, channels):
            c, _ = _match(c, out)
        sel = mask == k
        out[sel] = c[sel] if c.shape[0] > 1 else c[0]
    return out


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


def _noise_points(node: Node, points: np.ndarray, s: Samples) -> np.ndarray:
    """Time as a third noise axis for 2D points, as a moving offset for 3D points."""
    time = node.time + s.time
    if points.shape[1] == 2:
        return points if time == 0 else np.column_stack([points, np.full(len(points), time)])
    return points + time


def _turbulence(points: np.ndarray, fp: np.ndarray | None, t: Any, seed: int) -> np.ndarray:
    return fractal(points * t.scale, None if fp is None else fp * t.scale, octaves=t.octaves, absolute=True, seed=seed)


@node_evaluator(T.Checker, T.Checker3D)
def _checker(node, s):
    points, _ = coordinates(node, s)
    planar = type(node) is record_type(T.Checker)  # checker3d scales per axis of its 3D points
    scale = node.scale if planar else _vec(node.scale, points.shape[1], 1.0)
    # The planar checker reads the first two coordinates of 3D points (position, normal), as tiles do.
    return _select(P.checker(points[:, :2] if planar else points, scale), [value(c, s) for c in node.colors])


@node_evaluator(T.Tiles)
def _tiles(node, s):
    points, _ = coordinates(node, s)
    return _select(
        P.tiles(points, node.scale, node.mortar).astype(int), [value(node.tile_color, s), value(node.mortar_color, s)]
    )


@node_evaluator(T.Bricks)
def _bricks(node, s):
    points, _ = coordinates(node, s)
    mask = P.bricks(points, node.scale, node.mortar, node.shift).astype(int)
    return _select(mask, [value(node.brick_color, s), value(node.mortar_color, s)])


@node_evaluator(T.CircularTiles)
def _circular(node, s):
    points, _ = coordinates(node, s)
    inside = P.circular_tiles(points, node.scale, node.radius)
    return _select((~inside).astype(int), [value(node.tile_color, s), value(node.mortar_color, s)])


@node_evaluator(T.OctagonalTiles)
def _octagonal(node, s):
    points, _ = coordinates(node, s)
    mask = P.octagonal_tiles(points, node.scale, node.corner, node.mortar)
    return _select(mask, [value(node.tile_color, s), value(node.square_color, s), value(node.mortar_color, s)])


@node_evaluator(T.Noise)
def _noise(node, s):
    points, deriv = coordinates(node, s)
    basis = {"perlin": "perlin", "value_noise": "value", "simplex": "simplex"}[node.type]
    return fractal(_noise_points(node, points, s), None, basis=basis, seed=node.seed)[:, None]


@node_evaluator(T.Fractal)
def _fractal(node, s):
    points, deriv = coordinates(node, s)
    fp = footprint(deriv, len(points)) if node.bandlimit else None
    gain = node.gain if node.gain is not None else 1.0 / node.persistence
    out = fractal(
        _noise_points(node, points, s), fp, basis=node.basis, octaves=node.octaves, lacunarity=node.lacunarity,
        gain=gain, absolute=node.type == "turbulence", seed=node.seed,
    )  # fmt: skip
    return out[:, None]


@node_evaluator(T.Marble)
def _marble(node, s):
    points, deriv = coordinates(node, s)
    p, fp = _noise_points(node, points, s), footprint(deriv, len(points))
    phase = node.frequency * p[:, 0] + node.turbulence.amplitude * _turbulence(p, fp, node.turbulence, node.seed)
    return P.ramp(0.5 + 0.5 * np.sin(2 * np.pi * phase), *_stops(node.colors), "smooth")


@node_evaluator(T.Wood)
def _wood(node, s):
    points, deriv = coordinates(node, s)
    p, fp = _noise_points(node, points, s), footprint(deriv, len(points))
    radius = np.hypot(points[:, 0] - node.center[0], points[:, 1] - node.center[1])
    k = node.rings * (radius + node.turbulence.amplitude * _turbulence(p, fp, node.turbulence, node.seed))
    late = (k - np.floor(k)) ** 4  # early wood fades gradually into a sharp dark ring
    return _lerp(np.array([node.light]), np.array([node.dark]), late[:, None])


@node_evaluator(T.Granite)
def _granite(node, s):
    points, deriv = coordinates(node, s)
    p, fp = _noise_points(node, points, s), footprint(deriv, len(points))
    n = fractal(p * node.frequency, None if fp is None else fp * node.frequency, octaves=6, seed=node.seed)
    return P.ramp(np.clip(0.5 + 0.9 * n, 0, 1), *_stops(node.colors), "linear")


@node_evaluator(T.Clouds)
def _clouds(node, s):
    points, deriv = coordinates(node, s)
    p, fp = _noise_points(node, points, s) * node.frequency, footprint(deriv, len(points))
    fpf = None if fp is None else fp * node.frequency
    density = 0.5 + 0.7 * fractal(p, fpf, octaves=6, seed=node.seed)
    edge = 0.35 * fractal(p * 4.0, None if fpf is None else fpf * 4.0, octaves=4, absolute=True, seed=node.seed + 1)
    threshold = 1.0 - node.coverage
    alpha = P.smoothstep(threshold - node.softness / 2, threshold + node.softness / 2, density + edge - 0.15)
    return _lerp(np.array([node.sky]), np.array([node.cloud]), alpha[:, None])


@node_evaluator(T.Bark)
def _bark(node, s):
    points, deriv = coordinates(node, s)
    p, fp = _noise_points(node, points, s), footprint(deriv, len(points))
    squash = np.ones(p.shape[1])
    squash[1] = 1.0 / node.stretch  # furrows run along v
    turb = _turbulence(p * squash, fp, node.turbulence, node.seed)
    phase = node.frequency * p[:, 0] + node.turbulence.amplitude * node.frequency * turb / 4
    saw = phase - np.floor(phase)
    ridge = np.sqrt(saw)  # steep furrow wall, slow rise to the ridge
    return _lerp(np.array([node.dark]), np.array([node.light]), ridge[:, None])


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
        chain, points, filter=node.filter, wrap=(Wrap(wrap[0]), Wrap(wrap[1])), border_color=border,
        centers=Centers.CELL if node.sample_centers == "cell" else Centers.NODE,
        clamp_overshoot=node.clamp_overshoot, mipmap=node.mipmap if duv is not None else "none",
        duv=duv, max_anisotropy=node.max_anisotropy,
    )  # fmt: skip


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
    env = _environment_map(str(path), mtime, node.projection, node.layout, node.convention, node.up,
                           node.rotation, node.colorspace, s.working_space, s.ocio_config)  # fmt: skip
    return env.lookup(d).astype(np.float64) * node.strength


@functools.lru_cache(maxsize=8)
def _environment_map(path: str, mtime_ns: int, projection: str | None, layout: str | None, convention: str, up: str, rotation: float,
                     colorspace: str | None, working: str, ocio: str | None):  # fmt: skip
    """An environment file, read once per process (in the working space)."""
    from texbake.envmap.tasks import load

    return load(path, projection, None if layout == "faces" else layout, up, rotation, convention, colorspace, ocio,
                working)  # fmt: skip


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
        plane = Samples(uv=p[:, [a, b]], position=s.position, normal=s.normal, duv=duv, dposition=s.dposition,
                        base_dir=s.base_dir, named=s.named, working_space=s.working_space, ocio_config=s.ocio_config,
                        time=s.time, _cache={})  # fmt: skip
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

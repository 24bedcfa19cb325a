"""Filtered environment maps: SH9 irradiance, cosine-convolved irradiance maps, GGX prefiltered mip chains
(split-sum IBL, Karis 2013), the BRDF integration LUT, and HDR clamping with sun extraction.

Radiance is scene-linear; irradiance E(n) = integral of L(w) max(n . w, 0) dw (a constant sky of
radiance L gives pi L).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from texbake.envmap import _kernels as k
from texbake.envmap.image import EnvMap, from_function

# Ramamoorthi & Hanrahan 2001: the clamped cosine's zonal coefficients A_l.
COSINE_LOBE = np.array(
    [np.pi, 2 * np.pi / 3, 2 * np.pi / 3, 2 * np.pi / 3, np.pi / 4, np.pi / 4, np.pi / 4, np.pi / 4, np.pi / 4]
)
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


def sh9(env: EnvMap) -> np.ndarray:
    """(9, C) SH coefficients of the map's radiance in world directions (basis: _kernels.sh9_basis)."""
    src = env.cell_centered()
    return k.sh9_project(
        src.proj.kernel, np.ascontiguousarray(src.faces, np.float32), np.ascontiguousarray(src.frame.T)
    )


def sh9_basis(dirs: np.ndarray) -> np.ndarray:
    """(N, 9) basis values at world directions (N, 3) (the order and constants of _kernels.sh9_basis)."""
    d = np.asarray(dirs, np.float64).reshape(-1, 3)
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    a, b, c, e = 0.4886025119029199, 1.0925484305920792, 0.31539156525252005, 0.5462742152960396
    return np.stack(
        [
            np.full_like(x, 0.28209479177387814),
            a * y,
            a * z,
            a * x,
            b * x * y,
            b * y * z,
            c * (3 * z * z - 1),
            b * x * z,
            e * (x * x - y * y),
        ],
        axis=1,
    )


def sh9_irradiance(coefficients: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(N, C) irradiance at unit normals (N, 3) from radiance SH9 coefficients (9, C)."""
    return sh9_basis(normals) @ (coefficients * COSINE_LOBE[:, None])


def irradiance_map(
    env: EnvMap, projection: str, size: int, method: str = "sh9", frame: np.ndarray | None = None, units: str = "E"
) -> EnvMap:
    """Irradiance by normal direction, as a map: E, or with `units` "E/pi" the radiance a white Lambertian
    surface reflects (the cosine-weighted mean of L), as glTF-Sample-Viewer and most engines read a
    Lambertian cube (texbake.targets, `irradiance`).

    method : `sh9` (the nine coefficients, smooth, as engines evaluate them) or `exact` (brute-force
        cosine convolution of the map, first reduced to 64 x 32 texels of lat-long: irradiance varies
        slowly, so this is exact to well under 1% away from point-like sources).
    frame : (3, 3) the output's world-to-canonical matrix (default: the input's)
    """
    frame = env.frame if frame is None else frame
    scale = 1.0 / np.pi if units == "E/pi" else 1.0
    if method == "sh9":
        c = sh9(env) * scale
        return from_function(projection, size, lambda d: sh9_irradiance(c, d), frame)
    small = env.convert("latlong", 32, np.eye(3))
    dirs, _ = small.directions(0)
    omega = small.solid_angles()[0].ravel()
    src_dirs = dirs.reshape(-1, 3)
    radiance = small.faces[0].reshape(-1, small.channels).astype(np.float64) * scale

    def convolve(normals: np.ndarray) -> np.ndarray:
        return k.convolve_cosine(np.ascontiguousarray(normals), src_dirs, radiance, omega)

    return from_function(projection, size, convolve, frame)


def irradiance_exact(env: EnvMap, normals: np.ndarray) -> np.ndarray:
    """(N, C) brute-force irradiance at normals (N, 3) over every texel of the map (a reference)."""
    src = env.cell_centered()
    omega = src.solid_angles()
    dirs = np.concatenate([src.directions(f)[0].reshape(-1, 3) for f in range(len(src.faces))])
    radiance = src.faces.reshape(-1, src.channels).astype(np.float64)
    keep = omega.ravel() > 0
    return k.convolve_cosine(
        np.ascontiguousarray(normals, np.float64),
        np.ascontiguousarray(dirs[keep]),
        np.ascontiguousarray(radiance[keep]),
        np.ascontiguousarray(omega.ravel()[keep]),
    )


# GGX ----------------------------------------------------------------------------------------


def hammersley(n: int) -> np.ndarray:
    """(n, 2) Hammersley points: (i / n, radical inverse of i in base 2)."""
    i = np.arange(n, dtype=np.uint64)
    bits = i.copy()
    bits = ((bits << np.uint64(16)) | (bits >> np.uint64(16))) & np.uint64(0xFFFFFFFF)
    bits = ((bits & np.uint64(0x55555555)) << np.uint64(1)) | ((bits & np.uint64(0xAAAAAAAA)) >> np.uint64(1))
    bits = ((bits & np.uint64(0x33333333)) << np.uint64(2)) | ((bits & np.uint64(0xCCCCCCCC)) >> np.uint64(2))
    bits = ((bits & np.uint64(0x0F0F0F0F)) << np.uint64(4)) | ((bits & np.uint64(0xF0F0F0F0)) >> np.uint64(4))
    bits = ((bits & np.uint64(0x00FF00FF)) << np.uint64(8)) | ((bits & np.uint64(0xFF00FF00)) >> np.uint64(8))
    return np.stack([i / n, bits.astype(np.float64) / 2.0**32], axis=1)


def ggx_d(alpha: float, cos_h: np.ndarray) -> np.ndarray:
    """The GGX (Trowbridge-Reitz) normal distribution D(h) for alpha = roughness^2."""
    a2 = alpha * alpha
    return a2 / (np.pi * ((a2 - 1.0) * cos_h * cos_h + 1.0) ** 2)


def ggx_samples(roughness: float, count: int, source_size: int) -> np.ndarray:
    """(K, 5) the level's importance samples about +z: local direction, weight n.l, source mip (lod).

    Half vectors follow D(h) cos(h) (Karis 2013) with N = V; pdf(l) = D(h) / 4. Each sample reads the
    source mip whose texels match its share of solid angle (Krivanek & Colbert 2008, plus 1 level).
    """
    alpha = max(roughness * roughness, 1e-6)
    u = hammersley(count)
    phi = 2 * np.pi * u[:, 1]
    cos_h = np.sqrt((1 - u[:, 0]) / (1 + (alpha * alpha - 1) * u[:, 0]))
    sin_h = np.sqrt(1 - cos_h * cos_h)
    h = np.stack([sin_h * np.cos(phi), sin_h * np.sin(phi), cos_h], axis=1)
    l = 2 * cos_h[:, None] * h - np.array([0.0, 0.0, 1.0])  # reflect v = n = +z about h  # noqa: E741
    keep = l[:, 2] > 0
    pdf = ggx_d(alpha, cos_h[keep]) / 4
    omega_s = 1.0 / (count * pdf)
    omega_p = 4 * np.pi / (6 * source_size * source_size)
    lod = np.maximum(0.5 * np.log2(omega_s / omega_p) + 1.0, 0.0)
    return np.ascontiguousarray(np.column_stack([l[keep], l[keep, 2], lod]))


ROUGHNESS_MAPPINGS = ("linear", "quadratic", "filament", "unity")
"""How a GGX chain's levels map to perceptual roughness r, with t = level / (levels - 1) (the lod a
shader reads, over the last level): `linear` r = t (glTF-Sample-Viewer, Godot); `quadratic` r = t^2;
`filament` t = r (2 - r) (Filament's perceptualRoughnessToLod); `unity` t = r (1.7 - 0.7 r) (Unity's
PerceptualRoughnessToMipmapLevel). texbake.targets names the sources."""


def roughness_of(level: int, levels: int, mapping: str = "linear") -> float:
    """Perceptual roughness of mip `level` of `levels` under `mapping` (ROUGHNESS_MAPPINGS)."""
    t = level / max(levels - 1, 1)
    if mapping == "linear":
        return t
    if mapping == "quadratic":
        return t * t
    if mapping == "filament":
        return 1.0 - float(np.sqrt(max(1.0 - t, 0.0)))  # inverse of t = r (2 - r)
    if mapping == "unity":
        return (1.7 - float(np.sqrt(max(2.89 - 2.8 * t, 0.0)))) / 1.4  # inverse of t = r (1.7 - 0.7 r)
    raise ValueError(f"unknown roughness mapping '{mapping}' (choose from {', '.join(ROUGHNESS_MAPPINGS)})")


def ggx_chain(
    env: EnvMap, size: int, samples: int = 1024, mapping: str = "linear", levels: int | None = None
) -> list[EnvMap]:
    """Prefiltered cube levels size, size / 2, ... 1 (or `levels` of them); level 0 is the map itself."""
    cube = env if env.projection == "cube" and env.size == size else env.convert("cube", size)
    rgb = cube.faces if cube.channels == 3 else np.repeat(cube.faces[..., :1], 3, axis=3)
    count = levels or int(math.log2(size)) + 1
    # Source mips, padded across the cube's edges.
    mips = [np.ascontiguousarray(rgb, np.float32)]
    while mips[-1].shape[1] > 1:
        f = mips[-1]
        s2 = f.shape[1] // 2
        mips.append(f.reshape(6, s2, 2, s2, 2, -1).mean(axis=(2, 4), dtype=np.float64).astype(np.float32))
    padded = [k.pad_faces(k.CUBE, np.ascontiguousarray(m)).ravel() for m in mips]
    buf = np.concatenate(padded)
    offsets = np.cumsum([0] + [len(p) for p in padded[:-1]]).astype(np.int64)
    sizes = np.array([m.shape[1] for m in mips], np.int64)
    out = [cube]
    for level in range(1, count):
        r = roughness_of(level, count, mapping)
        table = ggx_samples(r, samples, size)
        faces = k.ggx_filter(buf, offsets, sizes, max(size >> level, 1), table)
        out.append(EnvMap("cube", faces if cube.channels == 3 else faces[..., :1], cube.frame))
    return out


def ggx_reference(env: EnvMap, roughness: float, normals: np.ndarray) -> np.ndarray:
    """(N, C) brute force of the prefiltered value: sum of L D(h) (n . l) over all texels / sum of D (n . l)."""
    src = env.cell_centered()
    alpha = max(roughness * roughness, 1e-6)
    omega = src.solid_angles().ravel()
    dirs = np.concatenate([src.directions(f)[0].reshape(-1, 3) for f in range(len(src.faces))])
    radiance = src.faces.reshape(-1, src.channels).astype(np.float64)
    out = []
    for n in np.asarray(normals, np.float64):
        cos_l = dirs @ n
        h = dirs + n
        h /= np.linalg.norm(h, axis=1, keepdims=True) + 1e-30
        w = ggx_d(alpha, np.clip(h @ n, 0, 1)) * np.maximum(cos_l, 0) * omega
        out.append((radiance * w[:, None]).sum(0) / w.sum())
    return np.array(out)


def brdf_lut(size: int = 128, samples: int = 1024, rows: str = "roughness_down") -> np.ndarray:
    """(size, size, 2) split-sum scale and bias of F0 (Karis 2013), height-correlated Smith visibility.

    Column i: n.v = (i + 0.5) / size. Row j (top first): roughness (j + 0.5) / size with `rows`
    "roughness_down", as glTF-Sample-Viewer's lut_ggx.png (its shader reads vec2(NdotV, roughness) with
    row 0 at t = 0); 1 - (j + 0.5) / size with "roughness_up".
    """
    u = hammersley(samples)
    phi = 2 * np.pi * u[:, 1]
    c = ((np.arange(size) + 0.5) / size)[:, None]  # n.v per column, against every sample
    v_x = np.sqrt(1 - c * c)
    out = np.zeros((size, size, 2))
    for j in range(size):
        rough = (j + 0.5) / size if rows == "roughness_down" else 1.0 - (j + 0.5) / size
        a2 = rough**4  # alpha^2 = roughness^4
        cos_h = np.sqrt((1 - u[:, 0]) / (1 + (a2 - 1) * u[:, 0]))
        hx = np.sqrt(1 - cos_h**2) * np.cos(phi)
        vh = v_x * hx + c * cos_h
        lz = 2 * vh * cos_h - c
        ok = lz > 0
        nl, vh = np.where(ok, lz, 1.0), np.maximum(vh, 0)
        vis = 0.5 / (nl * np.sqrt(c * c * (1 - a2) + a2) + c * np.sqrt(nl * nl * (1 - a2) + a2))
        g = np.where(ok, vis * 4 * nl * vh / cos_h, 0.0)  # visibility over the pdf D nh / (4 vh), times n.l
        fc = (1 - vh) ** 5
        out[j, :, 0] = ((1 - fc) * g).sum(axis=1) / samples
        out[j, :, 1] = (fc * g).sum(axis=1) / samples
    return out.astype(np.float32)


# HDR ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Sun:
    """What `extract_sun` took out of a map: a directional light keeping its energy.

    direction : (3,) unit world direction toward the sun; irradiance : (C,) at normal incidence, W/m^2;
    solid_angle : steradians of the texels taken; texels : how many.
    """

    direction: tuple[float, float, float]
    irradiance: tuple[float, ...]
    solid_angle: float
    texels: int


def clamp(env: EnvMap, maximum: float) -> EnvMap:
    """Every channel limited to `maximum` (energy above it is lost)."""
    return EnvMap(env.projection, np.minimum(env.faces, np.float32(maximum)), env.frame, env.border)


def extract_sun(env: EnvMap, threshold: float) -> tuple[EnvMap, Sun | None]:
    """Texels brighter than `threshold` (luminance) set to it; their excess becomes a Sun (no energy lost)."""
    src = env.cell_centered()
    lum = src.faces[..., :3] @ LUMINANCE[: src.channels] if src.channels >= 3 else src.faces[..., 0]
    hot = lum > threshold
    if not hot.any():
        return env, None
    scale = np.where(hot, threshold / np.maximum(lum, 1e-30), 1.0)[..., None]
    excess = src.faces * (1 - scale)
    omega = src.solid_angles()[..., None]
    dirs = np.stack([src.directions(f)[0] for f in range(len(src.faces))])
    energy = (excess * omega).reshape(-1, src.channels)
    weight = energy[:, :3] @ LUMINANCE if src.channels >= 3 else energy[:, 0]
    d = (dirs.reshape(-1, 3) * weight[:, None]).sum(0)
    d /= np.linalg.norm(d)
    sun = Sun(
        (float(d[0]), float(d[1]), float(d[2])),
        tuple(float(x) for x in energy.sum(0)),
        float((omega[..., 0] * hot).sum()),
        int(hot.sum()),
    )
    return EnvMap(src.projection, (src.faces * scale).astype(np.float32), src.frame), sun

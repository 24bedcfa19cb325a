"""Environment probes: the radiance arriving at a point of the scene from every direction, ray-traced.

Each probe texel averages `samples` rays from `at` through jittered points of the texel. A ray that
misses sees the skies; one that hits a surface sees its emission plus albedo / pi times the
irradiance there, path-traced exactly as light maps trace it (texbake.bake.lightmap): the same
lights, next-event estimation, bounces and Russian roulette. Point, spot, sun and area lights are
sampled by surfaces and not seen directly (as in light maps: they have no geometry).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from texbake.bake.lightmap import PATHS_PER_BATCH, SceneShading, scene_lights, trace_irradiance
from texbake.config.envmaps import ProbeSpec
from texbake.envmap.image import EnvMap
from texbake.envmap.projections import PROJECTIONS, face_shape, frame, to_world
from texbake.process import raise_if_stopped
from texbake.raytrace.rng import path_keys, uniform
from texbake.raytrace.scene import RayScene


def bake_probe(
    spec: ProbeSpec,
    scene: RayScene,
    shading: SceneShading,
    lights: list,
    base_dir: Path = Path("."),
    working: str = "lin_rec709",
    ocio: str | None = None,
    world_to_map: np.ndarray | None = None,
) -> EnvMap:
    """The probe's radiance map (F, H, W, 3) in its projection, in the frame `world_to_map` (3, 3) (default:
    OpenGL's cube convention, a lat-long in the khronos orientation)."""
    proj = PROJECTIONS[spec.projection]
    nf, h, w = face_shape(proj, spec.size)
    if world_to_map is None:
        world_to_map = frame("y", 0.0, "opengl", spec.projection)
    direct, skies = scene_lights(lights, base_dir, working, ocio)
    at = np.asarray(spec.at, np.float64)
    texels = nf * h * w
    radiance = np.zeros((texels, 3))
    per_batch = max(1, PATHS_PER_BATCH // spec.samples)
    for start in range(0, texels, per_batch):
        raise_if_stopped()
        index = np.arange(start, min(start + per_batch, texels))
        keys = path_keys(spec.seed, index, spec.samples)
        jitter = uniform(keys, 0, 2)
        texel = np.repeat(index, spec.samples)
        face, rest = np.divmod(texel, h * w)
        row, col = np.divmod(rest, w)
        canonical, on_map = to_world(proj, face, (col + jitter[:, 0]) / w, (row + jitter[:, 1]) / h)
        wi = canonical @ world_to_map  # canonical -> world (row vectors)
        values = np.zeros((len(wi), 3))
        hits = scene.intersect(np.broadcast_to(at, wi.shape).copy(), wi)
        miss = ~hits.hit
        for sky in skies:
            values[miss] += sky.radiance(wi[miss])
        hit = np.flatnonzero(hits.hit)
        if len(hit):
            f, bary = hits.face[hit], hits.bary[hit].astype(np.float64)
            p, n, ng = shading.hit_frame(f, bary, wi[hit])
            args = (hits.mesh[hit], f, bary, p, n)
            # Each hit gets one light-map path of its own (its index: the ray's, past every probe ray).
            e = trace_irradiance(
                p,
                n,
                ng,
                texels * spec.samples + start * spec.samples + hit,
                scene,
                shading,
                direct,
                skies,
                samples=1,
                bounces=spec.bounces,
                russian_roulette=spec.russian_roulette,
                seed=spec.seed,
            ).irradiance
            values[hit] = shading.albedo(*args) / np.pi * e
            if shading.emissive:
                values[hit] += shading.emission(*args)
        values *= on_map[:, None]
        radiance[index] = values.reshape(-1, spec.samples, 3).mean(axis=1)
    return EnvMap(proj.name, radiance.reshape(nf, h, w, 3).astype(np.float32), world_to_map)

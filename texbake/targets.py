"""Engine targets: every convention that differs between the consumers of texbake's files, in one table.

A job's `target:` (and `--target` on the commands that write such files) picks a column; the default
is glTF, as Khronos' viewers and tools read it. Each value names the consumer's source it was read
from (`docs/targets.md` is generated from this table), so a row can be checked against the engine.

Imports nothing heavy: the config schema reads the target names.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

TARGETS = ("gltf", "filament", "unity", "unreal", "godot")
"""Engine target names; the first is the default."""


@dataclass(frozen=True)
class Convention:
    """One convention: its value per target and where each value was read.

    Attributes
    ----------
    name : str
        As the docs name it.
    meaning : str
        What the values mean.
    values : dict
        target -> value.
    sources : dict
        target -> the consumer's file and function (or spec section) the value was read from.
    """

    name: str
    meaning: str
    values: dict[str, str]
    sources: dict[str, str]


def _all(value: str) -> dict[str, str]:
    return dict.fromkeys(TARGETS, value)


CONVENTIONS: dict[str, Convention] = {
    c.name: c
    for c in (
        Convention(
            "normal_y",
            "Tangent-space normal maps' green channel: `opengl` (+Y, bitangent up) or `directx` (-Y).",
            {**_all("opengl"), "unreal": "directx"},
            {
                "gltf": "glTF 2.0 spec, 3.9.3 (normalTexture: green maps to +Y, bitangent = cross(normal, tangent.xyz) * w)",
                "filament": "Filament materials docs, `normal` property (OpenGL tangent space, +Y up)",
                "unity": "Unity manual, Normal map import (OpenGL +Y; `Flip Green Channel` for DirectX maps)",
                "unreal": "UE docs, Normal Map texture settings (DirectX -Y; `Flip Green Channel` for OpenGL maps)",
                "godot": "Godot docs, StandardMaterial3D normal map (OpenGL +Y)",
            },
        ),
        Convention(
            "float_normals",
            "How float files (EXR, half TX) store unit vectors: `n*0.5+0.5` or `raw` n. Integer and GPU files "
            "always hold n * 0.5 + 0.5.",
            _all("n*0.5+0.5"),
            dict.fromkeys(
                TARGETS,
                "Blender source/blender/render/intern/bake.cc `normal_compress` (0.5 n + 0.5 in float images "
                "too), as Substance and Marmoset bake float normal maps",
            ),
        ),
        Convention(
            "roughness_lod",
            "Which MIP level of a prefiltered GGX chain of L levels a perceptual roughness r reads (the "
            "`roughness_mapping` texbake prefilters with): `linear` r (L - 1), `filament` r (2 - r) (L - 1), "
            "`unity` r (1.7 - 0.7 r) (L - 1).",
            {**_all("linear"), "filament": "filament", "unity": "unity"},
            {
                "gltf": "KhronosGroup/glTF-Sample-Viewer source/Renderer/shaders/ibl.glsl `getIBLRadianceGGX`: "
                "lod = roughness * (u_MipCount - 1)",
                "filament": "google/filament shaders/src/light_indirect.fs `perceptualRoughnessToLod`: "
                "iblRoughnessOneLevel * r * (2 - r)",
                "unity": "Unity-Technologies/Graphics com.unity.render-pipelines.core ShaderLibrary/"
                "ImageBasedLighting.hlsl `PerceptualRoughnessToMipmapLevel`: r (1.7 - 0.7 r) * maxMipLevel",
                "unreal": "not read: Unreal Engine's source is open only to Epic's GitHub organisation, not stored "
                "here (its ComputeReflectionCaptureMipFromRoughness maps roughness logarithmically): texbake "
                "writes the linear chain",
                "godot": "godotengine/godot servers/rendering/renderer_rd/shaders/forward_clustered/"
                "scene_forward_clustered.glsl: textureLod(reflection_atlas, ..., roughness * MAX_ROUGHNESS_LOD)",
            },
        ),
        Convention(
            "impostor_frames",
            "Where an octahedral impostor's N x N frames sit on its octahedral square: `vertices` (frame (i, j) "
            "at s = i / (N - 1), t = j / (N - 1): the square's corners and, for hemi-octahedral atlases, the "
            "horizon are frames) or `centers` (s = (i + 1/2) / N).",
            _all("vertices"),
            dict.fromkeys(
                TARGETS,
                "Amplify Impostors AmplifyImpostor.cs (octahedron frames: OctahedronToVector((x / (hframes - 1)) "
                "* 2 - 1, (y / (vframes - 1)) * 2 - 1)), as UE's ImpostorBaker grids its frames",
            ),
        ),
        Convention(
            "brdf_lut_rows",
            "Split-sum BRDF LUT orientation: `roughness_down` (image row 0, the top, is roughness 0; "
            "x is N.V) or `roughness_up`.",
            _all("roughness_down"),
            dict.fromkeys(
                TARGETS,
                "KhronosGroup/glTF-Sample-Viewer assets/images/lut_ggx.png read by ibl.glsl "
                "texture(u_GGXLUT, vec2(NdotV, roughness)) with no Y flip (row 0 at t = 0); "
                "KhronosGroup/glTF-IBL-Sampler writes the same",
            ),
        ),
        Convention(
            "latlong",
            "Which direction a lat-long (equirectangular) file's center looks along, read and written: `khronos` "
            "(+X at u = 0.5, +Z at u = 0.75, +Y at the top row) or `oiio` (+Z at the center, OIIO's and "
            "RenderMan's). Inputs default to `khronos` too (`latlong:` of an input, `--in-latlong`).",
            {**_all("khronos"), "filament": "oiio", "godot": "oiio"},
            {
                "gltf": "KhronosGroup/glTF-IBL-Sampler lib/shaders/filter.frag `dirToUV`: u = 0.5 + atan(dir.z, "
                "dir.x) / 2 pi, v = 1 - acos(dir.y) / pi; three.js src/renderers/shaders/ShaderChunk/common.glsl.js "
                "`equirectUv` (the same u)",
                "filament": "google/filament libs/ibl/src/CubemapUtils.cpp `equirectangularToCubemap` reads u = "
                "0.5 + atan2(x, z) / 2 pi into OpenGL's table (Cubemap.h `getDirectionFor`), then cmgen mirrors x "
                "by default (`--no-mirror` turns it off; filament PR #285, issue #2248) and "
                "shaders/src/light_indirect.fs `prefilteredRadiance` samples with the world reflection vector: "
                "u = 0.5 - atan2(x, z) / 2 pi in the world, +Z at the center, OIIO's",
                "unity": "Unity built-in shaders DefaultResourcesExtra/Skybox-Panoramic.shader `ToRadialCoords`: u = 0.5 - atan2(z, x) "
                "/ 2 pi in Unity's left-handed frame (z flipped from glTF's): the same image as glTF's",
                "unreal": "not read: Unreal Engine's source is open only to Epic's GitHub organisation, not stored "
                "here; texbake writes glTF's",
                "godot": "godotengine/godot servers/rendering/renderer_rd/shaders/environment/sky.glsl `main`: "
                "panorama_coords = (atan(x, -z) mod 2 pi, acos(y)) / (2 pi, pi): -Z at u = 0, +Z at the center, "
                "as OIIO's (Godot's frame is glTF's)",
            },
        ),
        Convention(
            "cube_faces",
            "The cube convention (face table and handedness, docs/envmaps.md) of cube files other than KTX2 "
            "(KTX2 cubes always hold OpenGL's and Vulkan's table, as the KTX2 spec defines).",
            {**_all("opengl"), "unity": "unity", "unreal": "unreal"},
            {
                "gltf": "KhronosGroup/glTF-IBL-Sampler lib/shaders/filter.frag `uvToXYZ` (OpenGL's face table, "
                "unmirrored); glTF-Sample-Viewer samples its cubes with world directions",
                "filament": "google/filament libs/ibl/include/ibl/Cubemap.h `Cubemap::getDirectionFor`: +X s -> -z, "
                "t -> -y; +Y s -> +x, t -> +z; ... -Z s -> -x, t -> -y (OpenGL's table)",
                "unity": "Unity's left-handed +Y-up frame: z flips between the handednesses (texbake "
                "envmap/projections.py CONVENTIONS['unity'])",
                "unreal": "Unreal's left-handed +Z-up frame, X forward (CONVENTIONS['unreal'])",
                "godot": "godotengine/godot servers/rendering/renderer_rd/environment/sky.cpp: its radiance cube is an "
                "RD::TEXTURE_TYPE_CUBE of 6 layers in Vulkan's order (+X -X +Y -Y +Z -Z, `view_normals`), and "
                "scene_forward_clustered.glsl samples it with world directions (samplerCube): Vulkan's face "
                "table, OpenGL's, in Godot's +Y-up right-handed frame (glTF's)",
            },
        ),
        Convention(
            "irradiance",
            "What an irradiance (Lambertian) map stores: `E/pi` (the outgoing radiance of a white "
            "Lambertian surface, cosine-weighted mean of L) or `E`.",
            _all("E/pi"),
            {
                "gltf": "KhronosGroup/glTF-Sample-Viewer ibl.glsl `getDiffuseLight` (diffuse = irradiance * "
                "baseColor, no 1/pi); glTF-IBL-Sampler's Lambertian filter",
                "filament": "google/filament shaders/src/light_indirect.fs `evaluateIBL`: Fd = diffuseColor * "
                'diffuseIrradiance(n) * ... ("Fd_Lambert() is baked in the SH below")',
                "unity": "Unity built-in shaders CGIncludes/UnityStandardBRDF.cginc `BRDF1_Unity_PBS`: diffColor * "
                "(gi.diffuse + ...), no 1/pi on the ambient term",
                "unreal": "not read: Unreal Engine's source is open only to Epic's GitHub organisation, not stored "
                "here; E/pi as glTF",
                "godot": "godotengine/godot 3.x drivers/gles2/shaders/scene.glsl: env_ambient = textureCubeLod("
                "radiance_map, ambient_dir, RADIANCE_MAX_LOD), then ambient_light *= albedo: a radiance (Godot "
                "makes that map from its sky), no 1/pi on the ambient term",
            },
        ),
    )
}
"""Every convention by name."""


def value(convention: str, target: str) -> str:
    """The value of `convention` for `target`."""
    return CONVENTIONS[convention].values[target]


def float_vectors(spec: Any, target: str) -> str:
    """How float files store a map's unit vectors: the map's `float_encoding`, else the target's."""
    own = getattr(spec, "float_encoding", None)
    if own is not None:
        return "n*0.5+0.5" if own == "unorm" else "raw"
    return value("float_normals", target)


def table_markdown() -> str:
    """docs/targets.md: one table per convention, its value and source per target."""
    lines: list[str] = [
        "# Engine targets",
        "",
        "<!-- Generated from texbake/targets.py by `python -m texbake.config.docs targets`; do not edit. -->",
        "",
        "A job's `target:` picks the column (default `gltf`). Each value names the consumer source it was",
        "read from.",
        "",
    ]
    for c in CONVENTIONS.values():
        lines += [f"## `{c.name}`", "", c.meaning, "", "| target | value | read from |", "|---|---|---|"]
        lines += [f"| {t} | `{c.values[t]}` | {c.sources[t]} |" for t in TARGETS]
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"

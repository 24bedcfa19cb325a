"""Blender Cycles bakes the Cornell light maps: the peer of bench/bench_lightmap.py.

Run by a Python that has Blender's `bpy` module (`pip install bpy==4.5.0` into a separate Python 3.11
environment) or by Blender itself (`blender -b --python-exit-code 1 -P cycles_lightmap.py -- SPEC`).
SPEC is a JSON file written by bench_lightmap.py:

    {"meshes": [{"name", "obj", "albedo": [r, g, b]}], "light": {"center", "edge_u", "edge_v", "radiance":
     [r, g, b]}, "resolution", "margin", "samples", "bounces", "seed", "threads", "output"}

Every mesh is the OBJ texbake wrote with its bake UVs, so both bake the same texels. The rect light
becomes an area light of the same size and radiance; Cycles' diffuse light pass (direct + indirect, no
color) is outgoing radiance over albedo, E / pi, so it is scaled by pi into irradiance. The maps are
written to `output` (.npz, one (H, W, 3) float32 array per mesh, row 0 at the top as texbake's) and the
bake's seconds are printed as `cycles-bake-seconds <s>`.
"""

from __future__ import annotations

import json
import math
import sys
import time

import bpy
import numpy as np
from mathutils import Matrix, Vector


def _spec() -> dict:
    args = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:]
    with open(args[0], encoding="utf-8") as f:
        return json.load(f)


def _material(name: str, albedo: list[float], image: bpy.types.Image) -> bpy.types.Material:
    """A Lambertian material whose active image node is the bake target."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    nodes.clear()
    bsdf = nodes.new("ShaderNodeBsdfDiffuse")
    bsdf.inputs["Color"].default_value = (*albedo, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.0
    out = nodes.new("ShaderNodeOutputMaterial")
    mat.node_tree.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    node = nodes.new("ShaderNodeTexImage")
    node.image = image
    nodes.active = node
    node.select = True
    return mat


def _area_light(light: dict) -> bpy.types.Object:
    """The rect light (edge_u x edge_v is the side it lights) as an area light facing the same way."""
    u, v = Vector(light["edge_u"]), Vector(light["edge_v"])
    data = bpy.data.lights.new("rect", "AREA")
    data.shape = "RECTANGLE"
    data.size, data.size_y = u.length, v.length
    radiance = light["radiance"]
    peak = max(radiance)
    data.color = [c / peak for c in radiance]
    # Power from the wanted radiance: Cycles' area light of power P and area A emits P / (pi A), so
    # power_per_radiance is pi (bench_lightmap.py's POWER_PER_RADIANCE, calibrated on direct light).
    data.energy = peak * light["power_per_radiance"] * u.length * v.length
    data.cycles.cast_shadow = True
    obj = bpy.data.objects.new("rect", data)
    # Local x along edge_u, local y along edge_v, and the light shines along local -z = edge_u x edge_v.
    x, y = u.normalized(), v.normalized()
    z = -(x.cross(y)).normalized()
    y = z.cross(x)
    rot = Matrix((x, y, z)).transposed().to_4x4()
    obj.matrix_world = Matrix.Translation(Vector(light["center"])) @ rot
    bpy.context.scene.collection.objects.link(obj)
    return obj


def main() -> int:
    spec = _spec()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    cycles = scene.cycles
    cycles.device = "CPU"
    cycles.samples = spec["samples"]
    cycles.use_adaptive_sampling = False  # every texel gets all its samples (on by default, it stops early)
    cycles.seed = spec["seed"]
    cycles.use_denoising = False
    cycles.max_bounces = cycles.diffuse_bounces = spec["bounces"]
    cycles.glossy_bounces = cycles.transmission_bounces = cycles.volume_bounces = 0
    cycles.transparent_max_bounces = 0
    cycles.sample_clamp_direct = cycles.sample_clamp_indirect = 0.0
    cycles.caustics_reflective = cycles.caustics_refractive = False
    cycles.light_sampling_threshold = 0.0  # never skip a light sample
    scene.render.threads_mode = "FIXED"
    scene.render.threads = spec["threads"]
    world = bpy.data.worlds.new("black")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene.world = world

    res = spec["resolution"]
    images = {}
    for m in spec["meshes"]:
        bpy.ops.wm.obj_import(filepath=m["obj"], forward_axis="Y", up_axis="Z")  # coordinates as they are
        obj = bpy.context.selected_objects[0]
        obj.name = m["name"]
        image = bpy.data.images.new(m["name"], res, res, float_buffer=True, alpha=False)
        image.colorspace_settings.name = "Non-Color"
        obj.data.materials.clear()
        obj.data.materials.append(_material(m["name"], m["albedo"], image))
        images[m["name"]] = image
    _area_light(spec["light"])

    bake = scene.render.bake
    bake.use_pass_direct = bake.use_pass_indirect = True
    bake.use_pass_color = False
    bake.margin = spec["margin"]
    bake.margin_type = "EXTEND"
    bake.target = "IMAGE_TEXTURES"
    bpy.ops.object.select_all(action="DESELECT")
    meshes = [o for o in scene.objects if o.type == "MESH"]
    for o in meshes:
        o.select_set(True)
    bpy.context.view_layer.objects.active = meshes[0]

    start = time.perf_counter()
    bpy.ops.object.bake(type="DIFFUSE", pass_filter={"DIRECT", "INDIRECT"}, use_clear=True, margin=spec["margin"])
    seconds = time.perf_counter() - start
    print(f"cycles-bake-seconds {seconds:.3f}", flush=True)

    maps = {}
    for name, image in images.items():
        px = np.empty(res * res * 4, np.float32)
        image.pixels.foreach_get(px)
        # Blender's rows run bottom-up; the diffuse light pass is E / pi.
        maps[name] = (px.reshape(res, res, 4)[::-1, :, :3] * math.pi).astype(np.float32)
    np.savez(spec["output"], **maps)
    return 0


if __name__ == "__main__":
    sys.exit(main())

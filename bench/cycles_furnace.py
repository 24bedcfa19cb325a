"""Cycles' furnace: a closed box (normals inward) of albedo 0.5 that emits radiance 1 everywhere.

Irradiance on its walls with b bounces is E / pi = sum over k = 0..b of 0.5^k, texbake's bounce
convention (tests/test_lightmap.py's furnace tests check texbake against it). Run by a Python with
Blender's `bpy` (`pip install bpy==4.5.0` into its own Python 3.11):

    PYTHON_WITH_BPY bench/cycles_furnace.py -- 0 1 2 4

prints Cycles' E / pi per bounce count against that sum (Blender 4.5 here: within 0.015% for 0, 1, 2
and 4 bounces at 512 samples), so the two renderers count bounces and end paths alike.
"""

from __future__ import annotations

import sys

import bpy
import numpy as np

ALBEDO = 0.5
SIZE = 32


def furnace(bounces: int) -> float:
    """Mean E / pi over the box's texels, baked by Cycles with `bounces`."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    cycles = scene.cycles
    cycles.device, cycles.samples = "CPU", 512
    cycles.use_adaptive_sampling = cycles.use_denoising = False
    cycles.max_bounces = cycles.diffuse_bounces = bounces
    cycles.glossy_bounces = cycles.transmission_bounces = cycles.transparent_max_bounces = 0
    cycles.sample_clamp_direct = cycles.sample_clamp_indirect = cycles.light_sampling_threshold = 0.0
    world = bpy.data.worlds.new("black")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene.world = world
    bpy.ops.mesh.primitive_cube_add(size=2)
    box = bpy.context.active_object
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.flip_normals()
    bpy.ops.uv.smart_project()
    bpy.ops.object.mode_set(mode="OBJECT")
    # Diffuse plus emission 1 on every wall; the active image node is the bake target.
    material = bpy.data.materials.new("wall")
    material.use_nodes = True
    nodes, links = material.node_tree.nodes, material.node_tree.links
    nodes.clear()
    diffuse = nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Color"].default_value = (ALBEDO, ALBEDO, ALBEDO, 1.0)
    emission = nodes.new("ShaderNodeEmission")
    emission.inputs["Strength"].default_value = 1.0
    both = nodes.new("ShaderNodeAddShader")
    out = nodes.new("ShaderNodeOutputMaterial")
    links.new(diffuse.outputs[0], both.inputs[0])
    links.new(emission.outputs[0], both.inputs[1])
    links.new(both.outputs[0], out.inputs[0])
    image = bpy.data.images.new("bake", SIZE, SIZE, float_buffer=True)
    image.colorspace_settings.name = "Non-Color"
    target = nodes.new("ShaderNodeTexImage")
    target.image = image
    nodes.active = target
    box.data.materials.append(material)
    bake = scene.render.bake
    bake.use_pass_direct = bake.use_pass_indirect = True
    bake.use_pass_color = False
    bpy.ops.object.bake(type="DIFFUSE", pass_filter={"DIRECT", "INDIRECT"}, margin=0)
    pixels = np.empty(SIZE * SIZE * 4, np.float32)
    image.pixels.foreach_get(pixels)
    red = pixels.reshape(-1, 4)[:, 0]
    return float(red[red > 0].mean())  # the diffuse light pass is E / pi


def main() -> int:
    counts = [int(a) for a in sys.argv[sys.argv.index("--") + 1 :]] if "--" in sys.argv else [0, 1, 2, 4]
    for b in counts:
        expected = sum(ALBEDO**k for k in range(b + 1))
        got = furnace(b)
        print(f"Cycles furnace, {b} bounces: E/pi {got:.5f}, expected {expected:.5f} (ratio {got / expected:.5f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

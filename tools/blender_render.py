"""Render a GLB in Blender's Cycles under a lat-long world, with the camera tools/three_render.html places.

Run with the bpy wheel's Python: `python blender_render.py scene.glb sky.exr out.png --size 256
--view=1,0.3,0.6 --fov 40 --samples 64` (or `blender -b --python blender_render.py -- ...`). A reference for the browser render (tests/test_browser.py): Blender's
glTF importer and world mapping (equirectangular, +X at the image's center, as glTF's IBL tools read it).
"""

from __future__ import annotations

import argparse
import math
import sys

import bpy
from mathutils import Vector


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("glb")
    ap.add_argument("sky")
    ap.add_argument("out")
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--view", default="0,0,1")
    ap.add_argument("--fov", type=float, default=40.0)
    ap.add_argument("--samples", type=int, default=64)
    args = ap.parse_args(sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:])

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    bpy.ops.import_scene.gltf(filepath=args.glb)

    # The world: the lat-long, as Blender's environment texture maps it.
    world = bpy.data.worlds.new("sky")
    scene.world = world
    world.use_nodes = True  # still needed by Blender 4.x
    nodes, links = world.node_tree.nodes, world.node_tree.links
    env = nodes.new("ShaderNodeTexEnvironment")
    env.image = bpy.data.images.load(args.sky)
    links.new(env.outputs["Color"], nodes["Background"].inputs["Color"])

    # The camera of three_render.html: glTF (x, y, z) is Blender (x, -z, y).
    points = [o.matrix_world @ Vector(c) for o in scene.objects if o.type == "MESH" for c in o.bound_box]
    lo = Vector([min(p[i] for p in points) for i in range(3)])
    hi = Vector([max(p[i] for p in points) for i in range(3)])
    center, radius = (lo + hi) / 2, (hi - lo).length / 2
    vx, vy, vz = (float(v) for v in args.view.split(","))
    view = Vector((vx, -vz, vy)).normalized()
    cam_data = bpy.data.cameras.new("cam")
    cam_data.angle = math.radians(args.fov)
    cam_data.clip_start, cam_data.clip_end = radius / 100, radius * 100
    cam = bpy.data.objects.new("cam", cam_data)
    scene.collection.objects.link(cam)
    cam.location = center + view * (radius / math.sin(math.radians(args.fov / 2)) * 1.05)
    cam.rotation_euler = (center - cam.location).to_track_quat("-Z", "Y").to_euler()
    scene.camera = cam

    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = args.samples
    scene.cycles.use_denoising = False
    scene.cycles.seed = 0
    scene.render.resolution_x = scene.render.resolution_y = args.size
    scene.render.resolution_percentage = 100
    scene.view_settings.view_transform = "Standard"  # sRGB out, no tone curve, as three.js's NoToneMapping
    scene.view_settings.look = "None"
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = args.out
    bpy.ops.render.render(write_still=True)


if __name__ == "__main__":
    main()

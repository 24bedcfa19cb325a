"""Blender's own MikkTSpace tangents of an OBJ, for tests/test_tangents.py (Blender has no numpy).

usage: blender -b --python blender_tangents.py -- MESH.obj OUT.bin
   or: PYTHON_WITH_BPY blender_tangents.py -- MESH.obj OUT.bin
OUT: float32 loop tangents (L, 3), bitangent signs (L,), loop normals (L, 3); int32 loop vertex
indices (L,); float32 vertex positions (V, 3); float32 loop UVs (L, 2).
"""

import array
import sys

import bpy


def values(collection, attribute: str, per_item: int, typecode: str = "f") -> array.array:
    out = array.array(typecode, [0]) * (len(collection) * per_item)
    collection.foreach_get(attribute, out)
    return out


src, dst = sys.argv[sys.argv.index("--") + 1 :]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.wm.obj_import(filepath=src)
mesh = bpy.context.selected_objects[0].data
mesh.calc_tangents()
with open(dst, "wb") as f:
    values(mesh.loops, "tangent", 3).tofile(f)
    values(mesh.loops, "bitangent_sign", 1).tofile(f)
    values(mesh.loops, "normal", 3).tofile(f)
    values(mesh.loops, "vertex_index", 1, "i").tofile(f)
    values(mesh.vertices, "co", 3).tofile(f)
    values(mesh.uv_layers.active.data, "uv", 2).tofile(f)

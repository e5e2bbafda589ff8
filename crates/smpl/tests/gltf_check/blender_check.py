"""Imports a bodykit GLB into Blender (3.4, headless) and measures its evaluated vertices
(shape keys + armature, in world space) at reference frames against bodykit's forward pass.

usage: blender -b --factory-startup --python blender_check.py -- BODY.glb REFERENCE.json
REFERENCE.json: {"frames": [...], "fps": F, "num_vertices": N, "vertices": "REF.bin"}, REF.bin
float64 little-endian (frames, N, 3) in glTF axes; with `"axes": "blender"` the reference is
in Blender's own (Z-up) world instead, e.g. a Z-up capture's OBJ. Optional `"head"`/`"foot"`
vertex indices: the head's height above the foot along Blender's Z is reported too. Prints one
line `BODYKIT_BLENDER {"max_deviation_m": ..., "frames": [...], "head_above_foot_m": [...]}`.
"""
import json
import os
import sys

import numpy as np

# Debian's numpy 1.24 removed the `np.bool` alias that Blender 3.4's glTF importer uses.
np.bool = bool

import bpy  # noqa: E402  (after the numpy fix, before the importer runs)

glb_path, ref_path = sys.argv[sys.argv.index("--") + 1:][:2]
with open(ref_path) as f:
    ref = json.load(f)
n = ref["num_vertices"]
expected = np.fromfile(os.path.join(os.path.dirname(ref_path), ref["vertices"]), dtype="<f8")
expected = expected.reshape(len(ref["frames"]), n, 3)

bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
# The importer places keys at time × scene fps: set the file's rate first, frame t = key t.
scene.render.fps = int(round(ref["fps"]))
scene.render.fps_base = 1.0
bpy.ops.import_scene.gltf(filepath=glb_path)

meshes = [o for o in scene.objects if o.type == "MESH"]
assert len(meshes) == 1, f"expected one mesh object, found {len(meshes)}"
body = meshes[0]
if len(body.data.vertices) != n:
    raise SystemExit(f"Blender mesh has {len(body.data.vertices)} vertices, reference {n}")

# Make the imported animation active on the armature and on the shape keys (the importer
# stashes actions in NLA tracks when there are several).
for owner in [o for o in scene.objects if o.type == "ARMATURE"] + [body.data.shape_keys]:
    if owner is None or owner.animation_data is None:
        continue
    if owner.animation_data.action is None:
        tracks = owner.animation_data.nla_tracks
        if tracks and tracks[0].strips:
            owner.animation_data.action = tracks[0].strips[0].action

per_frame, head_above_foot = [], []
for f, frame in enumerate(ref["frames"]):
    scene.frame_set(frame)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = body.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    co = np.empty(3 * len(mesh.vertices))
    mesh.vertices.foreach_get("co", co)
    evaluated.to_mesh_clear()
    world = np.array(evaluated.matrix_world)
    co = co.reshape(-1, 3) @ world[:3, :3].T + world[:3, 3]
    if ref.get("axes") != "blender":
        # Blender is z-up: glTF (x, y, z) = Blender (x, z, -y).
        co = np.stack([co[:, 0], co[:, 2], -co[:, 1]], axis=1)
    per_frame.append(float(np.abs(co - expected[f]).max()))
    if "head" in ref:
        blender_z = co[:, 2] if ref.get("axes") == "blender" else co[:, 1]
        head_above_foot.append(float(blender_z[ref["head"]] - blender_z[ref["foot"]]))

result = {"max_deviation_m": max(per_frame), "frames": per_frame}
if head_above_foot:
    result["head_above_foot_m"] = head_above_foot
print("BODYKIT_BLENDER " + json.dumps(result))

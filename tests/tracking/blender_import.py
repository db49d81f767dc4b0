# Imports a BVH and a glb export into Blender headless and prints what a user would see, one
# "RESULT ..." line per figure, for tests/tracking/export_test.cc to compare:
#   blender -b --factory-startup --python blender_import.py -- <file.bvh> <file.glb> <frame,frame,...>
import builtins
import json
import struct
import sys

import numpy

# Debian 12's Blender 3.4 meets numpy 1.24 (numpy.bool is gone) and Python 3.11 (open() without
# mode "U", which the BVH importer passes).
if not hasattr(numpy, "bool"):
    numpy.bool = bool
_builtin_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    return _builtin_open(file, mode.replace("U", ""), *args, **kwargs)


builtins.open = _open_without_u

import bpy  # noqa: E402

argv = sys.argv[sys.argv.index("--") + 1:]
bvh_path, glb_path = argv[0], argv[1]
frames = [int(text) for text in argv[2].split(",")]
scene = bpy.context.scene


def armature():
    return [o for o in scene.objects if o.type == "ARMATURE"][0]


def report_joints(kind, first_scene_frame):
    arm = armature()
    for frame in frames:
        scene.frame_set(first_scene_frame + frame)
        for bone in arm.pose.bones:
            head = arm.matrix_world @ bone.head
            print("RESULT", kind, "joint", frame, bone.name, head.x, head.y, head.z)


def clear():
    for obj in list(scene.objects):
        bpy.data.objects.remove(obj, do_unlink=True)
    for action in list(bpy.data.actions):
        bpy.data.actions.remove(action)


# BVH: Blender's own importer, Y-up file into its Z-up world, scale 1 (metres).
clear()
bpy.ops.import_anim.bvh(filepath=bvh_path, global_scale=1.0, frame_start=1, rotate_mode="NATIVE",
                        axis_forward="-Z", axis_up="Y", update_scene_fps=True, update_scene_duration=True)
action = armature().animation_data.action
start, end = action.frame_range
print("RESULT bvh frames", int(round(end - start)) + 1)
print("RESULT bvh fps", scene.render.fps / scene.render.fps_base)
print("RESULT bvh bones", len(armature().pose.bones))
report_joints("bvh", int(round(start)))

# glb: the frame rate comes from the file's asset.extras (glTF keys are in seconds).
clear()
with _builtin_open(glb_path, "rb") as file:
    header = file.read(20)
    json_length = struct.unpack("<I", header[12:16])[0]
    document = json.loads(file.read(json_length))
fps = document["asset"]["extras"]["fps"]
scene.render.fps = int(round(fps))
scene.render.fps_base = scene.render.fps / fps
bpy.ops.import_scene.gltf(filepath=glb_path)
arm = armature()
action = arm.animation_data.action
start, end = action.frame_range
print("RESULT glb frames", int(round(end - start)) + 1)
print("RESULT glb fps", fps)
print("RESULT glb bones", len(arm.pose.bones))
meshes = [o for o in scene.objects if o.type == "MESH"]
print("RESULT glb meshes", len(meshes))
body = meshes[0]
print("RESULT glb vertices", len(body.data.vertices))
print("RESULT glb shape_keys", 0 if body.data.shape_keys is None else len(body.data.shape_keys.key_blocks) - 1)
report_joints("glb", int(round(start)))
# The skinned mesh's bounding box at each frame (evaluated, world).
for frame in frames:
    scene.frame_set(int(round(start)) + frame)
    evaluated = body.evaluated_get(bpy.context.evaluated_depsgraph_get())
    points = [evaluated.matrix_world @ v.co for v in evaluated.data.vertices]
    low = [min(p[i] for p in points) for i in range(3)]
    high = [max(p[i] for p in points) for i in range(3)]
    print("RESULT glb bbox", frame, *low, *high)
print("RESULT done")

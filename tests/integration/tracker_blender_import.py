# Imports a BVH into Blender (headless) and writes what Blender made of it as JSON: the armature's
# bones with their parents, the action's frame range, and the world position of every pose bone's
# head (metres: the BVH's centimetres times global_scale 0.01; Blender's importer turns the BVH's
# Y up back into its own Z up) at the frames asked for.
#
#   blender -b --factory-startup --python tracker_blender_import.py -- IN.bvh OUT.json 1 50 100
import builtins
import json
import sys

import bpy

# Debian's Blender 3.4.1 opens the BVH with mode 'rU', which Python 3.11 removed.
_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    if isinstance(mode, str):
        mode = mode.replace("U", "")
    return _open(file, mode, *args, **kwargs)


builtins.open = _open_without_u

argv = sys.argv[sys.argv.index("--") + 1:]
bvh_path, out_path = argv[0], argv[1]
frames = [int(f) for f in argv[2:]]

result = bpy.ops.import_anim.bvh(filepath=bvh_path, global_scale=0.01, rotate_mode="NATIVE")
armature = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
action = armature.animation_data.action
out = {
    "import": sorted(result),
    "bones": [{"name": b.name, "parent": b.parent.name if b.parent else ""} for b in armature.data.bones],
    "frame_range": [action.frame_range[0], action.frame_range[1]],
    "heads": {},
}
scene = bpy.context.scene
for f in frames:
    scene.frame_set(f)
    out["heads"][str(f)] = {
        pb.name: list(armature.matrix_world @ pb.head) for pb in armature.pose.bones
    }
with _open(out_path, "w") as fh:
    json.dump(out, fh)

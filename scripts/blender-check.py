# Imports a GLB into Blender (headless) and checks that the head comes in at
# human size, upright and facing the front view, with its texture and its
# expressions (shape keys, of the names the file gives) where it has them:
#   blender -b --python scripts/blender-check.py -- head.glb
import json
import struct
import sys

import bpy
import numpy

numpy.bool = bool  # Debian 12: Blender 3.4's glTF add-on still uses numpy.bool, gone in numpy 1.24

bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=sys.argv[-1])
mesh = [o for o in bpy.context.scene.objects if o.type == 'MESH'][0]
vs = [mesh.matrix_world @ v.co for v in mesh.data.vertices]
xs, ys, zs = [v.x for v in vs], [v.y for v in vs], [v.z for v in vs]
size = (max(xs) - min(xs), max(ys) - min(ys), max(zs) - min(zs))
nose = min(vs, key=lambda v: v.y)  # Blender's front view looks along +y
print("blender: %d vertices, %.3f x %.3f x %.3f m (width, depth, height); nose at z %.3f, head z %.3f..%.3f"
      % (len(vs), size[0], size[1], size[2], nose.z, min(zs), max(zs)))
ok = 0.12 < size[0] < 0.30 and 0.15 < size[1] < 0.32 and 0.20 < size[2] < 0.40 and size[2] > size[0]
ok = ok and min(zs) < nose.z < max(zs) and (max(zs) - nose.z) < (nose.z - min(zs)) * 1.5
print("blender: " + ("size and orientation as expected" if ok else "WRONG size or orientation"))
with open(sys.argv[-1], "rb") as f:
    glb = f.read()
(length,) = struct.unpack("<I", glb[12:16])
gltf = json.loads(glb[20:20 + length])
has_image = bool(gltf.get("images"))
if has_image:
    images = [n.image for m in mesh.data.materials if m and m.use_nodes
              for n in m.node_tree.nodes if n.type == 'TEX_IMAGE' and n.image]
    size = tuple(images[0].size) if images else (0, 0)
    packed = images[0].packed_file.size if images and images[0].packed_file else 0
    textured = (size[0] > 0 or packed > 0) and len(mesh.data.uv_layers) > 0
    print("blender: texture %d x %d (%d bytes packed) on the base colour, %d UV layer(s)%s"
          % (size[0], size[1], packed, len(mesh.data.uv_layers), "" if textured else ": MISSING"))
    ok = ok and textured
names = gltf["meshes"][0].get("extras", {}).get("targetNames", [])
if names:
    keys = mesh.data.shape_keys.key_blocks if mesh.data.shape_keys else []
    got = [k.name for k in keys][1:]  # the first is the basis
    named = got == names
    moved = 0.0
    if "jawOpen" in got:
        basis, jaw = keys[0].data, keys["jawOpen"].data
        # The largest downward move (Blender: z up), metres.
        moved = max(basis[i].co.z - jaw[i].co.z for i in range(len(basis)))
    print("blender: %d shape keys%s; jawOpen at weight 1 lowers the jaw by %.1f mm"
          % (len(got), "" if named else " (NOT the file's %d names)" % len(names), moved * 1000))
    ok = ok and named and moved > 0.005
sys.exit(0 if ok else 1)

"""Builds a normal-mapped plane in Blender and exports it with Blender's own glTF exporter, for
tests/test_foreign_scenes.cpp (ForeignScenes.BlenderNormalMapTiltsTheShadingAsItsSunSees).

  blender -b --factory-startup --python scenes/foreign/make_blender_normal_map.py -- OUT_DIR

writes OUT_DIR/blender-normal.glb (the normal map in the binary chunk, TANGENT exported as
Blender users often do). The scene, in Blender's Z-up metres (the exporter turns it Y-up):
  - a 2 m plane at z = 0 facing +z, Lambertian, its default UVs (u along +x, v along +y);
  - its tangent-space normal map (Non-Color, a Normal Map node of strength 1): the left half
    (u < 0.5) tilted 30 degrees toward +u, the right half 30 degrees toward +v;
  - a sun whose light comes from L = (sin 30 cos 30, sin 30 sin 30, cos 30) (u, v, up): 30
    degrees off the zenith toward azimuth 30 degrees from +u. cos(n, L) is 0.9665 on the left
    half, 0.875 on the right; without the map 0.866, with R flipped 0.533 on the left, with G
    flipped 0.625 on the right, with R and G swapped the two halves trade values;
  - a camera 3 m above the plane looking straight down.
"""
import math
import os
import sys

import numpy as np

np.bool = bool  # Blender 3.4's glTF add-on uses np.bool, which numpy 1.24 removed
import bpy  # noqa: E402
from mathutils import Vector  # noqa: E402

out = sys.argv[sys.argv.index("--") + 1]
os.makedirs(out, exist_ok=True)
bpy.ops.wm.read_factory_settings(use_empty=True)

s, c = math.sin(math.radians(30)), math.cos(math.radians(30))
left = (0.5 + 0.5 * s, 0.5, 0.5 + 0.5 * c)   # (sin 30, 0, cos 30) in tangent space
right = (0.5, 0.5 + 0.5 * s, 0.5 + 0.5 * c)  # (0, sin 30, cos 30)
L = (s * c, s * s, c)  # 30 degrees off the zenith, toward azimuth 30 degrees from +u
w, h = 16, 8
im = bpy.data.images.new("normal_map", w, h, alpha=False, float_buffer=False)
im.colorspace_settings.name = "Non-Color"
px = []
for y in range(h):
    for x in range(w):
        px.extend((left if x < w // 2 else right) + (1.0,))
im.pixels = px
im.filepath_raw = os.path.join(out, "normal_map.png")
im.file_format = "PNG"
im.save()

bpy.ops.mesh.primitive_plane_add(size=2, location=(0, 0, 0))
plane = bpy.context.object
plane.name = "plane"
m = bpy.data.materials.new("bumped")
m.use_nodes = True
nodes, links = m.node_tree.nodes, m.node_tree.links
bsdf = nodes["Principled BSDF"]
bsdf.inputs["Base Color"].default_value = (0.5, 0.5, 0.5, 1.0)
bsdf.inputs["Metallic"].default_value = 0.0
bsdf.inputs["Roughness"].default_value = 1.0
bsdf.inputs["Specular"].default_value = 0.5
tex = nodes.new("ShaderNodeTexImage")
tex.image = im
normal_map = nodes.new("ShaderNodeNormalMap")
normal_map.space = "TANGENT"
normal_map.inputs["Strength"].default_value = 1.0
links.new(tex.outputs["Color"], normal_map.inputs["Color"])
links.new(normal_map.outputs["Normal"], bsdf.inputs["Normal"])
plane.data.materials.append(m)

# A sun shines along its local -z: its +z turned toward L, the light comes from L.
bpy.ops.object.light_add(type="SUN", location=(0, 0, 4))
sun = bpy.context.object
sun.rotation_mode = "QUATERNION"
sun.rotation_quaternion = Vector(L).to_track_quat("Z", "Y")
sun.name = "sun"
sun.data.energy = 3.0
sun.data.angle = 0.0
bpy.ops.object.camera_add(location=(0, 0, 3), rotation=(0, 0, 0))
cam = bpy.context.object
cam.name = "camera"
cam.data.sensor_fit = "VERTICAL"
cam.data.angle = 0.6
bpy.context.scene.camera = cam
bpy.context.scene.render.resolution_x = 64
bpy.context.scene.render.resolution_y = 64

bpy.ops.export_scene.gltf(filepath=os.path.join(out, "blender-normal.glb"), export_format="GLB",
                          export_cameras=True, export_lights=True, export_apply=True,
                          export_yup=True, export_tangents=True)
os.remove(im.filepath_raw)  # the .glb holds the image

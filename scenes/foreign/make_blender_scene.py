"""Builds a small scene in Blender and exports it with Blender's own glTF exporter, as users'
files come: the scene caustic's loader is tested on (tests/test_foreign_scenes.cpp).

  blender -b --factory-startup --python scenes/foreign/make_blender_scene.py -- OUT_DIR

writes OUT_DIR/blender.gltf (+ .bin + textures), blender.glb and blender-embedded.gltf (data
URIs). scenes/foreign/make_foreign_scenes then rewrites them with glTF-Transform. The scene, in
Blender's Z-up metres (the exporter turns it Y-up):
  - floor: 4 m square at z = 0, Lambertian, base colour from a 4 x 4 checker image
    (0.2 / 0.8 sRGB... see CHECKS) through a Mapping node of scale 2 (KHR_texture_transform);
  - box: 0.8 m cube with vertex colours (COLOR_0) times a white base colour;
  - ball: sphere with a metallic-roughness texture (roughness 0.3 .. 0.8, metallic 0);
  - panel: a small quad with an emissive texture;
  - a point light 2 m above the floor's centre, a camera looking down at the floor.
"""
import os
import sys

import numpy as np

np.bool = bool  # Blender 3.4's glTF add-on uses np.bool, which numpy 1.24 removed
import bpy  # noqa: E402

out = sys.argv[sys.argv.index("--") + 1]
os.makedirs(out, exist_ok=True)
bpy.ops.wm.read_factory_settings(use_empty=True)


def image(name, size, pixel):
    im = bpy.data.images.new(name, size, size, alpha=False)
    px = []
    for y in range(size):
        for x in range(size):
            px.extend(pixel(x, y) + (1.0,))
    im.pixels = px
    im.filepath_raw = os.path.join(out, name + ".png")
    im.file_format = "PNG"
    im.save()
    return im


def material(name):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    bsdf = m.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Metallic"].default_value = 0.0
    bsdf.inputs["Roughness"].default_value = 1.0
    bsdf.inputs["Specular"].default_value = 0.5
    return m, bsdf


def textured(m, bsdf, im, socket, mapping_scale=None):
    nodes, links = m.node_tree.nodes, m.node_tree.links
    tex = nodes.new("ShaderNodeTexImage")
    tex.image = im
    if mapping_scale:
        coords = nodes.new("ShaderNodeTexCoord")
        mapping = nodes.new("ShaderNodeMapping")
        mapping.inputs["Scale"].default_value = mapping_scale
        links.new(coords.outputs["UV"], mapping.inputs["Vector"])
        links.new(mapping.outputs["Vector"], tex.inputs["Vector"])
    if socket:
        links.new(tex.outputs["Color"], bsdf.inputs[socket])
    return tex


# Floor: a 4 x 4 checker of sRGB 0.2 / 0.8, repeated twice by the mapping (an 8 x 8 board).
checker = image("checker", 64, lambda x, y: (0.8,) * 3 if (x // 16 + y // 16) % 2 else (0.2,) * 3)
checker.colorspace_settings.name = "sRGB"
bpy.ops.mesh.primitive_plane_add(size=4, location=(0, 0, 0))
floor = bpy.context.object
floor.name = "floor"
m, bsdf = material("floor")
textured(m, bsdf, checker, "Base Color", (2.0, 2.0, 1.0))
floor.data.materials.append(m)

# Box with vertex colours.
bpy.ops.mesh.primitive_cube_add(size=0.8, location=(1.2, 1.0, 0.4))
box = bpy.context.object
box.name = "box"
colors = box.data.color_attributes.new("Col", "FLOAT_COLOR", "POINT")
for i, v in enumerate(box.data.vertices):
    colors.data[i].color = (0.9 if v.co.x > 0 else 0.1, 0.9 if v.co.y > 0 else 0.1, 0.5, 1.0)
m, bsdf = material("box")
attr = m.node_tree.nodes.new("ShaderNodeVertexColor")
attr.layer_name = "Col"
m.node_tree.links.new(attr.outputs["Color"], bsdf.inputs["Base Color"])
box.data.materials.append(m)

# Ball with a metallic-roughness texture (G roughness 0.3 .. 0.8, B metallic 0).
mr = image("ball_mr", 32, lambda x, y: (0.0, 0.3 + 0.5 * x / 31, 0.0))
mr.colorspace_settings.name = "Non-Color"
bpy.ops.mesh.primitive_uv_sphere_add(radius=0.4, segments=24, ring_count=12, location=(-1.1, 0.9, 0.4))
ball = bpy.context.object
ball.name = "ball"
bpy.ops.object.shade_smooth()
m, bsdf = material("ball")
bsdf.inputs["Base Color"].default_value = (0.7, 0.5, 0.3, 1.0)
tex = textured(m, bsdf, mr, None)
sep = m.node_tree.nodes.new("ShaderNodeSeparateColor")
m.node_tree.links.new(tex.outputs["Color"], sep.inputs["Color"])
m.node_tree.links.new(sep.outputs["Green"], bsdf.inputs["Roughness"])
m.node_tree.links.new(sep.outputs["Blue"], bsdf.inputs["Metallic"])
ball.data.materials.append(m)

# Panel with an emissive texture (a warm gradient), facing +y.
glow = image("panel_emission", 16, lambda x, y: (0.9, 0.4 + 0.5 * y / 15, 0.1))
bpy.ops.mesh.primitive_plane_add(size=0.6, location=(0, 1.9, 0.6), rotation=(1.5708, 0, 3.14159))
panel = bpy.context.object
panel.name = "panel"
m, bsdf = material("panel")
bsdf.inputs["Base Color"].default_value = (0.1, 0.1, 0.1, 1.0)
tex = textured(m, bsdf, glow, "Emission")
bsdf.inputs["Emission Strength"].default_value = 1.0
panel.data.materials.append(m)

# A point light 2 m above the floor's centre, and the camera.
bpy.ops.object.light_add(type="POINT", location=(0.25, 0.25, 2.0))
light = bpy.context.object
light.name = "light"
light.data.energy = 200.0
light.data.shadow_soft_size = 0.0
bpy.ops.object.camera_add(location=(0, -3.2, 3.0), rotation=(0.82, 0, 0))
cam = bpy.context.object
cam.name = "camera"
cam.data.sensor_fit = "VERTICAL"
cam.data.angle = 0.9
bpy.context.scene.camera = cam
bpy.context.scene.render.resolution_x = 64
bpy.context.scene.render.resolution_y = 64

common = dict(export_cameras=True, export_lights=True, export_colors=True, export_apply=True,
              export_yup=True)
bpy.ops.export_scene.gltf(filepath=os.path.join(out, "blender.gltf"), export_format="GLTF_SEPARATE", **common)
bpy.ops.export_scene.gltf(filepath=os.path.join(out, "blender.glb"), export_format="GLB", **common)
bpy.ops.export_scene.gltf(filepath=os.path.join(out, "blender-embedded.gltf"), export_format="GLTF_EMBEDDED", **common)

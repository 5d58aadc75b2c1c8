"""Imports a scene that `caustic bake` wrote into Blender (headless) and checks that Blender shows
the baked light: every lit mesh has the lightmap's UV layer and a material whose node tree holds
the baked image, loaded with pixels.

  blender -b --factory-startup --python scripts/blender_check.py -- BAKED.gltf lightmap|unlit

lightmap mode: Blender's importer knows no MOZ_lightmap, so this script registers an import
hook (what a lightmap add-on such as Mozilla Hubs' does) that adds the lightmap image, read
through TEXCOORD_1 (the importer's second UV layer), to each material carrying the extension.
unlit mode: the importer's own KHR_materials_unlit support attaches the lit texture.
Exit status 0 when every check passes, 1 otherwise. Run by scripts/check-blender.
"""
import json
import os
import sys
import types

import numpy as np

np.bool = bool  # Blender 3.4's glTF importer uses np.bool, which numpy 1.24 removed
import bpy  # noqa: E402


class MozLightmapImport:
    """glTF import hook: an image texture node for each material's MOZ_lightmap."""

    def gather_import_material_after_hook(self, pymaterial, vertex_color, mat, gltf):
        ext = (pymaterial.extensions or {}).get("MOZ_lightmap")
        if not ext:
            return
        texture = gltf.data.textures[ext["index"]]
        image = gltf.data.images[texture.source]
        path = os.path.join(os.path.dirname(gltf.filename), image.uri)
        node = mat.node_tree.nodes.new("ShaderNodeTexImage")
        node.name = node.label = "MOZ_lightmap"
        node.image = bpy.data.images.load(path, check_existing=True)
        uv = mat.node_tree.nodes.new("ShaderNodeUVMap")
        uv.uv_map = "UVMap.001" if ext.get("texCoord", 0) == 1 else "UVMap"
        mat.node_tree.links.new(uv.outputs["UV"], node.inputs["Vector"])


def register_hook():
    module = types.ModuleType("caustic_moz_lightmap")
    module.glTF2ImportUserExtension = MozLightmapImport
    sys.modules[module.__name__] = module
    bpy.context.preferences.addons.new().module = module.__name__


def images_of(material):
    if not material or not material.node_tree:
        return []
    return [n.image for n in material.node_tree.nodes if n.bl_idname == "ShaderNodeTexImage" and n.image]


def main():
    path, mode = sys.argv[sys.argv.index("--") + 1:][:2]
    with open(path) as f:
        doc = json.load(f)
    lit = {n["name"] for n in doc["nodes"] if "caustic_lightmap" in n.get("extras", {})}
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if mode == "lightmap":
        register_hook()
    bpy.ops.import_scene.gltf(filepath=path)
    failures = 0
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    for o in meshes:
        uv = [layer.name for layer in o.data.uv_layers]
        images = [im for m in o.data.materials for im in images_of(m)]
        loaded = [im for im in images if im.size[0] > 0 and im.has_data]  # size loads it
        want_uv = 2 if mode == "lightmap" else 1
        ok = o.name not in lit or (len(uv) >= want_uv and len(loaded) > 0)
        failures += not ok
        print("blender-check: %s %s: %d UV layers, images %s" %
              ("ok  " if ok else "FAIL", o.name, len(uv),
               ", ".join("%s %dx%d" % (im.name, im.size[0], im.size[1]) for im in loaded) or "none"))
    missing = lit - {o.name for o in meshes}
    for name in sorted(missing):
        print("blender-check: FAIL %s: not imported" % name)
    failures += len(missing)
    print("blender-check: %s: %d meshes, %d lit, %d failures" % (path, len(meshes), len(lit), failures))
    sys.exit(1 if failures or not lit else 0)


main()

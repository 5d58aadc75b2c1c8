#!/usr/bin/env python3
"""Writes the scenes that ship with Caustic, and the bad inputs the loader tests use.

Regenerate everything with `python3 scenes/make_scenes.py` from the repository root (or from
anywhere: paths are relative to this file); it needs only the Python 3 standard library and
overwrites scenes/<name>/<name>.gltf + .bin and tests/data/bad/*.gltf. The output is
deterministic, so running it again on an unchanged script changes no file. Every scene follows
docs/scene-conventions.md and has a perspective camera node named "camera"; cornell-diffuse
reproduces the reference scene in ../shared/refs/cornell-diffuse triangle for triangle.
"""

import base64
import json
import math
import os
import struct

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

FLOAT, UINT = 5126, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963


def f32(x):
    """x rounded to float32, as the .bin stores it (so min/max match the data exactly)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


class Gltf:
    """Accumulates one glTF document and its single binary buffer."""

    def __init__(self, name, note):
        self.name = name
        self.bin = bytearray()
        self.doc = {
            "asset": {"version": "2.0", "generator": "scenes/make_scenes.py",
                      "extras": {"scene": name, "note": note}},
            "scene": 0,
            "scenes": [{"name": name, "nodes": []}],
            "nodes": [], "meshes": [], "materials": [], "cameras": [],
            "accessors": [], "bufferViews": [], "buffers": [],
        }
        self.extensions_used = set()

    # -- binary data ------------------------------------------------------------------------
    def _view(self, data, target):
        while len(self.bin) % 4:
            self.bin.append(0)
        self.doc["bufferViews"].append({"buffer": 0, "byteOffset": len(self.bin),
                                        "byteLength": len(data), "target": target})
        self.bin += data
        return len(self.doc["bufferViews"]) - 1

    def vec3s(self, points):
        """An accessor of float VEC3s, with min/max."""
        flat = [f32(c) for p in points for c in p]
        view = self._view(struct.pack("<%df" % len(flat), *flat), ARRAY_BUFFER)
        cols = [flat[i::3] for i in range(3)]
        self.doc["accessors"].append({
            "componentType": FLOAT, "count": len(points), "type": "VEC3",
            "min": [min(c) for c in cols], "max": [max(c) for c in cols], "bufferView": view})
        return len(self.doc["accessors"]) - 1

    def indices(self, triangles):
        flat = [i for t in triangles for i in t]
        view = self._view(struct.pack("<%dI" % len(flat), *flat), ELEMENT_ARRAY_BUFFER)
        self.doc["accessors"].append({"componentType": UINT, "count": len(flat),
                                      "type": "SCALAR", "bufferView": view})
        return len(self.doc["accessors"]) - 1

    # -- scene objects ----------------------------------------------------------------------
    def material(self, name, base, metallic=0.0, roughness=1.0, emissive=None, strength=None,
                 transmission=None, ior=None):
        m = {"name": name, "pbrMetallicRoughness": {
            "baseColorFactor": list(base) + [1.0], "metallicFactor": metallic,
            "roughnessFactor": roughness}, "doubleSided": True}
        ext = {}
        if emissive is not None:
            m["emissiveFactor"] = list(emissive)
        if strength is not None:
            ext["KHR_materials_emissive_strength"] = {"emissiveStrength": strength}
        if transmission is not None:
            ext["KHR_materials_transmission"] = {"transmissionFactor": transmission}
        if ior is not None:
            ext["KHR_materials_ior"] = {"ior": ior}
        if ext:
            m["extensions"] = ext
            self.extensions_used.update(ext)
        self.doc["materials"].append(m)
        return len(self.doc["materials"]) - 1

    def primitive(self, positions, triangles, material, normals=None):
        attributes = {"POSITION": self.vec3s(positions)}
        if normals is not None:
            attributes["NORMAL"] = self.vec3s(normals)
        return {"attributes": attributes, "mode": 4, "indices": self.indices(triangles),
                "material": material}

    def mesh(self, name, primitives):
        self.doc["meshes"].append({"name": name, "primitives": primitives})
        return len(self.doc["meshes"]) - 1

    def node(self, name, **fields):
        self.doc["nodes"].append(dict(name=name, **fields))
        index = len(self.doc["nodes"]) - 1
        self.doc["scenes"][0]["nodes"].append(index)
        return index

    def camera(self, name, translation, yfov, rotation=None, aspect=1.0):
        self.doc["cameras"].append({"name": name, "type": "perspective", "perspective": {
            "yfov": yfov, "aspectRatio": aspect, "znear": 0.01}})
        fields = {"translation": list(translation),
                  "camera": len(self.doc["cameras"]) - 1}
        if rotation is not None:
            fields = {"translation": list(translation), "rotation": list(rotation),
                      "camera": fields["camera"]}
        return self.node(name, **fields)

    def point_light(self, name, position, color, intensity):
        ext = self.doc.setdefault("extensions", {}).setdefault("KHR_lights_punctual",
                                                               {"lights": []})
        ext["lights"].append({"name": name, "type": "point", "color": list(color),
                              "intensity": intensity})
        self.extensions_used.add("KHR_lights_punctual")
        return self.node(name, translation=list(position),
                         extensions={"KHR_lights_punctual": {"light": len(ext["lights"]) - 1}})

    def spot_light(self, name, position, rotation, color, intensity, outer):
        ext = self.doc.setdefault("extensions", {}).setdefault("KHR_lights_punctual",
                                                               {"lights": []})
        ext["lights"].append({"name": name, "type": "spot", "color": list(color),
                              "intensity": intensity,
                              "spot": {"innerConeAngle": 0.0, "outerConeAngle": outer}})
        self.extensions_used.add("KHR_lights_punctual")
        return self.node(name, translation=list(position), rotation=list(rotation),
                         extensions={"KHR_lights_punctual": {"light": len(ext["lights"]) - 1}})

    def wrap(self, name, **transform):
        """Moves every root node under one new root node with the given transform."""
        roots = self.doc["scenes"][0]["nodes"]
        self.doc["nodes"].append(dict(name=name, children=list(roots), **transform))
        self.doc["scenes"][0]["nodes"] = [len(self.doc["nodes"]) - 1]

    def expect(self, **what):
        """What every method must satisfy on this scene (the HardCases tests read it)."""
        self.doc["asset"]["extras"]["expect"] = what

    # -- output -----------------------------------------------------------------------------
    def write(self, folder):
        os.makedirs(folder, exist_ok=True)
        while len(self.bin) % 4:
            self.bin.append(0)
        self.doc["buffers"] = [{"uri": self.name + ".bin", "byteLength": len(self.bin)}]
        if self.extensions_used:
            self.doc["extensionsUsed"] = sorted(self.extensions_used)
        if not self.doc["cameras"]:
            del self.doc["cameras"]
        with open(os.path.join(folder, self.name + ".bin"), "wb") as f:
            f.write(self.bin)
        with open(os.path.join(folder, self.name + ".gltf"), "w") as f:
            json.dump(self.doc, f, indent=1)
            f.write("\n")


# ------------------------------------------------------------------------------------------
# Geometry

def uv_sphere(segments, rings, inward=False):
    """Unit sphere: shared vertices (closed, no seam), one vertex per pole; CCW seen from
    outside, or from inside when `inward`. Returns positions and triangles (normal = position)."""
    points = [(0.0, 1.0, 0.0)]
    for i in range(1, rings):
        theta = math.pi * i / rings
        for j in range(segments):
            phi = 2 * math.pi * j / segments
            points.append((math.sin(theta) * math.cos(phi), math.cos(theta),
                           -math.sin(theta) * math.sin(phi)))
    bottom = len(points)
    points.append((0.0, -1.0, 0.0))

    def ring(i, j):
        return 1 + (i - 1) * segments + j % segments

    tris = []
    for j in range(segments):
        tris.append((0, ring(1, j), ring(1, j + 1)))
        tris.append((bottom, ring(rings - 1, j + 1), ring(rings - 1, j)))
        for i in range(1, rings - 1):
            a, b = ring(i, j), ring(i, j + 1)
            c, d = ring(i + 1, j), ring(i + 1, j + 1)
            tris += [(a, c, d), (a, d, b)]
    if inward:
        tris = [(t[0], t[2], t[1]) for t in tris]
    return points, tris


def look_at_rotation(eye, target):
    """Quaternion (x, y, z, w) turning a camera (looking down -Z, +Y up) toward target."""
    f = [t - e for t, e in zip(target, eye)]
    n = math.sqrt(sum(c * c for c in f))
    f = [c / n for c in f]
    r = [-f[2], 0.0, f[0]]  # f x (0, 1, 0)
    n = math.sqrt(sum(c * c for c in r))
    r = [c / n for c in r]
    u = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]]
    b = [-c for c in f]  # columns of the rotation: r, u, b
    m00, m01, m02 = r[0], u[0], b[0]
    m10, m11, m12 = r[1], u[1], b[1]
    m20, m21, m22 = r[2], u[2], b[2]
    w = math.sqrt(max(0.0, 1 + m00 + m11 + m22)) / 2
    return [(m21 - m12) / (4 * w), (m02 - m20) / (4 * w), (m10 - m01) / (4 * w), w]


def x_rotation(angle):
    return [math.sin(angle / 2), 0.0, 0.0, math.cos(angle / 2)]


def y_rotation(angle):
    return [0.0, math.sin(angle / 2), 0.0, math.cos(angle / 2)]


# ------------------------------------------------------------------------------------------
# The Cornell box of the reference scene

ROOM_QUADS = [  # (corners, normal, material): floor, ceiling, back, left (red), right (green)
    ([(-1, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1)], (0, 1, 0), "white"),
    ([(-1, 2, -1), (1, 2, -1), (1, 2, 1), (-1, 2, 1)], (0, -1, 0), "white"),
    ([(-1, 0, -1), (1, 0, -1), (1, 2, -1), (-1, 2, -1)], (0, 0, 1), "white"),
    ([(-1, 2, -1), (-1, 2, 1), (-1, 0, 1), (-1, 0, -1)], (1, 0, 0), "red"),
    ([(1, 0, -1), (1, 0, 1), (1, 2, 1), (1, 2, -1)], (-1, 0, 0), "green"),
]
LIGHT_Y = 1.98


def cornell_room(g):
    """Room, ceiling light and camera of the reference; returns the material table."""
    mats = {
        "white": g.material("white", (0.725, 0.71, 0.68)),
        "red": g.material("red", (0.63, 0.065, 0.05)),
        "green": g.material("green", (0.14, 0.45, 0.091)),
        "light": g.material("light", (0.0, 0.0, 0.0), emissive=(1.0, 0.8, 0.55), strength=20.0),
    }
    room = [g.primitive(c, [(0, 1, 2), (0, 2, 3)], mats[m], [n] * 4) for c, n, m in ROOM_QUADS]
    g.node("room", mesh=g.mesh("room", room))
    return mats


def cornell_light_and_camera(g, mats):
    h = 0.25
    corners = [(-h, LIGHT_Y, -h), (h, LIGHT_Y, -h), (h, LIGHT_Y, h), (-h, LIGHT_Y, h)]
    light = g.primitive(corners, [(0, 1, 2), (0, 2, 3)], mats["light"], [(0, -1, 0)] * 4)
    g.node("light", mesh=g.mesh("light", [light]))
    g.camera("camera", (0.0, 1.0, 3.9), math.radians(40))


# The faces of a unit cube centred at the origin: corners counter-clockwise seen from outside,
# and the outward normal.
CUBE_FACES = [
    ([(.5, -.5, -.5), (.5, .5, -.5), (.5, .5, .5), (.5, -.5, .5)], (1, 0, 0)),
    ([(-.5, -.5, .5), (-.5, .5, .5), (-.5, .5, -.5), (-.5, -.5, -.5)], (-1, 0, 0)),
    ([(-.5, .5, .5), (.5, .5, .5), (.5, .5, -.5), (-.5, .5, -.5)], (0, 1, 0)),
    ([(-.5, -.5, -.5), (.5, -.5, -.5), (.5, -.5, .5), (-.5, -.5, .5)], (0, -1, 0)),
    ([(-.5, -.5, .5), (.5, -.5, .5), (.5, .5, .5), (-.5, .5, .5)], (0, 0, 1)),
    ([(-.5, .5, -.5), (.5, .5, -.5), (.5, -.5, -.5), (-.5, -.5, -.5)], (0, 0, -1)),
]


def cube_primitive(g, material, faces):
    """One primitive of quads (two triangles each) with flat normals."""
    positions = [p for c, _ in faces for p in c]
    normals = [n for _, n in faces for _ in range(4)]
    tris = [t for k in range(0, 4 * len(faces), 4) for t in ((k, k + 1, k + 2), (k, k + 2, k + 3))]
    return g.primitive(positions, tris, material, normals)


def open_box(g, material):
    """Unit cube without its bottom face, as in the reference."""
    faces = [f for f in CUBE_FACES if f[1] != (0, -1, 0)]
    return g.mesh("box", [cube_primitive(g, material, faces)])


FLOOR_EYE, FLOOR_TARGET = (0.0, 0.9, 2.2), (0.0, 0.45, 0.0)


def cornell_diffuse():
    g = Gltf("cornell-diffuse", "Cornell box, all Lambertian, two boxes, 0.5 m square light")
    mats = cornell_room(g)
    box = open_box(g, mats["white"])
    # The reference lists the boxes between the room and the light.
    angle = math.radians(17)
    g.node("short_box", translation=[0.35, 0.3, 0.35], rotation=y_rotation(-angle),
           scale=[0.6, 0.6, 0.6], mesh=box)
    g.node("tall_box", translation=[-0.35, 0.6, -0.3], rotation=y_rotation(angle),
           scale=[0.6, 1.2, 0.6], mesh=box)
    cornell_light_and_camera(g, mats)
    # A second view of the floor, the boxes and the walls, with the light out of the frame (the
    # bias-and-variance presets for photon mapping: no emitter edges to swamp the error).
    g.camera("floor", FLOOR_EYE, math.radians(40), look_at_rotation(FLOOR_EYE, FLOOR_TARGET))
    g.write(os.path.join(ROOT, "scenes", "cornell-diffuse"))


def cornell_box():
    g = Gltf("cornell-box", "Cornell box with a glass sphere and a mirror sphere (the default)")
    mats = cornell_room(g)
    glass = g.material("glass", (1.0, 1.0, 1.0), metallic=0.0, roughness=0.0, transmission=1.0,
                       ior=1.5)
    mirror = g.material("mirror", (0.9, 0.9, 0.9), metallic=1.0, roughness=0.0)
    points, tris = uv_sphere(32, 16)
    pos, nrm, idx = g.vec3s(points), g.vec3s(points), g.indices(tris)

    def sphere_mesh(name, material):
        prim = {"attributes": {"POSITION": pos, "NORMAL": nrm}, "mode": 4, "indices": idx,
                "material": material}
        return g.mesh(name, [prim])

    r = 0.35  # resting on the floor: centre at height r
    g.node("mirror_sphere", translation=[-0.45, r, -0.35], scale=[r, r, r],
           mesh=sphere_mesh("mirror_sphere", mirror))
    g.node("glass_sphere", translation=[0.45, r, 0.3], scale=[r, r, r],
           mesh=sphere_mesh("glass_sphere", glass))
    cornell_light_and_camera(g, mats)
    g.write(os.path.join(ROOT, "scenes", "cornell-box"))


def cornell_boxes(g, mats):
    """The two boxes of cornell-diffuse."""
    box = open_box(g, mats["white"])
    angle = math.radians(17)
    g.node("short_box", translation=[0.35, 0.3, 0.35], rotation=y_rotation(-angle),
           scale=[0.6, 0.6, 0.6], mesh=box)
    g.node("tall_box", translation=[-0.35, 0.6, -0.3], rotation=y_rotation(angle),
           scale=[0.6, 1.2, 0.6], mesh=box)


def small_light():
    """The diffuse Cornell box lit by a 1 cm square light 10 cm below the ceiling, facing up
    with the 0.5 m light's power: everything but the ceiling's bright spot is lit indirectly
    (the case bidirectional methods are for, docs/bidirectional.md)."""
    g = Gltf("small-light", "Cornell box, all Lambertian, lit by a 1 cm light facing the ceiling")
    mats = cornell_room(g)
    cornell_boxes(g, mats)
    lamp = g.material("lamp", (0.0, 0.0, 0.0), emissive=(1.0, 0.8, 0.55), strength=50000.0)
    h, y = 0.005, 1.9
    corners = [(-h, y, h), (h, y, h), (h, y, -h), (-h, y, -h)]  # counter-clockwise from above
    light = g.primitive(corners, [(0, 1, 2), (0, 2, 3)], lamp, [(0, 1, 0)] * 4)
    g.node("light", mesh=g.mesh("light", [light]))
    g.camera("camera", (0.0, 1.0, 3.9), math.radians(40))
    g.write(os.path.join(ROOT, "scenes", "small-light"))


def point_light():
    """The diffuse Cornell box lit by a point light where the ceiling light was (no area light:
    no strategy can hit it, every path starts or ends at it by a delta choice)."""
    g = Gltf("point-light", "Cornell box, all Lambertian, lit by a point light below the ceiling")
    mats = cornell_room(g)
    cornell_boxes(g, mats)
    g.point_light("bulb", (0.0, 1.9, 0.0), (1.0, 0.8, 0.55), 2.5)
    g.camera("camera", (0.0, 1.0, 3.9), math.radians(40))
    g.write(os.path.join(ROOT, "scenes", "point-light"))


def glass_point_light():
    """The empty diffuse Cornell room lit only by a point light 0.375 m above a floating glass
    sphere (radius 0.2 m, ior 1.5), which focuses it into a caustic on the floor below (a ball
    lens of focal length 1.5 r / (2 (1.5 - 1)) = 0.3 m images the light about 1.5 m below its
    centre). The camera looks at the floor with the sphere above the frame (cornell-diffuse's
    `floor` view), so every path the camera sees ends L (S|D)* D E: Mitsuba's light tracer
    renders all of it, while no path tracer reaches the point light through the glass."""
    g = Gltf("glass-point-light",
             "Cornell room lit by a point light behind a floating glass sphere, floor view")
    cornell_room(g)
    glass = g.material("glass", (1.0, 1.0, 1.0), metallic=0.0, roughness=0.0, transmission=1.0,
                       ior=1.5)
    points, tris = uv_sphere(32, 16)
    prim = {"attributes": {"POSITION": g.vec3s(points), "NORMAL": g.vec3s(points)}, "mode": 4,
            "indices": g.indices(tris), "material": glass}
    r = 0.2
    g.node("glass_sphere", translation=[0.0, 1.5, 0.0], scale=[r, r, r],
           mesh=g.mesh("glass_sphere", [prim]))
    g.point_light("bulb", (0.0, 1.875, 0.0), (1.0, 0.8, 0.55), 2.5)
    g.camera("camera", FLOOR_EYE, math.radians(40), look_at_rotation(FLOOR_EYE, FLOOR_TARGET))
    g.write(os.path.join(ROOT, "scenes", "glass-point-light"))


WATER_EYE, WATER_TARGET = (0.0, 1.7, 2.1), (0.0, 0.2, 0.0)


def water_block():
    """A floating water block: a 1.2 x 0.3 x 1.2 m slab of water (ior 1.33, a closed box) 10 cm
    above a tiled floor, lit by a 2 m square panel overhead, seen through its top face. The
    floor under the slab is lit and seen only through the water (L S S D S S E: caustics seen
    through glass, which vertex merging handles and connections cannot)."""
    g = Gltf("water-block", "a 1.2 x 0.3 x 1.2 m water slab 10 cm above a tiled floor, "
             "2 m overhead panel")
    light_tile = g.material("tile_light", (0.8, 0.8, 0.75))
    dark_tile = g.material("tile_dark", (0.15, 0.2, 0.3))
    water = g.material("water", (1.0, 1.0, 1.0), metallic=0.0, roughness=0.0, transmission=1.0,
                       ior=1.33)
    panel = g.material("panel", (0.0, 0.0, 0.0), emissive=(1.0, 0.95, 0.85), strength=4.0)
    tile, n = 0.4, 10  # 10 x 10 tiles of 40 cm: a 4 m square floor
    tiles = {0: [], 1: []}
    for i in range(n):
        for j in range(n):
            x0, z0 = -2 + i * tile, -2 + j * tile
            tiles[(i + j) % 2].append([(x0, 0, z0 + tile), (x0 + tile, 0, z0 + tile),
                                       (x0 + tile, 0, z0), (x0, 0, z0)])
    floor = []
    for k, m in ((0, light_tile), (1, dark_tile)):
        pos = [p for q in tiles[k] for p in q]
        tris = [t for b in range(0, len(pos), 4) for t in ((b, b + 1, b + 2), (b, b + 2, b + 3))]
        floor.append(g.primitive(pos, tris, m, [(0, 1, 0)] * len(pos)))
    g.node("floor", mesh=g.mesh("floor", floor))
    # The slab: a closed box, outward normals (flat faces, no vertex normals shared).
    x, y0, y1, z = 0.6, 0.1, 0.4, 0.6
    faces = [
        ([(-x, y1, z), (x, y1, z), (x, y1, -z), (-x, y1, -z)], (0, 1, 0)),
        ([(-x, y0, -z), (x, y0, -z), (x, y0, z), (-x, y0, z)], (0, -1, 0)),
        ([(x, y0, -z), (x, y1, -z), (x, y1, z), (x, y0, z)], (1, 0, 0)),
        ([(-x, y0, z), (-x, y1, z), (-x, y1, -z), (-x, y0, -z)], (-1, 0, 0)),
        ([(-x, y0, z), (x, y0, z), (x, y1, z), (-x, y1, z)], (0, 0, 1)),
        ([(x, y0, -z), (-x, y0, -z), (-x, y1, -z), (x, y1, -z)], (0, 0, -1)),
    ]
    pos = [p for c, _ in faces for p in c]
    nrm = [nn for _, nn in faces for _ in range(4)]
    tris = [t for b in range(0, 24, 4) for t in ((b, b + 1, b + 2), (b, b + 2, b + 3))]
    g.node("water", mesh=g.mesh("water", [g.primitive(pos, tris, water, nrm)]))
    h, y = 1.0, 2.5
    corners = [(-h, y, -h), (h, y, -h), (h, y, h), (-h, y, h)]  # counter-clockwise from below
    g.node("panel", mesh=g.mesh("panel", [g.primitive(corners, [(0, 1, 2), (0, 2, 3)], panel,
                                                       [(0, -1, 0)] * 4)]))
    g.camera("camera", WATER_EYE, math.radians(40), look_at_rotation(WATER_EYE, WATER_TARGET))
    g.write(os.path.join(ROOT, "scenes", "water-block"))


# ------------------------------------------------------------------------------------------
# Furnace: a closed emissive Lambertian sphere seen from its centre; L = 1 / (1 - a) exactly.

def furnace(albedo):
    name = "furnace-%g" % albedo
    g = furnace_doc(name, albedo,
                    "closed sphere, albedo %g, emission 1, inward-facing: radiance 1/(1-a) = %g"
                    % (albedo, 1 / (1 - albedo)))
    g.write(os.path.join(ROOT, "scenes", name))


def furnace_glass():
    """The a = 0.5 furnace with a flat-faceted, untinted glass sphere in front of the camera.
    A lossless dielectric inside an enclosure of uniform radiance leaves it uniform, so every
    pixel, through the glass or not, is exactly 1 / (1 - a) = 2 (internal reflection and
    total internal reflection included: losing them darkens the glass)."""
    name = "furnace-glass"
    g = Gltf(name, "furnace a = 0.5 with a glass sphere in view: radiance 2 everywhere")
    m = g.material("furnace", (0.5,) * 3, metallic=0.0, roughness=1.0, emissive=(1.0, 1.0, 1.0))
    glass = g.material("glass", (1.0, 1.0, 1.0), metallic=0.0, roughness=0.0, transmission=1.0,
                       ior=1.5)
    points, tris = uv_sphere(40, 20, inward=True)
    prim = {"attributes": {"POSITION": g.vec3s(points)}, "mode": 4,
            "indices": g.indices(tris), "material": m}
    g.node("sphere", mesh=g.mesh("sphere", [prim]))
    gp, gt = uv_sphere(24, 12)
    gprim = {"attributes": {"POSITION": g.vec3s(gp)}, "mode": 4, "indices": g.indices(gt),
             "material": glass}
    g.node("glass_sphere", translation=[0.0, 0.0, -0.55], scale=[0.3, 0.3, 0.3],
           mesh=g.mesh("glass_sphere", [gprim]))
    g.camera("camera", (0.0, 0.0, 0.0), 1.2)
    g.write(os.path.join(ROOT, "scenes", name))


# ------------------------------------------------------------------------------------------
# Glossy: Veach's multiple-importance-sampling scene in spirit.

GLOSSY_EYE, GLOSSY_TARGET = (0.0, 2.4, 6.0), (0.0, 0.7, 0.0)
GLOSSY_LIGHT_ROW = (2.3, -1.9)  # height and depth of the emitters' centres


def glossy():
    g = Gltf("glossy", "four GGX plates (roughness 0.05-0.7) lit by spheres of radius "
             "0.03-0.5 of equal power, plus a point light")
    floor_m = g.material("floor", (0.4, 0.4, 0.4))
    wall_m = g.material("wall", (0.3, 0.3, 0.3))
    floor = g.primitive([(-4, 0, 6.5), (4, 0, 6.5), (4, 0, -2.5), (-4, 0, -2.5)],
                        [(0, 1, 2), (0, 2, 3)], floor_m, [(0, 1, 0)] * 4)
    wall = g.primitive([(-4, 0, -2.5), (4, 0, -2.5), (4, 4, -2.5), (-4, 4, -2.5)],
                       [(0, 1, 2), (0, 2, 3)], wall_m, [(0, 0, 1)] * 4)
    g.node("floor", mesh=g.mesh("floor", [floor]))
    g.node("wall", mesh=g.mesh("wall", [wall]))

    # Plates: a unit quad in the xz plane facing +y, tilted about x so that each mirrors the
    # row of lights toward the camera.
    plate_pos = g.vec3s([(-.5, 0, .5), (.5, 0, .5), (.5, 0, -.5), (-.5, 0, -.5)])
    plate_nrm = g.vec3s([(0, 1, 0)] * 4)
    plate_idx = g.indices([(0, 1, 2), (0, 2, 3)])
    ly, lz = GLOSSY_LIGHT_ROW
    for k, roughness in enumerate((0.05, 0.15, 0.35, 0.7)):
        y, z = 0.3 + 0.25 * k, 1.5 - 0.9 * k
        to_eye = _unit((GLOSSY_EYE[1] - y, GLOSSY_EYE[2] - z))
        to_light = _unit((ly - y, lz - z))
        half = _unit((to_eye[0] + to_light[0], to_eye[1] + to_light[1]))
        tilt = math.atan2(half[1], half[0])  # rotation about +x taking +y to the half vector
        m = g.material("plate %g" % roughness, (0.9, 0.9, 0.9), metallic=1.0,
                       roughness=roughness)
        prim = {"attributes": {"POSITION": plate_pos, "NORMAL": plate_nrm}, "mode": 4,
                "indices": plate_idx, "material": m}
        g.node("plate_%d" % k, translation=[0.0, y, z], rotation=x_rotation(tilt),
               scale=[3.2, 1.0, 0.6], mesh=g.mesh("plate_%d" % k, [prim]))

    # Emitters of equal power: radiance ~ 1 / r^2 (the largest has radiance 1).
    points, tris = uv_sphere(16, 8)
    s_pos, s_nrm, s_idx = g.vec3s(points), g.vec3s(points), g.indices(tris)
    tints = [(1.0, 0.85, 0.6), (0.7, 1.0, 0.7), (0.6, 0.8, 1.0), (1.0, 0.7, 0.9)]
    for k, radius in enumerate((0.03, 0.1, 0.25, 0.5)):
        m = g.material("emitter %g" % radius, (0.0, 0.0, 0.0), emissive=tints[k],
                       strength=round(0.25 / radius ** 2, 4))
        prim = {"attributes": {"POSITION": s_pos, "NORMAL": s_nrm}, "mode": 4,
                "indices": s_idx, "material": m}
        g.node("emitter_%d" % k, translation=[-1.5 + k, ly, lz], scale=[radius] * 3,
               mesh=g.mesh("emitter_%d" % k, [prim]))

    g.point_light("key_light", (0.0, 3.5, 3.0), (1.0, 1.0, 1.0), 5.0)
    g.camera("camera", GLOSSY_EYE, math.radians(40), look_at_rotation(GLOSSY_EYE, GLOSSY_TARGET))
    g.write(os.path.join(ROOT, "scenes", "glossy"))


def _unit(v):
    n = math.sqrt(sum(c * c for c in v))
    return tuple(c / n for c in v)


# ------------------------------------------------------------------------------------------
# Veach's MIS scene (Veach and Guibas 1995, fig. 9): glossy plates of four roughnesses
# reflecting four spherical lights of equal power and very different sizes, nothing else (black
# background, no point light), so that light sampling, BSDF sampling and MIS are all unbiased
# and differ only in variance (the light-vs-bsdf study).

VEACH_EYE, VEACH_TARGET = (0.0, 2.0, 6.5), (0.0, 0.8, 0.0)
VEACH_LIGHT_ROW = (2.6, -2.0)  # height and depth of the lights' centres


def veach_mis():
    g = Gltf("veach-mis", "four metallic GGX plates (roughness 0.02-0.5) reflecting four spheres of "
             "radius 0.04-0.6 and equal power; black background, no other light")
    plate_pos = g.vec3s([(-.5, 0, .5), (.5, 0, .5), (.5, 0, -.5), (-.5, 0, -.5)])
    plate_nrm = g.vec3s([(0, 1, 0)] * 4)
    plate_idx = g.indices([(0, 1, 2), (0, 2, 3)])
    ly, lz = VEACH_LIGHT_ROW
    for k, roughness in enumerate((0.02, 0.08, 0.2, 0.5)):
        y, z = 0.2 + 0.3 * k, 1.6 - 1.0 * k
        to_eye = _unit((VEACH_EYE[1] - y, VEACH_EYE[2] - z))
        to_light = _unit((ly - y, lz - z))
        half = _unit((to_eye[0] + to_light[0], to_eye[1] + to_light[1]))
        tilt = math.atan2(half[1], half[0])
        m = g.material("plate %g" % roughness, (0.8, 0.8, 0.8), metallic=1.0,
                       roughness=roughness)
        prim = {"attributes": {"POSITION": plate_pos, "NORMAL": plate_nrm}, "mode": 4,
                "indices": plate_idx, "material": m}
        g.node("plate_%d" % k, translation=[0.0, y, z], rotation=x_rotation(tilt),
               scale=[4.0, 1.0, 0.7], mesh=g.mesh("plate_%d" % k, [prim]))
    # Equal power: emitted radiance ~ 1 / r^2 (area 4 pi r^2), white.
    points, tris = uv_sphere(16, 8)
    s_pos, s_nrm, s_idx = g.vec3s(points), g.vec3s(points), g.indices(tris)
    for k, radius in enumerate((0.04, 0.12, 0.3, 0.6)):
        m = g.material("light %g" % radius, (0.0, 0.0, 0.0), emissive=(1.0, 1.0, 1.0),
                       strength=round(0.36 / radius ** 2, 4))
        prim = {"attributes": {"POSITION": s_pos, "NORMAL": s_nrm}, "mode": 4,
                "indices": s_idx, "material": m}
        g.node("light_%d" % k, translation=[-1.8 + 1.2 * k, ly, lz], scale=[radius] * 3,
               mesh=g.mesh("light_%d" % k, [prim]))
    g.camera("camera", VEACH_EYE, math.radians(38), look_at_rotation(VEACH_EYE, VEACH_TARGET),
             aspect=1.5)
    g.write(os.path.join(ROOT, "scenes", "veach-mis"))


# ------------------------------------------------------------------------------------------
# Bad inputs for the loader and CLI tests: small self-contained files (data URIs).

BAD = os.path.join(ROOT, "tests", "data", "bad")
CAMERA = {"name": "camera", "type": "perspective",
          "perspective": {"yfov": 0.7, "aspectRatio": 1.0, "znear": 0.01}}


def bad_file(name, positions, indices=None, count=None, extra=None):
    """One triangle mesh (white Lambertian) plus a camera at z = 2 looking at it; `count`
    overrides the POSITION accessor's count; `extra` is merged into the document."""
    floats = struct.pack("<%df" % (3 * len(positions)), *[c for p in positions for c in p])
    data = bytearray(floats)
    views = [{"buffer": 0, "byteOffset": 0, "byteLength": len(floats)}]
    accessors = [{"bufferView": 0, "componentType": FLOAT, "type": "VEC3",
                  "count": len(positions) if count is None else count}]
    prim = {"attributes": {"POSITION": 0}, "material": 0}
    if indices is not None:
        idx = struct.pack("<%dH" % len(indices), *indices)
        views.append({"buffer": 0, "byteOffset": len(data), "byteLength": len(idx)})
        data += idx
        while len(data) % 4:
            data.append(0)
        accessors.append({"bufferView": 1, "componentType": 5123, "type": "SCALAR",
                          "count": len(indices)})
        prim["indices"] = 1
    doc = {
        "asset": {"version": "2.0", "generator": "scenes/make_scenes.py"},
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"name": "triangle", "mesh": 0},
                  {"name": "camera", "camera": 0, "translation": [0.0, 0.0, 2.0]}],
        "meshes": [{"name": "triangle", "primitives": [prim]}],
        "materials": [{"name": "white", "pbrMetallicRoughness": {
            "baseColorFactor": [0.8, 0.8, 0.8, 1.0], "metallicFactor": 0.0,
            "roughnessFactor": 1.0}}],
        "cameras": [CAMERA],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(data), "uri": "data:application/octet-stream;base64,"
                     + base64.b64encode(bytes(data)).decode("ascii")}],
    }
    for key, value in (extra or {}).items():
        doc[key] = value
    write_json(name, doc)
    return doc


def write_json(name, doc):
    os.makedirs(BAD, exist_ok=True)
    with open(os.path.join(BAD, name), "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")


TRIANGLE = [(-0.5, -0.5, 0.0), (0.5, -0.5, 0.0), (0.0, 0.5, 0.0)]


def bad_inputs():
    os.makedirs(BAD, exist_ok=True)
    with open(os.path.join(BAD, "not-gltf.gltf"), "w") as f:
        f.write("This is not a glTF file; it is plain text.\n")

    doc = bad_file("missing-bin.gltf", TRIANGLE)
    doc["buffers"][0]["uri"] = "missing-bin.bin"  # deliberately absent
    write_json("missing-bin.gltf", doc)

    bad_file("accessor-out-of-range.gltf", TRIANGLE, count=30)
    bad_file("index-out-of-range.gltf", TRIANGLE, indices=[0, 1, 7])
    bad_file("nan-position.gltf", [TRIANGLE[0], (math.nan, -0.5, 0.0), TRIANGLE[2]])
    bad_file("inf-position.gltf", [TRIANGLE[0], TRIANGLE[1], (0.0, 0.5, math.inf)])
    # Triangle 1 is degenerate: its third vertex lies on the edge between its first two.
    bad_file("zero-area.gltf", TRIANGLE + [(0.0, -0.5, 0.0)], indices=[0, 1, 2, 0, 1, 3])

    doc = bad_file("no-camera.gltf", TRIANGLE)
    doc["scenes"] = [{"nodes": [0]}]
    doc["nodes"] = doc["nodes"][:1]
    del doc["cameras"]
    write_json("no-camera.gltf", doc)

    bad_file("required-extension.gltf", TRIANGLE, extra={
        "extensionsUsed": ["EXT_unknown_thing"], "extensionsRequired": ["EXT_unknown_thing"]})

    doc = bad_file("zero-power-light.gltf", TRIANGLE, extra={
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"name": "dark", "type": "point", "color": [1.0, 1.0, 1.0], "intensity": 0.0}]}}})
    doc["nodes"].append({"name": "dark_light", "translation": [0.0, 1.0, 1.0],
                         "extensions": {"KHR_lights_punctual": {"light": 0}}})
    doc["scenes"][0]["nodes"].append(2)
    write_json("zero-power-light.gltf", doc)


# ------------------------------------------------------------------------------------------
# The hard-case corpus (scenes/hard/<name>/): scenes that break renderers, each with what every
# method must satisfy in asset.extras.expect, read by tests/test_hard_cases.cpp:
#   kind "exact":     every pixel's radiance is `value` (W m^-2 sr^-1);
#   kind "black":     every pixel is exactly 0;
#   kind "invariant": the image equals that of scenes/<reference> rendered the same way;
#   kind "agree":     the unbiased methods agree with each other (no exact answer known);
#   kind "finite":    exit 0 and finite, non-negative pixels only;
#   kind "error":     exit 2 with one line containing `message`.
# `flags` adds render flags; `methods` limits the claim to those methods, `exclude` takes
# methods out of it (they must still exit 0 with finite pixels); `exact_also` names methods
# that are not complete but must reach an "exact" case's value too (within twice its
# tolerance, as biased methods); `note` says why the case is hard, and why a method is
# excluded.

HARD = os.path.join(ROOT, "scenes", "hard")


def hard_write(g):
    g.write(os.path.join(HARD, g.name))


def furnace_doc(name, albedo, note):
    g = Gltf(name, note)
    m = g.material("furnace", (albedo,) * 3, metallic=0.0, roughness=1.0, emissive=(1.0, 1.0, 1.0))
    points, tris = uv_sphere(40, 20, inward=True)
    prim = {"attributes": {"POSITION": g.vec3s(points)}, "mode": 4,
            "indices": g.indices(tris), "material": m}
    g.node("sphere", mesh=g.mesh("sphere", [prim]))
    g.camera("camera", (0.0, 0.0, 0.0), 1.2)
    return g


def cornell_box_doc(name, note):
    """The default scene's Cornell box (glass and mirror spheres), to be moved or scaled."""
    g = Gltf(name, note)
    mats = cornell_room(g)
    glass = g.material("glass", (1.0, 1.0, 1.0), metallic=0.0, roughness=0.0, transmission=1.0,
                       ior=1.5)
    mirror = g.material("mirror", (0.9, 0.9, 0.9), metallic=1.0, roughness=0.0)
    points, tris = uv_sphere(32, 16)
    pos, nrm, idx = g.vec3s(points), g.vec3s(points), g.indices(tris)
    for name_, material, t in (("mirror_sphere", mirror, [-0.45, 0.35, -0.35]),
                               ("glass_sphere", glass, [0.45, 0.35, 0.3])):
        prim = {"attributes": {"POSITION": pos, "NORMAL": nrm}, "mode": 4, "indices": idx,
                "material": material}
        g.node(name_, translation=t, scale=[0.35] * 3, mesh=g.mesh(name_, [prim]))
    cornell_light_and_camera(g, mats)
    return g


def quad(g, corners, material, normal):
    return g.primitive(corners, [(0, 1, 2), (0, 2, 3)], material, [normal] * 4)


def floor_room(g, note_light=None):
    """A grey floor (4 m square) and a back wall, with a camera looking down at the floor."""
    grey = g.material("grey", (0.5, 0.5, 0.5))
    floor = quad(g, [(-2, 0, 2), (2, 0, 2), (2, 0, -2), (-2, 0, -2)], grey, (0, 1, 0))
    wall = quad(g, [(-2, 0, -2), (2, 0, -2), (2, 3, -2), (-2, 3, -2)], grey, (0, 0, 1))
    g.node("room", mesh=g.mesh("room", [floor, wall]))
    eye, target = (0.0, 1.6, 2.4), (0.0, 0.0, -0.2)
    g.camera("camera", eye, math.radians(45), look_at_rotation(eye, target))
    return grey


def hard_furnaces():
    """Furnaces of albedo 0.99 and 0.999: long paths, exact radiance 1/(1-a)."""
    # Paths average 1/(1-a) bounces here, so the tests' power is bought dearly: a z-test able
    # to see a 2 % error at a = 0.99 and a 5 % one at a = 0.999 (the capped roulette was 9 %
    # and 78 % off), photon mapping within twice that.
    for a, tol, photons in ((0.99, "2", "200k"), (0.999, "5", "50k")):
        g = furnace_doc("furnace-%g" % a, a, "albedo %g: a capped roulette (0.95) has infinite "
                        "variance here; exact radiance 1/(1-a)" % a)
        g.expect(kind="exact", value=round(1 / (1 - a), 6), flags=["--photons", photons],
                 tolerance=int(tol) / 100, exact_also=["radiosity"], exclude=["bdpt", "vcm", "mlt"],
                 note="unbiased methods: a z-test with the power to see a %s %% error; photon "
                 "mapping within twice that; radiosity too (it is not complete, but a closed "
                 "diffuse room is all it needs: its error is the solver's stopping point and "
                 "the facets' meshing). bdpt, vcm and mlt only stay finite here: each of "
                 "a sample's 1/(1-a) camera vertices makes up to 16 connections, so the "
                 "test's samples would take minutes (their furnace tests, a = 0.5 and 0.95, "
                 "are in tests/test_bdpt.cpp, test_vcm.cpp and test_mlt.cpp)" % tol)
        hard_write(g)


def hard_moved_boxes():
    """The default box far from the origin, scaled, mirrored or under a non-normalised
    rotation: the same image as the default box's."""
    for name, transform, note in (
            ("cornell-far-3e4", {"translation": [3e4, 0.0, 0.0]},
             "the default box 3e4 m from the origin (float grid 2 mm)"),
            ("cornell-far-1e5", {"translation": [1e5, 1e5, 0.0]},
             "the default box 1e5 m from the origin (float grid 8 mm): photons stack on the grid"),
            ("cornell-tiny", {"scale": [1e-3] * 3}, "the default box scaled by 1e-3"),
            ("cornell-huge", {"scale": [1e3] * 3}, "the default box scaled by 1e3"),
            ("cornell-mirrored", {"scale": [-1.0, 1.0, 1.0]},
             "the default box and camera under a negative scale: the same image"),
            ("cornell-unnormalised", {"rotation": [0.0, 0.0, 0.0, 3.0]},
             "a non-normalised identity quaternion (the loader normalises it)")):
        g = cornell_box_doc(name, note)
        g.wrap("moved", **transform)
        g.expect(kind="invariant", reference="cornell-box", note=note)
        hard_write(g)


def hard_huge_coordinates():
    """A camera or a light beyond the loader's coordinate limit: an error."""
    for name, where in (("huge-camera", "camera"), ("huge-light", "light")):
        g = Gltf(name, "a %s at x = 1e19 m (beyond Embree's range)" % where)
        floor_room(g)
        if where == "camera":
            g.doc["nodes"][-1]["translation"] = [1e19, 1.6, 2.4]
            g.point_light("lamp", (0.0, 2.0, 0.0), (1.0, 1.0, 1.0), 10.0)
        else:
            g.point_light("lamp", (1e19, 2.0, 0.0), (1.0, 1.0, 1.0), 10.0)
        g.expect(kind="error", message="beyond", note="coordinates past the loader's limit")
        hard_write(g)


def hard_slivers():
    """The floor as a fan of triangles of aspect ~1e6, against the same floor as two."""
    for name, slivers in (("slivers", True), ("slivers-reference", False)):
        g = Gltf(name, "a floor of sliver triangles (aspect 1e6)" if slivers else
                 "the sliver floor as two triangles")
        grey = g.material("grey", (0.5, 0.5, 0.5))
        light = g.material("light", (0.0, 0.0, 0.0), emissive=(1.0, 1.0, 1.0), strength=10.0)
        if slivers:
            n = 64
            pts = [(-2.0, 0.0, 2.0)] + [(-2.0 + 4.0 * i / n, 0.0, -2.0) for i in range(n + 1)]
            pts += [(2.0, 0.0, -2.0 + 4.0 * i / n) for i in range(1, n + 1)]
            tris = [(0, i + 1, i) for i in range(1, len(pts) - 1)]
            # plus near-degenerate slivers along one edge: 1e-6 m wide, 1 m long
            base = len(pts)
            for i in range(16):
                x = -1.5 + 0.2 * i
                pts += [(x, 0.0, 1.0), (x + 1e-6, 0.0, 1.0), (x, 0.0, 0.0)]
                tris.append((base + 3 * i, base + 3 * i + 1, base + 3 * i + 2))
            floor = g.primitive(pts, [(t[0], t[2], t[1]) for t in tris], grey, [(0, 1, 0)] * len(pts))
        else:
            floor = quad(g, [(-2, 0, 2), (2, 0, 2), (2, 0, -2), (-2, 0, -2)], grey, (0, 1, 0))
        lamp = quad(g, [(-0.3, 1.5, -0.3), (0.3, 1.5, -0.3), (0.3, 1.5, 0.3), (-0.3, 1.5, 0.3)],
                    light, (0, -1, 0))
        g.node("floor", mesh=g.mesh("floor", [floor]))
        g.node("lamp", mesh=g.mesh("lamp", [lamp]))
        eye, target = (0.0, 1.2, 2.5), (0.0, 0.0, 0.0)
        g.camera("camera", eye, math.radians(50), look_at_rotation(eye, target))
        if slivers:
            g.expect(kind="invariant", reference="hard/slivers-reference",
                     note="slivers must not change the image (the extra slivers overlap the fan: "
                          "coincident faces of one material)")
        else:
            g.expect(kind="agree")
        hard_write(g)


def hard_point_lights():
    """Point lights 1e-6 m and 1e-2 m above the floor."""
    for name, height in (("point-light-1e-6", 1e-6), ("point-light-1e-2", 1e-2)):
        g = Gltf(name, "a point light %g m above the floor" % height)
        floor_room(g)
        g.point_light("lamp", (0.0, height, 0.0), (1.0, 1.0, 1.0), 5.0)
        if height < 1e-3:
            g.expect(kind="invariant", methods=["light"], reference="hard/point-light-1e-2",
                     note="the micro-spot under the lamp holds nearly all of the floor's direct "
                          "light: the light tracer finds it, eye-path methods sample it with "
                          "probability ~ (h / pixel)^2 (docs/hard-cases.md)")
        else:
            g.expect(kind="finite", note="the reference of point-light-1e-6")
        hard_write(g)


def hard_closed_boxes():
    """Closed boxes: a light sealed in one, the camera inside a glass one, total internal
    reflection in a glass slab."""
    g = Gltf("sealed-box", "an area light sealed inside a closed box on the floor")
    floor_room(g)
    light = g.material("light", (0.0, 0.0, 0.0), emissive=(1.0, 1.0, 1.0), strength=50.0)
    white = g.material("white", (0.8, 0.8, 0.8))
    g.node("box", translation=[0.0, 0.4, 0.0], scale=[0.8] * 3, mesh=closed_box(g, white))
    g.node("inner_lamp", mesh=g.mesh("inner_lamp", [quad(
        g, [(-0.1, 0.6, -0.1), (0.1, 0.6, -0.1), (0.1, 0.6, 0.1), (-0.1, 0.6, 0.1)], light,
        (0, -1, 0))]))
    g.expect(kind="black", exclude=["lightmap", "radiosity"],
             note="no light leaves the box: photons inside must not be found outside (the "
                  "lightmap method still leaks at texel scale where a texel straddles a wall: "
                  "docs/lightmaps.md; radiosity leaks the same way as "
                  "lightmap: a floor texel under a wall of the box has its quadrature point "
                  "inside and is read outside: docs/radiosity.md)")
    hard_write(g)

    g = Gltf("camera-in-glass", "the camera inside a glass block, looking at a lit floor")
    floor_room(g)
    glass = g.material("glass", (1.0, 1.0, 1.0), metallic=0.0, roughness=0.0, transmission=1.0,
                       ior=1.5)
    g.node("block", translation=[0.0, 1.6, 2.4], scale=[0.6] * 3, mesh=closed_box(g, glass))
    g.point_light("lamp", (0.5, 2.0, 0.0), (1.0, 1.0, 1.0), 10.0)
    g.expect(kind="finite", note="every eye path starts inside glass (L ... S E)")
    hard_write(g)

    g = Gltf("tir-block", "a glass slab seen edge-on: light inside it is totally reflected")
    floor_room(g)
    glass = g.material("glass", (1.0, 1.0, 1.0), metallic=0.0, roughness=0.0, transmission=1.0,
                       ior=1.5)
    g.node("slab", translation=[0.0, 0.3, 0.0], scale=[1.6, 0.2, 1.0], mesh=closed_box(g, glass))
    light = g.material("light", (0.0, 0.0, 0.0), emissive=(1.0, 0.9, 0.8), strength=8.0)
    g.node("lamp", mesh=g.mesh("lamp", [quad(
        g, [(-0.4, 2.5, -0.4), (0.4, 2.5, -0.4), (0.4, 2.5, 0.4), (-0.4, 2.5, 0.4)], light,
        (0, -1, 0))]))
    g.expect(kind="agree", note="total internal reflection in the slab")
    hard_write(g)


def hard_glossy_grazing():
    """GGX planes (roughness 0.001 and 1) seen at a grazing angle."""
    for r in (0.001, 1.0):
        g = Gltf("glossy-grazing-%g" % r, "a GGX plane (roughness %g) seen at 89 degrees" % r)
        m = g.material("plane", (0.9, 0.9, 0.9), metallic=1.0, roughness=r)
        plane = quad(g, [(-50, 0, 50), (50, 0, 50), (50, 0, -50), (-50, 0, -50)], m, (0, 1, 0))
        g.node("plane", mesh=g.mesh("plane", [plane]))
        light = g.material("light", (0.0, 0.0, 0.0), emissive=(1.0, 1.0, 1.0), strength=2.0)
        g.node("lamp", mesh=g.mesh("lamp", [quad(
            g, [(-5, 3, -40), (5, 3, -40), (5, 3, -30), (-5, 3, -30)], light, (0, -1, 0))]))
        eye = (0.0, 0.3, 10.0)
        g.camera("camera", eye, math.radians(20), look_at_rotation(eye, (0.0, 0.0, -7.2)))
        g.expect(kind="agree" if r >= 1 else "finite", note="grazing angles on GGX")
        hard_write(g)


def hard_fields_of_view():
    """The default box seen with vertical fields of view of 1e-4 rad and 179 degrees."""
    for name, fov in (("fov-1e-4", 1e-4), ("fov-179", math.radians(179))):
        g = cornell_box_doc(name, "the default box seen with a vertical field of view of %g rad" % fov)
        cam = g.doc["cameras"][0]["perspective"]
        cam["yfov"] = fov
        g.doc["nodes"][-1]["translation"] = [0.0, 1.0, 0.9] if fov > 3 else [0.0, 0.35, 3.9]
        if fov < 1:  # aim at the glass sphere's caustic on the floor
            g.doc["nodes"][-1]["rotation"] = look_at_rotation((0.0, 0.35, 3.9), (0.45, 0.0, 0.3))
        g.expect(kind="agree", bound=0.15 if fov < 1 else 0.05,
                 **({"exclude": ["vcm"]} if fov < 1 else {}),
                 note="the analysis must not skip the maps on thin evidence" +
                      ("; a 1e-4 rad view spans a few mm of a caustic, which the caustic map "
                       "(k = 50 of 10k photons) blurs; vcm's merging radius (0.5 % of the "
                       "scene's diagonal, 1.7 cm) is wider than the whole view, and at 16 x 16 "
                       "px its 256 light paths per iteration leave merging to carry the "
                       "caustic: blurred over the radius, it came out 33 % dark" if fov < 1
                       else ""))
        hard_write(g)


def hard_degenerate_lighting():
    """Every photon on one point, no light at all, black materials."""
    g = Gltf("photons-one-point", "a spot light of cone 1e-6 rad: every photon lands on one point")
    floor_room(g)
    g.spot_light("pin", (0.0, 1.0, 0.0), x_rotation(-math.pi / 2), (1.0, 1.0, 1.0), 1e6, 1e-6)
    g.expect(kind="finite", note="photons piled on one point")
    hard_write(g)

    g = Gltf("no-lights", "a floor and a wall, no light")
    floor_room(g)
    g.expect(kind="black", note="no light: black, with a warning")
    hard_write(g)

    g = Gltf("black-materials", "black materials under a visible area light")
    black = g.material("black", (0.0, 0.0, 0.0))
    g.node("room", mesh=g.mesh("room", [quad(
        g, [(-2, 0, 2), (2, 0, 2), (2, 0, -2), (-2, 0, -2)], black, (0, 1, 0))]))
    light = g.material("light", (0.0, 0.0, 0.0), emissive=(1.0, 1.0, 1.0), strength=3.0)
    g.node("lamp", mesh=g.mesh("lamp", [quad(
        g, [(-0.5, 1.0, -1.5), (0.5, 1.0, -1.5), (0.5, 2.0, -1.5), (-0.5, 2.0, -1.5)], light,
        (0, 0, 1))]))
    g.camera("camera", (0.0, 1.5, 2.5), math.radians(45))
    g.expect(kind="invariant", reference="raycast", note="only the emitter itself is seen")
    hard_write(g)


def hard_coincident_faces():
    """Coplanar faces of two materials on one floor."""
    g = Gltf("coincident-faces", "two coplanar quads of different materials on one floor")
    red = g.material("red", (0.8, 0.1, 0.1))
    blue = g.material("blue", (0.1, 0.1, 0.8))
    corners = [(-1, 0, 1), (1, 0, 1), (1, 0, -1), (-1, 0, -1)]
    g.node("a", mesh=g.mesh("a", [quad(g, corners, red, (0, 1, 0))]))
    g.node("b", mesh=g.mesh("b", [quad(g, corners, blue, (0, 1, 0))]))
    g.point_light("lamp", (0.0, 1.5, 0.0), (1.0, 1.0, 1.0), 5.0)
    eye = (0.0, 1.5, 2.0)
    g.camera("camera", eye, math.radians(50), look_at_rotation(eye, (0.0, 0.0, 0.0)))
    g.expect(kind="agree", note="the loader keeps the first of coincident faces and warns")
    hard_write(g)


def hard_glass_ior_1():
    """Glass of ior 1 bends nothing and reflects nothing: the default box with its glass
    sphere at ior 1, against the box without the sphere."""
    for name, keep_glass in (("glass-ior-1", True), ("glass-ior-1-reference", False)):
        g = cornell_box_doc(name, "the default box, its glass sphere of ior 1" if keep_glass
                            else "the default box without its glass sphere")
        glass = next(m for m in g.doc["materials"] if m["name"] == "glass")
        glass["extensions"]["KHR_materials_ior"]["ior"] = 1.0
        if not keep_glass:
            index = next(i for i, n in enumerate(g.doc["nodes"]) if n["name"] == "glass_sphere")
            g.doc["scenes"][0]["nodes"].remove(index)
        if keep_glass:
            g.expect(kind="invariant", reference="hard/glass-ior-1-reference",
                     exclude=["raycast", "whitted", "radiosity"],
                     note="an interface of ior 1 must not change the image (raycast shades the "
                          "sphere's surface; Whitted's shadow rays stop at glass, and so do "
                          "radiosity's, and its form factors' visibility rays: ideal specular "
                          "surfaces are no patches and pass no light on, the classical limit)")
        else:
            g.expect(kind="finite", note="the reference of glass-ior-1")
        hard_write(g)


def hard_tiny_lights():
    """The default and the diffuse box lit by a 1 mm square light of the same power."""
    g = cornell_box_doc("light-1mm", "the default box lit by a 1 mm square light of the same power")
    g.doc["nodes"][next(i for i, n in enumerate(g.doc["nodes"]) if n["name"] == "light")][
        "scale"] = [0.002, 1.0, 0.002]
    lamp = next(m for m in g.doc["materials"] if m["name"] == "light")
    lamp["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"] *= (0.5 / 0.001) ** 2
    g.expect(kind="finite",
             note="seen directly and through the spheres, a 1 mm light is found by the light "
                  "tracer's connections only: eye paths hit it too rarely to test a mean at this "
                  "size (light-1mm-diffuse tests the room it lights)")
    hard_write(g)

    g = Gltf("light-1mm-diffuse", "the diffuse Cornell box lit by a 1 mm square light of the "
             "same power, seen from the floor view (the light out of frame)")
    mats = cornell_room(g)
    box = open_box(g, mats["white"])
    g.node("short_box", translation=[0.35, 0.3, 0.35], rotation=y_rotation(-math.radians(17)),
           scale=[0.6, 0.6, 0.6], mesh=box)
    cornell_light_and_camera(g, mats)
    g.doc["nodes"][-2]["scale"] = [0.002, 1.0, 0.002]  # the light's node
    g.doc["nodes"][-1].update(translation=list(FLOOR_EYE),
                              rotation=list(look_at_rotation(FLOOR_EYE, FLOOR_TARGET)))
    lamp = next(m for m in g.doc["materials"] if m["name"] == "light")
    lamp["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"] *= (0.5 / 0.001) ** 2
    g.expect(kind="agree", bound=0.05, note="a tiny bright light: every method agrees with path")
    hard_write(g)


def hard_tiny_budgets():
    """Fewer photons than k, and a one-pixel image."""
    g = cornell_box_doc("k-exceeds-photons", "the default box with 64 photons and k = 1000")
    g.expect(kind="finite", flags=["--photons", "64", "--caustic-photons", "16", "--k", "1000",
                                   "--caustic-k", "500"],
             note="density estimates with fewer photons than k stay finite")
    hard_write(g)

    g = cornell_box_doc("image-1x1", "the default box rendered to one pixel")
    g.expect(kind="finite", flags=["--width", "1", "--height", "1"], note="a 1x1 image")
    hard_write(g)


# The hard-case corpus (scenes/hard), one group of cases after another.
HARD_CASE_GROUPS = (
    hard_furnaces, hard_moved_boxes, hard_huge_coordinates, hard_slivers, hard_point_lights,
    hard_closed_boxes, hard_glossy_grazing, hard_fields_of_view, hard_degenerate_lighting,
    hard_coincident_faces, hard_glass_ior_1, hard_tiny_lights, hard_tiny_budgets,
)


def hard_cases():
    for group in HARD_CASE_GROUPS:
        group()


def closed_box(g, material):
    """A unit cube, all six faces, outward normals."""
    return g.mesh("closed_box", [cube_primitive(g, material, CUBE_FACES)])


def main():
    cornell_box()
    cornell_diffuse()
    furnace(0.5)
    furnace(0.95)
    furnace_glass()
    glossy()
    veach_mis()
    small_light()
    point_light()
    glass_point_light()
    water_block()
    hard_cases()
    bad_inputs()


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Scenes for validating the bidirectional methods against Mitsuba 3 that are not shipped:
variants of the shipped Cornell rooms, written with scenes/make_scenes.py's own code into
build/validation/ (or the folder given).

    python3 bench/validation_scenes.py [OUT_DIR]

  small-light-down   the diffuse Cornell box lit by a 1 cm square light 2 cm below the
                     ceiling, facing down, with the 0.5 m light's power (direct light from a
                     tiny source: next-event estimation's case; scenes/small-light faces up)
"""
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "scenes"))
import make_scenes as ms  # noqa: E402


def small_light_down(out):
    g = ms.Gltf("small-light-down", "Cornell box, all Lambertian, 1 cm light facing down")
    mats = ms.cornell_room(g)
    ms.cornell_boxes(g, mats)
    lamp = g.material("lamp", (0.0, 0.0, 0.0), emissive=(1.0, 0.8, 0.55), strength=50000.0)
    h, y = 0.005, 1.98
    corners = [(-h, y, -h), (h, y, -h), (h, y, h), (-h, y, h)]  # counter-clockwise from below
    light = g.primitive(corners, [(0, 1, 2), (0, 2, 3)], lamp, [(0, -1, 0)] * 4)
    g.node("light", mesh=g.mesh("light", [light]))
    g.camera("camera", (0.0, 1.0, 3.9), math.radians(40))
    g.write(os.path.join(out, "small-light-down"))


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(HERE), "build",
                                                             "validation")
    small_light_down(out)
    print(f"validation_scenes: wrote {out}/small-light-down", file=sys.stderr)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""pm and sppm under a 20 s budget at 256 x 256 against independent Mitsuba references.

    python3 bench/pm_time_validation.py [--time 20] [--width 256] [--scenes a,b] [--seeds 0]

For each scene: makes its Mitsuba 3 reference with bench/mitsuba_reference.py into
build/refs/<scene>-<width>.exr unless it exists (the integrator and spp below; the
diffuse Cornell box uses tests/data/refs/cornell-diffuse, Mitsuba's own 256 x 256 image),
renders `caustic render --method pm --time T` and `--method sppm --time T` at the reference's
size (default flags otherwise), and prints caustic compare's relative MSE, the reference's own
share of it (noise_relmse from the reference's JSON: its two halves' difference), the corrected
figure (measured minus that share) and the passes and samples each render ran. Issue 16's
target: relative MSE <= 0.005. Timings are wall-clock on whatever machine this runs on; on the
shared 2-core machine they vary with the other jobs.
"""

import argparse
import json
import os
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CAUSTIC = os.path.join(REPO, "build", "caustic")

# scene -> (Mitsuba integrator, spp of the 256 x 256 reference). ptracer where the camera sees
# light that no path tracer finds in time (a 1 cm light; a point light through glass, which a
# path tracer never reaches); path where the camera sees specular surfaces (the light tracer
# cannot render L ... S E). spp chosen for a reference noise (noise_relmse) well below 0.005 within about 5 minutes
# each on 2 shared cores (docs/pm.md has the seconds).
SCENES = {
    "cornell-box": ("path", 4096),
    "small-light": ("ptracer", 2048),
    "water-block": ("path", 8192),
    "cornell-diffuse": (None, None),  # tests/data/refs/cornell-diffuse (7680 spp, 256 x 256)
    "glass-point-light": ("ptracer", 4096),
}


def reference(scene, width):
    if scene == "cornell-diffuse":
        if width != 256:
            sys.exit("pm_time_validation: cornell-diffuse's reference is 256 x 256 only")
        return os.path.join(REPO, "tests", "data", "refs", "cornell-diffuse", "cornell-diffuse.exr"), None
    integrator, spp = SCENES[scene]
    out = os.path.join(REPO, "build", "refs", f"{scene}-{width}.exr")
    if not os.path.exists(out):
        os.makedirs(os.path.dirname(out), exist_ok=True)
        subprocess.run([sys.executable, os.path.join(REPO, "bench", "mitsuba_reference.py"),
                        os.path.join(REPO, "scenes", scene, scene + ".gltf"), "--width", str(width),
                        "--height", str(width), "--spp", str(spp), "--integrator", integrator,
                        "-o", out], check=True)
    with open(os.path.splitext(out)[0] + ".json") as f:
        return out, json.load(f)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--time", type=float, default=20)
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--methods", default="pm,sppm")
    ap.add_argument("--seeds", default="0", help="comma separated render seeds")
    args = ap.parse_args()
    out_dir = os.path.join(REPO, "build", "pm-time-validation")
    os.makedirs(out_dir, exist_ok=True)
    print("| scene | method | seed | wall s | passes | spp | rel. MSE | reference's share | corrected |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for scene in args.scenes.split(","):
        ref, meta = reference(scene, args.width)
        share = meta.get("noise_relmse") if meta else None
        for method in args.methods.split(","):
            for seed in args.seeds.split(","):
                img = os.path.join(out_dir, f"{scene}-{method}-{seed}.exr")
                st = os.path.splitext(img)[0] + ".json"
                t0 = time.perf_counter()
                subprocess.run([CAUSTIC, "render", os.path.join(REPO, "scenes", scene, scene + ".gltf"),
                                "--method", method, "--time", str(args.time), "--width", str(args.width),
                                "--height", str(args.width), "--seed", seed, "-q", "-o", img,
                                "--stats", st], check=True)
                wall = time.perf_counter() - t0
                cmp_json = os.path.join(out_dir, "compare.json")
                subprocess.run([CAUSTIC, "compare", img, ref, "--stats", cmp_json], check=True,
                               stdout=subprocess.DEVNULL)
                with open(cmp_json) as f:
                    rel = json.load(f)["relative_mse"]["value"]
                with open(st) as f:
                    stats = json.load(f)
                passes = stats.get("pm.passes", stats.get("sppm.passes", {})).get("value", 0)
                spp = stats["samples_per_pixel"]["value"]
                share_s = f"{share:.4g}" if share is not None else "unknown"
                corr = f"{rel - share:.4g}" if share is not None else ""
                print(f"| {scene} | {method} | {seed} | {wall:.1f} | {passes:.0f} | {spp:.0f} | {rel:.4g} | "
                      f"{share_s} | {corr} |", flush=True)


if __name__ == "__main__":
    main()

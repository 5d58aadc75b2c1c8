#!/usr/bin/env python3
"""A converged reference image of a Caustic scene by Mitsuba 3, for the test suite.

    python3 bench/mitsuba_reference.py scenes/cornell-box/cornell-box.gltf \\
        --width 64 --height 64 --spp 65536 -o tests/data/refs/cornell-box-64.exr

Converts the scene with mitsuba_efficiency.py's converter (Lambertian, ideal mirror and smooth
dielectric materials, emissive triangles, point lights; anything else is an error), renders it
with Mitsuba's `path` integrator, or `ptracer` with --integrator ptracer (llvm_ad_rgb,
unlimited depth, independent sampler, box filter) in
passes of --spp-per-pass with distinct seeds, as two halves, and writes their mean as a
32-bit float RGB EXR, plus OUT.json: the spp, the noise (RMSE(half1 - half2) / 2, an estimate
of the reference's own RMSE against the exact image, and noise_relmse, the same in caustic
compare's relative MSE), the mean RGB, the versions and the seconds. Mitsuba is only a measuring stick: it runs in the virtual environment that
mitsuba_efficiency.py creates (build-mitsuba-venv/), never as a dependency of Caustic.
"""

import argparse
import json
import math
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import mitsuba_efficiency as me  # noqa: E402  (the converter, the environment, EXR I/O)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("--width", type=int, default=64)
    ap.add_argument("--height", type=int, default=64)
    ap.add_argument("--spp", type=int, default=65536, help="samples per pixel in all (two halves)")
    ap.add_argument("--spp-per-pass", type=int, default=1024)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--integrator", choices=["path", "ptracer"], default="path",
                    help="Mitsuba's path tracer, or its light tracer (ptracer: particles from the "
                         "lights connected to the camera; converges far faster where light "
                         "reaches the camera's surfaces only indirectly, as in scenes/small-light, "
                         "but cannot see paths whose last bounce is ideal specular)")
    ap.add_argument("-o", "--output", required=True, help="OUT.exr (and OUT.json beside it)")
    args = ap.parse_args()
    if args.width < 1 or args.height < 1 or args.spp < 2 or args.spp_per_pass < 1:
        me.die("--width, --height, --spp-per-pass must be >= 1 and --spp >= 2")
    if not args.output.endswith(".exr"):
        me.die("--output must end in .exr")
    me.ensure_environment()
    import numpy as np
    import mitsuba as mi
    import drjit as dr
    mi.set_variant("llvm_ad_rgb")
    mi.set_log_level(mi.LogLevel.Warn)

    scene_path = os.path.abspath(args.scene)
    gs = me.GltfScene(scene_path)
    scene_dict = me.to_mitsuba(gs, args.width, args.height, args.spp_per_pass)
    scene_dict["integrator"] = {"type": args.integrator, "max_depth": -1}
    mscene = mi.load_dict(scene_dict)
    half = args.spp // 2
    t0 = time.perf_counter()
    halves = []
    for h in range(2):
        acc, done, i = 0.0, 0, 0
        while done < half:
            n = min(args.spp_per_pass, half - done)
            seed = args.seed * 1_000_000 + h * 100_000 + i
            acc = acc + np.array(mi.render(mscene, spp=n, seed=seed), dtype=np.float64) * n
            done, i = done + n, i + 1
            me.log(f"mitsuba_reference: half {h + 1}: {done}/{half} spp, {time.perf_counter() - t0:.0f} s")
        halves.append(acc / half)
    img = (halves[0] + halves[1]) / 2
    noise = math.sqrt(float(np.mean((halves[0] - halves[1]) ** 2))) / 2
    # The same in caustic compare's relative MSE ((A - B)^2 / (B^2 + 0.01)): the share of a
    # render's measured relative MSE against this image that is the image's own noise.
    noise_relmse = float(np.mean((halves[0] - halves[1]) ** 2 / 4 / (img ** 2 + 0.01)))
    tmp = args.output + ".partial.exr"
    me.write_exr(tmp, img)
    os.replace(tmp, args.output)
    meta = {
        "scene": os.path.relpath(scene_path, me.REPO),
        "width": args.width, "height": args.height, "spp": 2 * half,
        "noise_rmse": noise,
        "noise_note": "RMSE(half1 - half2) / 2: the reference's own RMSE against the exact image",
        "noise_relmse": noise_relmse,
        "noise_relmse_note": "mean of (half1 - half2)^2 / 4 / (ref^2 + 0.01): the reference's own "
                             "error in caustic compare's relative MSE",
        "mean_rgb": img.reshape(-1, 3).mean(0).tolist(),
        "renderer": f"Mitsuba {mi.__version__} (drjit {dr.__version__}), llvm_ad_rgb, {args.integrator} "
                    "max_depth -1, independent sampler, box filter",
        "seconds": time.perf_counter() - t0,
        "command": "python3 bench/mitsuba_reference.py " + " ".join(sys.argv[1:]),
    }
    with open(os.path.splitext(args.output)[0] + ".json", "w") as f:
        json.dump(meta, f, indent=1)
    me.log(f"mitsuba_reference: wrote {args.output}: mean RGB {np.round(meta['mean_rgb'], 4).tolist()}, "
           f"noise RMSE {noise:.3g}, {meta['seconds']:.0f} s")


if __name__ == "__main__":
    main()

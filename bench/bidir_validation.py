#!/usr/bin/env python3
"""The bidirectional methods against Mitsuba 3 references (docs/bidirectional.md, "Validation").

    python3 bench/bidir_validation.py                     # every scene below with its reference
    python3 bench/bidir_validation.py --scenes cornell-box --repeats 4

For each scene with a reference image REF (an EXR with a JSON beside it giving noise_rmse,
the reference's own RMSE, as mitsuba_reference.py writes), every method renders R times at the
reference's size with seeds 1..R and the given samples per pixel, and the script reports:
  - RMSE: sqrt of the mean over renders of the MSE against REF (all pixels and channels);
  - noise: what noise alone explains, sqrt(v + noise_rmse^2), v the renders' own per-value
    variance (the sample variance across the R renders, averaged over pixels and channels);
  - ratio RMSE / noise: 1 for an unbiased method (up to the estimate's spread); bias makes it
    larger (the issue's bound for bdpt: 1.25);
  - relative MSE of one render (core/film.h: (x - r)^2 / (r^2 + 0.01), pixels whose reference
    luminance exceeds 1.5 left out), mean over renders (the bound for vcm and mlt: 0.01);
  - the image mean against the reference's.
Then distribution at --max-depth D against path at the same depth (no roulette), both by
Caustic (8 renders each at least): per 8x8 block t-statistics from the renders' spread, their
mean square over blocks and channels normalised to 1 for agreement, and the largest.
Writes bench/results/bidir_validation.json. Needs numpy and the OpenEXR module.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bidir_efficiency import read_exr  # noqa: E402

# scene -> (gltf, reference, camera flags)
SCENES = {
    "cornell-box": ("scenes/cornell-box/cornell-box.gltf", "tests/data/refs/cornell-box-64.exr"),
    "cornell-diffuse": ("tests/data/refs/cornell-diffuse/cornell-diffuse.gltf",
                        "tests/data/refs/cornell-diffuse/cornell-diffuse.exr"),
    "small-light": ("scenes/small-light/small-light.gltf", "tests/data/refs/small-light-64.exr"),
    "small-light-down": ("build/validation/small-light-down/small-light-down.gltf",
                         "build/refs/small-light-down-64.exr"),
    "point-light": ("scenes/point-light/point-light.gltf", "tests/data/refs/point-light-64.exr"),
    "water-block": ("scenes/water-block/water-block.gltf", "tests/data/refs/water-block-64.exr"),
}


def render(binary, gltf, method, spp, w, h, seed, out, extra=()):
    subprocess.run([binary, "render", os.path.join(REPO, gltf), "--method", method, "--spp", str(spp),
                    "--width", str(w), "--height", str(h), "--seed", str(seed), "-o", out, "-q",
                    *extra], check=True, stderr=subprocess.DEVNULL)
    return read_exr(out)


def noise_of(ref_path):
    meta = os.path.splitext(ref_path)[0] + ".json"
    if os.path.exists(meta):
        return json.load(open(meta))["noise_rmse"]
    return {"tests/data/refs/cornell-diffuse/cornell-diffuse.exr": 0.0030}.get(
        os.path.relpath(ref_path, REPO), 0.0)


def method_figures(images, ref, noise):
    import numpy as np
    stack = np.array(images)
    mses = [float(((im - ref) ** 2).mean()) for im in images]
    own = float(stack.var(axis=0, ddof=1).mean())
    lum = 0.2126 * ref[..., 0] + 0.7152 * ref[..., 1] + 0.0722 * ref[..., 2]
    keep = lum <= 1.5
    rel = [float((((im - ref) ** 2) / (ref ** 2 + 0.01))[keep].mean()) for im in images]
    rmse = math.sqrt(np.mean(mses))
    explained = math.sqrt(own + noise ** 2)
    return {"rmse": rmse, "noise": explained, "ratio": rmse / explained, "own_variance": own,
            "relative_mse": float(np.mean(rel)), "mean": stack.mean(axis=(0, 1, 2)).tolist()}


def distribution_check(binary, gltf, w, h, depth, repeats, tmp):
    import numpy as np
    imgs = {}
    for method, spp, extra in (("distribution", 4, ("--max-depth", str(depth))),
                               ("path", 64, ("--max-depth", str(depth), "--rr-depth", str(depth + 1)))):
        imgs[method] = np.array([render(binary, gltf, method, spp, w, h, 100 + r,
                                        os.path.join(tmp, f"d-{method}-{r}.exr"), extra)
                                 for r in range(repeats)])
    b = 8
    blocks = {m: v.reshape(repeats, h // b, b, w // b, b, 3).mean(axis=(2, 4)) for m, v in imgs.items()}
    ma, mb = blocks["distribution"].mean(0), blocks["path"].mean(0)
    sa = blocks["distribution"].std(0, ddof=1) / math.sqrt(repeats)
    sb = blocks["path"].std(0, ddof=1) / math.sqrt(repeats)
    z = (ma - mb) / np.sqrt(sa ** 2 + sb ** 2 + 1e-30)
    # With R repeats each side the statistic is about Student's t with 2 (R - 1) degrees of
    # freedom, whose square has mean nu / (nu - 2): the figure below is normalised by it (1 when
    # the two agree).
    nu = 2 * (repeats - 1)
    return {"depth": depth, "chi2_per_dof": float((z ** 2).mean() * (nu - 2) / nu), "dof": int(z.size),
            "max_abs_z": float(np.abs(z).max()),
            "mean_relative_difference": float(ma.mean() / mb.mean() - 1)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", default=os.path.join(REPO, "build", "caustic"))
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--methods", default="bdpt:64,vcm:64,mlt:128",
                    help="method:spp pairs (mlt: mutations per pixel)")
    ap.add_argument("--repeats", type=int, default=4)
    ap.add_argument("--size", type=int, default=0, help="render size (default: the reference's)")
    ap.add_argument("--out", default=os.path.join(REPO, "bench", "results", "bidir_validation.json"))
    args = ap.parse_args()
    tmp = os.path.join(REPO, "build", "bidir-validation")
    os.makedirs(tmp, exist_ok=True)
    results = {"date": time.strftime("%Y-%m-%d %H:%M"), "repeats": args.repeats,
               "command": "python3 bench/bidir_validation.py " + " ".join(sys.argv[1:]), "scenes": {}}
    for scene in args.scenes.split(","):
        gltf, ref_rel = SCENES[scene]
        ref_path = os.path.join(REPO, ref_rel)
        if not os.path.exists(ref_path):
            print(f"{scene}: no reference {ref_rel} (see bench/README.md); skipped", file=sys.stderr)
            continue
        ref = read_exr(ref_path)
        h, w = ref.shape[:2]
        noise = noise_of(ref_path)
        print(f"{scene} ({w} x {h}; reference {ref_rel}, its noise {noise:.3g}, mean "
              f"{[round(v, 4) for v in ref.mean(axis=(0, 1))]}):")
        entry = {"reference": ref_rel, "reference_noise": noise, "methods": {}}
        for spec in args.methods.split(","):
            method, spp = spec.split(":")
            images = [render(args.binary, gltf, method, int(spp), w, h, r + 1,
                             os.path.join(tmp, f"{scene}-{method}-{r}.exr")) for r in range(args.repeats)]
            f = method_figures(images, ref, noise)
            f["spp"] = int(spp)
            entry["methods"][method] = f
            print(f"  {method:5s} {spp:>5s} spp: RMSE {f['rmse']:.4g}, noise explains {f['noise']:.4g}, "
                  f"ratio {f['ratio']:.3f}; relative MSE {f['relative_mse']:.4g}; mean "
                  f"{[round(v, 4) for v in f['mean']]}")
        d = distribution_check(args.binary, gltf, min(w, 64), min(h, 64), 3, max(args.repeats, 8), tmp)
        entry["distribution_vs_path"] = d
        print(f"  distribution vs path at depth 3 (8x8 blocks): chi2/dof {d['chi2_per_dof']:.3f} over "
              f"{d['dof']}, max |z| {d['max_abs_z']:.2f}, mean difference {100 * d['mean_relative_difference']:+.2f} %")
        results["scenes"][scene] = entry
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    with open(args.out + ".partial", "w") as f:
        json.dump(results, f, indent=1)
    os.replace(args.out + ".partial", args.out)
    print(f"bidir_validation: wrote {os.path.relpath(args.out, REPO)}", file=sys.stderr)


if __name__ == "__main__":
    main()

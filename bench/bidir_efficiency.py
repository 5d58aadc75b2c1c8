#!/usr/bin/env python3
"""Efficiency 1 / (MSE x seconds) of bdpt, vcm and mlt against path, at equal time, against
Mitsuba 3's references of the same scenes (tests/data/refs, made by mitsuba_reference.py).

    python3 bench/bidir_efficiency.py                       # cornell-box and small-light, 4 s, 3 seeds
    python3 bench/bidir_efficiency.py --time 2 --repeats 5 --methods path,bdpt
    python3 bench/bidir_efficiency.py --scenes water-block --methods path,bdpt,vcm --time 1

Every method renders each scene at the reference's size with `caustic render --time T` (the
driver's progressive rounds; mlt runs its bootstrap inside the budget), seeds 1..R, the
methods interleaved seed by seed so that they see the same machine load. Seconds are the
render pass's own (stats pass_seconds.render). Per render: MSE over all pixels and channels
minus the reference's own noise (noise_rmse^2 from its JSON), MSE without the emitter's
pixels (reference luminance above 1.5: every method sees those with the same camera rays, and
their antialiasing noise swamps the rest), and the relative MSE of core/film.h (the same
pixels, (x - r)^2 / (r^2 + 0.01)). Efficiency is 1 / (MSE x mean seconds); the ratios are over
path's; the spp column (mlt: mutations per pixel) gives the methods' relative cost per sample.
Writes bench/results/bidir_efficiency.json. Needs numpy and the OpenEXR module.
"""

import argparse
import json
import os
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def read_exr(path):
    import Imath
    import numpy as np
    import OpenEXR
    f = OpenEXR.InputFile(path)
    dw = f.header()["dataWindow"]
    w, h = dw.max.x - dw.min.x + 1, dw.max.y - dw.min.y + 1
    pt = Imath.PixelType(Imath.PixelType.FLOAT)
    return np.stack([np.frombuffer(f.channel(c, pt), dtype=np.float32).reshape(h, w)
                     for c in "RGB"], -1).astype(np.float64)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", default=os.path.join(REPO, "build", "caustic"))
    ap.add_argument("--scenes", default="cornell-box,small-light")
    ap.add_argument("--methods", default="path,bdpt,vcm,mlt")
    ap.add_argument("--time", type=float, default=4.0, help="seconds per render")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=os.path.join(REPO, "bench", "results", "bidir_efficiency.json"))
    args = ap.parse_args()
    import numpy as np
    tmp = os.path.join(REPO, "build", "bidir-efficiency")
    os.makedirs(tmp, exist_ok=True)
    results = {"time_budget": args.time, "repeats": args.repeats, "date": time.strftime("%Y-%m-%d %H:%M"),
               "command": "python3 bench/bidir_efficiency.py " + " ".join(sys.argv[1:]), "scenes": {}}
    for scene in args.scenes.split(","):
        ref_path = os.path.join(REPO, "tests", "data", "refs", scene + "-64.exr")
        meta = json.load(open(os.path.splitext(ref_path)[0] + ".json"))
        ref = read_exr(ref_path)
        h, w = ref.shape[:2]
        noise2 = meta["noise_rmse"] ** 2
        lum = 0.2126 * ref[..., 0] + 0.7152 * ref[..., 1] + 0.0722 * ref[..., 2]
        keep = lum <= 1.5
        gltf = os.path.join(REPO, "scenes", scene, scene + ".gltf")
        runs = {m: [] for m in args.methods.split(",")}
        for r in range(args.repeats):
            for m in runs:
                out = os.path.join(tmp, f"{scene}-{m}-{r}.exr")
                stats = os.path.join(tmp, f"{scene}-{m}-{r}.json")
                subprocess.run([args.binary, "render", gltf, "--method", m, "--time", str(args.time),
                                "--width", str(w), "--height", str(h), "--seed", str(r + 1),
                                "-o", out, "--stats", stats, "-q"], check=True,
                               stderr=subprocess.DEVNULL)
                img = read_exr(out)
                err = (img - ref) ** 2
                st = json.load(open(stats))
                runs[m].append({
                    "seconds": st["pass_seconds"]["render"],
                    "spp": st["samples_per_pixel"]["value"],
                    "mse": float(err.mean() - noise2),
                    "mse_no_emitter": float(err[keep].mean() - noise2),
                    "relative_mse": float((err / (ref ** 2 + 0.01))[keep].mean()),
                })
        table = {}
        for m, rs in runs.items():
            s = float(np.mean([x["seconds"] for x in rs]))
            row = {"seconds": s, "spp": float(np.mean([x["spp"] for x in rs]))}
            for key in ("mse", "mse_no_emitter", "relative_mse"):
                v = float(np.mean([x[key] for x in rs]))
                row[key] = v
                row[key + "_stderr"] = float(np.std([x[key] for x in rs], ddof=1) / np.sqrt(len(rs)))
                row["efficiency_" + key] = 1 / (v * s) if v > 0 else 0.0
            table[m] = row
        print(f"{scene} ({w} x {h}, --time {args.time}, {args.repeats} seeds; reference noise "
              f"{meta['noise_rmse']:.3g}):")
        print("  method   seconds   spp  MSE        MSE w/o emitter  rel. MSE   eff.(MSE)  ratio  "
              "eff.(w/o em.)  ratio  eff.(rel.)  ratio")
        base = table.get("path")
        for m, row in table.items():
            ratio = {k: (row["efficiency_" + k] / base["efficiency_" + k] if base and base["efficiency_" + k] > 0 else 0)
                     for k in ("mse", "mse_no_emitter", "relative_mse")}
            print(f"  {m:7s} {row['seconds']:7.2f} {row['spp']:5.0f}  {row['mse']:.3e}  {row['mse_no_emitter']:.3e}        "
                  f"{row['relative_mse']:.4f}   {row['efficiency_mse']:9.1f}  {ratio['mse']:5.2f}  "
                  f"{row['efficiency_mse_no_emitter']:13.1f}  {ratio['mse_no_emitter']:5.2f}  "
                  f"{row['efficiency_relative_mse']:10.2f}  {ratio['relative_mse']:5.2f}")
            row["ratio_to_path"] = ratio
        results["scenes"][scene] = {"reference": os.path.relpath(ref_path, REPO), "methods": table, "runs": runs}
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    with open(args.out + ".partial", "w") as f:
        json.dump(results, f, indent=1)
    os.replace(args.out + ".partial", args.out)
    print(f"bidir_efficiency: wrote {os.path.relpath(args.out, REPO)}", file=sys.stderr)


if __name__ == "__main__":
    main()

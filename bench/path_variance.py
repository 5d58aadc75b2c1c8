#!/usr/bin/env python3
"""Per-sample variance of Caustic's path tracer against Mitsuba 3's, without timings.

    python3 bench/path_variance.py SCENE.gltf --spp 16 --seeds 4 \
        --caustic independent,independent+rr-depth=5 --mitsuba independent

For each row it renders --seeds images (distinct seeds) and prints:
  - mse_spp: MSE against the reference (its own noise^2 subtracted) x spp, the mean over the
    seeds and its standard error: the estimator's variance per sample plus its bias^2 x spp;
  - rays/spl: Caustic's rays per sample (camera, bounce and shadow rays, from --stats): a
    cost that does not depend on the machine's load;
  - var_spp: the variance per sample from the seed pairs alone, mean over pairs of
    mean((a - b)^2) / 2 x spp (no reference: it works at any --max-depths, where no
    reference exists), with its standard error over the pairs (not independent: indicative).
--max-depths D1,D2,... repeats everything with the path length limited, so that the
variance can be split by bounce: Caustic's --max-depth D (D bounces after the camera hit:
1 = direct light) is Mitsuba's max_depth D + 1. -1 is no limit (the default).

Rows: --caustic takes entries sampler[+flag=value...] as mitsuba_efficiency.py's --samplers
(e.g. independent+rr-depth=5); --mitsuba takes sampler[+rr_depth=N] (Mitsuba's own
rr_depth, default 5). Mitsuba renders in calls of at most 64 spp that are averaged. Uses
mitsuba_efficiency.py's environment (build-mitsuba-venv/), scene converter and reference
rules (--reference, --reference-noise, else the one shipped beside the scene). Writes
bench/results/path_variance.json. No timing is taken: the numbers do not depend on load.
"""

import argparse
import json
import math
import os
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mitsuba_efficiency as me  # noqa: E402


def mean_se(xs):
    m = statistics.fmean(xs)
    se = statistics.stdev(xs) / math.sqrt(len(xs)) if len(xs) > 1 else float("nan")
    return m, se


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--height", type=int, default=256)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--seeds", type=int, default=4, help="images per row (distinct seeds), at least 2")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--caustic", default="build/caustic", help="the caustic binary")
    ap.add_argument("--rows", default="independent", help="Caustic rows, comma-separated (see above)")
    ap.add_argument("--mitsuba", default="independent", help="Mitsuba rows, comma-separated; '' for none")
    ap.add_argument("--max-depths", default="-1")
    ap.add_argument("--reference", default=None)
    ap.add_argument("--reference-noise", type=float, default=None)
    ap.add_argument("-o", "--output", default=os.path.join(me.HERE, "results", "path_variance.json"))
    args = ap.parse_args()
    if args.seeds < 2:
        me.die("--seeds: expected at least 2 (the variance comes from seed pairs)")
    if args.spp < 1:
        me.die("--spp: expected at least 1")
    me.ensure_environment()

    import numpy as np
    import mitsuba as mi
    import drjit as dr
    mi.set_variant("llvm_ad_rgb")
    mi.set_log_level(mi.LogLevel.Warn)
    if args.threads:
        dr.set_thread_count(args.threads)
    W, H, spp = args.width, args.height, args.spp
    scene_path = os.path.abspath(args.scene)
    depths = [int(d) for d in args.max_depths.split(",")]

    ref, noise2 = None, 0.0
    shipped = me.shipped_reference(scene_path)
    ref_path = args.reference or (shipped[0] if shipped else None)
    if ref_path:
        noise = args.reference_noise if args.reference_noise is not None else (shipped[1] if shipped else None)
        if noise is None:
            me.die(f"{ref_path}: its own noise is unknown: pass --reference-noise")
        ref = me.read_exr(ref_path)
        if ref.shape[:2] != (H, W):
            me.die(f"--reference {ref_path} is {ref.shape[1]}x{ref.shape[0]}, rendering {W}x{H}")
        noise2 = noise * noise
        me.log(f"path_variance: reference {ref_path}, own noise RMSE {noise}")

    caustic = me.Caustic(os.path.abspath(args.caustic), args.threads, W, H)
    gs = me.GltfScene(scene_path)

    rays = []  # rays per sample of the last Caustic row (from --stats: a cost free of timing)

    def caustic_images(row, depth):
        flags = row if depth < 0 else f"{row}+max-depth={depth}"
        imgs = []
        rays.clear()
        for s in range(args.seeds):
            imgs.append(caustic.render(scene_path, spp, flags, 7001 + s, "pv")[0])
            with open(os.path.join(me.WORK, "pv.json")) as f:
                rays.append(float(json.load(f)["rays"]["value"]) / (W * H * spp))
        return imgs

    def mitsuba_images(row, depth):
        sampler, *extra = row.split("+")
        integ = {"type": "path", "max_depth": -1 if depth < 0 else depth + 1}
        for item in extra:
            k, _, v = item.partition("=")
            integ[k] = int(v)
        d = me.to_mitsuba(gs, W, H, min(spp, 64), sampler=sampler)
        d["integrator"] = integ
        scene = mi.load_dict(d)
        imgs = []
        for s in range(args.seeds):
            acc, done, i = 0.0, 0, 0
            while done < spp:
                n = min(64, spp - done)
                acc = acc + np.array(mi.render(scene, spp=n, seed=(7001 + s) * 1000 + i), dtype=np.float64) * n
                done, i = done + n, i + 1
            imgs.append(acc / spp)
        return imgs

    rows = [("caustic", r) for r in args.rows.split(",") if r] + \
           [("mitsuba", r) for r in args.mitsuba.split(",") if r]
    results = []
    print(f"{os.path.basename(scene_path)} {W}x{H}, {spp} spp, {args.seeds} seeds")
    print(f"{'row':<44} {'max-depth':>9} {'mse_spp':>16} {'var_spp':>16} {'mean':>8} {'rays/spl':>8}")
    for depth in depths:
        for who, row in rows:
            rays.clear()
            imgs = caustic_images(row, depth) if who == "caustic" else mitsuba_images(row, depth)
            rps = statistics.fmean(rays) if rays else None
            pairs = [float(np.mean((imgs[i] - imgs[j]) ** 2)) / 2 * spp
                     for i in range(len(imgs)) for j in range(i + 1, len(imgs))]
            v, v_se = mean_se(pairs)
            m = m_se = None
            if ref is not None and depth < 0:
                m, m_se = mean_se([(me.mse(img, ref) - noise2) * spp for img in imgs])
            mean = float(np.mean([img.mean() for img in imgs]))
            name = f"{who} {row}"
            mtxt = f"{m:.4g} ± {m_se:.2g}" if m is not None else "-"
            print(f"{name:<44} {depth:>9} {mtxt:>16} {v:.4g} ± {v_se:.2g} {mean:8.4f} {rps or float('nan'):8.3f}", flush=True)
            results.append({"renderer": who, "row": row, "max_depth": depth, "mse_spp": m, "mse_spp_se": m_se,
                            "var_spp": v, "var_spp_se": v_se, "mean": mean,
                            "rays_per_sample": rps})
    os.makedirs(os.path.dirname(args.output), exist_ok=True)
    with open(args.output, "w") as f:
        json.dump({"scene": os.path.relpath(scene_path, me.REPO), "width": W, "height": H, "spp": spp,
                   "seeds": args.seeds, "reference": ref_path and os.path.relpath(ref_path, me.REPO),
                   "git": me.git_state(), "rows": results}, f, indent=1)


if __name__ == "__main__":
    main()

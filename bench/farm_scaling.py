#!/usr/bin/env python3
"""Farm scaling (docs/farm.md): wall time against the number of parallel parts on this machine,
and the speed-up a farm of 10, 100 and 1000 nodes would see, from measured costs.

    python3 bench/farm_scaling.py [SCENE] [--width 128 --height 96 --spp 64 --parts 1,2,4,8]

The render is the farm recipe's (scripts/slurm-render.sh): pm, the photon maps shot once
(`caustic maps --save`), every part a `caustic render --load-maps --sample-range` process, one
`caustic merge`. Every process runs with --threads 1 (one core = one node here). Measured:
  - S, shooting: `caustic maps --save` wall time; B, the map file's size;
  - F, a part's fixed cost: a render of one pixel at one sample (process start, scene load,
    map load, kD-trees and radiance photons rebuilt, irradiance-cache overture);
  - parts: for each N of --parts, the N sample ranges run one after another (each part's
    wall time: the cost a node pays), then run --jobs at a time (the wall time on this
    machine, which has only that many cores), then merged (M(N), the merge's wall time), and
    N row bands (a crop split, rendered at 1 spp) merged;
  - W, the parallel work: from a least-squares fit of every part's time t = F' + w samples.
Model (Amdahl with the merge): a farm of N nodes takes T(N) = S + B / bandwidth + F' + W / N +
M(N), M(N) = m0 + m1 N fitted to the merges; one process takes T1 = S + F' + W. The serial
fraction is f = (S + B / bandwidth + F') / (S + B / bandwidth + F' + W): shooting and the
broadcast happen once, F' on every node but in parallel, so it does not shrink with N either.
Printed: speed-up T1 / T(N) and Amdahl's 1 / (f + (1 - f) / N) for 10, 100 and 1000 nodes,
for the measured frame and for --farm-frame (W scaled by pixel-samples, a sample-range merge
by pixels, a row-band merge's fixed part by pixels and its cost per part kept; S, B and F'
kept), for sample-range and for row-band splits. Timings on a shared machine are noisy (repeats: the fastest).
Writes bench/results/farm_scaling.json.
"""

import argparse
import concurrent.futures
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def run(cmd):
    """Runs cmd and returns its wall time in seconds; stops on failure."""
    t0 = time.perf_counter()
    r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    t = time.perf_counter() - t0
    if r.returncode != 0:
        sys.exit(f"farm_scaling: error: {' '.join(cmd)} failed: {r.stderr.strip()}")
    return t


def fastest(cmd, repeats):
    return min(run(cmd) for _ in range(repeats))


def fit_line(xs, ys):
    """Least-squares y = a + b x; returns (a, b)."""
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    b = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx > 0 else 0.0
    return my - b * mx, b


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", nargs="?", default=os.path.join(ROOT, "scenes/cornell-box/cornell-box.gltf"))
    ap.add_argument("--caustic", default=os.path.join(ROOT, "build/caustic"))
    ap.add_argument("--width", type=int, default=128)
    ap.add_argument("--height", type=int, default=96)
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--parts", default="1,2,4,8", help="part counts, comma separated")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="parts run at once on this machine")
    ap.add_argument("--repeats", type=int, default=3, help="repeats of the shooting and fixed-cost runs")
    ap.add_argument("--bandwidth", type=float, default=1.25e9,
                    help="map broadcast bandwidth in bytes/s (default 1.25e9: 10 Gbit/s)")
    ap.add_argument("--farm-frame", default="1920x1080x1024", help="WxHxSPP of the extrapolated farm render")
    ap.add_argument("--nodes", default="10,100,1000")
    ap.add_argument("-o", "--output", default=os.path.join(HERE, "results", "farm_scaling.json"))
    args = ap.parse_args()
    parts_list = [int(p) for p in args.parts.split(",")]
    if any(p < 1 or p > args.spp for p in parts_list):
        sys.exit("farm_scaling: error: --parts: each count must lie in 1..--spp")
    if not os.access(args.caustic, os.X_OK):
        sys.exit(f"farm_scaling: error: --caustic: {args.caustic} is not an executable (build it first)")
    fw, fh, fspp = (int(v) for v in args.farm_frame.split("x"))
    nodes = [int(n) for n in args.nodes.split(",")]

    tmp = tempfile.mkdtemp(prefix="caustic-farm-bench.")
    try:
        c = args.caustic
        maps = os.path.join(tmp, "maps.cmap")
        shoot = fastest([c, "maps", args.scene, "--save", maps, "--threads", "1", "-q"], args.repeats)
        map_bytes = os.path.getsize(maps)
        base = [c, "render", args.scene, "--method", "pm", "--width", str(args.width), "--height",
                str(args.height), "--spp", str(args.spp), "--threads", "1", "-q", "--load-maps", maps]
        fixed = fastest([c, "render", args.scene, "--method", "pm", "--width", str(args.width), "--height",
                         str(args.height), "--spp", "1", "--threads", "1", "-q", "--load-maps", maps,
                         "--crop", "0,0,1,1", "-o", os.path.join(tmp, "pixel.exr")], args.repeats)
        print(f"shooting S = {shoot:.3f} s (caustic maps --save, 1 thread); map file B = {map_bytes / 1e6:.1f} MB "
              f"({map_bytes / args.bandwidth:.4f} s at {args.bandwidth / 1e9:.2f} GB/s)", flush=True)
        print(f"a part's fixed cost F = {fixed:.3f} s (1 pixel, 1 sample, maps loaded)", flush=True)

        rows, samples, times = [], [], []
        for n in parts_list:
            cmds, files = [], []
            for i in range(n):
                a, b = i * args.spp // n, (i + 1) * args.spp // n
                files.append(os.path.join(tmp, f"part-{n}-{i}.exr"))
                part = ["--sample-range", f"{a}:{b}"] if n > 1 else []
                cmds.append((b - a, base + part + ["-o", files[-1]]))
            seq = []
            for count, cmd in cmds:
                t = run(cmd)
                seq.append(t)
                samples.append(count)
                times.append(t)
            with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
                t0 = time.perf_counter()
                list(pool.map(lambda cmd: run(cmd[1]), cmds))
                machine = time.perf_counter() - t0
            merge = run([c, "merge", *files, "-o", os.path.join(tmp, f"merged-{n}.exr"), "-q"]) if n > 1 else 0.0
            # The merge of N row bands (a crop split): rendered at 1 spp, since a merge's cost
            # depends on pixels and files, not on samples.
            crop_merge = 0.0
            if n > 1:
                bands = []
                for i in range(n):
                    y0, y1 = i * args.height // n, (i + 1) * args.height // n
                    bands.append(os.path.join(tmp, f"band-{n}-{i}.exr"))
                    run(base[:10] + ["1"] + base[11:] + ["--crop", f"0,{y0},{args.width},{y1}", "-o", bands[-1]])
                crop_merge = run([c, "merge", *bands, "-o", os.path.join(tmp, f"bands-{n}.exr"), "-q"])
            rows.append({"parts": n, "part_seconds": seq, "part_seconds_max": max(seq),
                         "part_seconds_sum": sum(seq), "machine_wall_seconds": machine,
                         "merge_seconds": merge, "crop_merge_seconds": crop_merge})
            print(f"N = {n:4d}: parts {min(seq):.3f}..{max(seq):.3f} s each, {sum(seq):.3f} s in all; "
                  f"{args.jobs} at a time: {machine:.3f} s wall; merge {merge:.3f} s "
                  f"(of {n} row bands: {crop_merge:.3f} s)", flush=True)

        f_fit, w_per_sample = fit_line(samples, times)
        if not w_per_sample > 0:
            sys.exit("farm_scaling: error: the parts' times do not grow with their samples (noise): "
                     "raise --spp or the frame size")
        work = w_per_sample * args.spp
        merges = [(r["parts"], r["merge_seconds"]) for r in rows if r["parts"] > 1]
        m0, m1 = fit_line([n for n, _ in merges], [m for _, m in merges]) if len(merges) >= 2 else (0.0, 0.0)
        m0, m1 = max(m0, 0.0), max(m1, 0.0)
        bands = [(r["parts"], r["crop_merge_seconds"]) for r in rows if r["parts"] > 1]
        c0, c1 = fit_line([n for n, _ in bands], [m for _, m in bands]) if len(bands) >= 2 else (0.0, 0.0)
        c0, c1 = max(c0, 0.0), max(c1, 0.0)
        print(f"fit: part = {f_fit:.3f} s + {w_per_sample * 1e3:.2f} ms per sample per pixel "
              f"(W = {work:.3f} s for {args.spp} spp); merge of sample ranges = {m0:.3f} s + "
              f"{m1 * 1e3:.2f} ms per part; of row bands = {c0:.3f} s + {c1 * 1e3:.2f} ms per part")

        def model(work_s, m0_s, m1_s):
            serial = shoot + map_bytes / args.bandwidth + f_fit
            single = shoot + f_fit + work_s
            f = serial / (serial + work_s)
            out = []
            for n in nodes:
                farm = serial + work_s / n + m0_s + m1_s * n
                out.append({"nodes": n, "farm_seconds": farm, "speedup": single / farm,
                            "amdahl_speedup": 1 / (f + (1 - f) / n)})
            return {"serial_seconds": serial, "parallel_seconds": work_s, "serial_fraction": f,
                    "single_process_seconds": single, "merge_m0": m0_s, "merge_m1": m1_s, "nodes": out}

        scale = (fw * fh * fspp) / (args.width * args.height * args.spp)
        pixel_scale = (fw * fh) / (args.width * args.height)
        # A sample-range part holds the whole frame: its merge cost scales with the pixels. A row
        # band holds pixels / N: the merge's fixed part scales with the pixels, its cost per part
        # (a file opened) does not.
        measured = model(work, m0, m1)
        farm = model(work * scale, m0 * pixel_scale, m1 * pixel_scale)
        measured_bands = model(work, c0, c1)
        farm_bands = model(work * scale, c0 * pixel_scale, c1)
        small = f"{args.width}x{args.height}, {args.spp} spp"
        big = f"{fw}x{fh}, {fspp} spp: W x {scale:.0f}, pixels x {pixel_scale:.0f}"
        for name, m, frame in (("sample ranges, measured frame", measured, small),
                               ("sample ranges, farm frame", farm, big),
                               ("row bands, measured frame", measured_bands, small),
                               ("row bands, farm frame", farm_bands, big)):
            print(f"\n{name} ({frame}): serial {m['serial_seconds']:.3f} s, parallel {m['parallel_seconds']:.3f} s, "
                  f"serial fraction f = {m['serial_fraction']:.4f}; one process {m['single_process_seconds']:.1f} s")
            print("  nodes   farm wall s   speed-up   Amdahl 1/(f+(1-f)/N)")
            for r in m["nodes"]:
                print(f"  {r['nodes']:5d}   {r['farm_seconds']:11.3f}   {r['speedup']:8.2f}   {r['amdahl_speedup']:8.2f}")

        os.makedirs(os.path.dirname(args.output), exist_ok=True)
        commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True).stdout.strip()
        result = {"scene": os.path.relpath(args.scene, ROOT), "width": args.width, "height": args.height,
                  "spp": args.spp, "jobs": args.jobs, "machine": platform.processor() or platform.machine(),
                  "cores": os.cpu_count(), "commit": commit, "units": "seconds, bytes, bytes/s",
                  "shoot_seconds": shoot, "map_bytes": map_bytes, "bandwidth": args.bandwidth,
                  "fixed_seconds_one_pixel": fixed, "fit_fixed_seconds": f_fit,
                  "fit_seconds_per_spp": w_per_sample, "rows": rows, "measured_model": measured,
                  "farm_frame": args.farm_frame, "farm_model": farm,
                  "measured_model_row_bands": measured_bands, "farm_model_row_bands": farm_bands}
        with open(args.output + ".tmp", "w") as out:
            json.dump(result, out, indent=2)
        os.replace(args.output + ".tmp", args.output)
        print(f"\nwrote {os.path.relpath(args.output)}", file=sys.stderr)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Progressive pm under --time with given per-pass sizes: MSE against a reference per budget.

    python3 bench/pm_pass_size.py --sizes -:-:-,20k:10k:4,50k:25k:8 --budgets 1,4,16 --seeds 2

Each size is GLOBAL:CAUSTIC:SPP, the per-pass --photons, --caustic-photons and --spp ("-":
the flag is not given, so the budget rule of passes/pass_size.h chooses it; "-:-:-" is the
rule itself). For every size, budget and seed (0, 1, ...) it runs
`caustic render SCENE --method pm --time BUDGET` at --width (default the scene and reference
of the measurement in docs/pm.md: scenes/cornell-box at 64 x 64 against Mitsuba's
tests/data/refs/cornell-box-64.exr), measures caustic compare's MSE against the reference and
prints the wall time, the passes and samples per pixel run, each seed's MSE and their mean.
The MSE includes the reference's own noise (cornell-box-64: RMSE 0.0032, i.e. about 1e-5).
"""

import argparse
import json
import os
import subprocess
import tempfile
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CAUSTIC = os.path.join(REPO, "build", "caustic")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default=os.path.join(REPO, "scenes", "cornell-box", "cornell-box.gltf"))
    ap.add_argument("--reference", default=os.path.join(REPO, "tests", "data", "refs", "cornell-box-64.exr"))
    ap.add_argument("--width", type=int, default=64)
    ap.add_argument("--sizes", default="-:-:-")
    ap.add_argument("--budgets", default="1,4,16")
    ap.add_argument("--seeds", type=int, default=2)
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="pm-pass-size-")
    img, st, cmp_json = (os.path.join(tmp, n) for n in ("i.exr", "i.json", "c.json"))
    print("| global | caustic | spp | budget s | wall s | passes | spp run | MSE per seed | mean MSE |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for size in args.sizes.split(","):
        g, c, spp = size.split(":")
        for budget in args.budgets.split(","):
            mses, walls, passes, spps = [], [], [], []
            for seed in range(args.seeds):
                cmd = [CAUSTIC, "render", args.scene, "--method", "pm", "--width", str(args.width),
                       "--time", budget, "--seed", str(seed), "-q", "-o", img, "--stats", st]
                for flag, v in (("--photons", g), ("--caustic-photons", c), ("--spp", spp)):
                    if v != "-":
                        cmd += [flag, v]
                t0 = time.perf_counter()
                subprocess.run(cmd, check=True)
                walls.append(time.perf_counter() - t0)
                with open(st) as f:
                    stats = json.load(f)
                passes.append(int(stats["pm.passes"]["value"]))
                spps.append(int(stats["samples_per_pixel"]["value"]))
                subprocess.run([CAUSTIC, "compare", img, args.reference, "--stats", cmp_json],
                               check=True, stdout=subprocess.DEVNULL)
                with open(cmp_json) as f:
                    mses.append(json.load(f)["mse"]["value"])
            print(f"| {g} | {c} | {spp} | {budget} | {sum(walls) / len(walls):.2f} | "
                  f"{', '.join(map(str, passes))} | {', '.join(map(str, spps))} | "
                  f"{', '.join(f'{m:.3g}' for m in mses)} | {sum(mses) / len(mses):.3g} |", flush=True)


if __name__ == "__main__":
    main()

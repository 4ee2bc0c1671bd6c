"""Deep water: a still tank 30 layers deep, error against cost at several substeps x iterations.

    python benchmarks/bench_deep_water.py [--warm 0.5] [--write]

A 12 x 12 x 30 block of water (1 cm spacing, 4320 particles; unified/fluid_lab.py: tank)
settles for 2 s in a box that fits it; then 30 frames are timed (the least of three blocks
of 10). Per setting: the interior density error (max and mean |rho / rho0 - 1|,
FluidDensity.density_report), the column's height over its rest height (the mean of the top
layer plus r, over 0.3 m) and ms/frame; * marks the Pareto front of max error against
ms/frame. --warm sets the warm start (constraints/fluid.py WARM_START): 0 is plain PBF.
"""
import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import unified as u  # noqa: E402
from unified import fluid_lab  # noqa: E402
from unified.sweep import pareto  # noqa: E402
from bench_common import machine, publish  # noqa: E402

SETTINGS = [(4, 2), (4, 4), (4, 8), (8, 2), (8, 4), (16, 2)]
WIDTH, LAYERS, D = 12, 30, 0.01


def measure(substeps, iterations):
    world = fluid_lab.tank(substeps, iterations, WIDTH, LAYERS, D)
    world.step(120)
    blocks = []
    for _ in range(3):          # the least of three blocks of 10 frames: timings here jitter
        t0 = time.perf_counter()
        world.step(10)
        blocks.append(1e3 * (time.perf_counter() - t0) / 10)
    ms = min(blocks)
    res = world.stats()["residuals"]["fluid"]
    height = np.sort(world.positions()[:, 1])[-WIDTH * WIDTH:].mean() + D / 2
    return res["density_error_max"], res["density_error_mean"], height / (LAYERS * D), ms


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--warm", type=float, default=None)
    ap.add_argument("--write", action="store_true")
    args = ap.parse_args(argv)
    from unified.constraints import fluid
    if args.warm is not None:
        fluid.WARM_START = args.warm
    u.init(arch="cpu")
    rows = [(s, i, *measure(s, i)) for s, i in SETTINGS]
    marked = pareto([dict(error=r[2], ms=r[5]) for r in rows])
    lines = [f"{machine()}; warm start {fluid.WARM_START}", "",
             "| substeps x iterations | max interior error | mean | height / rest | ms/frame |",
             "|---|---|---|---|---|"]
    for r, m in zip(rows, marked):
        mark = " *" if m["pareto"] else ""
        lines.append(f"| {r[0]}x{r[1]}{mark} | {100 * r[2]:.1f}% | {100 * r[3]:.2f}% | "
                     f"{r[4]:.3f} | {r[5]:.1f} |")
    publish(lines, f"DEEP_WATER_{fluid.WARM_START:g}", args.write)


if __name__ == "__main__":
    main()

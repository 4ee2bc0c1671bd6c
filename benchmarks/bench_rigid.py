"""Rigid-body benchmark: the rigid_pile demo at 100, 500 and 2000 bodies.

    python benchmarks/bench_rigid.py [--sizes 100,500,2000] [--frames 5] [--write]

The demo's mixed shapes (boxes, balls, capsules, rings; about 29 particles per body) dropped in
layers into a box, at the demo's 6 substeps x 3 iterations, 1/60 s frames, rendering excluded.
Frames after a 3-frame start are timed, then rerun profiled per phase: contacts (particle
contacts with the signed-distance normals, their Jacobi apply and the stabilization passes),
shape matching (fit, rotation and goals of every body, and its start-of-substep fit), the
grid, and the rest (prediction, walls). Shape matching is three launches per iteration over
all particles and bodies, with no per-body Python loop, so its cost should grow linearly.
"""
import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import unified as u  # noqa: E402
from unified import demos  # noqa: E402
from bench_common import machine, publish, timed_runs  # noqa: E402


def measure(bodies, frames):
    world = demos.find("rigid_pile").build(bodies=bodies).build()
    wall, timers = timed_runs(world, frames, warmup=3)
    ms = {k: 1000 * v / frames for k, v in timers.items()}
    count = world.particles.count
    return dict(bodies=bodies, particles=count, ms=1000 * wall / frames,
                contacts=ms.get("contacts", 0) + ms.get("begin", 0),
                rigid=ms.get("rigid", 0), grid=ms.get("grid", 0),
                other=ms.get("integrate", 0) + ms.get("colliders", 0) + ms.get("end", 0),
                per_particle=1e6 * ms.get("rigid", 0) / 1000 / count)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="100,500,2000")
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--write", action="store_true", help="update docs/PERFORMANCE.md")
    args = ap.parse_args()
    u.init(arch="cpu")
    rows = [measure(int(n), args.frames) for n in args.sizes.split(",")]
    lines = [f"{machine()}; rigid_pile, 6 substeps x 3 iterations, {args.frames} frames "
             f"after 3", "", "| bodies | particles | ms/frame | contacts ms | shape matching ms "
             "| grid ms | other ms | shape matching us per particle-frame |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['bodies']} | {r['particles']} | {r['ms']:.0f} | {r['contacts']:.0f} "
                     f"| {r['rigid']:.0f} | {r['grid']:.0f} | {r['other']:.0f} | "
                     f"{r['per_particle']:.2f} |")
    publish(lines, "RIGID", args.write)


if __name__ == "__main__":
    main()

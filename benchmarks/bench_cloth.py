"""Cloth benchmark: ms per frame for n x n cloths, with the strain they are left with.

    python benchmarks/bench_cloth.py [--sizes 32,64,128] [--frames 60] [--write]

A 1 m square cloth of n x n particles hangs from two corners (tethers on, the default) with
stretch, shear (diagonal springs) and dihedral bending, no self-collision, at 1/60 s frames,
10 substeps x 1 iteration; rendering excluded. Frames 30 to 30 + N are timed (profiled per
phase in a second pass); the strain columns are the max and mean over the profiled frames.
A second table runs the cloth demos at their defaults (stats every frame, so the ms/frame
there includes the residuals) and reports the strain they keep.
"""
import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import unified as u  # noqa: E402
from unified import demos  # noqa: E402
from bench_common import machine, timed_runs, write_table  # noqa: E402


def corners(p):
    top = p[:, 1] > p[:, 1].max() - 1e-6
    return top & ((p[:, 0] < 1e-6) | (p[:, 0] > 1 - 1e-6))


def measure(n, frames, substeps=10, iterations=1, warmup=30):
    scene = u.Scene(radius=0.5 / (n - 1), substeps=substeps, iterations=iterations,
                    particle_collisions=False)
    scene.add_cloth((1.0, 1.0), resolution=(n, n), origin=(0, 1, 0), plane="xy",
                    pinned=corners, self_collide=False, name="cloth")
    world = scene.build()
    strain = dict(max=0.0, mean=0.0)

    def record(w):
        res = w.stats()["residuals"]["cloth.stretch"]
        strain["max"] = max(strain["max"], res["max_strain"])
        strain["mean"] += res["mean_strain"] / frames
    wall, timers = timed_runs(world, frames, warmup, record)
    per_frame = {k: 1000 * v / frames for k, v in timers.items()}
    return dict(n=n, particles=world.particles.count, ms=1000 * wall / frames,
                fps=frames / wall, rate=world.particles.count * substeps * frames / wall,
                stretch=per_frame.get("cloth.stretch", 0) + per_frame.get("cloth.tethers", 0),
                shear=per_frame.get("cloth.shear", 0), bend=per_frame.get("cloth.bend", 0),
                other=per_frame.get("integrate", 0) + per_frame.get("begin", 0)
                + per_frame.get("end", 0), max_strain=strain["max"], mean_strain=strain["mean"])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="32,64,128")
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--write", action="store_true", help="update docs/PERFORMANCE.md")
    args = ap.parse_args()
    u.init(arch="cpu")
    rows = [measure(int(n), args.frames) for n in args.sizes.split(",")]
    lines = [f"{machine()}; cloth hanging from two corners, 10 substeps x 1 iteration, "
             f"{args.frames} frames after a 30-frame settle", "",
             "| cloth | particles | ms/frame | frames/s | particle-substeps/s | stretch+tethers ms "
             "| shear ms | bending ms | integrate ms | max strain | mean strain |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['n']}x{r['n']} | {r['particles']} | {r['ms']:.1f} | {r['fps']:.0f} | "
                     f"{r['rate'] / 1e6:.2f} M | {r['stretch']:.1f} | {r['shear']:.1f} | "
                     f"{r['bend']:.1f} | {r['other']:.1f} | {r['max_strain']:.1%} | "
                     f"{r['mean_strain']:.2%} |")
    table = "\n".join(lines)
    print(table)
    demo_table = demo_strain()
    print(demo_table)
    if args.write:
        write_table("CLOTH", table)
        write_table("CLOTH_DEMOS", demo_table)


def demo_strain():
    """Each cloth demo at its default settings for its default frames: its stretch residual
    after the first second (max over frames, median) and at the end."""
    lines = ["| demo | particles | substeps x iterations | ms/frame | max strain after 1 s "
             "| median | at the end |", "|---|---:|---:|---:|---:|---:|---:|"]
    for name, group in (("cloth_drape", "cloth.stretch"), ("flag", "flag.stretch")):
        module = demos.find(name)
        world = module.build().build()
        strains, t0 = [], time.perf_counter()
        for frame in range(module.frames):
            world.step()
            if frame >= 60:
                strains.append(world.stats()["residuals"][group]["max_strain"])
        ms = 1000 * (time.perf_counter() - t0) / module.frames
        lines.append(f"| {name} | {world.particles.count} | {world.substeps} x "
                     f"{world.iterations} | {ms:.0f} | {max(strains):.1%} | "
                     f"{np.median(strains):.1%} | {strains[-1]:.1%} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()

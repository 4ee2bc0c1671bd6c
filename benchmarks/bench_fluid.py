"""Fluid benchmark: the dam break at about 20k, 100k and 250k fluid particles.

    python benchmarks/bench_fluid.py [--sizes 20000,100000,250000] [--frames 5] [--write]

A column of water 1 x 2 x 1 in shape (spacing 2r, r chosen for the particle count) collapses
in a tank 4 columns long; 1/60 s frames at 2 substeps x 4 iterations (the issue's setting;
scenes with fluid default to 4 x 4, which costs about twice as much); rendering excluded.
Frames after a 3-frame start are timed, then rerun profiled per phase: grid (the neighbour
lists), density iterations (lambda and corrections, both kernels, with their Jacobi apply),
velocity passes (XSPH and vorticity), and the rest (prediction, tank walls).
"""
import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import unified as u  # noqa: E402
from bench_common import machine, timed_runs, write_table  # noqa: E402


def dam_break(particles, substeps=2, iterations=4):
    side = (particles / 2.0) ** (1 / 3)                 # column side in particles
    radius = 0.5 / side / 2.0                           # column 0.5 x 1.0 x 0.5 m
    scene = u.Scene(radius=radius, substeps=substeps, iterations=iterations)
    scene.add_fluid_block((0, 0, 0), (0.5, 1.0, 0.5), name="water", vorticity=0.02)
    scene.add_box_container((0, 0, 0), (2.0, 1.5, 0.5), friction=0.0)
    return scene.build()


def measure(n, frames):
    world = dam_break(n)
    wall, timers = timed_runs(world, frames, warmup=3)
    ms = {k: 1000 * v / frames for k, v in timers.items()}
    count = world.particles.count
    return dict(particles=count, ms=1000 * wall / frames, fps=frames / wall,
                grid=ms.get("grid", 0), density=ms.get("fluid", 0), velocity=ms.get("end", 0),
                other=ms.get("integrate", 0) + ms.get("colliders", 0) + ms.get("begin", 0),
                per_particle=1e6 * wall / frames / count)


def kernel_table(n=20000, repeats=20):
    """Each fluid kernel alone, timed in a loop, on the dam-break column at rest."""
    import time

    import numpy as np
    import taichi as ti

    from unified import grid as G
    from unified.constraints import fluid as F
    world = dam_break(n)
    world.step(1)
    g, ps, grid = world.group("fluid"), world.particles, world.grid
    args = g._args(world)
    vel = (ps.x, ps.v, ps.phase, ps.inv_mass, grid.nbr, grid.nbr_count, g.prm, g.rho,
           g.omega, g.normal, g.v_new)
    o, ic, dm = grid._args

    def timed(fn):
        fn()
        ti.sync()
        t0 = time.perf_counter()
        for _ in range(repeats):
            fn()
        ti.sync()
        return 1000 * (time.perf_counter() - t0) / repeats

    grid.build(ps.x)
    counts = grid.cell_count.to_numpy().reshape(tuple(grid.dims))
    pad = np.pad(counts, 1)
    around = sum(pad[a:a + counts.shape[0], b:b + counts.shape[1], c:c + counts.shape[2]]
                 for a in range(3) for b in range(3) for c in range(3))
    candidates = float((around * counts).sum() / counts.sum())
    pairs = float(grid.nbr_count.to_numpy().mean())
    rows = [("neighbour lists", timed(lambda: G.neighbor_lists_only(
                ps.x, grid.cell_start, grid.sorted_ids, grid.nbr, grid.nbr_count, o, ic, dm,
                grid.radius, grid.cut_counts, grid.serial_lists)), candidates),
            ("whole grid build", timed(lambda: grid.build(ps.x)), candidates),
            ("lambda pass", timed(lambda: F._lambdas(*args, g.rho, g.lam, g.serial)), pairs),
            ("correction pass", timed(lambda: F._corrections(*args, g.lam, ps.dx, ps.dn,
                                                             ps.push, 1.0, g.serial)), pairs),
            ("velocity fields", timed(lambda: F._velocity_fields(*vel, g.serial)), pairs),
            ("velocity forces", timed(lambda: F._velocity_forces(*vel, 1 / 120, g.serial)),
             pairs)]
    ps.dx.fill(0)
    ps.dn.fill(0)
    count = ps.count
    lines = [f"{count} particles at rest, each kernel alone, mean of {repeats} launches", "",
             "| kernel | ms | pairs visited per particle | ns per pair |",
             "|---|---:|---:|---:|"]
    for name, ms, per in rows:
        lines.append(f"| {name} | {ms:.1f} | {per:.0f} | {1e6 * ms / (count * per):.1f} |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="20000,100000,250000")
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--write", action="store_true", help="update docs/PERFORMANCE.md")
    args = ap.parse_args()
    u.init(arch="cpu")
    rows = [measure(int(n), args.frames) for n in args.sizes.split(",")]
    lines = [f"{machine()}; dam break, 2 substeps x 4 iterations, {args.frames} frames after 3",
             "", "| fluid particles | ms/frame | frames/s | grid ms | density iterations ms "
             "| velocity passes ms | other ms | us per particle-frame |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['particles']} | {r['ms']:.0f} | {r['fps']:.1f} | {r['grid']:.0f} | "
                     f"{r['density']:.0f} | {r['velocity']:.0f} | {r['other']:.0f} | "
                     f"{r['per_particle']:.1f} |")
    table = "\n".join(lines) + "\n\n" + kernel_table()
    print(table)
    if args.write:
        write_table("FLUID", table)


if __name__ == "__main__":
    main()

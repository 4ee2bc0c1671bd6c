"""Granular benchmark: ms per substep split into grid build, contact iterations and the rest.

    python benchmarks/bench_granular.py [--sizes 10000,50000,200000] [--frames 10] [--write]

Runs the `granular` demo scene at 2 substeps x 2 iterations (rendering excluded), after a
warm-up that compiles every kernel, and prints a table; --write also records it in
docs/PERFORMANCE.md between the BENCH markers. A tiny scene measures the fixed Python and
launch overhead per substep, which must not grow with the particle count.
"""
import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import unified as u  # noqa: E402
from bench_common import machine, publish, substep_overhead, timed_runs  # noqa: E402
from unified import demos  # noqa: E402


def measure(particles, frames, substeps=2, iterations=2, warmup=5, shuffle=False):
    scene = demos.find("granular").build(particles=particles, substeps=substeps,
                                         iterations=iterations)
    if shuffle:     # the same grains stored in a random order: what memory locality is worth
        perm = np.random.default_rng(0).permutation(scene.count)
        for attr in ("_x", "_v", "_inv_mass", "_phase"):
            setattr(scene, attr, [np.concatenate(getattr(scene, attr))[perm]])
    world = scene.build()
    wall, timers = timed_runs(world, frames, warmup)
    n_sub = frames * substeps
    ms = {k: 1000 * v / n_sub for k, v in timers.items()}
    grid = ms.pop("grid", 0.0)
    contacts = ms.pop("contacts", 0.0)
    stabilization = ms.pop("begin", 0.0)
    rest = sum(ms.values())
    return dict(n=world.particles.count, substep_ms=1000 * wall / n_sub, grid=grid,
                contacts=contacts, stabilization=stabilization, rest=rest,
                fps=frames / wall, rate=world.particles.count * n_sub / wall)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="10000,50000,200000")
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--write", action="store_true", help="update docs/PERFORMANCE.md")
    args = ap.parse_args()
    u.init(arch="cpu")
    rows = [measure(int(n), args.frames) for n in args.sizes.split(",")]
    n_small, small_ms, eager_ms = substep_overhead()
    lines = [
        f"{machine()}; granular demo, 2 substeps x 2 iterations, "
        f"frames {5}-{5 + args.frames} of the collapse",
        "",
        "| particles | ms/substep | grid ms | contacts ms (2 it.) | stabilization ms | rest ms "
        "| grid ms per 10k | contacts ms per 10k | particle-substeps/s | frames/s |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['n']} | {r['substep_ms']:.1f} | {r['grid']:.1f} | {r['contacts']:.1f} | "
            f"{r['stabilization']:.1f} | {r['rest']:.1f} | {1e4 * r['grid'] / r['n']:.2f} | "
            f"{1e4 * r['contacts'] / r['n']:.2f} | {r['rate'] / 1e6:.2f} M | {r['fps']:.1f} |")
    big = int(args.sizes.split(",")[-1])
    shuffled = measure(big, args.frames, shuffle=True)
    lines += ["", f"fixed overhead: {small_ms:.3f} ms per substep for a {n_small}-particle scene "
              f"at 4 x 2 ({eager_ms:.3f} ms with every kernel launched from Python; the same at "
              f"every size)",
              f"locality: the {shuffled['n']} grains stored in a random order take "
              f"{shuffled['substep_ms']:.1f} ms per substep (contacts {shuffled['contacts']:.1f}, "
              f"stabilization {shuffled['stabilization']:.1f}) against "
              f"{rows[-1]['substep_ms']:.1f} in the order they were made"]
    publish(lines, "BENCH", args.write)


if __name__ == "__main__":
    main()

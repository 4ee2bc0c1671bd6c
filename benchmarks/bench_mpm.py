"""Material point phase benchmark: the MPM demos, and the cost per particle as a block grows.

    python benchmarks/bench_mpm.py [--write] [--quick]

1. The MPM demos at their defaults (f32, simulation only): particles, substeps a frame (the
   elastic wave limit sets them), ms per frame over frames 31-90 after 30 of warm-up.
2. A Herschel-Bulkley slump (the mpm_lab case's material) of 20k to 250k particles on a plate,
   at the substep its waves allow: ms per substep and nanoseconds per particle per substep.
3. Accuracy against cost: each mpm_lab case (the tests' references) at the substeps its
   waves allow and at twice as many, with its ms per frame.
With --write: the tables into docs/PERFORMANCE.md (markers MPM and MPM_ACCURACY).
--flip X: the accuracy table only, with FLIP share X (0: APIC alone; docs/MPM.md quotes it).
"""
import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


import unified as u  # noqa: E402
from bench_common import machine, publish  # noqa: E402
from unified import demos, mpm_lab  # noqa: E402

DEMOS = ["shaving_cream", "jelly_cloth", "honey"]
SIZES = [20_000, 50_000, 100_000, 250_000]


def demo_row(name, frames, warmup):
    module = demos.find(name)
    world = demos.build_scene(module).build()
    world.step(warmup)
    t0 = time.perf_counter()
    world.step(frames)
    ms = 1e3 * (time.perf_counter() - t0) / frames
    s = world.stats()
    return f"| {name} | {s['particles']} | {s['substeps']} | {ms:.1f} | {1e3 / ms:.1f} |"


def block_row(n, substeps):
    side = 0.01 * round((n / 8) ** (1 / 3))       # spacing 1 cm: (side / 0.01)^3 particles
    scene = u.Scene(radius=0.005, substeps=1)
    scene.add_plane()
    material = u.HerschelBulkley(yield_stress=200.0, consistency=20.0, bulk=1e5, shear=1e4)
    scene.add_mpm_block((-side, 0, -side), (side, 2 * side, side), material, spacing=0.01)
    world = scene.build()
    world.step(1)
    steps = world.stats()["substeps"]
    frames = substeps // steps + 1
    t0 = time.perf_counter()
    world.step(frames)
    ms = 1e3 * (time.perf_counter() - t0) / (frames * steps)
    count = world.particles.count
    return f"| {count} | {ms:.2f} | {1e6 * ms / count:.0f} |"


def accuracy_rows(quick):
    rows = ["| case | reference | x1: measured, ms/frame | x2 substeps: measured, ms/frame |",
            "|---|---|---|---|"]

    def pair(fn, measure, reference, label, **kw):
        one = fn(**kw)
        two = fn(**kw, substeps=2 * one["substeps"])
        rows.append(f"| {label} | {reference(one)} | {measure(one)}, {one['ms']:.0f} | "
                    f"{measure(two)}, {two['ms']:.0f} |")
    for tau in (0.1, 0.2):
        pair(mpm_lab.slump, lambda r: f"{r['height']:.3f} H", lambda r: f"{r['reference']:.3f} H",
             f"Bingham slump, tau_y = {tau} rho g H (Pashias)", tau_ratio=tau)
    for eta in ((40.0,) if quick else (40.0, 10.0)):
        pair(mpm_lab.film, lambda r: f"{r['mean_velocity'] / r['nusselt']:.3f}, "
             f"surface {r['surface_over_mean']:.2f}",
             lambda r: "mean / Nusselt 1, surface / mean 1.5",
             f"Newtonian film on 10 deg, mu = {eta:g} Pa s", consistency=eta)
    pair(mpm_lab.confined_column, lambda r: f"{1e3 * r['settlement']:.2f} mm",
         lambda r: f"{1e3 * r['reference']:.2f} mm", "confined elastic column, settlement")
    pair(mpm_lab.bounce, lambda r: f"{r['volume_error_max']:.4f}, rebound "
         f"{r['rebound_speed'] / r['impact_speed']:.2f}",
         lambda r: "volume error < 0.02", "dropped jelly: volume error, rebound / impact")
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--quick", action="store_true", help="fewer frames, smaller blocks")
    ap.add_argument("--flip", type=float, help="only the accuracy table, at this FLIP share")
    args = ap.parse_args()
    u.init(arch="cpu")
    if args.flip is not None:
        from unified.constraints import material_point
        material_point.FLIP = args.flip
        publish([machine(), f"FLIP share {args.flip:g}", ""] + accuracy_rows(args.quick),
                "MPM_ACCURACY", False)
        return
    frames, warmup = (10, 5) if args.quick else (60, 30)
    lines = [machine(), "",
             "| demo | particles | substeps / frame | ms / frame | frames / s |",
             "|---|---:|---:|---:|---:|"]
    lines += [demo_row(name, frames, warmup) for name in DEMOS]
    lines += ["", "| MPM particles (slump) | ms / substep | ns / particle / substep |",
              "|---:|---:|---:|"]
    lines += [block_row(n, 20 if args.quick else 60)
              for n in (SIZES[:2] if args.quick else SIZES)]
    publish(lines, "MPM", args.write)
    publish([machine(), ""] + accuracy_rows(args.quick), "MPM_ACCURACY", args.write)


if __name__ == "__main__":
    main()

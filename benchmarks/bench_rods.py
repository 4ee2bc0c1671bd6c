"""Rod benchmark: accuracy against steps, stability with and without rotary inertia, speed.

    python benchmarks/bench_rods.py [--write]

1. Cantilever (f64): a 1 m rod (r = 1 cm, 1000 kg/m^3, E = 1 GPa, 20 segments) clamped at
   one end sags under gravity; its tip deflection after 50 damped frames against
   Euler-Bernoulli's w L^4 / (8 E I), per substeps x iterations, with ms per frame.
2. Stability (f32): a free 3-turn helix (E = 10 MPa, 2 cm segments, no gravity or contacts)
   kicked with random 0.03 m/s velocities; the peak speed over 60 frames (a stable run stays
   near the kick, an unstable one reaches metres per second), with and without the
   segments' spin carried between substeps (rotary_inertia).
3. Speed (f32): the rod_pile demo at 10, 40 and 160 rods, 5 frames after 3.
Each part runs in its own process (one Taichi runtime per precision).
"""
import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import unified as u  # noqa: E402
from bench_common import machine, publish, timed_runs  # noqa: E402

CANTILEVER = [(20, 1), (20, 10), (100, 1), (400, 1)]
STABILITY = [(10, 1), (20, 1), (20, 2), (40, 1)]
PILES = [10, 40, 160]


def cantilever(substeps, iterations, L=1.0, r=0.01, rho=1000.0, E=1e9):
    s = u.Scene(radius=0.025, substeps=substeps, iterations=iterations, damping=20.0,
                particle_collisions=False)
    s.add_rod(u.straight_rod((0, 1, 0), (L, 1, 0), segments=20), radius=r, density=rho,
              young_modulus=E, clamp="first", name="beam")
    w = s.build()
    w.step()                                    # compiles; not timed
    t = time.perf_counter()
    w.step(49)
    ms = 1e3 * (time.perf_counter() - t) / 49
    theory = rho * np.pi * r ** 2 * 9.81 * L ** 4 / (8 * E * np.pi * r ** 4 / 4)
    return float((1 - w.positions("beam")[-1, 1]) / theory), ms


def kicked_helix(substeps, iterations, rotary_inertia):
    s = u.Scene(radius=0.01, substeps=substeps, iterations=iterations, gravity=(0, 0, 0),
                particle_collisions=False)
    s.add_rod(u.helix(center=(0, 0.3, 0), radius=0.1, pitch=0.05, turns=3, spacing=0.02),
              radius=0.01, young_modulus=1e7, rotary_inertia=rotary_inertia, name="spring")
    w = s.build()
    v = np.random.default_rng(1).normal(0, 0.03, (w.particles.count, 3))
    w.particles.v.from_numpy(v.astype(w.particles.velocities().dtype))
    peak = 0.0
    for _ in range(60):
        w.step()
        peak = max(peak, w.stats()["max_speed"])
    return peak


def pile(count, frames=5):
    from unified import demos
    world = demos.find("rod_pile").build(count=count).build()
    wall, _ = timed_runs(world, frames, warmup=3)
    return world.particles.count, 1e3 * wall / frames


def part(name):
    if name == "accuracy":
        u.init(arch="cpu", precision="f64")
        return [[s, i, *cantilever(s, i)] for s, i in CANTILEVER]
    u.init(arch="cpu")
    if name == "stability":
        return [[s, i, kicked_helix(s, i, False), kicked_helix(s, i, True)]
                for s, i in STABILITY]
    return [[n, *pile(n)] for n in PILES]


def run_part(name):
    out = subprocess.run([sys.executable, __file__, "--part", name], capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--write", action="store_true", help="update docs/PERFORMANCE.md")
    ap.add_argument("--part", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.part:
        print(json.dumps(part(args.part)))
        return
    lines = [f"{machine('f64')}; cantilever, 50 frames", "",
             "| substeps x iterations | tip deflection / Euler-Bernoulli | ms/frame |",
             "|---|---:|---:|"]
    lines += [f"| {s} x {i} | {ratio:.2f} | {ms:.0f} |" for s, i, ratio, ms in
              run_part("accuracy")]
    lines += ["", f"{machine()}; kicked helix, peak speed over 60 frames (kick 0.03 m/s)", "",
              "| substeps x iterations | no spin carried (default) m/s | rotary_inertia=True m/s |",
              "|---|---:|---:|"]
    lines += [f"| {s} x {i} | {a:.2f} | {b:.2f} |" for s, i, a, b in run_part("stability")]
    lines += ["", f"{machine()}; rod_pile, 12 substeps x 2 iterations, 5 frames after 3", "",
              "| rods | particles | ms/frame | us per particle-frame |", "|---:|---:|---:|---:|"]
    lines += [f"| {n} | {p} | {ms:.0f} | {1e3 * ms / p:.1f} |" for n, p, ms in run_part("speed")]
    publish(lines, "RODS", args.write)


if __name__ == "__main__":
    main()

"""Where two cores pay off now that launches are cheap (compiled substeps): demos of a few
hundred to a few thousand particles at the engine's serial/parallel thresholds and at lower
ones, in one process, ms per frame (simulation only).

    python benchmarks/bench_parallel.py [--write] [--demos a,b,c]

runtime.NEIGHBOR_PARALLEL_MIN (loops over neighbour lists) and runtime.PARALLEL_MIN (plain
loops) decide, per kernel, whether a loop runs on one thread; the engine's values are the
first row. --write records the table in docs/PERFORMANCE.md between the PARALLEL markers.
"""
import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import unified as u  # noqa: E402
from bench_common import machine, publish  # noqa: E402
from unified import demos, runtime  # noqa: E402

SETTINGS = ((runtime.NEIGHBOR_PARALLEL_MIN, runtime.PARALLEL_MIN), (1000, runtime.PARALLEL_MIN),
            (runtime.NEIGHBOR_PARALLEL_MIN, 5000), (1000, 5000))


def ms_per_frame(name, frames=15):
    world = demos.find(name).build().build()
    world.step(3)
    t0 = time.perf_counter()
    world.step(frames)
    return 1000 * (time.perf_counter() - t0) / frames, world.particles.count


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--write", action="store_true", help="update docs/PERFORMANCE.md")
    ap.add_argument("--demos", default="cloth_drape,unified,fluid_cloth,rigid_pile,rigid_fluid")
    args = ap.parse_args()
    u.init(arch="cpu", seed=0)
    names = args.demos.split(",")
    rows = []
    for neighbor_min, plain_min in SETTINGS:
        runtime.NEIGHBOR_PARALLEL_MIN, runtime.PARALLEL_MIN = neighbor_min, plain_min
        rows.append((neighbor_min, plain_min, [ms_per_frame(n) for n in names]))
        print(rows[-1], flush=True)
    lines = [f"{machine()}; ms/frame at each demo's defaults, rendering excluded", "",
             "| parallel from (neighbour loops, plain loops) | " +
             " | ".join(f"{n} ({c})" for n, (_, c) in zip(names, rows[0][2])) + " |",
             "|---|" + "---:|" * len(names)]
    for neighbor_min, plain_min, results in rows:
        label = f"{neighbor_min}, {plain_min}" + (" (the engine's)" if rows[0][:2] == (
            neighbor_min, plain_min) else "")
        lines.append(f"| {label} | " + " | ".join(f"{ms:.1f}" for ms, _ in results) + " |")
    publish(lines, "PARALLEL", args.write)


if __name__ == "__main__":
    main()

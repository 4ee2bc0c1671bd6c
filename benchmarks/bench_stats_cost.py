"""What reading the stats every frame costs: demos at their defaults, stepped one frame at a
time with the stats measured after each (World.step's default, and the demos' energy
watchers on, as a run with --check does) and without (`step(stats=False)`,
world.checking off: `unified run` without --check). Minimum of three runs each, ms/frame.

    python benchmarks/bench_stats_cost.py [--demos chain,helix_spring,rope,rigid_pile]
                                          [--frames 40]
"""
import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import unified as u  # noqa: E402
from bench_common import machine  # noqa: E402
from unified import demos  # noqa: E402


def ms_per_frame(module, frames, read):
    world = module.build().build()
    world.checking = read
    world.step(5)
    t0 = time.perf_counter()
    for _ in range(frames):
        world.step(stats=read)
    return 1e3 * (time.perf_counter() - t0) / frames


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--demos", default="chain,helix_spring,rope,rigid_pile")
    ap.add_argument("--frames", type=int, default=40)
    args = ap.parse_args()
    u.init(arch="cpu", seed=0)
    print(machine())
    print("| demo | stats read every frame | stats not read | saved |")
    print("|---|---:|---:|---:|")
    for name in args.demos.split(","):
        module = demos.find(name)
        runs = {True: [], False: []}
        for _ in range(3):
            for read in (True, False):      # alternating, so drift hits both alike
                runs[read].append(ms_per_frame(module, args.frames, read))
        read, skip = min(runs[True]), min(runs[False])
        print(f"| {name} | {read:.2f} | {skip:.2f} | {1 - skip / read:.0%} |", flush=True)


if __name__ == "__main__":
    main()

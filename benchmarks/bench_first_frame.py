"""What a demo's first frame costs in a fresh process (build, then one frame: Taichi's
frontend turns every kernel's Python into IR on its first launch, which its offline cache
does not keep), with the frontend's source excerpts memoised (unified/frontend_cache.py,
the default) and without (UNIFIED_FRONTEND_CACHE=0). Each demo's process runs twice per
mode, alternating, the offline cache warm; the minimum is shown, in seconds.

    python benchmarks/bench_first_frame.py [--demos chain,rigid_stack,dam_break,unified]
                                           [--write]
"""
import argparse
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench_common import machine, publish  # noqa: E402

CHILD = """
import time
t0 = time.perf_counter()
import unified as u
from unified import demos
u.init(arch="cpu")
world = demos.build_scene(demos.find({name!r})).build()
t1 = time.perf_counter()
world.step(stats=False)
print("times", t1 - t0, time.perf_counter() - t1)
"""


def first_frame(name, memo):
    env = {**os.environ, "UNIFIED_FRONTEND_CACHE": "1" if memo else "0"}
    out = subprocess.run([sys.executable, "-c", CHILD.format(name=name)], cwd=ROOT, env=env,
                         capture_output=True, text=True, check=True)
    build, frame = map(float, out.stdout.split("times")[1].split())
    return build, frame


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--demos", default="chain,rigid_stack,dam_break,unified")
    ap.add_argument("--write", action="store_true")
    args = ap.parse_args()
    lines = [machine(), "",
             "| demo | first frame, memoised [s] | without [s] | saved | import + build [s] |",
             "|---|---:|---:|---:|---:|"]
    for name in args.demos.split(","):
        runs = {True: [], False: []}
        first_frame(name, True)         # the offline cache warm for this demo
        for _ in range(2):
            for memo in (True, False):
                runs[memo].append(first_frame(name, memo))
        on, off = min(f for _, f in runs[True]), min(f for _, f in runs[False])
        build = min(b for b, _ in runs[True])
        lines.append(f"| {name} | {on:.2f} | {off:.2f} | {1 - on / off:.0%} | {build:.2f} |")
        print(lines[-1], flush=True)
    publish(lines, "FIRST_FRAME", args.write)


if __name__ == "__main__":
    main()

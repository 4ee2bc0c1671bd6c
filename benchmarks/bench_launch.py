"""Kernel launch costs on this machine: why small loops run serially (runtime.serial).

    python benchmarks/bench_launch.py [--write]

Times one launch of a trivial kernel over n items, as a parallel loop and as a serial one,
and the extra cost of each ndarray argument; rendering and physics play no part.
"""
import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import taichi as ti  # noqa: E402

import unified as u  # noqa: E402
from bench_common import machine, write_table  # noqa: E402


@ti.kernel
def _touch(a: ti.types.ndarray(), serial: ti.template()):
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(a.shape[0]):
        a[i] = a[i] * 0.5 + 1.0


@ti.kernel
def _touch4(a: ti.types.ndarray(), b: ti.types.ndarray(), c: ti.types.ndarray(),
            d: ti.types.ndarray(), serial: ti.template()):
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(a.shape[0]):
        a[i] = a[i] * 0.5 + b[i] + c[i] + d[i]


def per_launch(kernel, args, repeats=500):
    kernel(*args)
    ti.sync()
    t0 = time.perf_counter()
    for _ in range(repeats):
        kernel(*args)
    ti.sync()
    return 1e6 * (time.perf_counter() - t0) / repeats


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--write", action="store_true", help="update docs/PERFORMANCE.md")
    args = ap.parse_args()
    u.init(arch="cpu")
    lines = [machine(), "", "| items | parallel us/launch | serial us/launch |",
             "|---:|---:|---:|"]
    for n in (16, 4096, 50_000, 200_000, 1_000_000):
        a = ti.ndarray(ti.f32, n)
        lines.append(f"| {n} | {per_launch(_touch, (a, False)):.0f} | "
                     f"{per_launch(_touch, (a, True)):.0f} |")
    arrays = [ti.ndarray(ti.f32, 16) for _ in range(4)]
    extra = (per_launch(_touch4, (*arrays, True)) - per_launch(_touch, (arrays[0], True))) / 3
    lines += ["", f"each further ndarray argument: about {extra:.0f} us per launch"]
    table = "\n".join(lines)
    print(table)
    if args.write:
        write_table("LAUNCH", table)


if __name__ == "__main__":
    main()

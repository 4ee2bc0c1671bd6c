"""Kernel launch costs on this machine: why small loops run serially (runtime.serial).

    python benchmarks/bench_launch.py [--write]

Times one launch of a trivial kernel over n items, as a parallel loop and as a serial one,
and the extra cost of each ndarray argument; then the execution mechanisms that were weighed
for compiled substeps (docs/ARCHITECTURE.md, "Execution"), on one small serial loop with six
3-vector arrays: ndarray arguments, fields as template arguments, fields read as globals,
ten loops in one field kernel, and ten ndarray launches recorded into one compute graph
(unified/launch.py) and replayed. Rendering and physics play no part.
"""
import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import taichi as ti  # noqa: E402

import unified as u  # noqa: E402
from unified.launch import Recorder, kernel  # noqa: E402
from bench_common import machine, publish  # noqa: E402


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


@kernel
def _six(a: ti.types.ndarray(), b: ti.types.ndarray(), c: ti.types.ndarray(),
         d: ti.types.ndarray(), e: ti.types.ndarray(), f: ti.types.ndarray(), h: float):
    ti.loop_config(serialize=True)
    for i in range(a.shape[0]):
        a[i] += h * (b[i] + c[i] + d[i] + e[i] + f[i])


@kernel
def _two(a: ti.types.ndarray(), b: ti.types.ndarray(), h: float):
    ti.loop_config(serialize=True)
    for i in range(a.shape[0]):
        a[i] += h * b[i]


@ti.kernel
def _six_fields(a: ti.template(), b: ti.template(), c: ti.template(), d: ti.template(),
                e: ti.template(), f: ti.template(), h: float):
    ti.loop_config(serialize=True)
    for i in range(a.shape[0]):
        a[i] += h * (b[i] + c[i] + d[i] + e[i] + f[i])


def mechanisms(n=64):
    """us per launch (per ten for the last two) of the same loop, five ways."""
    real = u.runtime.real()
    arrays = [ti.Vector.ndarray(3, real, n) for _ in range(6)]
    fields = [ti.Vector.field(3, real, n) for _ in range(6)]
    a, b, c, d, e, f = fields

    @ti.kernel
    def globals_one(h: float):
        ti.loop_config(serialize=True)
        for i in range(a.shape[0]):
            a[i] += h * (b[i] + c[i] + d[i] + e[i] + f[i])

    @ti.kernel
    def globals_ten(h: float):
        for _ in ti.static(range(10)):
            ti.loop_config(serialize=True)
            for i in range(a.shape[0]):
                a[i] += h * (b[i] + c[i] + d[i] + e[i] + f[i])

    recorder = Recorder()
    with recorder:
        for _ in range(10):
            _six(*arrays, 0.1)
    replay = recorder.compile()
    two = Recorder()            # the same ten launches with two ndarray arguments
    with two:
        for _ in range(10):
            _two(arrays[0], arrays[1], 0.1)
    replay_two = two.compile()
    return [("one launch, six ndarray arguments", per_launch(_six, (*arrays, 0.1))),
            ("one launch, six fields as template arguments",
             per_launch(_six_fields, (*fields, 0.1))),
            ("one launch, six fields read as globals", per_launch(globals_one, (0.1,))),
            ("ten loops in one field kernel", per_launch(globals_ten, (0.1,))),
            ("ten ndarray launches recorded in one graph, replayed", per_launch(replay, ())),
            ("the same ten with two ndarray arguments instead of six",
             per_launch(replay_two, ()))]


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
    lines += ["", f"each further ndarray argument: about {extra:.0f} us per launch", "",
              "| mechanism (64 items, serial) | us |", "|---|---:|"]
    lines += [f"| {what} | {us:.0f} |" for what, us in mechanisms()]
    publish(lines, "LAUNCH", args.write)


if __name__ == "__main__":
    main()

"""Shared by the benchmarks: timing a world, the machine line, and writing a table into
docs/PERFORMANCE.md between its markers."""
import time
from pathlib import Path

DOC = Path(__file__).resolve().parent.parent / "docs" / "PERFORMANCE.md"


def write_table(marker, table):
    """Put `table` between <!-- {marker}:START --> and <!-- {marker}:END -->."""
    text = DOC.read_text()
    start, end = f"<!-- {marker}:START -->", f"<!-- {marker}:END -->"
    if start not in text:
        text += f"\n{start}\n{end}\n"
    head, rest = text.split(start)
    _, tail = rest.split(end)
    DOC.write_text(f"{head}{start}\n{table}\n{end}{tail}")
    print(f"updated {DOC}")


def machine(precision="f32"):
    import os
    import platform

    import taichi as ti
    return (f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
            f"Taichi {'.'.join(map(str, ti.__version__))}, arch cpu, {precision}")


def timed_runs(world, frames, warmup, each_frame=None):
    """Step `warmup` frames, time `frames` frames; then reset and run the same frames again
    profiled (each phase synchronised, so the plain timing stays free of that cost), calling
    each_frame(world) after each profiled frame. Returns (seconds, {phase: seconds})."""
    world.step(warmup)
    t0 = time.perf_counter()
    world.step(frames)
    wall = time.perf_counter() - t0
    world.reset()
    world.step(warmup)
    world.solver_impl.timers = {}
    for _ in range(frames):
        world.step()
        if each_frame is not None:
            each_frame(world)
    timers, world.solver_impl.timers = world.solver_impl.timers, None
    return wall, timers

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


def publish(lines, marker, write, rerun=None):
    """Print the table made of `lines`; with `write`, also put it between its markers.
    rerun: the names (first cells) of the rows `lines` holds when only some rows were
    measured again (--only): the table's other rows are kept, all sorted by name."""
    if write and rerun is not None:
        lines = _with_kept_rows(lines, marker, set(rerun))
    table = "\n".join(lines)
    print(table)
    if write:
        write_table(marker, table)


def _with_kept_rows(lines, marker, rerun):
    """lines (a title, a blank, the header, its rule, rows, then any notes) with the rows
    of the table now in the document kept where their names are not in `rerun`."""
    text = DOC.read_text()
    start, end = f"<!-- {marker}:START -->", f"<!-- {marker}:END -->"
    old = text.split(start)[1].split(end)[0].splitlines() if start in text else []

    def rows(table):
        return {r.split("|")[1].strip(): r for r in table
                if r.startswith("| ") and r != lines[2]}
    kept = {n: r for n, r in rows(old).items() if n not in rerun}
    kept.update(rows(lines[4:]))
    notes = [r for r in lines[4:] if not r.startswith("| ")]
    return lines[:4] + [kept[n] for n in sorted(kept)] + notes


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


def substep_overhead(frames=200):
    """The fixed cost of a substep: a few particles in a box, contacts on, 4 substeps x 2
    iterations. Returns (particles, ms compiled, ms eager)."""
    import unified as u
    scene = u.Scene(substeps=4, iterations=2)
    scene.add_particle_block((0, 0.02, 0), (0.1, 0.1, 0.1))
    scene.add_box_container((-0.2, 0, -0.2), (0.3, 1, 0.3))
    world = scene.build()
    out = []
    for compiled, n in ((True, frames), (False, frames // 4)):
        world.compiled = compiled
        world.step(3)
        t0 = time.perf_counter()
        world.step(n)
        out.append(1000 * (time.perf_counter() - t0) / (4 * n))
    return world.particles.count, out[0], out[1]

"""What drawing costs next to simulating: ms per captured frame of several demos, fluid as
particles or as its surface, shadows on or off, and the surface's extraction alone.

    python benchmarks/bench_render.py [--frames 10] [--res 640x360] [--write]

Each demo is run to the middle of its default length (so the water has spread), then the
same state is drawn `frames` times per setting (Renderer.frame, what a capture pays per
image, read-back included; the fluid surface rebuilt every time, as after a step). The
scene is drawn once, the fluid surface twice (its depth, then blended over what lies
under it: Renderer._draw_water), in a capture and a window alike.
"""
import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import unified as u  # noqa: E402
from bench_common import machine, publish  # noqa: E402

DEMOS = ("dam_break", "fluid_drop", "rigid_fluid", "unified", "granular", "rigid_pile",
         "cloth_drape")


def per_frame(renderer, frames):
    renderer.frame()
    t = time.perf_counter()
    for _ in range(frames):
        renderer._surface_key = None        # as after a step: the surface is rebuilt
        renderer.frame()
    return 1e3 * (time.perf_counter() - t) / frames


def measure(name, res, frames):
    from unified import demos
    from unified.render import Renderer
    module = demos.find(name)
    world = module.build().build()
    world.checking = False      # as `unified run` without --check
    world.step(module.frames // 2)
    t = time.perf_counter()
    world.step(3)
    simulate = 1e3 * (time.perf_counter() - t) / 3
    row = {"sim": simulate}
    fluid = any(h.kind == "fluid" for h in world.bodies.values())
    settings = [("particles", False), ("particles", True)] + \
        ([("surface", True)] if fluid else [])
    for mode, shadows in settings:
        r = Renderer(world, res, getattr(module, "camera", None), fluid=mode, shadows=shadows)
        row[mode, shadows] = per_frame(r, frames)
        if r.surface is not None:
            x = world.particles.x
            host = x.to_numpy()
            t = time.perf_counter()
            for _ in range(frames):
                r.surface.update(x, host)
            row["extract"] = 1e3 * (time.perf_counter() - t) / frames
            row["triangles"] = r.surface.index_count // 3
        r.close()
    return world.particles.count, row


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--res", default="640x360")
    ap.add_argument("--demos", default=",".join(DEMOS))
    ap.add_argument("--write", action="store_true", help="update docs/PERFORMANCE.md")
    args = ap.parse_args()
    res = tuple(int(v) for v in args.res.split("x"))
    u.init(arch="cpu")
    lines = [f"{machine()}; {args.res}, Mesa's software Vulkan (lavapipe); ms per frame, "
             f"mean of {args.frames} at the middle of each demo's run", "",
             "| demo | particles | simulate | draw: particles, no shadows | + shadows "
             "| fluid surface, see-through | surface extraction alone | surface triangles |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for name in args.demos.split(","):
        n, row = measure(name, res, args.frames)
        surface = row.get(("surface", True))
        fluid = (f"{surface:.0f} | {row['extract']:.0f} | {row['triangles']}" if surface
                 else "- | - | -")
        lines.append(f"| {name} | {n} | {row['sim']:.0f} | {row['particles', False]:.0f} "
                     f"| {row['particles', True]:.0f} | {fluid} |")
        print(lines[-1], flush=True)
    publish(lines, "RENDER", args.write)


if __name__ == "__main__":
    main()

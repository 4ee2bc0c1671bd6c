"""How often a headless capture's read-back loses a mesh draw, and what guarding it costs.

    python benchmarks/bench_capture.py [--frames 100] [--write]

With Mesa's software Vulkan a read-back now and then lacks one of the frame's mesh draws (the
floor, a balloon) while the rest is there. This captures balloon_burst two ways: one draw and
read-back per frame, and Renderer.frame(), which reads back again when the background grew
since the last frame. A frame counts as short of a mesh when its background (pixels of the
clear colour) exceeds the run's median by more than 1 % of the image.
"""
import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import unified as u  # noqa: E402
from bench_common import machine, write_table  # noqa: E402
from unified import demos  # noqa: E402
from unified.render import Renderer  # noqa: E402


def background_share(img, background):
    colour = np.round(np.asarray(background) * 255)
    return (np.abs(img.astype(float) - colour).max(axis=2) <= 2).mean()


def capture(frames, res, guarded):
    """(frames short of a mesh, extra read-backs, ms per frame) over a run of balloon_burst."""
    module = demos.find("balloon_burst")
    world = module.build().build()
    r = Renderer(world, res, module.camera)
    r.warm_up()
    shares, seconds = [], 0.0
    for _ in range(frames):
        world.step()
        t = time.perf_counter()
        if guarded:
            img = r.frame()
        else:
            r.draw()
            img = r.image()
        seconds += time.perf_counter() - t
        shares.append(background_share(img, r.background))
    shares = np.array(shares)
    return int((shares > np.median(shares) + 0.01).sum()), r.rereads, 1e3 * seconds / frames


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--write", action="store_true", help="update docs/PERFORMANCE.md")
    args = ap.parse_args()
    u.init(arch="cpu")
    lines = [f"{machine()}; balloon_burst, {args.frames} frames", "",
             "| resolution | read-backs | frames short of a mesh | extra read-backs | "
             "ms per frame |", "|---|---|---:|---:|---:|"]
    for res in ((320, 240), (1280, 720)):
        for guarded in (False, True):
            short, rereads, ms = capture(args.frames, res, guarded)
            lines.append(f"| {res[0]}x{res[1]} | {'Renderer.frame()' if guarded else 'one'} | "
                         f"{short} of {args.frames} | {rereads if guarded else '-'} | "
                         f"{ms:.0f} |")
    table = "\n".join(lines)
    print(table)
    if args.write:
        write_table("CAPTURE", table)


if __name__ == "__main__":
    main()

"""How often a headless capture loses its mesh draws, with one draw per frame and with two.

    python benchmarks/bench_capture.py [--frames 40] [--write]

With Mesa's software Vulkan a frame read back after a single draw now and then lacks its
mesh draws (cloth, balloon, floor) while its particles are there. This captures the
balloon_burst demo both ways and counts the frames whose share of strongly coloured pixels
(the balloon) falls under half the run's median. Renderer.frame() draws twice.
"""
import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import unified as u  # noqa: E402
from bench_common import machine, write_table  # noqa: E402
from unified import demos  # noqa: E402
from unified.render import Renderer  # noqa: E402


def coloured_share(img):
    img = img.astype(float)
    return ((img.max(axis=2) - img.min(axis=2)) > 60).mean()


def dropped(draws, frames):
    module = demos.find("balloon_burst")
    world = module.build().build()
    r = Renderer(world, (320, 240), module.camera)
    r.warm_up()
    shares = []
    for _ in range(frames):
        world.step()
        for _ in range(draws):
            r.draw()
        shares.append(coloured_share(r.image()))
    shares = np.array(shares)
    return int((shares < 0.5 * np.median(shares)).sum())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--write", action="store_true", help="update docs/PERFORMANCE.md")
    args = ap.parse_args()
    u.init(arch="cpu")
    lines = [f"{machine()}; balloon_burst, 320x240, {args.frames} frames", "",
             "| draws per frame | frames without their mesh |", "|---:|---:|"]
    for draws in (1, 2):
        lines.append(f"| {draws} | {dropped(draws, args.frames)} of {args.frames} |")
    table = "\n".join(lines)
    print(table)
    if args.write:
        write_table("CAPTURE", table)


if __name__ == "__main__":
    main()

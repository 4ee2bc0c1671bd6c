"""How often a headless capture loses a mesh draw, with each mesh submitted once or twice.

    python benchmarks/bench_capture.py [--runs 6] [--frames 30] [--write]

With Mesa's software Vulkan one mesh draw of a frame (the floor, balloon_burst's balloon)
is now and then missing from the read-back while the rest is there; some processes lose
one in nearly every other frame, others none. Each run is a fresh process capturing the
balloon_burst demo at 320x240 and reading every frame back three times; a read-back counts
as short of a mesh when its background (pixels of the clear colour) exceeds the run's
median by more than 1 % of the image. Renderer draws each mesh twice (mesh_repeats = 2).
The first read-back of each frame is Renderer.frame's, which reads a frame again when its
background grew since the last one; the third column counts the frames it still returned
short of a mesh.
"""
import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import unified as u  # noqa: E402
from bench_common import machine, publish  # noqa: E402

READS = 3


def background_share(img, background):
    colour = np.round(np.asarray(background) * 255)
    return (np.abs(img.astype(float) - colour).max(axis=2) <= 2).mean()


def capture(frames, repeats):
    """(read-backs short of a mesh, frames short of one after Renderer.frame's re-reads,
    ms per frame) over one run of balloon_burst."""
    from unified import demos
    from unified.render import Renderer
    module = demos.find("balloon_burst")
    world = module.build().build()
    r = Renderer(world, (320, 240), module.camera)
    r.mesh_repeats = repeats
    r.warm_up()
    shares, framed, seconds = [], [], 0.0
    for _ in range(frames):
        world.step()
        t = time.perf_counter()
        framed.append(background_share(r.frame(), r.background))
        seconds += time.perf_counter() - t
        shares.append(framed[-1])
        for _ in range(READS - 1):
            r.draw()
            shares.append(background_share(r.image(), r.background))
    limit = np.median(shares) + 0.01
    return (int((np.array(shares) > limit).sum()), int((np.array(framed) > limit).sum()),
            1e3 * seconds / frames)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=6)
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--write", action="store_true", help="update docs/PERFORMANCE.md")
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)     # repeats, in this process
    args = ap.parse_args()
    if args.one:
        u.init(arch="cpu")
        print(json.dumps(capture(args.frames, args.one)))
        return
    lines = [f"{machine()}; balloon_burst, 320x240, {args.runs} processes x {args.frames} "
             f"frames x {READS} read-backs", "",
             "| each mesh drawn | read-backs short of a mesh, per process "
             f"| captured frames short of one, per process (of {args.frames}) | ms per frame |",
             "|---:|---|---|---:|"]
    for repeats in (1, 2):
        results = [json.loads(subprocess.run(
            [sys.executable, __file__, "--frames", str(args.frames), "--one", str(repeats)],
            capture_output=True, text=True, check=True).stdout.strip().splitlines()[-1])
            for _ in range(args.runs)]
        lost = ", ".join(str(n) for n, _, _ in results)
        kept = ", ".join(str(n) for _, n, _ in results)
        ms = np.mean([m for _, _, m in results])
        lines.append(f"| {repeats}x | {lost} (of {READS * args.frames} each) | {kept} | "
                     f"{ms:.0f} |")
    publish(lines, "CAPTURE", args.write)


if __name__ == "__main__":
    main()

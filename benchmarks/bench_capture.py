"""How often a headless capture loses a mesh, drawn as GGUI's plain mesh or as the renderer
draws it (one instance of an identity transform).

    python benchmarks/bench_capture.py [--runs 6] [--frames 20] [--write]

GGUI's mesh shader reads an instance transform for every mesh and, for a plain mesh,
multiplies it by 0; the buffer it reads is never written, so where that memory held a NaN
(freed data, which some processes reuse and others do not) the whole mesh vanished. Each
run is a fresh process capturing balloon_burst at 320x240 and reading every frame back
three times; a read-back counts as short of a mesh when its background (pixels of the clear
colour) exceeds the run's median by more than 1 % of the image. The poisoned column draws
a frame of NaN meshes straight through GGUI before every frame, so the freed memory holds
NaN for certain.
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
PATHS = {"plain": "GGUI's plain mesh (scene.mesh)", "identity": "one identity instance (renderer)"}


def background_share(img, background):
    colour = np.round(np.asarray(background) * 255)
    return (np.abs(img.astype(float) - colour).max(axis=2) <= 2).mean()


def nan_fields():
    """Vertex fields of 1 to 12 NaN vertices, made once (Taichi allows a few hundred fields
    made after the first launch in a process)."""
    import taichi as ti
    fields = [ti.Vector.field(3, ti.f32, n) for n in range(1, 13)]
    for f in fields:
        f.from_numpy(np.full((f.shape[0], 3), np.nan, np.float32))
    return fields


def poison(r, fields):
    for f in fields:
        r.scene.mesh(f, normals=f)
    r.canvas.scene(r.scene)
    r.window.get_image_buffer_as_numpy()


def capture(frames, path, poisoned):
    """(read-backs short of a mesh, ms per captured frame) over one run of balloon_burst."""
    from unified import demos
    from unified.render import Renderer
    module = demos.find("balloon_burst")
    world = module.build().build()
    r = Renderer(world, (320, 240), module.camera)
    if path == "plain":
        r._mesh = lambda vertices, **kw: r.scene.mesh(vertices, **kw)
    fields = nan_fields() if poisoned else None
    shares, seconds = [], 0.0
    for _ in range(frames):
        world.step()
        for k in range(READS):
            if poisoned:
                poison(r, fields)
            t = time.perf_counter()
            img = r.frame()
            seconds += (time.perf_counter() - t) * (k == 0)
            shares.append(background_share(img, r.background))
    r.close()
    limit = np.median(shares) + 0.01
    return int((np.array(shares) > limit).sum()), 1e3 * seconds / frames


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=6)
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--write", action="store_true", help="update docs/PERFORMANCE.md")
    ap.add_argument("--one", help=argparse.SUPPRESS)     # path,poisoned in this process
    args = ap.parse_args()
    if args.one:
        u.init(arch="cpu")
        path, poisoned = args.one.split(",")
        print(json.dumps(capture(args.frames, path, poisoned == "1")))
        return
    reads = READS * args.frames
    lines = [f"{machine()}; balloon_burst, 320x240, {args.runs} processes x {args.frames} "
             f"frames x {READS} read-backs", "",
             f"| each mesh drawn as | read-backs short of a mesh, per process (of {reads}) "
             f"| the same, poisoned | ms per frame |",
             "|---|---|---|---:|"]
    for path, label in PATHS.items():
        cells, ms = [], []
        for poisoned in ("0", "1"):
            results = [json.loads(subprocess.run(
                [sys.executable, __file__, "--frames", str(args.frames), "--one",
                 f"{path},{poisoned}"], capture_output=True, text=True,
                check=True).stdout.strip().splitlines()[-1]) for _ in range(args.runs)]
            cells.append(", ".join(str(n) for n, _ in results))
            ms += [m for _, m in results] if poisoned == "0" else []
        lines.append(f"| {label} | {cells[0]} | {cells[1]} | {np.mean(ms):.0f} |")
    publish(lines, "CAPTURE", args.write)


if __name__ == "__main__":
    main()

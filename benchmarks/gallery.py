"""The gallery: every demo at its defaults, three frames of it and what it costs.

    python benchmarks/gallery.py [--demos a,b] [--res 640x360]      (make gallery)

Each demo runs its default frames; its first-tenth, middle and last frames are captured at
640x360 (as a capture draws them: fluid surfaces, shadows) and put side by side in
docs/gallery/NAME.jpg, and docs/gallery.md gets a row per demo: its ms per frame
simulating and drawing, the largest share of its particles outside the image in any frame
(each frame's particles projected through the demo's camera), and whether its check()
passed at the end. A run of some demos only updates their rows.
"""
import argparse
import re
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import unified as u  # noqa: E402
from bench_common import machine  # noqa: E402

DOC = ROOT / "docs" / "gallery.md"
SHEETS = ROOT / "docs" / "gallery"
HEAD = "| demo | frames | particles | simulate, ms/frame | draw, ms/frame | most out of frame | check |"
INTRO = """# Gallery

Every demo at its defaults, as `unified run NAME --headless` captures it: a frame a tenth of
the way in, the middle frame and the last one, at 640x360. Regenerate with `make gallery`
(benchmarks/gallery.py, about 10 minutes on 2 cores); `python benchmarks/gallery.py
--demos NAME` redoes one. *Most out of frame* is the largest share of the scene's particles
that lay outside the image in any frame of the run; *check* is the demo's own `check()` at
the end (particle_dreams keeps its unborn particles waiting 50 m up, out of the
picture). The times are this machine's, simulation and drawing measured apart.
"""


def capture(name, res):
    from unified import demos
    from unified.render import Renderer
    module = demos.find(name)
    world = module.build().build()
    frames = module.frames
    picks = sorted({max(frames // 10, 1), frames // 2, frames})
    r = Renderer(world, res, getattr(module, "camera", None),
                 follow=bool(getattr(module, "follow", False)))
    r.frame()       # untimed: the first draw compiles GGUI's copy kernels for this scene
    images, sim, draw, worst = [], 0.0, 0.0, 0.0
    for f in range(1, frames + 1):
        t = time.perf_counter()
        world.step()
        sim += time.perf_counter() - t
        worst = max(worst, r.out_of_frame())
        if f in picks:
            t = time.perf_counter()
            images.append(r.frame())
            draw += time.perf_counter() - t
    r.close()
    try:
        module.check(world)
        check = "passed"
    except AssertionError as e:
        check = f"failed: {e}"
    SHEETS.mkdir(parents=True, exist_ok=True)
    import imageio.v3 as iio
    iio.imwrite(SHEETS / f"{name}.jpg", np.concatenate(images, axis=1), quality=85)
    return (f"| [{name}](gallery/{name}.jpg) | {frames} | {world.particles.count} "
            f"| {1e3 * sim / frames:.0f} | {1e3 * draw / len(picks):.0f} | {worst:.1%} "
            f"| {check} |"), module.description


def write(rows, line):
    """Rows by demo name into docs/gallery.md, keeping the rows of demos not rerun."""
    old = DOC.read_text() if DOC.exists() else ""
    kept = {m.group(1): (m.group(0), d) for m, d in
            ((re.match(r"\| \[(\w+)\]\(gallery/.*", l), None) for l in old.splitlines()) if m}
    table, sheets = {}, {}
    for name, (row, _) in kept.items():
        table[name] = row
    for name, (row, description) in rows.items():
        table[name] = row
    for m in re.finditer(r"^## (\w+)\n\n(.*?)\n\n!\[", old, re.M | re.S):
        sheets[m.group(1)] = m.group(2)
    for name, (_, description) in rows.items():
        sheets[name] = description
    text = [INTRO, line, "", HEAD, "|---|---:|---:|---:|---:|---:|---|"]
    text += [table[n] for n in sorted(table)]
    for n in sorted(table):
        text += ["", f"## {n}", "", sheets.get(n, ""), "", f"![{n}](gallery/{n}.jpg)"]
    DOC.write_text("\n".join(text) + "\n")
    print(f"updated {DOC}")


def main():
    from unified import demos
    ap = argparse.ArgumentParser()
    ap.add_argument("--demos", help="comma-separated (default: all)")
    ap.add_argument("--res", default="640x360")
    args = ap.parse_args()
    res = tuple(int(v) for v in args.res.split("x"))
    names = args.demos.split(",") if args.demos else sorted(demos.available())
    u.init(arch="cpu")
    rows = {}
    for name in names:
        rows[name] = capture(name, res)
        print(rows[name][0], flush=True)
    write(rows, f"{machine()}; {args.res}")


if __name__ == "__main__":
    main()

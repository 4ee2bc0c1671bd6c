"""The race against the peers (../shared/peers/): the same scenes in pypbd (Jan Bender's
PositionBasedDynamics, C++ with OpenMP), NVIDIA Warp's XPBD on the CPU and unified, run
interleaved in one process tree on this machine, medians of `--reps` runs.

    python benchmarks/bench_peers.py [--write] [--reps 3] [--peers DIR]

Scenes: the pinned cloth at 64x64 and 128x128 (1/60 s steps of 5 substeps x 1 iteration;
unified at its cloth defaults) and ~50k particles falling into a box (unified's
unified_particles.py against warp_particles.py). A peer whose venv is missing from DIR
(default .peers/, see ../shared/peers/README.md for how to make them) is skipped and said so.
--write records the table in docs/PERFORMANCE.md between the PEERS markers.
"""
import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench_common import machine, publish  # noqa: E402

PEERS = ROOT.parent / "shared" / "peers"


def run(cmd, timeout=900):
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    lines = [ln for ln in out.stdout.splitlines() if ln.startswith("{")]
    if out.returncode != 0 or not lines:
        return None
    return json.loads(lines[-1])


def median(runs, key):
    values = [r[key] for r in runs if r is not None and key in r]
    return statistics.median(values) if values else None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--write", action="store_true", help="update docs/PERFORMANCE.md")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--peers", default=str(ROOT / ".peers"), help="folder of the peers' venvs")
    ap.add_argument("--particles", type=int, default=50_000)
    args = ap.parse_args()
    if not PEERS.is_dir():
        print(f"no peer scripts at {PEERS}: skipped")
        return
    venvs = Path(args.peers)
    engines = {"unified": sys.executable,
               "pypbd": venvs / ".venv-pypbd" / "bin" / "python",
               "warp": venvs / ".venv-warpsim" / "bin" / "python"}
    missing = [e for e, py in engines.items() if not Path(py).exists()]
    for e in missing:
        print(f"{e}: no venv at {engines[e]}: skipped")
    jobs = []       # (scene, engine, command)
    for n in (64, 128):
        cloth = f"cloth {n}x{n}"
        jobs += [(cloth, "pypbd", [engines["pypbd"], PEERS / "pypbd_cloth.py", n, 200]),
                 (cloth, "warp", [engines["warp"], PEERS / "warp_cloth.py", n, 200]),
                 (cloth, "unified", [sys.executable, PEERS / "unified_cloth.py", n, 200, 10, 5,
                                     "default"])]
    box = f"{args.particles // 1000}k particles into a box"
    jobs += [(box, "warp", [engines["warp"], PEERS / "warp_particles.py", args.particles, 30]),
             (box, "unified", [sys.executable, PEERS / "unified_particles.py",
                               args.particles, 30])]
    jobs = [j for j in jobs if j[1] not in missing]
    results = {}
    for rep in range(args.reps):            # interleaved: every engine sees the same machine
        for scene, engine, cmd in jobs:
            r = run([str(c) for c in cmd])
            results.setdefault((scene, engine), []).append(r)
            ms = f"{1000 * r['s_per_step']:.1f} ms/step" if r else "failed"
            print(f"[{rep + 1}/{args.reps}] {scene}, {engine}: {ms}", flush=True)
    lines = [f"{machine()}; 1/60 s steps of 5 substeps x 1 iteration; medians of "
             f"{args.reps} interleaved runs", "",
             "| scene | engine | ms/step | unified's speed-up | max / mean edge strain | "
             "quality check |", "|---|---|---:|---:|---:|---|"]
    for scene in dict.fromkeys(s for s, _, _ in jobs):
        ours = median(results.get((scene, "unified"), []), "s_per_step")
        for engine in ("pypbd", "warp", "unified"):
            runs = results.get((scene, engine))
            if not runs:
                continue
            s = median(runs, "s_per_step")
            if s is None:
                lines.append(f"| {scene} | {engine} | failed | | | |")
                continue
            speed = f"{s / ours:.2f}x" if ours and engine != "unified" else ""
            if "cloth" in scene:
                quality = (f"{100 * median(runs, 'grid_edge_strain_max'):.0f}% / "
                           f"{100 * median(runs, 'grid_edge_strain_mean'):.1f}%")
                check = f"free edge at y = {median(runs, 'check_free_edge_y'):.2f} m"
            else:
                quality = ""
                mean_y = median(runs, "check_y_mean")
                check = (f"mean height {mean_y:.3f} m" if mean_y is not None else "")
            lines.append(f"| {scene} | {engine} | {1000 * s:.1f} | {speed} | {quality} | "
                         f"{check} |")
    if missing:
        lines += ["", f"skipped (no venv): {', '.join(missing)}"]
    publish(lines, "PEERS", args.write)


if __name__ == "__main__":
    main()

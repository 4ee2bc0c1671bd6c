"""Sound benchmark: what the rods' sound costs next to the simulation, and the spectrograms.

    python benchmarks/bench_sound.py [--write]

For the chimes and sticks demos at their defaults (f32, one process): ms per frame of the
simulation with the sound group off, and with it on, split into the simulation and the
synthesis (the frame's history turned into 735 samples: unified/sound.py); the target is
synthesis at most 20% of the simulation. Side by side in one run, after 30 frames of
warm-up: medians of 3 alternating runs of 60 frames each. With --write: the table into docs/PERFORMANCE.md, and
docs/sound/NAME_spectrogram.png of each demo's default run (matplotlib).
"""
import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import unified as u  # noqa: E402
from bench_common import machine, publish  # noqa: E402
from unified import demos  # noqa: E402

DEMOS = ["chimes", "sticks"]
FRAMES, WARMUP, REPEATS = 60, 30, 3


def measure(name):
    module = demos.find(name)
    quiet = demos.build_scene(module).build()
    quiet.group("sound").enabled = False
    quiet.observers.clear()                 # the sound's frame observer
    loud = demos.build_scene(module).build()
    spent = []
    add = loud.audio.add_frame

    def timed(*args):
        t0 = time.perf_counter()
        add(*args)
        spent.append(time.perf_counter() - t0)
    loud.audio.add_frame = timed
    runs = {"off": [], "on": [], "synth": []}
    for world in (quiet, loud):
        world.step(WARMUP)
    for _ in range(REPEATS):        # alternating, medians: this machine's speed drifts
        for label, world in (("off", quiet), ("on", loud)):
            spent.clear()
            t0 = time.perf_counter()
            world.step(FRAMES)
            runs[label].append(1e3 * (time.perf_counter() - t0) / FRAMES)
            if label == "on":
                runs["synth"].append(1e3 * sum(spent) / FRAMES)
    out = {k: float(np.median(v)) for k, v in runs.items()}
    synth = out["synth"]
    modes = sum(len(f) for f in loud.audio.modes().values())
    return dict(particles=loud.particles.count, rods=len(loud.audio.rods), modes=modes,
                off=out["off"], on=out["on"], synth=synth, sim=out["on"] - synth)


def spectrogram(name, folder):
    from unified import plot
    plt = plot.pyplot()
    module = demos.find(name)
    world = demos.build_scene(module).build()
    world.step(module.frames)
    p = world.audio.pressure()
    fig, ax = plt.subplots(figsize=(8, 3.2), dpi=100)
    ax.specgram(p, NFFT=2048, Fs=world.audio.rate, noverlap=1536, cmap="magma",
                scale="dB", vmin=-140)
    ax.set(ylim=(0, 8000), xlabel="time [s]", ylabel="frequency [Hz]",
           title=f"{name}: the sound at the listener (unified run {name})")
    fig.tight_layout()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}_spectrogram.png"
    plot.save(fig, path)
    print(f"wrote {path}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--write", action="store_true")
    args = ap.parse_args()
    u.init(arch="cpu", precision="f32", seed=0)
    lines = [machine(), "",
             "| demo | particles | sounding rods | modes | ms/frame, sound off | "
             "ms/frame, sound on | of which synthesis | synthesis / simulation |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for name in DEMOS:
        r = measure(name)
        lines.append(f"| {name} | {r['particles']} | {r['rods']} | {r['modes']} | "
                     f"{r['off']:.1f} | {r['on']:.1f} | {r['synth']:.2f} | "
                     f"{100 * r['synth'] / r['sim']:.0f}% |")
    lines += ["", "| demo | rod | its first three mode frequencies [Hz] |", "|---|---|---|"]
    for name in DEMOS:
        world = demos.build_scene(demos.find(name)).build()
        for rod, freqs in world.audio.modes().items():
            first = np.unique(np.round(freqs))[:3]     # bending modes come in pairs (2 planes)
            lines.append(f"| {name} | {rod} | {', '.join(f'{f:.0f}' for f in first)} |")
    publish(lines, "sound", args.write)
    if args.write:
        for name in DEMOS:
            spectrogram(name, ROOT / "docs" / "sound")


if __name__ == "__main__":
    main()

"""Energy audit of the demos (issue 18): each demo at its defaults over its default frames,
with the stats' total energy (kinetic + gravity's potential + what the groups store) read
after every frame, the scenes' random jitter seeded (SEED) so that the table repeats.

    python benchmarks/energy_audit.py [--write] [--only NAME,NAME] [--frames N]
                                      [--set KEY=VALUE ...] [--build KEY=VALUE ...]

"gain" is the largest rise of the energy the drivers did not bring in (the total less
stats["driver_work"], what wind, emitters and throws did) above its lowest value so far,
counted from the built state ("in frame 1": the part of it the first frame gives, which
the demos' checks, counting from the end of frame 1, leave out); "released" the most it
fell below its start. "drivers" names the groups that may do work on the scene
(a balloon's gas, wind, emitters and streams, turned rod ends, the scene file's own
groups), starred where their work is not measured, and "unseen" the stored energy the
total leaves out (hard constraints' stretch is counted, rigid bodies store none, a
target-volume gas is a source whose work p dV is counted; a force-driven scene's springs
and conservative fields are counted, and the material points' strain energy; an ideal
gas's energy is not): a gain with neither is energy from nowhere. --set changes a Scene
setting before the build (substeps=12, stabilization_iterations=0,
max_depenetration_speed=0.01), --build passes an argument to the demo's build() (seed=2).
--write puts the table in docs/PERFORMANCE.md between the ENERGY markers (with --only, the
other demos' rows are kept).
"""
import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import unified as u  # noqa: E402
from bench_common import machine, publish  # noqa: E402
from unified import demos, stats  # noqa: E402
from unified.constraints.cloth import VolumeConstraint  # noqa: E402
from unified.emitter import FluidEmitter  # noqa: E402
from unified.forces import Aerodynamics  # noqa: E402

UNSEEN = {VolumeConstraint: "gas"}
# Unseeded, the demos' jittered starts (granular's column) differ between processes, and so
# did their rows (granular's first frame 0.309-0.353 J); with one seed the table repeats.
SEED = 1


def drivers(world, module):
    """The names of the groups that may do work on the scene, and of those among them
    whose work is not measured (Constraint.work None)."""
    out, unmeasured = [], []
    for g in world.groups:
        own = type(g).__module__ == getattr(module, "__name__", None)
        work = g.work(world)        # None: streams, recyclers (unmeasured)
        if work is None:
            unmeasured.append(g.name)
        if own or work is None or work != 0 or isinstance(g, (Aerodynamics, FluidEmitter)):
            out.append(g.name)
    integrator = world.solver_impl.integrator       # force fields with no potential
    fields = [type(f).__name__ for f in integrator.working] if integrator is not None else []
    return out + fields, unmeasured


def net_energy(world):
    return stats.net_energy(world.stats())


def audit(name, frames=None, settings=(), build=()):
    """The demo's largest gain of net_energy above its running lowest, counted from the
    built state (the demos' checks count from the first frame: "first" is the part of the
    gain a first frame's kick gives)."""
    module = demos.find(name)
    scene = demos.build_scene(module, **dict(build))
    for key, value in settings:
        setattr(scene, key, value)
    world = scene.build()
    start = low = net_energy(world)
    gain, at, first = 0.0, 0, 0.0
    for frame in range(frames or module.frames):
        world.step()
        e = net_energy(world)
        if frame == 0:
            first = max(e - start, 0.0)
        low = min(low, e)
        if e - low > gain:
            gain, at = e - low, frame + 1
    # a target-volume gas is a source (its work p dV is counted); an ideal gas stores
    # energy (n R T ln V) the total leaves out; rigid bodies are exactly rigid
    unseen = sorted(label for cls, label in UNSEEN.items() for g in world.groups
                    if isinstance(g, cls) and getattr(g, "model", "") != "target_volume")
    names, unmeasured = drivers(world, module)
    return dict(name=name, frames=world.frame, released=start - low, gain=gain, at=at,
                first=first, work=world.stats()["driver_work"], drivers=names,
                unmeasured=unmeasured, unseen=unseen)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--only", help="comma-separated demo names")
    ap.add_argument("--frames", type=int, help="at most this many frames per demo")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="Scene settings to change before the build")
    ap.add_argument("--build", nargs="*", default=[], metavar="KEY=VALUE",
                    help="arguments of the demo's build() (seed=2)")
    args = ap.parse_args()

    def value(text):        # 12, 0.01, True, gauss-seidel
        for kind in (int, float):
            try:
                return kind(text)
            except ValueError:
                pass
        return {"True": True, "False": False}.get(text, text)

    def numbers(items):
        return [(k, value(v)) for k, v in (item.split("=", 1) for item in items)]
    settings, build = numbers(args.set), numbers(args.build)
    u.init(arch="cpu", precision="f32", seed=SEED)     # the jittered starts repeat
    names = args.only.split(",") if args.only else sorted(demos.available())
    lines = [machine() + f", seed {SEED}" + "".join(f", {k} = {v}" for k, v in settings + build),
             "",
             "| demo | frames | released [J] | drivers' work [J] | gain [J] | gain / released "
             "| at frame | in frame 1 [J] | drivers (* work not measured) | unseen |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---|---|"]
    for name in names:
        module = demos.find(name)
        r = audit(name, min(args.frames, module.frames) if args.frames else None, settings,
                  build)
        share = f"{r['gain'] / r['released']:.2%}" if r["released"] > 0 else "-"
        work = "-" if r["work"] is None else f"{r['work']:.3g}"
        listed = [d + " *" if d in r["unmeasured"] else d for d in r["drivers"]]
        lines.append(f"| {name} | {r['frames']} | {r['released']:.3g} | {work} | "
                     f"{r['gain']:.3g} | {share} | {r['at'] if r['gain'] > 0 else '-'} | "
                     f"{r['first']:.3g} | {', '.join(listed) or '-'} | "
                     f"{', '.join(r['unseen']) or '-'} |")
        print(lines[-1], flush=True)
    publish(lines, "ENERGY", args.write, rerun=names if args.only else None)


if __name__ == "__main__":
    main()

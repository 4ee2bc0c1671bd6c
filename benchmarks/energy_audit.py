"""Energy audit of the demos (issue 18): each demo at its defaults over its default frames,
with the stats' total energy (kinetic + gravity's potential + the compliant groups' elastic
energy) read after every frame.

    python benchmarks/energy_audit.py [--write] [--only NAME,NAME] [--frames N]
                                      [--set KEY=VALUE ...]

"gain" is the largest rise of the total energy above its lowest value so far (energy that
appeared after some was lost), "released" the most it fell below its start; a scene with
nothing driving it should gain nothing. "drivers" names the groups that may do work on the
scene (pressure ramps, wind, emitters and streams, turned rod ends, the scene file's own
groups) and "unseen" the stored energy the total leaves out (hard constraints store none;
Cosserat rods' and rigid bodies' elastic energy, a gas's, the material points', and in a
force-driven scene its fields' and springs' potentials are not counted), so a gain there
is not proof of energy from nowhere. --set changes a Scene
setting before the build (substeps=12, stabilization_iterations=0,
max_depenetration_speed=0.01). --write puts the table in docs/PERFORMANCE.md between the
ENERGY markers.
"""
import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import unified as u  # noqa: E402
from bench_common import machine, publish  # noqa: E402
from unified import demos  # noqa: E402
from unified.constraints.cloth import VolumeConstraint  # noqa: E402
from unified.constraints.rod import CosseratRods, RodDrivers  # noqa: E402
from unified.emitter import FluidEmitter  # noqa: E402
from unified.forces import Aerodynamics  # noqa: E402

UNSEEN = {CosseratRods: "rods", VolumeConstraint: "gas"}


def drivers(world, module):
    """The names of the groups that may do work on the scene."""
    out = []
    for g in world.groups:
        own = type(g).__module__ == getattr(module, "__name__", None)
        ramp = isinstance(g, VolumeConstraint) and callable(g.pressure)
        stream = g.name == "mpm" and getattr(g, "streams", None)
        if own or ramp or stream or isinstance(g, (Aerodynamics, FluidEmitter, RodDrivers)):
            out.append(g.name)
    return out


def audit(name, frames=None, settings=()):
    module = demos.find(name)
    scene = demos.build_scene(module)
    for key, value in settings:
        setattr(scene, key, value)
    world = scene.build()
    start = low = world.stats()["energy"]
    gain, at = 0.0, 0
    for frame in range(frames or module.frames):
        world.step()
        e = world.stats()["energy"]
        low = min(low, e)
        if e - low > gain:
            gain, at = e - low, frame + 1
    unseen = sorted({label for cls, label in UNSEEN.items()
                     for g in world.groups if isinstance(g, cls)} |
                    ({"rigid", "mpm"} & {g.name for g in world.groups}) |
                    ({"fields, springs"} if world.integrator is not None else set()))
    return dict(name=name, frames=world.frame, start=start, released=start - low, gain=gain,
                at=at, drivers=drivers(world, module), unseen=unseen)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--only", help="comma-separated demo names")
    ap.add_argument("--frames", type=int, help="at most this many frames per demo")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="Scene settings to change before the build")
    args = ap.parse_args()
    settings = [(k, float(v) if "." in v else int(v)) for k, v in
                (item.split("=", 1) for item in args.set)]
    u.init(arch="cpu", precision="f32")
    names = args.only.split(",") if args.only else sorted(demos.available())
    lines = [machine() + "".join(f", {k} = {v}" for k, v in settings), "",
             "| demo | frames | released [J] | gain [J] | gain / released | at frame | drivers "
             "| unseen |", "|---|---:|---:|---:|---:|---:|---|---|"]
    for name in names:
        module = demos.find(name)
        r = audit(name, min(args.frames, module.frames) if args.frames else None, settings)
        share = f"{r['gain'] / r['released']:.2%}" if r["released"] > 0 else "-"
        lines.append(f"| {name} | {r['frames']} | {r['released']:.3g} | {r['gain']:.3g} | "
                     f"{share} | {r['at'] if r['gain'] > 0 else '-'} | "
                     f"{', '.join(r['drivers']) or '-'} | {', '.join(r['unseen']) or '-'} |")
        print(lines[-1], flush=True)
    publish(lines, "ENERGY", args.write)


if __name__ == "__main__":
    main()

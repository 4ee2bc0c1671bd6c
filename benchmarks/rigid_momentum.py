"""Rigid bodies' momentum: rigid_pile at seed 4 gained 86.8 J (energy_audit.py --build
seed=4) before the particle contacts gave bodies impulses (c13d748), rising from frame 144
where a box lodged in a ring's hole climbed through the pile with it (2.1 m/s alone). This
takes such pairs out.

    python benchmarks/rigid_momentum.py [--frame 146] [--seed 4] [--write]

It runs rigid_pile (seed 4) to `--frame` and finds every box that touches a ring with its
centre at the ring's hole (in it or over it). It builds each such pair alone, where they
are, at rest, with their own masses, in zero gravity with no walls, at the pile's settings
(6 x 3). No outside force acts, so their momentum must stay 0, and with no energy stored
their kinetic energy too. After 1 s it reports the speed of their centre of mass and their
kinetic energy at the pile's friction 0.5, and for the fastest pair also frictionless
and with the box made as heavy as the ring.
"""
import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import unified as u  # noqa: E402
from unified import demos, quaternion  # noqa: E402
from bench_common import machine, publish  # noqa: E402

SHAPES = 5          # rigid_pile cycles box, flat box, ball, capsule, ring: body k is k % 5
RING, BOXES = 4, {0: (0.12, 0.12, 0.12), 1: (0.2, 0.08, 0.12)}


def lodged_pairs(seed, frame):
    """[(ring, box)] of every box whose centre lies at a ring's hole at `frame` and that
    touches it, each body a dict: name, position, rotation, mass, size (a box's, or None)."""
    world = demos.find("rigid_pile").build(seed=seed).build()
    world.step(frame)
    poses = world.rigid_transforms()
    mass = 1.0 / world.particles.inv_mass.to_numpy()

    def body(name, size):
        h = world.bodies[name]
        p = poses[name]
        return dict(name=name, position=p["position"], rotation=p["rotation"],
                    mass=float(mass[h.slice].sum()), size=size)
    rings = [n for n in poses if int(n[4:]) % SHAPES == RING]
    boxes = [n for n in poses if int(n[4:]) % SHAPES in BOXES]
    x = world.positions()

    def touching(a, b):
        return np.linalg.norm(x[world.bodies[a].slice][:, None] - x[world.bodies[b].slice][None],
                              axis=2).min() < 2.1 * world.radius
    return [(body(r, None), body(b, BOXES[int(b[4:]) % SHAPES])) for r in rings for b in boxes
            if _in_hole(poses[r], poses[b]["position"]) and touching(r, b)]


def _in_hole(ring, point):
    """Whether `point` lies at the ring's hole: within the hole's 7 cm radius of the ring's
    axis (the torus's y), and within 12 cm of its plane (in it, or over it)."""
    local = quaternion.to_matrix(ring["rotation"]).T @ (point - ring["position"])
    return bool(np.hypot(local[0], local[2]) < 0.07 and abs(local[1]) < 0.12)


def alone(ring, box, friction, box_mass=None, seconds=1.0):
    """The two bodies by themselves: (centre-of-mass speed [m/s], kinetic energy [J])."""
    scene = u.Scene(radius=0.02, substeps=6, iterations=3, gravity=(0, 0, 0),
                    friction=friction)
    for body, shape, mass in ((ring, u.load_obj(u.ASSET_DIR / "torus.obj"), ring["mass"]),
                              (box, u.Box(box["size"]), box_mass or box["mass"])):
        scene.add_rigid(shape, tuple(body["position"]), rotation=tuple(body["rotation"]),
                        mass=mass, name=body["name"])
    world = scene.build()
    world.step(int(round(60 * seconds)))
    mass = 1.0 / world.particles.inv_mass.to_numpy()
    v = world.velocities()
    speed = float(np.linalg.norm((mass[:, None] * v).sum(axis=0)) / mass.sum())
    return speed, 0.5 * float((mass * (v ** 2).sum(axis=1)).sum())


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=4)
    ap.add_argument("--frame", type=int, default=146)
    ap.add_argument("--write", action="store_true")
    args = ap.parse_args(argv)
    u.init(arch="cpu")
    pairs = lodged_pairs(args.seed, args.frame)
    if not pairs:
        raise SystemExit(f"no box touches a ring at its hole at frame {args.frame}")
    lines = [f"{machine()}; rigid_pile seed {args.seed}, frame {args.frame}: each box touching "
             f"a ring with its centre at the ring's hole, the pair alone, at rest, zero "
             f"gravity, 6 x 3, after 1 s", "",
             "| pair (masses) | friction | centre-of-mass speed [m/s] | kinetic energy [J] |",
             "|---|---|---:|---:|"]
    rows = []
    for ring, box in pairs:
        label = f"{box['name']} ({box['mass']:.2f} kg) at {ring['name']}'s hole " \
            f"({ring['mass']:.2f} kg)"
        speed, energy = alone(ring, box, 0.5)
        rows.append((speed, label, ring, box))
        lines.append(f"| {label} | 0.5 (the pile's) | {speed:.3f} | {energy:.3g} |")
    _, label, ring, box = max(rows, key=lambda r: r[0])     # the fastest, again:
    for case, friction, heavier in (("0 (frictionless)", 0.0, None),
                                    ("0.5, the box as heavy as the ring", 0.5, ring["mass"])):
        speed, energy = alone(ring, box, friction, heavier)
        lines.append(f"| {label} | {case} | {speed:.3f} | {energy:.3g} |")
    publish(lines, "RIGID_MOMENTUM", args.write)


if __name__ == "__main__":
    main()

"""Rigid stack: a tower of boxes stands on the floor until a heavy ball knocks it over."""
import numpy as np

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "rigid_stack"
description = "a tower of boxes standing until a ball knocks it over"
frames = 240
camera = dict(position=(2.2, 1.2, 2.2), lookat=(0.0, 0.6, 0.0))
ARRIVAL = 0.6           # [s] when the ball strikes


def build(levels=8, size=0.2, radius=0.02, substeps=4, iterations=2, **settings):
    """`levels` boxes of `size` m stacked on the floor, touching (started 1 mm up, the
    tower fell onto its contacts, which sprang back with 0.22 J more than it had
    released); a 0.15 m ball (4000 kg/m^3) lobbed from 1.5 m away strikes the tower's
    middle after ARRIVAL s (a flat lob: a steep one only grazed down the tower's side)."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    friction=0.6, **settings)
    for k in range(levels):
        turn = k % 2 * 0.1          # alternate a small twist, so the tower reads as blocks
        scene.add_rigid(u.Box((size, size, size)), (0, size / 2 + k * size, 0),
                        rotation=(np.cos(turn), 0, np.sin(turn), 0), name=f"box{k}",
                        color=[(0.85, 0.55, 0.25), (0.35, 0.55, 0.80)][k % 2])
    mid = levels * size * 0.55
    t = ARRIVAL                 # a lob: up and back down to the tower's middle in t seconds
    scene.add_rigid(u.Sphere(0.15), (-1.5, mid, 0), density=4000.0,
                    velocity=((1.5 - size / 2 - 0.15) / t, 0.5 * 9.81 * t, 0.0), name="ball",
                    color=(0.8, 0.25, 0.25))
    scene.add_plane(friction=0.6)
    watch_energy(scene)      # nothing drives it: its energy may only fall (check)
    return scene


def check(world):
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN in the stack"
    assert x[:, 1].min() > -1e-3, "a box below the floor"
    assert_no_energy_gain(world)
    if world.time < ARRIVAL - 0.1:      # before the ball arrives the tower stands
        top = world.rigid_transforms()["box7"]["position"] if "box7" in world.bodies else None
        if top is not None:
            assert abs(top[0]) < 0.02, "the tower leaned before the ball arrived"
    boxes = [n for n in world.bodies if n.startswith("box")]
    if world.time > 3.0 and len(boxes) >= 4:    # knocked over: no box high up any more
        size = float(np.ptp(world.positions("box0")[:, 1])) + 2 * world.radius
        highest = max(world.rigid_transforms()[n]["position"][1] for n in boxes)
        assert highest < 0.5 * len(boxes) * size, \
            f"the tower still stands ({highest:.2f} m high) after the ball struck"

"""A chain pinned at one end swings down over a sphere, folds onto itself and piles on the
floor: 60 links of 4 cm from 1.4 m up, so about a third of it ends on the floor."""
import numpy as np

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "chain"
description = "a hanging chain of distance constraints swinging into the floor and itself"
frames = 300
camera = dict(position=(0.6, 1.0, 3.6), lookat=(0.5, 0.6, 0.0))


def build(links=60, radius=0.02, substeps=12, iterations=3, **settings):
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    friction=0.3, **settings)
    length = 2 * radius * (links - 1)
    scene.add_chain((-0.05, 1.4, 0.0), (-0.05 + length, 1.4, 0.02), links=links, name="chain")
    scene.add_sphere_collider((0.35, 0.45, 0.0), 0.2)
    scene.add_plane((0, 0, 0), (0, 1, 0), friction=0.5)
    watch_energy(scene)      # nothing drives it: its energy may only fall (check)
    return scene


def check(world):
    assert_no_energy_gain(world)
    x = world.positions("chain")
    assert np.all(np.isfinite(x)), "NaN in the chain"
    assert x[:, 1].min() > -1e-3, "chain below the floor"
    stretch = world.stats()["residuals"]["chain.links"]["max_stretch"]
    assert stretch < 0.10, f"chain links stretched by {stretch:.1%}"
    if world.time > 2.0 and len(x) >= 60:       # swung down: its end lies on the floor
        on_floor = int((x[:, 1] < world.radius + 2e-3).sum())
        assert on_floor >= 10, f"only {on_floor} links on the floor"

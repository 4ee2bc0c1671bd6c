"""A chain pinned at one end swings down, folds onto itself and lands on the floor."""
import numpy as np

import unified as u

name = "chain"
description = "a hanging chain of distance constraints swinging into the floor and itself"
frames = 300
camera = dict(position=(0.6, 1.0, 3.6), lookat=(0.5, 0.6, 0.0))


def build(links=40, radius=0.02, substeps=12, iterations=3, **settings):
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    friction=0.3, **settings)
    length = 2 * radius * (links - 1)
    scene.add_chain((-0.05, 1.4, 0.0), (-0.05 + length, 1.4, 0.02), links=links, name="chain")
    scene.add_sphere_collider((0.35, 0.45, 0.0), 0.2)
    scene.add_plane((0, 0, 0), (0, 1, 0), friction=0.5)
    return scene


def check(world):
    x = world.positions("chain")
    assert np.all(np.isfinite(x)), "NaN in the chain"
    assert x[:, 1].min() > -1e-3, "chain below the floor"
    stretch = world.stats()["residuals"]["chain.links"]["max_stretch"]
    assert stretch < 0.10, f"chain links stretched by {stretch:.1%}"

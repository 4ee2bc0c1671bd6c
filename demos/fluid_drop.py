"""A ball of water falls into a pool, splashes and settles; cohesion and surface tension keep
the splashed drops round and let them merge back."""
import numpy as np

import unified as u

name = "fluid_drop"
description = "a ball of water dropped into a pool, splashing into round drops (surface tension)"
frames = 150
camera = dict(position=(0.9, 0.75, 1.1), lookat=(0.3, 0.15, 0.3))


def build(radius=0.008, pool=0.6, depth=0.12, ball=0.09, drop_height=0.45, substeps=4,
          iterations=None, **settings):
    """A pool `pool` m square and `depth` m deep; a ball of `ball` m radius released
    `drop_height` m above the floor (spacing 2r)."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    **settings)
    fluid = dict(viscosity=0.02, cohesion=0.02, surface_tension=0.05, vorticity=0.02)
    scene.add_fluid_block((0, 0, 0), (pool, depth, pool), name="pool", **fluid)
    c = np.array([pool / 2, drop_height, pool / 2])
    scene.add_fluid_block(c - ball, c + ball, name="drop", velocity=(0, -1.0, 0),
                          inside=lambda p: np.linalg.norm(p - c, axis=1) < ball)
    scene.add_box_container((0, 0, 0), (pool, 4 * depth, pool), friction=0.0)
    return scene


def check(world):
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN in the water"
    assert x[:, 1].min() > -1e-3, "water below the floor"
    assert np.all((x[:, [0, 2]] > -1e-3) & (x[:, [0, 2]] < 0.6 + 1e-3)), "water left the pool"

"""Water poured into a cloth hammock: the cloth sags under the water's weight and holds it;
fluid and cloth meet through the shared contacts and the cloth counts in the water's density."""
import numpy as np

import unified as u

name = "fluid_cloth"
description = "water poured into a cloth hammock that sags under its weight"
frames = 180
camera = dict(position=(0.75, 1.0, 0.95), lookat=(0.0, 0.5, 0.0))


def build(radius=0.01, size=0.6, pour_time=1.5, substeps=10, iterations=None, **settings):
    """A size x size m hammock (1.5 kg/m^2) held by its four edges 0.6 m up (a sagging bowl); a nozzle
    0.3 m above it pours water for `pour_time` s."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    friction=0.1, **settings)
    h = size / 2
    scene.add_cloth((size, size), origin=(-h, 0.6, -h), plane="xz", density=1.5,
                    pinned=lambda p: np.max(np.abs(p[:, [0, 2]]), axis=1) > h - 1e-6,
                    name="hammock", color=(0.80, 0.45, 0.30), self_collide=False)
    scene.add_fluid_emitter((0.0, 0.75, 0.0), direction=(0, -1, 0), speed=0.7,
                            radius=3.2 * radius, until=pour_time, name="water")
    scene.add_plane((0, 0, 0), (0, 1, 0), friction=0.3)
    return scene


def check(world):
    water = world.bodies["water"]
    x = world.positions("water")[:water.emitter.emitted]
    cloth = world.positions("hammock")
    assert np.all(np.isfinite(x)) and np.all(np.isfinite(cloth)), "NaN in the scene"
    if len(x):
        # Nothing leaks through: water under the hammock's footprint stays above its lowest
        # point (drops that splash over the edges may fall to the floor).
        h = np.abs(cloth[:, [0, 2]]).max()
        under = np.all(np.abs(x[:, [0, 2]]) < h - 2 * world.radius, axis=1)
        leaked = int(np.sum(under & (x[:, 1] < cloth[:, 1].min() - 2 * world.radius)))
        assert leaked == 0, f"{leaked} water particles leaked through the hammock"

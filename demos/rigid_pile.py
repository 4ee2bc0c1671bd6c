"""Rigid pile: a few hundred boxes, balls, capsules and rings (a mesh from assets/) tumble
into a box and pile up; every body is particles plus one shape-matching group."""

import numpy as np

import unified as u

name = "rigid_pile"
description = "a few hundred boxes, balls, capsules and rings tumbling into a pile"
frames = 240
camera = dict(position=(1.6, 1.3, 2.0), lookat=(0.0, 0.3, 0.0))
follow = True           # the camera pulls back while the bodies drop from high up
RING = u.ASSET_DIR / "torus.obj"


def build(bodies=200, radius=0.02, substeps=6, iterations=3, seed=1, **settings):
    """`bodies` shapes (about 20 particles each) dropped in layers above a 1 m box."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    friction=0.5, seed=seed, **settings)
    rng = np.random.default_rng(seed)
    ring = u.load_obj(RING)
    shapes = [u.Box((0.12, 0.12, 0.12)), u.Box((0.2, 0.08, 0.12)), u.Sphere(0.07),
              u.Capsule(0.05, 0.12), ring]
    per_layer = 16
    for k in range(bodies):
        layer, slot = divmod(k, per_layer)
        gx, gz = divmod(slot, 4)
        pos = (-0.36 + 0.24 * gx + rng.uniform(-0.02, 0.02), 0.15 + 0.22 * layer,
               -0.36 + 0.24 * gz + rng.uniform(-0.02, 0.02))
        q = rng.normal(size=4)
        scene.add_rigid(shapes[k % len(shapes)], pos, rotation=q / np.linalg.norm(q),
                        density=rng.choice([400.0, 800.0, 1500.0]),
                        angular_velocity=rng.normal(0, 2, 3), name=f"body{k}")
    scene.add_box_container((-0.5, 0, -0.5), (0.5, 0.22 * (bodies // per_layer + 2), 0.5),
                            friction=0.5)
    return scene


def check(world):
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN in the pile"
    assert x[:, 1].min() > -1e-3, "a body below the floor"
    assert world.stats()["residuals"]["rigid"]["max_goal_deviation"] < 1e-3, "a body deformed"

"""A square of cloth falls onto a sphere and the floor, folding over itself as it drapes."""
import numpy as np

import unified as u

name = "cloth_drape"
description = "a cloth falling and folding over a sphere and the floor (self-collision on)"
frames = 240
camera = dict(position=(1.5, 1.2, 1.8), lookat=(0.0, 0.3, 0.0))


def build(size=1.2, radius=0.02, substeps=10, iterations=3, **settings):
    """A size x size m cloth (vertices 2r apart) dropped from 0.75 m onto a 0.3 m sphere."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    friction=0.4, **settings)
    cloth = scene.add_cloth((size, size), origin=(-size / 2, 0.75, -size / 2), plane="xz",
                    density=0.2, bend_compliance=20.0, name="cloth", color=(0.85, 0.35, 0.30))
    scene.add_aerodynamics(cloth, drag=1.0, lift=0.3)     # still air: drag calms the corners
    scene.add_sphere_collider((0.0, 0.3, 0.0), 0.3, friction=0.3)
    scene.add_plane((0, 0, 0), (0, 1, 0), friction=0.3)
    return scene


def check(world):
    x = world.positions("cloth")
    assert np.all(np.isfinite(x)), "NaN in the cloth"
    assert x[:, 1].min() > -1e-3, "cloth below the floor"
    inside = np.linalg.norm(x - [0.0, 0.3, 0.0], axis=1) < 0.3 - 1e-3
    assert not inside.any(), f"{inside.sum()} cloth particles inside the sphere"
    strain = world.stats()["residuals"]["cloth.stretch"]["max_strain"]
    assert strain < 0.05, f"cloth stretched by {strain:.1%} (more than 5%)"

"""A balloon full of confetti inflates until its membrane tears; it bursts and empties."""
import numpy as np

import unified as u

name = "balloon_burst"
description = "a balloon full of confetti inflating until the membrane tears and it bursts"
frames = 240
camera = dict(position=(1.3, 0.9, 2.0), lookat=(0.0, 0.35, 0.0))


def build(radius=0.015, balloon_radius=0.25, subdivisions=3, tear_strain=0.22, substeps=10,
          iterations=2, **settings):
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    friction=0.3, **settings)
    center = np.array([0.0, balloon_radius + 0.02, 0.0])
    scene.add_balloon(center=center, radius=balloon_radius, subdivisions=subdivisions,
                      pressure=u.ramp(1.0, 2.5, 3.0), stretch_compliance=2e-4, density=0.1,
                      tear_strain=tear_strain, name="balloon", color=(0.95, 0.55, 0.15))
    half = 0.4 * balloon_radius
    scene.add_particle_block(center - half, center + half, jitter=0.1, density=300.0,
                             name="confetti", color=(0.25, 0.65, 0.85))
    scene.add_plane((0, 0, 0), (0, 1, 0), friction=0.5)
    return scene


def check(world):
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN in the scene"
    assert x[:, 1].min() > -1e-3, "something fell through the floor"
    volume = world.group("balloon.volume")
    if volume.enabled:
        res = world.stats()["residuals"]["balloon.volume"]
        assert abs(res["volume_ratio"] / res["target_ratio"] - 1) < 0.05, "balloon lost volume"

"""A balloon inflates on the floor and is knocked around by a volley of heavy balls."""
import numpy as np

import unified as u

name = "balloon"
description = "a balloon inflating (pressure ramp) and knocked around by a volley of balls"
frames = 240
camera = dict(position=(1.2, 0.8, 1.9), lookat=(0.0, 0.3, 0.0))


def build(radius=0.015, balloon_radius=0.25, subdivisions=3, substeps=10, iterations=2,
          **settings):
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    friction=0.3, **settings)
    scene.add_balloon(center=(0.0, balloon_radius + 0.02, 0.0), radius=balloon_radius,
                      subdivisions=subdivisions, pressure=u.ramp(0.5, 1.4, 1.5),
                      stretch_compliance=2e-4, density=0.1, name="balloon",
                      color=(0.90, 0.25, 0.35))
    # A clump of heavy balls thrown at it once it is inflated (they start far away).
    scene.add_particle_block((-2.4, 0.25, -0.08), (-2.24, 0.41, 0.08), velocity=(4.0, 1.2, 0.0),
                             density=3000.0, name="balls", color=(0.3, 0.3, 0.35))
    scene.add_plane((0, 0, 0), (0, 1, 0), friction=0.5)
    return scene


def check(world):
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN in the scene"
    assert x[:, 1].min() > -1e-3, "something fell through the floor"
    res = world.stats()["residuals"]["balloon.volume"]
    assert abs(res["volume_ratio"] / res["target_ratio"] - 1) < 0.05, \
        f"balloon volume {res['volume_ratio']:.3f} x rest, target {res['target_ratio']:.3f}"

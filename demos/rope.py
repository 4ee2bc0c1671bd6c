"""Ropes: three ropes pinned at one end swing down; one drapes over a sphere, two cross and
wrap loosely around each other before they come to rest on the floor."""
import numpy as np

import unified as u

name = "rope"
description = "ropes swinging, draping over a sphere and winding loosely around each other"
frames = 300
camera = dict(position=(0.3, 1.2, 2.6), lookat=(0.1, 0.6, 0.0))


def build(radius=0.012, length=1.1, mode="rope", substeps=16, iterations=2, **settings):
    """Three ropes of `length` m (mode "rope": distance and bending springs; "cosserat":
    full rods) of `radius` m, spaced 2 radius apart along their length."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    friction=0.4, **settings)
    spacing = 2 * radius
    rope = dict(radius=radius, density=600.0, mode=mode, fixed=[0])
    # One starts above the sphere and falls across it.
    scene.add_rod(u.straight_rod((-0.55, 1.05, -0.35), (-0.55 + length, 1.05, -0.35),
                                 spacing=spacing), name="draped", color=(0.85, 0.55, 0.2),
                  **rope)
    # Two pinned near each other swing towards each other, cross and wind together.
    scene.add_rod(u.straight_rod((-0.25, 1.4, 0.25), (-0.25 + length, 1.4, 0.3),
                                 spacing=spacing), name="left", color=(0.25, 0.5, 0.85),
                  **rope)
    scene.add_rod(u.straight_rod((0.45, 1.4, 0.3), (0.45 - length, 1.4, 0.25),
                                 spacing=spacing), name="right", color=(0.85, 0.3, 0.35),
                  **rope)
    scene.add_sphere_collider((0.05, 0.55, -0.35), 0.22, friction=0.4)
    scene.add_plane(friction=0.6)
    return scene


def check(world):
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN in the ropes"
    assert x[:, 1].min() > -1e-3, "a rope went through the floor"
    center = np.array([0.05, 0.55, -0.35])
    inside = np.linalg.norm(world.positions("draped") - center, axis=1).min()
    assert inside > 0.22 - 1e-3, "the rope went into the sphere"
    stretch = max(v["max_stretch"] for k, v in world.stats()["residuals"].items()
                  if k.endswith(".stretch"))
    assert stretch < 0.1, f"a rope stretched {stretch:.1%}"

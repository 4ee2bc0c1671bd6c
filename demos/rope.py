"""Ropes: one falls across a sphere and drapes over it; two pinned side by side swing down in
crossing planes and wind loosely around each other."""
import numpy as np

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "rope"
description = "ropes swinging, draping over a sphere and winding loosely around each other"
frames = 300
camera = dict(position=(1.08, 1.21, 1.45), lookat=(0.17, 0.76, 0.05))
SPHERE = ((0.0, 0.35, -0.3), 0.2)


def build(radius=0.012, length=1.0, mode="rope", substeps=16, iterations=2, **settings):
    """Ropes of `length` m (mode "rope": distance and bending springs; "cosserat": full
    rods) of `radius` m, their particles 2 radius apart. One falls free across a sphere and
    drapes over it; two pinned 6 cm apart start out level at right angles to each other,
    one just above the other where they cross, swing down in crossing planes, collide and
    wind loosely around each other."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    friction=0.5, **settings)
    spacing = 2 * radius
    rope = dict(radius=radius, density=600.0, mode=mode)
    center, r = SPHERE
    scene.add_rod(u.straight_rod((center[0] - length / 2, center[1] + r + 0.25, center[2]),
                                 (center[0] + length / 2, center[1] + r + 0.25, center[2]),
                                 spacing=spacing), name="draped", color=(0.9, 0.6, 0.2),
                  **rope)
    top = 1.25      # swing_x crosses over swing_z's pin, 2.5 radii above it (touching at
    # the start, the contacts would push the ropes apart in the first frame: 0.57 J)
    over = top + 2.5 * radius
    scene.add_rod(u.straight_rod((-0.03, over, 0.2), (-0.03 + length, over, 0.2),
                                 spacing=spacing), fixed=[0], name="swing_x",
                  color=(0.25, 0.5, 0.85), **rope)
    scene.add_rod(u.straight_rod((0.03, top, 0.2), (0.03, top, 0.2 - length),
                                 spacing=spacing), fixed=[0], name="swing_z",
                  color=(0.85, 0.3, 0.35), **rope)
    scene.add_sphere_collider(center, r, friction=0.5)
    scene.add_plane(friction=0.6)
    watch_energy(scene)      # nothing drives it: its energy may only fall (check)
    return scene


def check(world):
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN in the ropes"
    assert_no_energy_gain(world)
    assert x[:, 1].min() > -1e-3, "a rope went through the floor"
    center, r = SPHERE
    inside = np.linalg.norm(world.positions("draped") - center, axis=1).min()
    assert inside > r - 1e-3, "the rope went into the sphere"
    stretch = max(v["max_stretch"] for k, v in world.stats()["residuals"].items()
                  if k.endswith(".stretch"))
    assert stretch < 0.1, f"a rope stretched {stretch:.1%}"

"""Helix spring: a stiff helical rod with a helical rest shape bounces on the floor and keeps
its shape (Cosserat stretch, shear, bend and twist)."""
import numpy as np

import unified as u

name = "helix_spring"
description = "a helical spring bouncing on the floor, keeping its shape"
frames = 240
camera = dict(position=(0.9, 0.6, 1.2), lookat=(0.0, 0.25, 0.0))


def build(coil=0.1, wire=0.012, turns=4.0, pitch=0.07, young_modulus=1e7, substeps=20,
          iterations=2, **settings):
    """A rubber spring (E in Pa) of `turns` turns of `coil` m radius wound from a rod of
    `wire` m radius, dropped on its side from 0.3 m, a little tilted and spinning. On its
    side its coils carry its weight by bending; standing up, a rubber spring this size would
    squash under its own weight (its axial stiffness comes from the wire's torsion)."""
    scene = u.Scene(name=name, radius=wire, substeps=substeps, iterations=iterations,
                    friction=0.4, **settings)
    pts = u.helix(radius=coil, pitch=pitch, turns=turns, spacing=2 * wire)
    pts -= pts.mean(axis=0)
    tilt = np.pi / 2 - 0.2                      # its axis nearly horizontal
    c, s = np.cos(tilt), np.sin(tilt)
    pts = pts @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T + [0, coil + 0.3, 0]
    scene.add_rod(pts, radius=wire, young_modulus=young_modulus, name="spring",
                  velocity=(0.3, 0, 0), color=(0.85, 0.35, 0.25))
    scene.add_plane(friction=0.4)
    return scene


def check(world):
    x = world.positions("spring")
    assert np.all(np.isfinite(x)), "NaN in the spring"
    assert x[:, 1].min() > -1e-3, "the spring went through the floor"
    res = world.stats()["residuals"]["rods"]
    assert res["max_stretch"] < 0.05, f"the wire stretched {res['max_stretch']:.1%}"

"""Helix spring: a helical rod with a helical rest shape thrown against the floor of a box
under gravity; it squashes, bounces off and lands keeping its shape (Cosserat stretch,
shear, bend and twist, solved directly)."""
import numpy as np

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "helix_spring"
description = "a plastic helical spring thrown at a floor: it squashes, bounces, keeps its shape"
frames = 300
camera = dict(position=(0.74, 0.52, 0.62), lookat=(0.20, 0.27, -0.13))


def build(coil=0.1, wire=0.012, turns=4.0, pitch=0.07, young_modulus=2e9, speed=2.0,
          substeps=8, iterations=2, **settings):
    """A stiff plastic spring (E in Pa; 2 GPa, about nylon) of `turns` turns of `coil` m
    radius wound from a rod of `wire` m radius, thrown at `speed` m/s down at the floor of
    a 0.8 m high box, tumbling. A rubber one (E = 10 MPa) would be an axial spring of about
    4 N/m carrying 1.1 kg: it could not hold its own shape under gravity, and does not."""
    scene = u.Scene(name=name, radius=wire, substeps=substeps, iterations=iterations,
                    damping=1.0, friction=0.3, **settings)
    pts = u.helix(radius=coil, pitch=pitch, turns=turns, spacing=2 * wire)
    pts -= pts.mean(axis=0)
    tilt = 0.6
    c, s = np.cos(tilt), np.sin(tilt)
    pts = pts @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T + [0, 0.45, 0]
    scene.add_rod(pts, radius=wire, young_modulus=young_modulus, name="spring",
                  velocity=(0.4, -speed, 0.2), color=(0.85, 0.35, 0.25))
    scene.add_box_container((-0.6, 0, -0.6), (0.6, 0.8, 0.6), friction=0.3)
    watch_energy(scene)      # nothing drives it: its energy may only fall (check)
    return scene


def shape_error(x, rest):
    """Largest distance of a particle from the rest shape moved rigidly onto x (Kabsch)."""
    a, b = x - x.mean(axis=0), rest - rest.mean(axis=0)
    U, _, Vt = np.linalg.svd(a.T @ b)
    R = U @ np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    return float(np.abs(a - b @ R.T).max())


def check(world):
    x = world.positions("spring")
    assert np.all(np.isfinite(x)), "NaN in the spring"
    assert_no_energy_gain(world)
    assert x[:, 1].min() > -1e-3, "the spring went through the floor"
    res = world.stats()["residuals"]["rods"]
    assert res["max_stretch"] < 0.05, f"the wire stretched {res['max_stretch']:.1%}"
    rest = u.helix(radius=0.1, pitch=0.07, turns=4.0, spacing=0.024)     # build's defaults
    if len(rest) == len(x) and world.time > 3.5:        # bounced and settled
        error = shape_error(x, rest)
        assert error < 0.005, f"the spring is {error * 1e3:.0f} mm off its shape"

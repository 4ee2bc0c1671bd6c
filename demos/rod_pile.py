"""Rod pile: dozens of elastic rods, straight and bent, rain into a box and pile up,
colliding with each other and the floor (in the spirit of Kaufman et al. 2014's rod
assemblies)."""
import numpy as np

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "rod_pile"
description = "dozens of elastic rods dropped into a box, piling up"
frames = 300
camera = dict(position=(0.75, 0.75, 1.05), lookat=(0.0, 0.15, 0.0))
follow = True           # the camera pulls back while the bodies drop from high up


def build(count=40, radius=0.01, young_modulus=5e7, box=0.5, substeps=12, iterations=2,
          seed=3, **settings):
    """`count` rods of 0.25-0.45 m (a third of them bent into arcs), `radius` m thick, at
    random headings, one above another over a `box` m wide box."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    friction=0.4, **settings)
    rng = np.random.default_rng(seed)
    palette = [(0.85, 0.45, 0.2), (0.25, 0.55, 0.85), (0.35, 0.7, 0.4), (0.85, 0.75, 0.3)]
    gap = 0.06                  # one rod per layer, so none overlap at the start
    for k in range(count):
        length = rng.uniform(0.25, 0.45)
        n = max(int(round(length / (2 * radius))), 2)
        s = np.linspace(-0.5, 0.5, n + 1) * length
        bend = rng.uniform(1.5, 4.0) if k % 3 == 0 else 0.0     # curvature [1/m]
        yaw, tilt = rng.uniform(0, np.pi), rng.uniform(-0.05, 0.05)
        d = np.array([np.cos(yaw) * np.cos(tilt), np.sin(tilt), np.sin(yaw) * np.cos(tilt)])
        side = np.array([-np.sin(yaw), 0.0, np.cos(yaw)])      # bent arcs stay level
        center = np.array([rng.uniform(-0.05, 0.05), 0.3 + gap * k, rng.uniform(-0.05, 0.05)])
        pts = center + s[:, None] * d + (bend * s ** 2 / 2)[:, None] * side
        scene.add_rod(pts, radius=radius, young_modulus=young_modulus, name=f"rod{k}",
                      color=palette[k % len(palette)])
    half = box / 2
    scene.add_box_container((-half, 0, -half), (half, 0.6 + gap * count, half),
                            friction=0.4)
    watch_energy(scene)      # nothing drives it: its energy may only fall (check)
    return scene


def check(world):
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN in the pile"
    assert_no_energy_gain(world)
    assert x[:, 1].min() > -1e-3, "a rod went through the floor"
    res = world.stats()["residuals"]["rods"]
    assert res["max_stretch"] < 0.05, f"a rod stretched {res['max_stretch']:.1%}"
    # No two rods inside each other: particles of different rods stay over r apart.
    owner = np.concatenate([np.full(h.count, k) for k, h in enumerate(world.bodies.values())])
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    d[owner[:, None] == owner[None]] = np.inf
    assert d.min() > world.radius, f"two rods {d.min() * 1e3:.1f} mm apart (r = {world.radius})"

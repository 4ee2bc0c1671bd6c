"""Rod pile: dozens of elastic rods, straight and bent, rain into a box and pile up,
colliding with each other and the floor (in the spirit of Kaufman et al. 2014's rod
assemblies)."""
import numpy as np

import unified as u

name = "rod_pile"
description = "dozens of elastic rods dropped into a box, piling up"
frames = 300
camera = dict(position=(0.75, 0.75, 1.05), lookat=(0.0, 0.15, 0.0))


def build(count=40, radius=0.01, young_modulus=5e7, box=0.5, substeps=12, iterations=2,
          seed=3, **settings):
    """`count` rods of 0.25-0.45 m (a third of them bent into arcs), `radius` m thick, at
    random orientations in four columns above a `box` m wide box."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    friction=0.4, **settings)
    rng = np.random.default_rng(seed)
    palette = [(0.85, 0.45, 0.2), (0.25, 0.55, 0.85), (0.35, 0.7, 0.4), (0.85, 0.75, 0.3)]
    for k in range(count):
        length = rng.uniform(0.25, 0.45)
        n = max(int(round(length / (2 * radius))), 2)
        s = np.linspace(-0.5, 0.5, n + 1) * length
        bend = rng.uniform(1.5, 4.0) if k % 3 == 0 else 0.0     # curvature [1/m]
        local = np.stack([s, bend * s ** 2 / 2, np.zeros_like(s)], axis=1)
        R = _random_rotation(rng)
        column = np.array([(-1, -1), (1, -1), (-1, 1), (1, 1)][k % 4]) * 0.08
        center = [column[0] + rng.uniform(-0.03, 0.03), 0.3 + 0.1 * (k // 4),
                  column[1] + rng.uniform(-0.03, 0.03)]
        scene.add_rod(local @ R.T + center, radius=radius, young_modulus=young_modulus,
                      name=f"rod{k}", color=palette[k % len(palette)])
    half = box / 2
    scene.add_box_container((-half, 0, -half), (half, 0.6 + 0.1 * (count // 4), half),
                            friction=0.4)
    return scene


def _random_rotation(rng):
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def check(world):
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN in the pile"
    assert x[:, 1].min() > -1e-3, "a rod went through the floor"
    res = world.stats()["residuals"]["rods"]
    assert res["max_stretch"] < 0.05, f"a rod stretched {res['max_stretch']:.1%}"

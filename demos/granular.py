"""Granular column collapse: a tall block of sand drops into a box and spreads into a pile."""
import numpy as np

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "granular"
description = "about 20k sand particles poured into a box, piling up with friction"
frames = 240
camera = dict(position=(1.82, 1.74, 2.39), lookat=(0.50, 0.70, 0.50))


def build(particles=20000, radius=0.01, substeps=3, iterations=2, friction=0.5, sor=1.5,
          **settings):
    """A column of about `particles` grains [radius m] released above a 1 m box. The grains
    start loosely packed (2.5 r apart, jittered): they settle into a random packing as the
    column falls, as sand does; a lattice of touching grains would stand as a cubic stack."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    friction=friction, sor=sor, **settings)
    spacing = 2.5 * radius
    side = max(2, int(round((particles / 3.0) ** (1 / 3))))   # column 1 x 3 x 1 in shape
    width = side * spacing
    lower = np.array([0.5 - width / 2, 0.02, 0.5 - width / 2])
    upper = lower + np.array([width, 3 * side * spacing, width])
    sand = scene.add_particle_block(lower, upper, spacing=spacing, jitter=0.4, name="sand")
    sand.colors = layers(scene.positions(sand)[:, 1], lower[1], upper[1])
    scene.add_box_container((0, 0, 0), (1, 1.2, 1), friction=friction)
    watch_energy(scene)      # nothing drives it: its energy may only fall (check)
    return scene


def layers(height, bottom, top, count=6):
    """Colours in horizontal bands of the column, light and dark sand, so the frames show
    how the column flows out: the top slides over the bottom (as in coloured-layer
    column-collapse experiments, Lube et al. 2004)."""
    band = np.clip(((height - bottom) / (top - bottom) * count).astype(int), 0, count - 1)
    return np.where((band % 2 == 0)[:, None], (0.92, 0.72, 0.40), (0.62, 0.38, 0.18))


def check(world):
    assert_no_energy_gain(world)
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN in the sand"
    assert x[:, 1].min() > -1e-3, "sand below the floor"
    assert np.all((x[:, [0, 2]] > -1e-3) & (x[:, [0, 2]] < 1 + 1e-3)), "sand left the box"

"""Dam break: a column of water collapses in a tank, surges along the floor and splashes up the
far wall (Martin & Moyce 1952; Ritter's solution bounds the front speed at 2 sqrt(g H))."""
import numpy as np

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "dam_break"
description = "a column of water collapsing in a tank, surging and splashing (PBF)"
frames = 180
camera = dict(position=(0.8, 1.1, 2.5), lookat=(0.8, 0.35, 0.2))   # the run-up on the far wall in view


def build(radius=0.01, width=0.4, height=0.6, depth=0.4, length=1.6, substeps=4,
          iterations=None, **settings):
    """A width x height x depth m column of water (spacing 2r) at the end of a tank `length`
    m long; the defaults give 12k particles."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    **settings)
    scene.add_fluid_block((0, 0, 0), (width, height, depth), name="water", viscosity=0.02,
                          vorticity=0.02)
    scene.add_box_container((0, 0, 0), (length, 1.5 * height, depth), friction=0.0)
    watch_energy(scene)      # nothing drives it: its energy may only fall (check)
    return scene


def check(world):
    assert_no_energy_gain(world)
    x = world.positions("water")
    lo, hi = world.colliders[0]["a"], world.colliders[0]["b"]
    assert np.all(np.isfinite(x)), "NaN in the water"
    assert len(x) == world.bodies["water"].count, "water particles lost"
    assert np.all(x >= lo - 1e-3) and np.all(x[:, [0, 2]] <= hi[[0, 2]] + 1e-3), \
        "water left the tank"

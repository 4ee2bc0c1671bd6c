"""Shaving cream squeezed from a nozzle onto a plate: the foam piles up, folds over itself
and, once the nozzle stops, the pile holds its shape, because its yield stress carries its
weight (a material point phase: Herschel-Bulkley foam, Yue et al. 2015).

A pile of foam of height H stands when its yield stress exceeds about rho g H / sqrt(3)
(mpm_lab.pashias_height: a column of this foam 0.2 m tall would keep 0.85 of its height);
a liquid of the same density and viscosity would spread flat. The check asserts the pile's
height, and that it neither sags nor spreads after the nozzle stops (world.notes,
measured each frame by _watch)."""
import numpy as np

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "shaving_cream"
description = "foam squeezed onto a plate: a pile that holds its shape (yield stress, MPM)"
frames = 210
camera = dict(position=(0.26, 0.2, 0.32), lookat=(0.0, 0.09, 0.0))    # the nozzle in view
UNTIL = 2.0             # [s] when the nozzle stops


def foam(yield_stress=60.0):
    """Shaving foam (Yue et al. 2015 fit foams with yield stresses of tens to hundreds of Pa
    and flow indices about 0.4); the elastic moduli are far below a real foam's, which only
    shortens the explicit step's limit (the stiff ones take 100 substeps a frame)."""
    return u.HerschelBulkley(yield_stress=yield_stress, consistency=4.0, power=0.4,
                             bulk=1e4, shear=1e3)


def build(radius=0.0025, yield_stress=60.0, height=0.16, speed=0.4, substeps=1, **settings):
    """A nozzle of 1.5 cm radius `height` m above the plate extrudes foam (100 kg/m^3) at
    `speed` m/s for UNTIL seconds; substeps are what the foam's elastic waves need."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, **settings)
    scene.add_plane(friction=0.8)
    scene.add_mpm_stream((0.0, height, 0.0), foam(yield_stress), speed=speed, radius=0.015,
                         until=UNTIL, density=100.0, name="cream", color=(0.96, 0.96, 0.93))
    scene.on_frame(_watch)
    watch_energy(scene)      # the nozzle's work counted (check)
    return scene


def _watch(world):
    """The pile's height (its 99th percentile) and radius (the 99th percentile of the
    released foam's distance from the axis) each frame."""
    h = world.bodies["cream"]
    out = h.emitter.emitted
    if out < 20:
        return
    x = world.positions("cream")[:out]
    notes = world.notes
    notes.setdefault("height", []).append(float(np.percentile(x[:, 1], 99) + world.radius))
    notes.setdefault("spread", []).append(float(np.percentile(np.hypot(x[:, 0], x[:, 2]),
                                                              99)))
    notes.setdefault("time", []).append(world.time)


def check(world):
    x = world.positions("cream")
    assert np.all(np.isfinite(x)), "NaN in the foam"
    assert x[:, 1].min() > -1e-3, "foam below the plate"
    assert_no_energy_gain(world)
    notes = world.notes
    if world.time < UNTIL + 0.5 or "time" not in notes:
        return
    t = np.array(notes["time"])
    height, spread = np.array(notes["height"]), np.array(notes["spread"])
    stop = np.searchsorted(t, UNTIL + 0.25)
    assert height[-1] > 0.04, f"the pile is {height[-1] * 100:.1f} cm tall: it flowed out"
    assert height[-1] > 0.9 * height[stop], \
        f"the pile sagged from {height[stop] * 100:.1f} to {height[-1] * 100:.1f} cm"
    assert spread[-1] < 1.1 * spread[stop], \
        f"the pile spread from {spread[stop] * 100:.1f} to {spread[-1] * 100:.1f} cm"

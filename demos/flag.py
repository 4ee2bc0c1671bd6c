"""A flag on a pole flapping in gusty wind (drag and lift on every triangle). The check
asserts that it stays whole, is held out and flaps, and that it gains no energy beyond the
wind's work (stats "driver_work")."""
import math

import numpy as np

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "flag"
description = "a flag pinned to a pole, flapping in gusty wind (aerodynamic drag and lift)"
frames = 300
camera = dict(position=(0.7, 1.5, 2.6), lookat=(0.6, 1.4, 0.0))


def gusts(speed):
    """Wind along +x [m/s] that rises over the first second, then swells and veers a little:
    a smooth function of time."""
    def wind(t):
        rise = min(t, 1.0)
        s = rise * speed * (1.0 + 0.35 * math.sin(1.3 * t) + 0.15 * math.sin(3.7 * t + 1.0))
        return (s, 0.0, 0.12 * s * math.sin(0.9 * t))
    return wind


def build(width=1.0, height=0.6, radius=0.01, wind_speed=5.0, substeps=18, iterations=3,
          **settings):
    """A width x height m flag (vertices 2r apart) hanging from its pole at x = 0."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    particle_collisions=False, **settings)
    flag = scene.add_cloth((width, height), origin=(0.0, 1.8 - height, 0.0), plane="xy",
                           density=0.15, bending="isometric", bend_compliance=50.0,
                           self_collide=False,
                           pinned=lambda p: p[:, 0] < 1e-6, name="flag",
                           color=(0.20, 0.40, 0.80))
    scene.add_aerodynamics(flag, wind=gusts(wind_speed), drag=1.2, lift=0.4)
    watch_energy(scene)     # only the wind brings energy in (check)
    scene.add_plane((0, 0, 0), (0, 1, 0))
    scene.on_frame(_watch)
    return scene


def _watch(world):
    """The free bottom corner (picked at the first frame, still near the rest shape) and
    its height over the run after the first second, for the check: a flapping flag moves
    it."""
    x = world.positions("flag")
    k = world.notes.setdefault("corner", int(np.argmax(x[:, 0] - x[:, 1])))
    if world.time > 1.0:
        world.notes.setdefault("corner_heights", []).append(float(x[k, 1]))


def check(world):
    x = world.positions("flag")
    assert np.all(np.isfinite(x)), "NaN in the flag"
    assert_no_energy_gain(world)
    if world.time > 1.0:        # after the first swing from rest and the wind's rise
        strain = world.stats()["residuals"]["flag.stretch"]["max_strain"]
        assert strain < 0.05, f"flag stretched by {strain:.1%} (more than 5%)"
        assert x[:, 0].mean() > 0.3, "the wind does not hold the flag out"
        heights = world.notes.get("corner_heights", [])
        if world.time > 3.0 and heights:
            swing = max(heights) - min(heights)
            assert swing > 0.05, f"the flag's free corner moved only {swing * 100:.1f} cm"
    else:
        assert world.stats()["residuals"]["flag.stretch"]["max_strain"] < 0.15

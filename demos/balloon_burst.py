"""A balloon full of confetti inflates until its membrane tears; it bursts, its skin
collapses and the confetti spills out."""
import numpy as np

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "balloon_burst"
description = "a balloon full of confetti inflating until the membrane tears and it bursts"
frames = 240
camera = dict(position=(0.58, 0.55, 0.97), lookat=(0.0, 0.25, 0.0))


def build(radius=0.015, balloon_radius=0.25, subdivisions=3, tear_strain=0.22,
          substeps=10, iterations=2, **settings):
    """A balloon full of confetti, inflating until an edge stretches by `tear_strain` (at
    about 1.6 s); then it bursts: the gas is out, the torn skin goes limp and folds down
    onto the confetti, which spills out over the floor."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    friction=0.3, **settings)
    center = np.array([0.0, balloon_radius + 0.02, 0.0])
    scene.add_balloon(center=center, radius=balloon_radius, subdivisions=subdivisions,
                      pressure=u.ramp(1.0, 1.6, 3.0), stretch_compliance=2e-4, density=0.1,
                      tear_strain=tear_strain, name="balloon",
                      color=(0.95, 0.55, 0.15))
    half = 0.4 * balloon_radius
    # Paper-light confetti: heavy grains (300 kg/m^3) dropped onto the thin skin tore it
    # from inside long before the pressure did.
    scene.add_particle_block(center - half, center + half, jitter=0.1, density=30.0,
                             name="confetti", color=(0.25, 0.65, 0.85))
    scene.add_plane((0, 0, 0), (0, 1, 0), friction=0.5)
    scene.on_frame(_watch)
    watch_energy(scene)      # the gas's work counted (check)
    return scene


def enclosed_volume(world):
    """The volume [m^3] the skin's triangles enclose (divergence theorem), torn or not."""
    x = world.positions("balloon")
    t = world.bodies["balloon"].triangles - world.bodies["balloon"].start
    a, b, c = x[t[:, 0]], x[t[:, 1]], x[t[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6)


def _watch(world):
    """The largest volume the skin reached, and its mean height when it burst, for the
    check."""
    n = world.notes
    n["peak_volume"] = max(n.get("peak_volume", 0.0), enclosed_volume(world))
    if world.group("balloon.volume").burst_time is not None and "burst_height" not in n:
        n["burst_height"] = float(world.positions("balloon")[:, 1].mean())


def check(world):
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN in the scene"
    assert x[:, 1].min() > -1e-3, "something fell through the floor"
    assert_no_energy_gain(world)
    volume = world.group("balloon.volume")
    if volume.enabled:
        res = world.stats()["residuals"]["balloon.volume"]
        assert abs(res["volume_ratio"] / res["target_ratio"] - 1) < 0.05, "balloon lost volume"
    elif world.time > volume.burst_time + 1.0:      # burst a second ago: it has collapsed
        left = enclosed_volume(world) / world.notes["peak_volume"]
        assert left < 0.3, f"the burst skin still holds {left:.0%} of its peak volume"
        height = float(np.median(world.positions("balloon")[:, 1]))
        assert height < 0.6 * world.notes["burst_height"], \
            f"the skin is still {height:.2f} m up (at {world.notes['burst_height']:.2f} when " \
            f"it burst)"
        inside = np.abs(world.positions("confetti")[:, [0, 2]]).max(axis=1) < 0.1
        assert inside.mean() < 0.9, "the confetti did not spill out"

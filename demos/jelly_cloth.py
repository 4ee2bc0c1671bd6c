"""Three jelly cubes drop one after another into a cloth hammock: the cloth gives under
them, they wobble, tumble into its trough and come to rest on it and on each other,
keeping their volume; a material point phase (Neo-Hookean jelly) coupled two ways with
position-based cloth through the particle contacts.

The jellies differ in stiffness (Young's modulus 1.5e4, 3e4 and 6e4 Pa) and start at
different heights, so they land in turn. The check asserts that the cloth gives under the
jellies' weight, that they rest on it (not through it), that each keeps its volume
within 3%, and that no energy is gained (the jellies' strain energy counted)."""
import numpy as np

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "jelly_cloth"
description = "jelly cubes dropped into a cloth hammock, resting on it (MPM coupled with cloth)"
frames = 180
camera = dict(position=(0.54, 0.64, 0.67), lookat=(0.00, 0.37, 0.00))
RIM = 0.3
JELLIES = [(1.5e4, (0.90, 0.30, 0.35), (-0.12, 0.40, 0.02)),     # Young's modulus, colour,
           (3e4, (0.35, 0.75, 0.40), (0.10, 0.62, -0.08)),       # where it starts
           (6e4, (0.95, 0.70, 0.25), (0.0, 0.85, 0.12))]


def build(radius=0.006, slack=0.08, substeps=1, iterations=4, stretch_compliance=3e-4,
          cloth_density=2.0, lift=0.3, **settings):
    """A 0.6 m cloth (`cloth_density` kg/m^2, vertices 2r apart) held along two opposite
    edges RIM m up, cut to hang `slack` m deep empty; 10 cm jellies (300 kg/m^3) start at
    rest above it at different heights (JELLIES' heights above the cloth times `lift`), so
    they land in turn. Gentle drops: struck harder (lift 0.5 and more) a light cloth lets
    a jelly through (docs/MPM.md, coupling)."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    **settings)
    n = int(round(0.6 / (2 * radius))) + 1
    sheet = u.geometry.grid((0.6, 0.6), (n, n), origin=(-0.3, RIM, -0.3), plane="xz")
    sheet.vertices[:, 1] -= slack * (1 - (sheet.vertices[:, 0] / 0.3) ** 2)   # the slack
    scene.add_cloth_mesh(sheet, shear="diagonal", density=cloth_density,
                         stretch_compliance=stretch_compliance,
                         pinned=lambda p: np.abs(p[:, 0]) > 0.3 - 1e-6, name="hammock",
                         color=(0.30, 0.45, 0.75), self_collide=False)
    for k, (E, color, centre) in enumerate(JELLIES):
        c = np.array(centre)
        c[1] = RIM + 0.06 + lift * (c[1] - RIM - 0.06)
        scene.add_mpm_block(c - 0.05, c + 0.05, u.NeoHookean(E, 0.4), density=300.0,
                            name=f"jelly{k}", color=color)
    scene.add_plane(friction=0.5)
    scene.on_frame(_watch)
    watch_energy(scene)      # the jellies' strain energy counted (check)
    return scene


def _watch(world):
    """How far the cloth has moved down from where it started (its deepest point)."""
    cloth = world.positions("hammock")
    start = world.notes.setdefault("start", cloth[:, 1].copy())
    world.notes["sag"] = max(world.notes.get("sag", 0.0), float((start - cloth[:, 1]).max()))


def check(world):
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN in the scene"
    assert_no_energy_gain(world)
    cloth = x[world.bodies["hammock"].slice]
    mpm = world.group("mpm")
    volumes = mpm.volumes()
    k = 0
    for j in range(len(JELLIES)):
        h = world.bodies[f"jelly{j}"]
        v = volumes[k:k + h.count]
        k += h.count
        assert abs(v.sum() / (h.count * (2 * world.radius) ** 3) - 1) < 0.03, \
            f"jelly{j} changed its volume by more than 3%"
        jelly = x[h.slice]
        assert jelly[:, 1].min() > cloth[:, 1].min() - 0.01, f"jelly{j} fell through the cloth"
    if world.time > 1.5:
        assert world.notes["sag"] > 0.01, \
            f"the cloth gave only {world.notes['sag'] * 100:.1f} cm under the jellies"

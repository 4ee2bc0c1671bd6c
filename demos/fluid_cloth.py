"""Water poured into a cloth hammock: a slack sheet held by its four edges hangs as a bowl
and holds the water as one pool, whose surface comes to rest level. Fluid and cloth meet
through the shared contacts, and the cloth counts in the water's density.

The sheet is cut with slack: it hangs 12 cm deep (a sixth of its span) before the water
comes. It is nearly inextensible (stretch compliance 3e-4 m/N), so the 4.5 kg of water deepen
it by only a few millimetres; a stretchier sheet would sag more, but its stretched quads let
the heavy water particles through (particle contacts, not triangles, hold the water). The
nozzle sits at the rim: water falling 20 cm (2 m/s) tunnels through too. At 4 iterations
the first drops, landing alone in the empty bowl (a water particle weighs nine of the
sheet's), were squeezed through by the water behind them: 7 of the first 500 on one
machine, 6 on another; at 5 iterations (15% dearer) or 12 substeps none.
The check asserts the sag, that the water stays in the hammock, that none leaks through,
that once the pour has settled the pool's surface is level (hydrostatics), and that the
scene gains no energy beyond what the emitter brings in (its work, stats "driver_work")."""
import numpy as np

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "fluid_cloth"
description = "water poured into a slack cloth hammock that holds it as a level pool"
frames = 240
camera = dict(position=(0.72, 0.82, 0.80), lookat=(0.0, 0.5, 0.0))

RIM = 0.6           # height of the frame holding the hammock's edges [m]
NOZZLE = 0.0        # nozzle height above the rim [m]


def build(radius=0.007, size=0.6, slack=0.12, pour_time=2.5, substeps=10, iterations=5,
          stretch_compliance=3e-4, **settings):
    """A size x size m hammock (1.5 kg/m^2, vertices 2r apart) held by its four edges RIM m
    up, cut so that it hangs `slack` m deep empty; a nozzle at the rim's height pours water
    at 0.7 m/s for `pour_time` s."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    friction=0.1, **settings)
    h = size / 2
    n = int(round(size / (2 * radius))) + 1
    sheet = u.geometry.grid((size, size), (n, n), origin=(-h, RIM, -h), plane="xz")
    x, z = sheet.vertices[:, 0] / h, sheet.vertices[:, 2] / h
    sheet.vertices[:, 1] -= slack * (1 - x * x) * (1 - z * z)     # the slack: a bowl
    scene.add_cloth_mesh(sheet, shear="diagonal", density=1.5,
                         stretch_compliance=stretch_compliance,
                         pinned=lambda p: np.max(np.abs(p[:, [0, 2]]), axis=1) > h - 1e-6,
                         name="hammock", color=(0.80, 0.45, 0.30), self_collide=False)
    scene.add_fluid_emitter((0.0, RIM + NOZZLE, 0.0), direction=(0, -1, 0), speed=0.7,
                            radius=4 * radius, until=pour_time, name="water", draw_scale=1.4)
    scene.add_plane((0, 0, 0), (0, 1, 0), friction=0.3)
    scene.on_frame(_watch)
    watch_energy(scene)     # only the emitter brings energy in (check)
    return scene


def _watch(world):
    """The hammock's sag (its lowest point below the rim) until the water comes down past
    the rim, for the check to compare the full hammock with; and when the pour ended."""
    emitter = world.bodies["water"].emitter
    water = world.positions("water")[:emitter.emitted]
    if "empty_sag" not in world.notes or len(water) == 0 or water[:, 1].min() > RIM:
        world.notes["empty_sag"] = RIM - world.positions("hammock")[:, 1].min()
    if emitter.emitted < emitter.count:
        world.notes["poured"] = world.time      # when the last water left the nozzle


def check(world):
    water = world.bodies["water"]
    x = world.positions("water")[:water.emitter.emitted]
    cloth = world.positions("hammock")
    assert np.all(np.isfinite(x)) and np.all(np.isfinite(cloth)), "NaN in the scene"
    assert_no_energy_gain(world)
    if not len(x):
        return
    # Nothing leaks through: water under the hammock's footprint stays above its lowest
    # point (drops that splash over the edges may fall to the floor).
    h = np.abs(cloth[:, [0, 2]]).max()
    under = np.all(np.abs(x[:, [0, 2]]) < h - 2 * world.radius, axis=1)
    leaked = int(np.sum(under & (x[:, 1] < cloth[:, 1].min() - 2 * world.radius)))
    assert leaked <= 0.01 * len(x), f"{leaked} water particles leaked through the hammock"
    if world.time > 1.0:        # a kilogram and more of water in it
        held = np.mean(under & (x[:, 1] > cloth[:, 1].min() - 2 * world.radius))
        assert held > 0.95, f"only {held:.0%} of the water is in the hammock"
        sag, empty = RIM - cloth[:, 1].min(), world.notes["empty_sag"]
        assert sag > 0.1 and sag > empty + 1e-3, \
            f"the hammock sags {sag * 100:.1f} cm full, {empty * 100:.1f} cm empty"
    if world.time > world.notes["poured"] + 0.7:     # settled: a still pool's surface is level
        spacing = 2 * world.radius
        pool = x[under & (x[:, 1] > cloth[:, 1].min() - 2 * world.radius)]
        cells, where = np.unique(np.floor(pool[:, [0, 2]] / (2 * spacing)).astype(int),
                                 axis=0, return_inverse=True)
        tops = np.full(len(cells), -np.inf)
        np.maximum.at(tops, where.ravel(), pool[:, 1])
        tops = tops[np.bincount(where.ravel()) >= 3]
        assert np.std(tops) < 0.5 * spacing, \
            f"the pool's surface is not level: its height varies by {np.std(tops) * 100:.1f} cm"

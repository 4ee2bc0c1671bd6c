"""Wind chime: five aluminium tubes of different lengths hang in a ring from strings, and a
clapper in their middle, pushed by gusts of wind, strikes them. The tubes are rods with
sound (unified/sound.py): each strike rings at the struck tube's own free-free bending
modes, and a captured MP4 carries the sound track (`--audio FILE.wav` writes it alone).

Each tube hangs from a string tied at 22.4% of its length, a node of its first mode, as
real chimes are hung so they ring freely."""
import numpy as np
import taichi as ti

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "chimes"
description = "a wind chime: tubes struck by a clapper in gusts ring at their own pitches"
frames = 360
camera = dict(position=(0.42, 1.42, 0.92), lookat=(0.0, 1.08, 0.0))
LENGTHS = (0.56, 0.50, 0.45, 0.41, 0.37)       # [m] about a pentatonic set of pitches
RING = 0.09                                  # [m] radius of the ring the tubes hang on
TOP = 1.40                                    # [m] height of the ring
TUBE = dict(radius=0.0127, wall=0.0015)       # 1 inch aluminium tubes, 1.5 mm wall
SWING = 0.7                                   # [s] the wind turns back this often


@ti.kernel
def _blow(v: ti.types.ndarray(), inv_mass: ti.types.ndarray(), start: int, count: int,
          wx: float, wz: float, rate: float, h: float) -> float:
    """Drag toward the wind (wx, 0, wz) [m/s] at `rate` [1/s] on particles start..; returns
    its work, the kinetic energy it added, m dv . (v + dv / 2) [J]."""
    work = 0.0
    ti.loop_config(serialize=True)
    for i in range(start, start + count):
        if inv_mass[i] > 0:
            dv = rate * h * (ti.Vector([wx, 0.0, wz]) - ti.Vector([v[i][0], 0.0, v[i][2]]))
            work += dv.dot(v[i] + 0.5 * dv) / inv_mass[i]
            v[i] += dv
    return work


class Gusts(u.Constraint):
    """The wind on the clapper: a drag toward a gusty wind (a breeze that swings round, and
    gusts that come and go): dv/dt = rate (wind - v) in the horizontal, on each particle.
    Its wind changes every substep, so it runs from Python (captured = False)."""

    name = "gusts"

    def __init__(self, handle, breeze=0.5, gust=2.0, rate=3.0, seed=0):
        self.handle, self.breeze, self.gust, self.rate = handle, breeze, gust, rate
        self.phases = np.random.default_rng(seed).uniform(0, 2 * np.pi, 4)
        self.time, self.done = 0.0, 0.0

    def work(self, world):
        return self.done    # the wind's work on the clapper [J]

    def reset(self, world):
        self.time, self.done = 0.0, 0.0

    def wind(self, t):
        """The wind (x, z) [m/s] at time t: a heading that swings round slowly and turns
        back about every 0.7 s, so the gusts throw the clapper across the ring from tube to
        tube (a steady wind only pressed it against one tube, which hardly rings)."""
        p = self.phases
        heading = 0.4 * t + 0.8 * np.sin(0.23 * t + p[0])
        if np.sin(np.pi * t / SWING + p[1]) < 0:
            heading += np.pi
        strength = self.breeze + self.gust * max(0.0, abs(np.sin(1.7 * t + p[1])) + 0.25 *
                                                 np.sin(4.3 * t + p[3]))
        return strength * np.cos(heading), strength * np.sin(heading)

    def begin_substep(self, world, h):
        self.time += h
        ps = world.particles
        self.done += _blow(ps.v, ps.inv_mass, self.handle.start, self.handle.count,
                           *self.wind(self.time), self.rate, h)


def build(substeps=20, iterations=2, gust=2.0, seed=0, **settings):
    """Five tubes (LENGTHS) round a clapper; `gust` [m/s] the gusts' strength."""
    scene = u.Scene(name=name, radius=0.0127, substeps=substeps, iterations=iterations,
                    damping=0.2, friction=0.3, **settings)
    sound = u.RodSound(young_modulus=69e9, density=2700.0, damping=(1.2, 2e-8),
                       contact_time=6e-4, **TUBE)                # a wooden clapper
    # the simulated tube: its real mass on a solid rod of its radius, a stiff rod
    ro, ri = TUBE["radius"], TUBE["radius"] - TUBE["wall"]
    density = 2700.0 * (1 - (ri / ro) ** 2)
    palette = [(0.78, 0.80, 0.84), (0.72, 0.76, 0.82), (0.80, 0.78, 0.74),
               (0.74, 0.80, 0.78), (0.82, 0.76, 0.80)]
    for k, length in enumerate(LENGTHS):
        a = 2 * np.pi * k / len(LENGTHS)
        x, z = RING * np.cos(a), RING * np.sin(a)
        top = TOP - 0.05                  # 5 cm of string above the tube, tied inside it
        tie = top - 0.224 * length
        pts = u.straight_rod((x, top, z), (x, top - length, z), spacing=2 * ro)
        tube = scene.add_rod(pts, radius=ro, density=density, young_modulus=5e8,
                             name=f"tube{k}", color=palette[k], sound=sound)
        node = tube.start + int(np.argmin(np.abs(pts[:, 1] - tie)))
        anchor = scene.add_particles([[x, TOP, z]], fixed=[0], name=f"tie{k}",
                                     color=(0.35, 0.25, 0.18))
        scene.add_distance_constraints([[anchor.start, node]], name=f"string{k}", drawn=True)
    # the clapper: a wooden ball on a string from the middle of the ring, at the tubes'
    # lower thirds: a cluster of seven particles (a centre and six round it) held by
    # distance constraints, so the gusts can push it as particles
    anchor = scene.add_particles([[0.0, TOP, 0.0]], fixed=[0], name="hook",
                                 color=(0.35, 0.25, 0.18))
    c = np.array([0.0, TOP - 0.40, 0.0])
    d = 3 * ro
    offsets = np.array([[0, 0, 0], [d, 0, 0], [-d, 0, 0], [0, d, 0], [0, -d, 0], [0, 0, d],
                        [0, 0, -d]], float)
    clapper = scene.add_particles(c + offsets, mass=[0.02] * 7, name="clapper",
                                  color=(0.62, 0.42, 0.25))
    ids = clapper.indices
    pairs = [[ids[i], ids[j]] for i in range(7) for j in range(i + 1, 7)]
    scene.add_distance_constraints(np.array(pairs), name="clapper.shape")
    scene.add_distance_constraints([[anchor.start, ids[3]]], name="clapper_string",
                                   drawn=True)
    scene.add_constraint(Gusts(clapper, gust=gust, seed=seed))
    scene.add_plane()
    scene.set_listener(camera["position"])
    watch_energy(scene)      # only the gusts bring energy in (check)
    return scene


def check(world):
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN in the chime"
    assert_no_energy_gain(world)
    for k, length in enumerate(LENGTHS):        # strings hold: every tube still hangs
        tube = world.positions(f"tube{k}")
        assert tube[:, 1].min() > TOP - 0.05 - length - 0.05, f"tube{k} fell"
    if world.time > 3.0:                        # the clapper has struck: the chime rings
        p = world.audio.pressure()
        loud = np.abs(p).max()
        assert loud > 1e-3, f"no strike heard (peak pressure {loud:.2e} Pa)"

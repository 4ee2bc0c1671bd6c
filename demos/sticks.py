"""Sticks: eight metal rods and tubes of different lengths let go one after another above a
hard floor, each landing with its own clatter. The rods are rods with sound
(unified/sound.py): every bounce rings the rod at its free-free bending modes, so the long
tubes sound low and the short rods high, and each clatter is as loud as its landing."""
import numpy as np
import taichi as ti

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "sticks"
description = "metal rods and tubes dropped on a floor, each clattering at its own pitch"
frames = 330
camera = dict(position=(0.15, 0.75, 1.35), lookat=(0.0, 0.2, 0.0))
# (length [m], outer radius [m], wall [m] or None for a solid rod, drop height [m])
STICKS = [(0.60, 0.0127, 0.0015, 0.30), (0.45, 0.010, None, 0.35),
          (0.52, 0.0127, 0.0015, 0.30), (0.30, 0.008, None, 0.40),
          (0.40, 0.010, 0.0012, 0.35), (0.35, 0.008, None, 0.30),
          (0.55, 0.0127, 0.0015, 0.40), (0.25, 0.008, None, 0.35)]
EVERY = 0.45                    # [s] between one stick's release and the next's


@ti.kernel
def _copy_range(src: ti.types.ndarray(), dst: ti.types.ndarray(), start: int, count: int,
                scale: float):
    for i in range(start, start + count):
        dst[i] = scale * src[i]


class LetGo(u.Constraint):
    """Holds each stick still (its particles pinned) until its release time [s], then lets
    it fall. Its releases happen between substeps, so it runs from Python."""

    name = "let_go"

    def __init__(self, handles, times):
        self.handles, self.times = list(handles), list(times)
        self.time, self.done = 0.0, 0.0

    def attach(self, world):
        from unified import runtime
        self.masses = ti.ndarray(runtime.real(), world.particles.count)   # as built
        self.masses.from_numpy(world.particles.inv_mass.to_numpy())
        self.reset(world)

    def work(self, world):
        return self.done    # what the sticks let go brought in: their potential energy

    def reset(self, world):
        self.time, self.released, self.done = 0.0, 0, 0.0
        for h in self.handles:
            _copy_range(self.masses, world.particles.inv_mass, h.start, h.count, 0.0)

    def begin_substep(self, world, h):
        self.time += h
        while self.released < len(self.handles) and self.time >= self.times[self.released]:
            handle = self.handles[self.released]
            _copy_range(self.masses, world.particles.inv_mass, handle.start, handle.count, 1.0)
            # held, with inv_mass 0, it counted for nothing; free, it counts m (v^2 / 2 - g . x)
            w = self.masses.to_numpy()[handle.slice]
            x, v = world.positions(handle.name), world.velocities(handle.name)
            self.done += float(((0.5 * (v * v).sum(1) - x @ world.gravity) / w).sum())
            self.released += 1


def build(substeps=20, iterations=2, seed=0, **settings):
    """The sticks of STICKS, held at their drop heights, a little tilted, over a spread of
    0.5 m, and let go EVERY s one after another; aluminium (tubes) and steel (rods)."""
    scene = u.Scene(name=name, radius=0.008, substeps=substeps, iterations=iterations,
                    friction=0.35, damping=0.1, **settings)
    rng = np.random.default_rng(seed)
    sticks, placed = [], np.zeros((0, 3))
    for k, (length, radius, wall, height) in enumerate(STICKS):
        tube = wall is not None
        E, rho = (69e9, 2700.0) if tube else (200e9, 7850.0)
        fill = 1 - ((radius - wall) / radius) ** 2 if tube else 1.0     # a tube's mass
        sound = u.RodSound(young_modulus=E, density=rho, radius=radius, wall=wall,
                           damping=(3.0, 3e-8), modes=16)
        pts = _held_apart(rng, length, height, placed, apart=2.5 * scene.radius)
        placed = np.concatenate([placed, pts])
        colour = (0.78, 0.80, 0.84) if tube else (0.55, 0.57, 0.62)
        sticks.append(scene.add_rod(pts, radius=radius, density=rho * fill,
                                    young_modulus=2e8, name=f"stick{k}", color=colour,
                                    sound=sound))
    scene.add_constraint(LetGo(sticks, [0.1 + EVERY * k for k in range(len(sticks))]))
    scene.add_plane(friction=0.35)
    scene.set_listener(camera["position"])
    watch_energy(scene)      # only the sticks let go bring energy in (check)
    return scene


def _held_apart(rng, length, height, placed, apart, tries=200):
    """The points of a stick of `length` held at `height`, a little tilted, at a random
    yaw and place, drawn again until none is within `apart` of the `placed` points: sticks
    held overlapping were pushed apart as they fell, energy from nowhere (seeds 1 to 4
    started pairs 0.3-0.7 x 2r apart and gained up to 27% of what they released)."""
    for _ in range(tries):
        yaw, tilt = rng.uniform(0, np.pi), rng.uniform(0.08, 0.25)
        axis = np.array([np.cos(yaw) * np.cos(tilt), np.sin(tilt), np.sin(yaw) * np.cos(tilt)])
        centre = np.array([rng.uniform(-0.25, 0.25), height, rng.uniform(-0.2, 0.2)])
        pts = u.straight_rod(centre - axis * length / 2, centre + axis * length / 2,
                             spacing=2 * 0.008)
        if len(placed) == 0 or \
                np.linalg.norm(pts[:, None] - placed[None], axis=2).min() >= apart:
            return pts
    raise RuntimeError(f"no room for a {length} m stick at {height} m after {tries} tries")


def check(world):
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN in the sticks"
    assert_no_energy_gain(world)
    assert x[:, 1].min() > -1e-3, "a stick went through the floor"
    if world.time > 0.1 + EVERY * len(STICKS) + 0.6:     # all have landed and were heard
        p = world.audio.pressure()
        assert np.abs(p).max() > 1e-3, "no clatter heard"
        assert x[:, 1].max() < 0.1, "a stick is still in the air"

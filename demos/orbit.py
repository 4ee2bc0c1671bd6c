"""Orbit: the lecture's circle example. Particles on zero-length springs to a fixed centre
(a central force -k x) circle it; at this coarse step (20 per orbit) the integrator shows:
forward Euler spirals out, backward Euler spirals in, symplectic Euler, Verlet, RK4 and
Newmark keep their orbits. Pick one with `unified run orbit --integrator NAME`."""
import numpy as np

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "orbit"
description = "particles circling a centre on springs: each integrator's drift (--integrator)"
frames = 600
camera = dict(position=(0.0, 2.6, 2.2), lookat=(0.0, 0.0, 0.0))
STIFFNESS, MASS = 4.0 * np.pi ** 2, 1.0           # omega = 2 pi: one orbit per second


def build(integrator="symplectic_euler", rings=6, steps_per_orbit=60, **settings):
    """`rings` particles at radii 0.3..0.9 m, each started on its circle; the frame is 1/60 s
    and the substeps make `steps_per_orbit` steps per orbit."""
    omega = np.sqrt(STIFFNESS / MASS)
    period = 2 * np.pi / omega
    substeps = max(1, round(steps_per_orbit * (1 / 60) / period))
    dt = period / steps_per_orbit * substeps
    scene = u.Scene(name=name, dt=dt, substeps=substeps, gravity=(0, 0, 0), radius=0.03,
                    integrator=integrator, particle_collisions=False, **settings)
    radii = np.linspace(0.3, 0.9, rings)
    phase = np.linspace(0, 2 * np.pi, rings, endpoint=False)
    pos = np.stack([radii * np.cos(phase), np.zeros(rings), radii * np.sin(phase)], axis=1)
    vel = omega * np.stack([-pos[:, 2], np.zeros(rings), pos[:, 0]], axis=1)
    scene.add_particles([[0, 0, 0]], mass=[MASS], fixed=[0], name="centre",
                        color=(0.3, 0.3, 0.35))
    planets = scene.add_particles(pos, velocities=vel, mass=[MASS] * rings, name="planets",
                                  color=(0.9, 0.55, 0.2))
    planets.draw_radius = 0.05
    planets.label = f"{integrator}, {steps_per_orbit} steps per orbit (rings: exact orbits)"
    scene.add_springs([[0, i] for i in planets.indices], stiffness=STIFFNESS, rest=0.0)
    # The exact orbits, drawn as rings of small pinned markers to read the drift against.
    a = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    rings_xyz = np.concatenate([np.stack([r * np.cos(a), np.zeros_like(a), r * np.sin(a)], 1)
                                for r in radii])
    scene.add_particles(rings_xyz, mass=[1.0] * len(rings_xyz),
                        fixed=list(range(len(rings_xyz))), name="exact_orbits",
                        color=(0.7, 0.72, 0.78)).draw_radius = 0.006
    watch_energy(scene)      # the springs' energy is the field energy (check)
    return scene


def error(world):
    """The sweep's measure: the largest relative drift of a planet off its orbit's radius."""
    radii = np.linalg.norm(world.positions("planets"), axis=1)
    return float(np.abs(radii / np.linspace(0.3, 0.9, len(radii)) - 1).max())


def check(world):
    x = world.positions("planets")
    assert np.all(np.isfinite(x)), "NaN in the orbit"
    if world.integrator in ("symplectic_euler", "verlet", "rk4", "newmark"):
        drift = error(world)
        assert drift < 0.15, f"{world.integrator} drifted {drift:.0%} off its orbits"
    if world.integrator != "forward_euler" and world.last_h and "energy_first" in world.notes:
        # Symplectic Euler conserves a modified energy exactly, H~ = H - h omega^2 x v / 2
        # (Hairer, Lubich & Wanner, "Geometric Numerical Integration", IX.1), and
        # |x v| <= H / omega, so H swings within H~ / (1 +- omega h / 2) without drifting:
        # a rise of at most E omega h / (1 - omega h / 2). Verlet, Newmark and RK4 stay far
        # inside that, and backward Euler only loses energy; forward Euler gains a factor
        # 1 + (omega h)^2 per step: what it shows.
        wh = np.sqrt(STIFFNESS / MASS) * world.last_h
        assert_no_energy_gain(world, slack=wh / (1 - wh / 2) * world.notes["energy_first"])

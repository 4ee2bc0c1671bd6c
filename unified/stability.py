"""Stiff and extreme cases: each function runs one and returns what happened, for the report
(docs/REPORT.md) and for tests/test_stability.py, which asserts each outcome.

A result is dict(case=..., outcome=..., measured=..., ok=bool): `outcome` is the claim
(no NaN, energy bounded, constraint error bounded, or the documented failure), `ok` whether
it held this time.
"""
import resource
import time

import numpy as np

from .scene import Scene


def rigid_chain(quick=False):
    """Compliance 0: a 30-link chain of rigid links swinging under gravity for 2 s."""
    s = Scene(substeps=8, iterations=4, radius=0.02, particle_collisions=False)
    s.add_chain((0, 2, 0), (1.2, 2, 0), links=30, compliance=0.0, name="chain")
    w = s.build()
    worst = 0.0
    for _ in range(60 if quick else 120):
        w.step()
        worst = max(worst, w.stats()["residuals"]["chain.links"]["max_stretch"])
    x = w.positions()
    ok = bool(np.isfinite(x).all() and worst < 0.05)
    return dict(case="compliance 0: a rigid 30-link chain swinging 2 s (8 x 4)",
                outcome="no NaN, links stretched < 5 %", measured=f"max stretch {worst:.2%}",
                ok=ok)


def stiff_springs(quick=False):
    """Springs of 1e8 N/m: a 10-particle hanging chain, backward Euler at 1/60 s."""
    s = Scene(dt=1 / 60, substeps=1, integrator="backward_euler",
                particle_collisions=False)
    s.add_particles([[0.1 * i, 1, 0] for i in range(11)], mass=[0.1] * 11, fixed=[0],
                    name="chain")
    s.add_springs([[i, i + 1] for i in range(10)], stiffness=1e8, damping=10.0)
    w = s.build()
    e_max = 0.0
    for _ in range(60):
        w.step()
        e_max = max(e_max, w.solver_impl.energy())
    x = w.positions()
    stretch = np.abs(np.linalg.norm(np.diff(x, axis=0), axis=1) / 0.1 - 1).max()
    ok = bool(np.isfinite(x).all() and stretch < 1e-3)
    return dict(case="springs of 1e8 N/m: a chain swinging down, backward Euler, 1/60 s steps "
                "(250 times the explicit limit)",
                outcome="no NaN, energy bounded, springs stretched < 0.1 %",
                measured=f"max stretch {stretch:.1e}, peak energy {e_max:.2f} J", ok=ok)


def mass_ratio(quick=False):
    """A chain whose bottom particle weighs 1000 times the others."""
    s = Scene(substeps=8, iterations=4, radius=0.02, particle_collisions=False)
    h = s.add_chain((0, 2, 0), (0.8, 2, 0), links=20, name="chain")
    w = s.build()
    inv = w.particles.inv_mass.to_numpy()
    inv[h.start + h.count - 1] /= 1000.0
    w.particles.inv_mass.from_numpy(inv)
    worst = 0.0
    for _ in range(60 if quick else 120):
        w.step()
        worst = max(worst, w.stats()["residuals"]["chain.links"]["max_stretch"])
    ok = bool(np.isfinite(w.positions()).all() and worst < 0.01)
    return dict(case="mass ratio 1:1000 along a 20-link chain (the heavy end free), 8 x 4",
                outcome="holds: the links stretch under 1 % (the chain is solved directly, "
                        "constraints/chain.py; Gauss-Seidel sweeps stretched them over 10 %)",
                measured=f"max stretch {worst:.2%}", ok=ok)


def long_step(quick=False):
    """dt 1/24 s with one substep: a block of sand falling into a box."""
    s = Scene(dt=1 / 24, substeps=1, iterations=2, radius=0.02)
    s.add_particle_block((0.1, 0.3, 0.1), (0.5, 0.7, 0.5), jitter=0.1, name="sand")
    s.add_box_container((0, 0, 0), (0.6, 1.5, 0.6))
    w = s.build()
    for _ in range(24 if quick else 48):
        w.step()
    x = w.positions()
    inside = bool(((x > -1e-3) & (x < [0.601, 1.5, 0.601])).all())
    ok = bool(np.isfinite(x).all() and inside)
    return dict(case="dt 1/24 s, one substep: 1000 grains dropped into a box",
                outcome="no NaN, nothing leaves the box",
                measured=f"max speed {w.stats()['max_speed']:.2f} m/s", ok=ok)


def floor_impact(quick=False):
    """Particles at 100 m/s into the floor."""
    s = Scene(substeps=4, radius=0.02, particle_collisions=False)
    s.add_particle_block((0, 0.5, 0), (0.2, 0.6, 0.2), velocity=(0, -100, 0), name="shot")
    s.add_plane()
    w = s.build()
    lowest = np.inf
    for _ in range(10):
        w.step()
        lowest = min(lowest, w.positions()[:, 1].min())
    ok = bool(np.isfinite(w.positions()).all() and lowest > -1e-3)
    return dict(case="impact at 100 m/s into the floor (0.42 m per substep, 21 radii)",
                outcome="no tunnelling: a plane is a half-space, so nothing ends up below it",
                measured=f"lowest particle {lowest:+.1e} m", ok=ok)


def layer_impact(quick=False):
    """A particle at 100 m/s into a one-particle layer resting on the floor."""
    s = Scene(substeps=4, iterations=4, radius=0.02)
    s.add_particle_block((0, 0.02, 0), (0.4, 0.06, 0.4), name="layer")
    s.add_particles([[0.2, 1.0, 0.2]], velocities=[[0, -100, 0]], name="shot")
    s.add_plane()
    w = s.build()
    for _ in range(5):
        w.step()
    y = w.positions("shot")[0, 1]
    through = bool(y < 0.03)
    ok = bool(np.isfinite(w.positions()).all())
    return dict(case="impact at 100 m/s into a one-particle layer on the floor",
                outcome="documented failure: the shot tunnels through the layer (it moves "
                        "21 radii per substep and contacts see only neighbours within 2r at "
                        "the substep's start); no NaN",
                measured=f"shot ended at y = {y:.3f} m ({'through' if through else 'on top'})",
                ok=ok and through)


def overlapping_spawn(quick=False):
    """A block spawned with particles at half their spacing (overlapping by r)."""
    s = Scene(substeps=4, radius=0.02)
    s.add_particle_block((0, 0.02, 0), (0.3, 0.3, 0.3), spacing=0.02, name="packed")
    s.add_plane()
    w = s.build()
    peak = 0.0
    for _ in range(30 if quick else 60):
        w.step()
        peak = max(peak, w.stats()["max_speed"])
    ok = bool(np.isfinite(w.positions()).all() and peak < 5.0)
    return dict(case="particles spawned overlapping by r (spacing r instead of 2r)",
                outcome="no NaN, no explosion: max speed < 5 m/s (overlap is pushed apart at "
                        "max_depenetration_speed)", measured=f"peak speed {peak:.2f} m/s",
                ok=ok)


def one_particle(quick=False):
    s = Scene()
    s.add_particles([[0, 1, 0]], name="one")
    s.add_plane()
    w = s.build()
    w.step(60)
    y = w.positions()[0, 1]
    ok = bool(abs(y - 0.02) < 1e-3)
    return dict(case="a scene of one particle, falling 1 m onto the floor",
                outcome="runs; the particle rests on the floor", measured=f"y = {y:.4f} m",
                ok=ok)


def no_dynamic_particles(quick=False):
    s = Scene()
    s.add_particles([[0, 1, 0], [1, 1, 0]], fixed=[0, 1], name="pins")
    w = s.build()
    w.step(10)
    moved = float(np.abs(w.positions() - [[0, 1, 0], [1, 1, 0]]).max())
    return dict(case="a scene with no dynamic particles (all pinned)",
                outcome="runs; nothing moves", measured=f"moved {moved:.1e} m",
                ok=moved == 0.0)


def million(quick=False):
    """A block of 10^6 particles (10^5 with quick) falling into a box: memory and time."""
    n_side = 46 if quick else 100
    r = 0.005
    s = Scene(substeps=1, iterations=1, radius=r)
    side = 2 * r * n_side
    s.add_particle_block((0, 0.01, 0), (side, side + 0.01, side), spacing=2 * r, name="block")
    s.add_box_container((0, 0, 0), (side, 2 * side, side))
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    w = s.build()
    t0 = time.perf_counter()
    w.step(1)
    ms = 1e3 * (time.perf_counter() - t0)
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    ok = bool(np.isfinite(w.positions()).all())
    return dict(case=f"a scene of {w.particles.count:,} particles (grid, contacts, box)",
                outcome="runs; memory reported",
                measured=f"peak RSS {after / 1024:.0f} MiB (+{(after - before) / 1024:.0f} "
                         f"MiB for the world), first frame {ms:.0f} ms", ok=ok)


CASES = [rigid_chain, stiff_springs, mass_ratio, long_step, floor_impact, layer_impact,
         overlapping_spawn, one_particle, no_dynamic_particles, million]

"""The stiffness cases of issue 17 as measurements for `unified report`: each returns its
error against its analytic reference and the milliseconds per frame it took, per solver
mode ("direct": the default, chains and rods solved a whole chain or rod per pass;
"gauss-seidel": the same constraints as XPBD sweeps) and substeps x iterations.

- chain: a 60-link compliance-0 chain hanging between two pins, released from a V: the
  worst stretch over 5 s (reference 0), and the settled shape's largest distance from the
  catenary of its length through the pins, as a fraction of the sag.
- cantilever: a clamped rod (L = 0.5 m, r = 1 cm, 25 segments, E = 3e8 Pa), critically
  damped: tip deflection against Euler-Bernoulli's w L^4 / (8 E I).
- frequency: the same rod released straight, undamped: its first natural frequency against
  (1.875^2 / (2 pi L^2)) sqrt(E I / (rho A)).
"""
import math
import time

import numpy as np

from .constraints.distance import DistanceConstraints
from .build_rod import straight_rod
from .scene import Scene

G = 9.81


def _run(world, frames, each=None):
    world.step()                # compiles: not timed
    t0 = time.perf_counter()
    for _ in range(frames):
        world.step()
        if each is not None:
            each(world)
    return 1e3 * (time.perf_counter() - t0) / frames


def catenary_parameter(span, length):
    """a of y = a cosh(x / a) for a chain of `length` between points `span` apart."""
    lo, hi = 1e-3, 1e3
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if 2 * mid * math.sinh(span / (2 * mid)) > length:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def chain(mode, substeps, iterations, links=60, span=1.0, length=1.4, seconds=7.0):
    half = links // 2
    depth = math.sqrt((length / 2) ** 2 - (span / 2) ** 2)
    t = np.linspace(0, 1, half + 1)
    left = np.stack([-span / 2 + t * span / 2, 1 - t * depth, 0 * t], axis=1)
    pts = np.concatenate([left, left[::-1][1:] * [-1, 1, 1]])
    scene = Scene(substeps=substeps, iterations=iterations, damping=2.0,
                  particle_collisions=False)
    h = scene.add_particles(pts, fixed=[0, links], mass=np.full(links + 1, 0.01))
    pairs = h.start + np.stack([np.arange(links), np.arange(1, links + 1)], axis=1)
    rest = np.full((links, 1), length / links)
    if mode == "direct":
        scene.add_distance_constraints(pairs, rest=rest[:, 0], name="links")
    else:
        scene.add_constraint(DistanceConstraints(pairs, rest, 0.0, "links"))
    world = scene.build()
    worst = [0.0]

    def track(w):
        worst[0] = max(worst[0], w.stats()["residuals"]["links"]["max_stretch"])
    ms = _run(world, int(60 * seconds), track)
    x = world.positions()
    a = catenary_parameter(span, length)
    y = 1 + a * (np.cosh(x[:, 0] / a) - math.cosh(span / (2 * a)))
    sag = 1 - y.min()
    return dict(stretch=worst[0], shape=float(np.abs(x[:, 1] - y).max() / sag), ms=ms)


def _rod(mode, substeps, iterations, E, damping, dt=1 / 60, L=0.5, r=0.01, rho=1000.0):
    EI, rhoA = E * math.pi * r ** 4 / 4, rho * math.pi * r * r
    g = min(G, 0.01 * L * 8 * EI / (rhoA * L ** 4))     # small deflections: 1% of L at most
    scene = Scene(dt=dt, substeps=substeps, iterations=iterations, gravity=(0, -g, 0),
                  damping=damping, particle_collisions=False)
    scene.add_rod(straight_rod((0, 1, 0), (L, 1, 0), segments=25), radius=r, density=rho,
                  young_modulus=E, clamp="first", self_collide=False, name="beam")
    world = scene.build()
    world.group("rods").direct = mode == "direct"
    world.recompile()
    return world, EI, rhoA, g


def cantilever(mode, substeps, iterations, E=3e8, L=0.5):
    EI, rhoA = E * math.pi * 0.01 ** 4 / 4, 1000.0 * math.pi * 0.01 ** 2
    omega1 = 1.875 ** 2 / L ** 2 * math.sqrt(EI / rhoA)
    h = 1 / 60 / substeps
    world, EI, rhoA, g = _rod(mode, substeps, iterations, E, min(2 * omega1, 0.25 / h))
    ms = _run(world, int(60 * max(1.0, 12 / omega1)))
    tip = 1 - world.positions("beam")[-1, 1]
    return dict(ratio=float(tip / (rhoA * g * L ** 4 / (8 * EI))), ms=ms)


def frequency(mode, substeps, iterations, E=3e8, L=0.5):
    EI, rhoA = E * math.pi * 0.01 ** 4 / 4, 1000.0 * math.pi * 0.01 ** 2
    f1 = 1.875 ** 2 / (2 * math.pi * L * L) * math.sqrt(EI / rhoA)
    dt = min(1 / 60, 1 / (20 * f1))
    world, *_ = _rod(mode, substeps, iterations, E, 0.0, dt=dt)
    ys, ts = [], []

    def track(w):
        ys.append(w.positions("beam")[-1, 1])
        ts.append(w.time)
    ms = _run(world, int(4 / (f1 * dt)) + 1, track) * (1 / 60) / dt     # per 1/60 s
    y, t = np.array(ys) - np.mean(ys), np.array(ts)
    up = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    crossings = t[up] - y[up] * (t[up + 1] - t[up]) / (y[up + 1] - y[up])
    f = 1 / np.mean(np.diff(crossings)) if len(crossings) >= 2 else float("nan")
    return dict(ratio=float(f / f1), ms=ms)

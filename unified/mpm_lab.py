"""The material point phase's cases of issue 22 as measurements, each against its
reference, for the tests and `unified report`; each returns a dict of what it measured, the
reference and the milliseconds per frame it took.

- slump: a Bingham cylinder (Herschel-Bulkley, power 1) of height H = diameter released on a
  plate: its final height over H against Pashias et al. 1996 (J. Rheol. 40, 1179), with the
  yield condition the model's own. Pashias's column yields where the weight above, rho g z,
  exceeds 2 tau_y (Tresca); the material's von Mises surface yields a uniaxial stress at
  sqrt(3) tau_y, so a = sqrt(3) tau_y / (rho g H) stands for Pashias's 2 tau', and the final
  height is a (1 - ln a) of H.
- film: a Newtonian film (yield stress 0, power 1) flowing down a no-slip incline: its
  depth-averaged velocity against Nusselt's, rho g sin(alpha) h^2 / (3 mu), with h the local
  thickness of the middle section of a long film (lubrication theory), and its surface
  velocity against 1.5 times the mean.
- confined_column: a Neo-Hookean column in a frictionless box, at rest under gravity: its
  top's settlement against the linear-elastic (oedometric) estimate rho g H^2 / (2 M),
  M = lambda + 2 mu.
- bounce: a Neo-Hookean block dropped on the floor: it comes back up, and its volume (the
  sum of J V0) stays within a tolerance of the start's at every frame.
- free_flight: a spinning, deforming block in zero gravity: mass on the grid against the
  particles' mass, and linear and angular momentum (of the particles' centres; APIC keeps a
  little in the affine velocities) against the start's.
"""
import math
import time

import numpy as np

from .fluid_lab import timed
from .materials import HerschelBulkley, NeoHookean
from .scene import Scene

G = 9.81


def pashias_height(tau_y, density, height):
    """Final slump height over the column's height (Pashias et al. 1996) for the von Mises
    yield surface; 0 for a material that yields at any stress."""
    a = math.sqrt(3.0) * tau_y / (density * G * height)
    return a * (1.0 - math.log(a)) if a > 0 else 0.0


def _mpm(world):
    return world.group("mpm")


def slump(tau_ratio, height=0.2, spacing=0.01, consistency=20.0, seconds=1.0, substeps=1,
          friction=0.5):
    """tau_ratio = tau_y / (rho g H); a cylinder of diameter H on a plate of `friction`."""
    rho, R = 1000.0, height / 2
    tau_y = tau_ratio * rho * G * height
    scene = Scene(radius=spacing / 2, substeps=substeps)
    scene.add_plane(friction=friction)
    material = HerschelBulkley(yield_stress=tau_y, consistency=consistency, power=1.0,
                               bulk=1e5, shear=1e4)
    scene.add_mpm_block((-R, 0, -R), (R, height, R), material, density=rho, spacing=spacing,
                        inside=lambda p: p[:, 0] ** 2 + p[:, 2] ** 2 <= R * R, name="column")
    world = scene.build()
    frames = int(round(seconds / scene.dt))
    ms = timed(world, frames)
    x = world.positions()
    axis = x[:, 0] ** 2 + x[:, 2] ** 2 < (0.3 * R) ** 2
    final = (x[axis, 1].max() + spacing / 2) / height
    speed = float(np.percentile(np.linalg.norm(world.velocities(), axis=1), 99))
    return dict(tau_ratio=tau_ratio, height=float(final),
                reference=pashias_height(tau_y, rho, height),
                spread=float(np.sqrt(x[:, 0] ** 2 + x[:, 2] ** 2).max() / R),
                speed99=speed, substeps=world.stats()["substeps"], ms=ms,
                particles=int(len(x)))


def film(consistency=40.0, alpha_deg=10.0, thickness=0.04, length=0.4, spacing=0.005,
         seconds=0.5, substeps=1):
    """A film `length` x `thickness`, 4 particles wide between frictionless side planes, on
    a floor of friction 1 (> tan alpha: its nodes stick) with gravity tilted by alpha."""
    rho, a = 1000.0, math.radians(alpha_deg)
    width = 4 * spacing
    scene = Scene(radius=spacing / 2, substeps=substeps,
                  gravity=(G * math.sin(a), -G * math.cos(a), 0.0))
    scene.add_plane(friction=1.0)
    scene.add_plane((0, 0, 0), (0, 0, 1), friction=0.0)
    scene.add_plane((0, 0, width), (0, 0, -1), friction=0.0)
    material = HerschelBulkley(yield_stress=0.0, consistency=consistency, power=1.0,
                               bulk=1e5, shear=1e4)
    scene.add_mpm_block((0, 0, 0), (length, thickness, width), material, density=rho,
                        spacing=spacing, name="film")
    world = scene.build()
    ms = timed(world, int(round(seconds / scene.dt)))
    x, v = world.positions(), world.velocities()
    front = x[:, 0].max()
    middle = (x[:, 0] > 0.35 * front) & (x[:, 0] < 0.55 * front)
    h = float(np.percentile(x[middle, 1], 99) + spacing / 2)
    mean = float(v[middle, 0].mean())
    surface = float(v[middle & (x[:, 1] > h - spacing), 0].mean())
    return dict(thickness=h, mean_velocity=mean,
                nusselt=rho * G * math.sin(a) * h ** 2 / (3 * consistency),
                surface_over_mean=surface / mean, substeps=world.stats()["substeps"], ms=ms)


def confined_column(youngs_modulus=2e4, poisson_ratio=0.3, height=0.2, width=0.06,
                    spacing=0.01, seconds=2.0, damping=8.0, substeps=1):
    """Settled with a drag of `damping` [1/s] (the elastic waves would ring for long)."""
    scene = Scene(radius=spacing / 2, substeps=substeps, damping=damping)
    scene.add_box_container((0, 0, 0), (width, 1.0, width), friction=0.0)
    material = NeoHookean(youngs_modulus, poisson_ratio)
    scene.add_mpm_block((0, 0, 0), (width, height, width), material, density=1000.0,
                        spacing=spacing, name="column")
    world = scene.build()
    x0 = world.positions()
    top = x0[:, 1] > x0[:, 1].max() - 1e-6
    ms = timed(world, int(round(seconds / scene.dt)))
    x = world.positions()
    M = material.lam + 2 * material.mu
    return dict(settlement=float(x0[top, 1].mean() - x[top, 1].mean()),
                reference=1000.0 * G * height ** 2 / (2 * M),
                speed=float(np.abs(world.velocities()).max()),
                substeps=world.stats()["substeps"], ms=ms)


def bounce(youngs_modulus=1e5, poisson_ratio=0.45, drop=0.1, size=0.1, spacing=0.01,
           seconds=1.0, substeps=1):
    scene = Scene(radius=spacing / 2, substeps=substeps)
    scene.add_plane(friction=0.5)
    s = size / 2
    scene.add_mpm_block((-s, drop, -s), (s, drop + size, s),
                        NeoHookean(youngs_modulus, poisson_ratio), density=1000.0,
                        spacing=spacing, name="jelly")
    world = scene.build()
    group = _mpm(world)
    v0 = group.volumes().sum()
    volume, vy = [], []
    t0 = time.perf_counter()
    for _ in range(int(round(seconds / scene.dt))):
        world.step()
        volume.append(group.volumes().sum() / v0 - 1.0)
        vy.append(world.velocities()[:, 1].mean())
    vy = np.array(vy)
    hit = int(np.argmin(vy))
    return dict(volume_error_max=float(np.abs(volume).max()), impact_speed=float(-vy[hit]),
                rebound_speed=float(vy[hit:].max()), substeps=world.stats()["substeps"],
                ms=1e3 * (time.perf_counter() - t0) / len(vy))


def free_flight(seconds=0.5, spacing=0.01):
    """A block flung spinning (1 m/s, 6 rad/s) with no gravity and nothing to meet."""
    scene = Scene(radius=spacing / 2, substeps=1, gravity=(0.0, 0.0, 0.0))
    scene.add_mpm_block((0, 0, 0), (0.1, 0.06, 0.08), NeoHookean(5e4, 0.3), density=800.0,
                        spacing=spacing, velocity=(1.0, 0.2, 0.0), angular_velocity=(0, 0, 6),
                        name="block")
    world = scene.build()
    group = _mpm(world)
    mass = group.pdata.to_numpy()[:, 0].astype(float)

    def momenta():
        x, v = world.positions().astype(float), world.velocities().astype(float)
        c = (mass[:, None] * x).sum(axis=0) / mass.sum()
        return (mass[:, None] * v).sum(axis=0), (mass[:, None] * np.cross(x - c, v)).sum(axis=0)
    p0, l0 = momenta()
    world.step(int(round(seconds / scene.dt)))
    p, l = momenta()
    return dict(momentum_error=float(np.linalg.norm(p - p0) / np.linalg.norm(p0)),
                angular_momentum_error=float(np.linalg.norm(l - l0) / np.linalg.norm(l0)),
                grid_mass_error=float(abs(group.grid_mass(world) / mass.sum() - 1.0)),
                volume_error_max=world.stats()["residuals"]["mpm"]["volume_error_max"])


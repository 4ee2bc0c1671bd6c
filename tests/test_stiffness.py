"""Stiff constraints at interactive settings (issue 17): inextensible chains, stiff rods,
membrane stiffness under gas pressure, each against its analytic reference."""
import math

import numpy as np
import pytest

import unified as u
from unified.stiffness import catenary_parameter

G = 9.81


def _hanging_chain(substeps, iterations, links=60, span=1.0, length=1.4, frames=420,
                   shuffle=False):
    """A compliance-0 chain of `links` links and `length` [m] between pins `span` apart, released
    from a V of the right length, settling under damping. Returns (worst stretch over the run,
    positions at the end)."""
    half = links // 2
    depth = math.sqrt((length / 2) ** 2 - (span / 2) ** 2)
    t = np.linspace(0, 1, half + 1)
    left = np.stack([-span / 2 + t * span / 2, 1 - t * depth, 0 * t], axis=1)
    pts = np.concatenate([left, left[::-1][1:] * [-1, 1, 1]])
    scene = u.Scene(dt=1 / 60, substeps=substeps, iterations=iterations, damping=2.0,
                    particle_collisions=False)
    h = scene.add_particles(pts, fixed=[0, links], mass=np.full(links + 1, 0.01))
    pairs = h.start + np.stack([np.arange(links), np.arange(1, links + 1)], axis=1)
    if shuffle:         # any order and orientation of the pairs: the same chain
        rng = np.random.default_rng(1)
        pairs = pairs[rng.permutation(links)]
        flip = rng.random(links) < 0.5
        pairs[flip] = pairs[flip][:, ::-1]
    scene.add_distance_constraints(pairs, rest=length / links)
    world = scene.build()
    worst = 0.0
    for _ in range(frames):
        world.step()
        x = world.positions()
        stretch = np.linalg.norm(np.diff(x, axis=0), axis=1) / (length / links) - 1
        worst = max(worst, float(np.abs(stretch).max()))
    return worst, world.positions()


@pytest.mark.parametrize("substeps, iterations", [(4, None), (16, 4)])
def test_hanging_chain_is_inextensible_and_a_catenary(substeps, iterations):
    """At the Scene defaults (4 x 2) and at 16 x 4: stretch under 1% at every frame while the
    chain falls from a V and swings, and the settled shape within 1% of the catenary
    y = a cosh(x / a) + b of the same length through the pins (a from 2 a sinh(D / 2a) = L).
    Gauss-Seidel XPBD gave 9.9% stretch and a sag 31% too deep at 4 x 2."""
    span, length = 1.0, 1.4
    worst, x = _hanging_chain(substeps, iterations, span=span, length=length)
    a = catenary_parameter(span, length)
    y_cat = 1 + a * (np.cosh(x[:, 0] / a) - math.cosh(span / (2 * a)))
    sag = 1 - y_cat.min()
    assert worst < 0.01
    assert np.abs(x[:, 1] - y_cat).max() < 0.01 * sag
    assert abs((1 - x[:, 1].min()) / sag - 1) < 0.01


def test_add_chain_and_paths_are_solved_directly_and_other_graphs_are_not():
    scene = u.Scene()
    chain = scene.add_chain((0, 1, 0), (1, 1, 0), links=10)
    h = scene.add_particles(np.random.default_rng(0).random((4, 3)))
    loop = scene.add_distance_constraints(h.start + np.array([[0, 1], [1, 2], [2, 3], [3, 0]]))
    star = scene.add_distance_constraints(h.start + np.array([[0, 1], [0, 2], [0, 3]]))
    path = scene.add_distance_constraints(h.start + np.array([[2, 1], [3, 2], [0, 1]]))
    from unified.constraints.chain import ChainConstraints
    assert isinstance(chain.constraints[0], ChainConstraints)
    assert isinstance(path, ChainConstraints)
    assert not isinstance(loop, ChainConstraints) and not isinstance(star, ChainConstraints)
    assert isinstance(path, u.DistanceConstraints)      # same stats and API


def test_a_chain_given_in_any_order_is_the_same_chain():
    _, ordered = _hanging_chain(4, None, frames=60)
    _, shuffled = _hanging_chain(4, None, frames=60, shuffle=True)
    assert np.abs(ordered - shuffled).max() < 1e-4


def _cantilever(E, substeps, iterations, segments=25, L=0.5, r=0.01, rho=1000.0, g=G,
                damping=0.0, dt=1 / 60):
    scene = u.Scene(dt=dt, substeps=substeps, iterations=iterations, gravity=(0, -g, 0),
                    damping=damping, particle_collisions=False)
    scene.add_rod(u.straight_rod((0, 1, 0), (L, 1, 0), segments=segments), radius=r,
                  density=rho, young_modulus=E, clamp="first", self_collide=False, name="beam")
    return scene.build()


def _beam(E, L=0.5, r=0.01, rho=1000.0):
    """(E I, rho A) and the gravity that bends the beam by 1% of its length in theory (at
    most g): Euler-Bernoulli is the small-deflection reference."""
    EI, rhoA = E * math.pi * r ** 4 / 4, rho * math.pi * r * r
    return EI, rhoA, min(G, 0.01 * L * 8 * EI / (rhoA * L ** 4))


@pytest.mark.parametrize("E", [1e6, 1e8, 1e10])
@pytest.mark.parametrize("substeps, iterations", [(4, 2), (20, 4)])
def test_cantilever_deflection_matches_euler_bernoulli_for_soft_and_stiff_rods(
        E, substeps, iterations):
    """A clamped rod (L = 0.5 m, r = 1 cm, 25 segments) settled under its weight, critically
    damped: tip deflection w L^4 / (8 E I) within 3% at the defaults and at 20 x 4 for E
    from 1e6 to 1e10 Pa (measured 0.1-1.5%). The Gauss-Seidel solve gave 49.5x at 4 x 2
    and 37.9x at 20 x 2 (E = 3e8)."""
    L = 0.5
    EI, rhoA, g = _beam(E, L)
    omega1 = 1.875 ** 2 / L ** 2 * math.sqrt(EI / rhoA)
    h = 1 / 60 / substeps       # critical damping, at most a quarter of the speed per substep
    world = _cantilever(E, substeps, iterations, g=g, damping=min(2 * omega1, 0.25 / h))
    world.step(int(60 * max(1.0, 12 / omega1)))
    tip = 1 - world.positions("beam")[-1, 1]
    theory = rhoA * g * L ** 4 / (8 * EI)
    assert tip == pytest.approx(theory, rel=0.03)
    # At rest: in a further second the tip moves under 1% of its deflection (a speed of
    # 0.01 omega1 w over it). Not max_speed: in f32 a still rod's round-off, about an ulp of
    # its coordinates per substep, reads as 1e-4 m/s at 20 substeps, above 0.01 omega1 w
    # for the softest rod.
    before = world.positions("beam")[-1]
    world.step(60)
    assert np.linalg.norm(world.positions("beam")[-1] - before) < 0.01 * theory


@pytest.mark.parametrize("E", [1e6, 3e8, 1e10])
def test_cantilever_first_natural_frequency(E):
    """Released straight under gravity, undamped, the rod swings about its static shape at
    f1 = (1.875^2 / (2 pi L^2)) sqrt(E I / (rho A)): within 10% at 20 x 4 (measured 2%),
    frames short enough to sample 20 per period."""
    L = 0.5
    EI, rhoA, g = _beam(E, L)
    f1 = 1.875 ** 2 / (2 * math.pi * L * L) * math.sqrt(EI / rhoA)
    dt = min(1 / 60, 1 / (20 * f1))
    world = _cantilever(E, 20, 4, g=g, dt=dt)
    ys, ts = [], []
    for _ in range(int(4 / (f1 * dt)) + 1):        # four periods
        world.step()
        ys.append(world.positions("beam")[-1, 1])
        ts.append(world.time)
    y, t = np.array(ys) - np.mean(ys), np.array(ts)
    up = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    crossings = t[up] - y[up] * (t[up + 1] - t[up]) / (y[up + 1] - y[up])
    assert len(crossings) >= 3
    assert 1 / np.mean(np.diff(crossings)) == pytest.approx(f1, rel=0.10)


def _gas_balloon(overpressure, skin, substeps=4, iterations=2, frames=240, **kw):
    scene = u.Scene(substeps=substeps, iterations=iterations, gravity=(0, 0, 0), damping=5.0,
                    particle_collisions=False)
    scene.add_balloon(radius=0.2, subdivisions=3, pressure=overpressure,
                      pressure_model="ideal_gas", stretch_compliance=skin, name="b", **kw)
    world = scene.build()
    world.step(frames)
    return world.stats()["residuals"]


@pytest.mark.parametrize("substeps, iterations", [(4, 2), (8, 4)])
def test_ideal_gas_balloon_inflates_less_with_a_stiffer_skin(substeps, iterations):
    """The same gas (20 kPa over ambient at the rest volume) in skins of falling stiffness:
    the volume grows as the skin softens, from the rest volume for a near-rigid skin toward
    Boyle's limit (1 + 20 / 101.325) = 1.197 for no skin at all; in the target-volume model
    every skin reached the same volume (a 1e-7 skin strained 26.5% at pressure 1.5)."""
    volumes = [_gas_balloon(2e4, skin, substeps, iterations)["b.volume"]["volume_ratio"]
               for skin in (1e-7, 1e-4, 1e-3, 1e-2)]
    assert abs(volumes[0] - 1) < 0.005
    assert all(b > a + 0.005 for a, b in zip(volumes, volumes[1:])), volumes
    assert volumes[-1] < 1 + 2e4 / 101_325 + 0.005


def test_ideal_gas_in_a_rigid_skin_and_in_a_free_one():
    """At one atmosphere over ambient a near-rigid skin (compliance 1e-7) holds the gas at
    its rest volume (within 1%, the skin strained under 2%); a skin with no stiffness lets it
    expand to ambient pressure: V = (1 + p / p_ambient) V_rest (Boyle, isothermal)."""
    rigid = _gas_balloon(101_325.0, 1e-7)
    assert abs(rigid["b.volume"]["volume_ratio"] - 1) < 0.01
    assert rigid["b.stretch"]["max_strain"] < 0.02
    # 6 substeps: at 4 this skin without stiffness, shear or bending crumples chaotically
    # (peaks of 20-30 m/s, and f32 round-off decides whether it blows up), at 5 it settles
    # at 1.74 V_rest: a known defect of the gas in a skin with no stiffness at all.
    free = _gas_balloon(3e4, 10.0, substeps=6, shear=None, bending=None)
    assert free["b.volume"]["volume_ratio"] == pytest.approx(1 + 3e4 / 101_325, rel=0.01)
    assert abs(free["b.volume"]["gas_pressure"]) < 0.05 * 3e4       # measured 3%

"""A ball of water hits a thin film of water at 3 m/s: a crown rises around the impact, its
rim breaks into drops that cohesion and surface tension hold together, the crater closes
into a central jet and the water settles.

A thin film (depth H = 0.2 of the ball's diameter D) is where crowns form: a drop on a deep
pool makes a crater, on a film (H/D < 1) the spreading sheet is turned up into a crown
(Yarin 2006, Annu. Rev. Fluid Mech. 38, "Drop impact dynamics"; Cossali et al. 1997).
The drops are made of a few particles each: at 8 mm spacing real water's surface tension
(0.072 N/m, Weber number about 3e4 here) is far too weak to shape them, so cohesion and
surface tension (Akinci et al. 2013) are set so that spray flies as drops, not as single
particles. The check asserts the crown, the drops and the settling (world.notes, measured
each frame by _watch)."""
import numpy as np

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "fluid_drop"
description = "a ball of water hitting a thin film: a crown splash breaking into round drops"
frames = 150
camera = dict(position=(0.66, 0.34, 0.74), lookat=(0.2, 0.06, 0.2))

SECTORS = 8             # the crown must stand all around the impact, not as one jet
G = 9.81


def build(radius=0.004, pool=0.4, depth=0.024, ball=0.06, impact_speed=3.0, substeps=5,
          iterations=None, cohesion=0.2, surface_tension=0.5, **settings):
    """A pool `pool` m square with a film `depth` m deep; a ball of `ball` m radius released
    1 cm above it, moving down so that it hits at `impact_speed` m/s. 5 substeps: at 4 a
    3 m/s impact moves the ball 1.5 spacings a substep and sprays single particles faster
    than it came (3.7 m/s)."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    **settings)
    fluid = dict(viscosity=0.02, cohesion=cohesion, surface_tension=surface_tension,
                 vorticity=0.02, draw_scale=1.4)
    scene.add_fluid_block((0, 0, 0), (pool, depth, pool), name="film", **fluid)
    gap = 0.01
    speed = np.sqrt(max(impact_speed ** 2 - 2 * G * gap, 0.0))
    c = np.array([pool / 2, depth + gap + ball, pool / 2])
    scene.add_fluid_block(c - ball, c + ball, name="drop", velocity=(0, -speed, 0),
                          inside=lambda p: np.linalg.norm(p - c, axis=1) < ball,
                          draw_scale=1.4)
    scene.add_box_container((0, 0, 0), (pool, 12 * depth, pool), friction=0.0)
    spacing = 2 * radius
    settled = depth + (4 / 3 * np.pi * ball ** 3) / pool ** 2     # the ball spread over the film
    layout = dict(centre=np.array([pool / 2, 0.0, pool / 2]), film_top=depth, ball=ball,
                  pool=pool, air=settled + 3 * spacing, lifted=depth + 3 * spacing)
    scene.on_frame(lambda world: _watch(world, layout))
    watch_energy(scene)      # nothing drives it: its energy may only fall (check)
    return scene


def _in_drops(air, spacing, sample=256):
    """Fraction of airborne particles with at least two others within 1.5 spacings (held in
    a drop, not flying alone), over every k-th of them (at most `sample`: it runs each other
    frame of the splash and must not cost more than the frame)."""
    if len(air) < 3:
        return 0.0
    probe = air[::max(1, len(air) // sample)]
    d = np.linalg.norm(probe[:, None] - air[None], axis=2)
    held = (d < 1.5 * spacing).sum(axis=1) >= 3        # itself and two others
    return float(held.mean())


def _watch(world, layout):
    """Each frame: the crown's height (in each of SECTORS sectors around the impact, the
    height that a quarter of the film water lifted there rises above, at least 20 particles
    of it; the lowest sector counts, so that one jet is not a crown), the fraction of
    the spray held in drops while the splash flies, and how much water is still in the air."""
    n, spacing = world.notes, 2 * world.radius
    n.setdefault("layout", layout)
    centre, ball = layout["centre"], layout["ball"]
    x = world.positions()       # one copy a frame, the film sliced from it
    film = x[world.bodies["film"].slice]
    lifted = film[film[:, 1] > layout["lifted"]]
    r = np.hypot(lifted[:, 0] - centre[0], lifted[:, 2] - centre[2])
    ring = lifted[(r > 0.5 * ball) & (r < 3 * ball)]
    crown = 0.0
    if len(ring):
        angle = np.arctan2(ring[:, 2] - centre[2], ring[:, 0] - centre[0])
        sector = ((angle + np.pi) / (2 * np.pi) * SECTORS).astype(int) % SECTORS
        tops = [np.percentile(ring[sector == k, 1], 75) if np.sum(sector == k) >= 20 else 0.0
                for k in range(SECTORS)]
        crown = max(float(min(tops)) - layout["film_top"], 0.0)
    n["crown_height"] = max(n.get("crown_height", 0.0), crown)
    air = x[x[:, 1] > layout["air"]]
    n["airborne"] = len(air) / len(x)
    if len(air) >= 100 and world.frame % 2 == 0:      # the splash: enough spray to judge
        n.setdefault("in_drops", []).append(_in_drops(air, spacing))


def check(world):
    assert_no_energy_gain(world)
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN in the water"
    assert x[:, 1].min() > -1e-3, "water below the floor"
    n = world.notes
    if "layout" not in n:       # not stepped yet
        return
    pool, ball = n["layout"]["pool"], n["layout"]["ball"]
    assert np.all((x[:, [0, 2]] > -1e-3) & (x[:, [0, 2]] < pool + 1e-3)), "water left the pool"
    if world.time > 0.15:       # the impact is at about 0.003 s; the crown stands by 0.1 s
        assert n["crown_height"] > 0.5 * ball, \
            f"no crown: the lowest sector rose {n['crown_height'] * 100:.1f} cm above the film"
        held = np.median(n["in_drops"])
        assert held > 0.88, f"the spray flies as single particles ({held:.0%} in drops)"
    if world.time > 2.0:
        assert n["airborne"] < 0.005, f"{n['airborne']:.1%} of the water is still in the air"

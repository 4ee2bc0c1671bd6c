"""A round tablecloth falls over a ball onto the floor and drapes in folds all around it.

A disc has more cloth around its rim than the ball's girth can take, so the skirt buckles into
folds (the nodes of Cusick's drape test, 1968: 5 to 10 for soft fabrics) whose crests touch
their neighbours (self-collision on). `check` counts them.

12 substeps: at 10 the edges stretched 5.2% as the skirt landed (frame 77, on one machine;
under 5% on another), 4.3% at 12, 2.3% at 20 (tests/test_demos.py asks under 5%).
"""
import numpy as np

import unified as u
from unified import geometry
from unified.stats import assert_no_energy_gain, watch_energy

name = "cloth_drape"
description = "a round tablecloth draped over a ball, its skirt buckling into folds"
frames = 240
camera = dict(position=(1.05, 0.95, 1.3), lookat=(0.0, 0.28, 0.0))
BALL = (0.0, 0.3, 0.0), 0.3                 # centre [m], radius [m]: resting on the floor


def build(size=0.75, radius=0.02, substeps=12, iterations=3, **settings):
    """A cloth disc of radius `size` m (vertices 2r apart) dropped from 10 cm above the ball."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    friction=0.4, **settings)
    (cx, cy, cz), r = BALL
    mesh = geometry.disc(size, 2 * radius, (cx, cy + r + 0.1, cz))
    cloth = scene.add_cloth_mesh(mesh, density=0.2, shear="triangle", shear_compliance=0.01,
                                 bend_compliance=1000.0, name="cloth", color=(0.85, 0.35, 0.30))
    scene.add_aerodynamics(cloth, drag=1.0, lift=0.3)     # still air: drag calms the skirt
    scene.add_sphere_collider(BALL[0], r, friction=0.6)
    scene.add_plane((0, 0, 0), (0, 1, 0), friction=0.3)
    watch_energy(scene)     # the air only takes energy out; its work is counted (check)
    return scene


def folds(x, low=0.05, high=0.3, bins=120, depth=0.01):
    """The folds of the skirt: maxima of its reach from the ball's axis against the angle
    around it (particles between `low` and `high` m up), each standing `depth` m out from
    the troughs within 45 degrees on both sides."""
    skirt = x[(x[:, 1] > low) & (x[:, 1] < high)] - BALL[0]
    if len(skirt) < bins // 4:
        return 0
    angle = np.arctan2(skirt[:, 2], skirt[:, 0])
    reach = np.hypot(skirt[:, 0], skirt[:, 2])
    k = ((angle + np.pi) / (2 * np.pi) * bins).astype(int) % bins
    profile = np.full(bins, -np.inf)
    np.maximum.at(profile, k, reach)
    seen = np.isfinite(profile)
    profile = np.interp(np.arange(bins), np.nonzero(seen)[0], profile[seen], period=bins)
    smooth = np.convolve(np.r_[profile[-2:], profile, profile[:2]], np.ones(5) / 5, "valid")
    span = np.arange(1, bins // 8 + 1)
    count = 0
    for i in range(bins):
        if smooth[i] > smooth[i - 1] and smooth[i] >= smooth[(i + 1) % bins]:
            left, right = smooth[(i - span) % bins].min(), smooth[(i + span) % bins].min()
            count += smooth[i] - max(left, right) > depth
    return count


def check(world):
    x = world.positions("cloth")
    assert np.all(np.isfinite(x)), "NaN in the cloth"
    assert x[:, 1].min() > -1e-3, "cloth below the floor"
    centre, r = np.asarray(BALL[0]), BALL[1]
    inside = np.linalg.norm(x - centre, axis=1) < r - 1e-3
    assert not inside.any(), f"{inside.sum()} cloth particles inside the ball"
    strain = world.stats()["residuals"]["cloth.stretch"]["max_strain"]
    assert strain < 0.05, f"cloth stretched by {strain:.1%} (more than 5%)"
    assert_no_energy_gain(world)
    if world.time > 2.0:            # landed: it still covers the ball, centred, in folds
        off = np.hypot(*(x.mean(axis=0) - centre)[[0, 2]])
        assert off < 0.03, f"the cloth slid {off:.3f} m off the ball's axis"
        assert x[:, 1].max() > centre[1] + r, "the cloth no longer covers the ball"
        n = folds(x)
        assert n >= 5, f"the skirt has {n} folds (a draped disc makes 5 or more)"

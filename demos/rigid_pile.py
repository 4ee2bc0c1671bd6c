"""Rigid pile: a few hundred boxes, balls, capsules and rings (a mesh from assets/) tumble
into a box and pile up; every body is particles plus one shape-matching group."""

import numpy as np

import unified as u
from unified import quaternion
from unified.stats import assert_no_energy_gain, watch_energy

name = "rigid_pile"
description = "a few hundred boxes, balls, capsules and rings tumbling into a pile"
frames = 240
camera = dict(position=(1.6, 1.3, 2.0), lookat=(0.0, 0.3, 0.0))
follow = True           # the camera pulls back while the bodies drop from high up
RING = u.ASSET_DIR / "torus.obj"


def build(bodies=200, radius=0.02, substeps=6, iterations=3, seed=1, **settings):
    """`bodies` shapes (about 20 particles each) dropped in layers above a 1 m box. None
    starts touching another or a wall: each is raised, if need be, until its particles
    clear those placed before it (an overlapping start is pushed apart in the first frame,
    energy from nowhere: 89 J here once)."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    friction=0.5, seed=seed, **settings)
    rng = np.random.default_rng(seed)
    ring = u.load_obj(RING)
    shapes = [u.Box((0.12, 0.12, 0.12)), u.Box((0.2, 0.08, 0.12)), u.Sphere(0.07),
              u.Capsule(0.05, 0.12), ring]
    offsets = [_particles(shape, radius) for shape in shapes]
    per_layer, half = 16, 0.5
    placed = []                 # the particles of the bodies placed so far, body by body
    extent = np.zeros((bodies, 4))
    for k in range(bodies):
        layer, slot = divmod(k, per_layer)
        gx, gz = divmod(slot, 4)
        jitter = rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02)
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        shape = shapes[k % len(shapes)]
        body = offsets[k % len(shapes)] @ quaternion.to_matrix(q).T   # about its centre
        lo, hi = body.min(axis=0) - radius, body.max(axis=0) + radius
        x, z = (np.clip(-0.36 + 0.24 * g + j, -half - lo[a], half - hi[a])
                for g, j, a in ((gx, jitter[0], 0), (gz, jitter[1], 2)))
        y = max(0.15 + 0.22 * layer, -lo[1], _clear_above(body + (x, 0.0, z), placed,
                                                            extent[:k], 2 * radius))
        placed.append(body + (x, y, z))
        extent[k] = (*placed[-1][:, ::2].min(axis=0), *placed[-1][:, ::2].max(axis=0))
        scene.add_rigid(shape, (x, y, z), rotation=q,
                        density=rng.choice([400.0, 800.0, 1500.0]),
                        angular_velocity=rng.normal(0, 2, 3), name=f"body{k}")
    top = max(b[:, 1].max() for b in placed)
    scene.add_box_container((-half, 0, -half), (half, max(0.22 * (bodies // per_layer + 2),
                                                          top + 0.1), half),
                            friction=0.5)
    watch_energy(scene)      # nothing drives it: its energy may only fall (check)
    return scene


def _particles(shape, radius):
    """A body of `shape`'s particles about its centre of mass, unrotated."""
    probe = u.Scene(radius=radius)
    return probe.positions(probe.add_rigid(shape, (0.0, 0.0, 0.0)))


def _clear_above(body, placed, extent, gap):
    """The least height to lift `body` (points at height 0) by so that each of its points is
    at least `gap` from every point of the bodies `placed` (a list of point arrays, their
    extents across (x0, z0, x1, z1) in `extent`) it could meet, coming down from above.
    Only the bodies whose extent overlaps its own are looked at, so that a build of n
    bodies costs about n times the few under each, not n^2 points."""
    lo, hi = body.min(axis=0) - gap, body.max(axis=0) + gap
    under = np.nonzero(np.all(extent[:, :2] < hi[::2], axis=1) &
                       np.all(extent[:, 2:] > lo[::2], axis=1))[0]
    if not len(under):
        return 0.0
    near = np.concatenate([placed[i] for i in under])
    near = near[np.all((near[:, ::2] > lo[::2]) & (near[:, ::2] < hi[::2]), axis=1)]
    if not len(near):
        return 0.0
    across = np.hypot(body[:, None, 0] - near[None, :, 0], body[:, None, 2] - near[None, :, 2])
    lift = near[None, :, 1] - body[:, None, 1] + np.sqrt(np.maximum(gap ** 2 - across ** 2, 0))
    return float(np.where(across < gap, lift, 0.0).max())


def check(world):
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN in the pile"
    assert_no_energy_gain(world)
    assert x[:, 1].min() > -1e-3, "a body below the floor"
    assert world.stats()["residuals"]["rigid"]["max_goal_deviation"] < 1e-3, "a body deformed"

"""Twisted rod: an elastic rod clamped at both ends, with a little slack, has one end turned
round and round; past a critical twist it buckles out of its plane and coils into loops
that wrap around each other (plectonemes), colliding with itself."""
import numpy as np

import unified as u

name = "twisted_rod"
description = "a rod clamped at both ends, one end turned until it coils into loops"
frames = 360
camera = dict(position=(0.15, 0.8, 1.3), lookat=(0.0, 0.62, 0.0))


def build(length=1.2, span=0.5, radius=0.01, turns=8.0, turn_time=5.0, young_modulus=1e7,
          substeps=40, iterations=2, damping=4.0, **settings):
    """A rod of `length` m between clamps `span` m apart (the slack lets it coil), with no
    gravity; the right end turns `turns` times over `turn_time` s."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, iterations=iterations,
                    gravity=(0, 0, 0), damping=damping, friction=0.2, **settings)
    n = int(round(length / (2 * radius)))
    # A shallow arch of the rod's length between the clamps (its rest shape is straight),
    # 1 mm out of its plane so the buckling picks a side.
    s = np.linspace(0, 1, n + 1)
    rise = _rise(length, span)
    pts = np.stack([span * (s - 0.5), 0.55 + rise * np.sin(np.pi * s),
                    0.001 * np.sin(np.pi * s)], axis=1)
    angle = 2 * np.pi * turns
    twist = lambda t: angle * min(t / turn_time, 1.0)      # noqa: E731
    scene.add_rod(pts, radius=radius, rest_shape="straight", young_modulus=young_modulus,
                  clamp="both", twist_end=twist, name="rod", color=(0.3, 0.65, 0.45))
    scene.add_constraint(Clamps(pts[[0, -1]], pts[[1, -1]] - pts[[0, -2]], twist))
    return scene


class Clamps(u.Constraint):
    """What the rod is clamped in, drawn (it constrains nothing: the rod's own clamps hold
    it): a square jaw across each end and a crank on the turned one that shows its twist."""

    name = "clamps"

    def __init__(self, ends, tangents, twist, size=0.03):
        self.ends, self.twist, self.size = np.asarray(ends, float), twist, float(size)
        self.axes = [t / np.linalg.norm(t) for t in np.asarray(tangents, float)]

    def segments(self, world):
        lines = []
        for k, (c, t) in enumerate(zip(self.ends, self.axes)):
            a = np.cross(t, [0.0, 0.0, 1.0])
            a /= np.linalg.norm(a)
            b = np.cross(t, a)
            turn = self.twist(world.time) if k == 1 else 0.0
            a, b = np.cos(turn) * a + np.sin(turn) * b, np.cos(turn) * b - np.sin(turn) * a
            s = self.size
            corners = [c + s * (i * a + j * b) for i, j in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
            lines += [(corners[i], corners[(i + 1) % 4]) for i in range(4)]
            lines += [(c - 0.02 * t, c + 0.02 * t)]                     # the jaw's depth
            if k == 1:
                lines += [(c, c + 2.5 * s * a), (c + 2.5 * s * a, c + 2.5 * s * a + s * t)]
        return np.asarray(lines)


def _rise(length, span):
    """The height of a half sine over `span` whose arc is `length` long (bisection)."""
    t = np.linspace(0, 1, 2001)
    lo, hi = 0.0, length
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        arc = np.hypot(np.diff(span * t), np.diff(mid * np.sin(np.pi * t))).sum()
        lo, hi = (mid, hi) if arc < length else (lo, mid)
    return lo


def check(world):
    x = world.positions("rod")
    assert np.all(np.isfinite(x)), "NaN in the rod"
    res = world.stats()["residuals"]["rods"]
    assert res["max_stretch"] < 0.05, f"the rod stretched {res['max_stretch']:.1%}"
    if world.time > 3.0:        # twisted well past buckling: it has coiled round itself
        contacts = self_contacts(x, world.radius)
        assert contacts >= 10, f"the rod touches itself at only {contacts} pairs: no coils"


def self_contacts(x, r):
    """Pairs of rod particles at least 4 apart along it that touch (closer than 2.5 r):
    where the plectoneme's strands wrap round each other."""
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    i, j = np.triu_indices(len(x), 4)
    return int((d[i, j] < 2.5 * r).sum())

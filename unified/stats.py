"""Per-frame diagnostics: energy, speed, NaN count and each group's residual."""
import json

import taichi as ti


class SimulationError(RuntimeError):
    """A step produced NaN or Inf (or another state the engine cannot continue from)."""


@ti.kernel
def _reduce(x: ti.types.ndarray(), v: ti.types.ndarray(), inv_mass: ti.types.ndarray(),
            out: ti.types.ndarray()):
    ke, vmax, bad, first = 0.0, 0.0, 0, x.shape[0]
    for i in range(x.shape[0]):
        xi, vi = x[i], v[i]
        finite = True
        for k in ti.static(range(3)):
            # NaN fails every comparison; |value| < 1e30 also rejects Inf.
            if not (ti.abs(xi[k]) < 1e30 and ti.abs(vi[k]) < 1e30):
                finite = False
        if finite:
            if inv_mass[i] > 0:
                ke += 0.5 * vi.norm_sqr() / inv_mass[i]
            ti.atomic_max(vmax, vi.norm())
        else:
            bad += 1
            ti.atomic_min(first, i)
    out[0], out[1], out[2], out[3] = ke, vmax, bad, first


def residuals(world):
    return {g.name: g.residual(world) for g in world.active_groups()}


def frame_stats(world, wall):
    out = world._stats_buffer
    ps = world.particles
    _reduce(ps.x, ps.v, ps.inv_mass, out)
    ke, vmax, bad, first = out.to_numpy().tolist()
    stats = dict(frame=world.frame, time=world.time, wall=wall, particles=ps.count,
                 kinetic_energy=ke, max_speed=vmax, nan_count=int(bad), residuals=None)
    if world.grid is not None:
        stats["neighbor_overflow"] = int(world.grid.overflow)
    return stats, int(first)


class StatsWriter:
    """Writes one JSON object per frame (JSON Lines), flushed so a crash keeps what ran."""

    def __init__(self, path):
        self.file = open(path, "w")

    def write(self, stats):
        self.file.write(json.dumps(stats) + "\n")
        self.file.flush()

    def close(self):
        self.file.close()

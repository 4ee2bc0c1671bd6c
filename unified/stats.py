"""Per-frame diagnostics: energy, speed, NaN count and each group's residual."""
import json
import math

import taichi as ti


class SimulationError(RuntimeError):
    """A step produced NaN or Inf (or another state the engine cannot continue from)."""


@ti.kernel
def _reduce(x: ti.types.ndarray(), v: ti.types.ndarray(), inv_mass: ti.types.ndarray(),
            overflow: ti.types.ndarray(), gravity: ti.types.ndarray(),
            serial: ti.template()) -> ti.types.vector(6, ti.f64):
    """(kinetic energy, max speed, NaN count, first bad particle, neighbour overflow,
    gravity's potential energy -sum m g . x), as a return value: one launch and no
    read-back kernel per frame."""
    ke, vmax, bad, first, pe = 0.0, 0.0, 0, x.shape[0], 0.0
    g = gravity[0]
    if ti.static(serial):
        ti.loop_config(serialize=True)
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
                pe -= g.dot(xi) / inv_mass[i]
            ti.atomic_max(vmax, vi.norm())
        else:
            bad += 1
            ti.atomic_min(first, i)
    return ti.Vector([ke, vmax, bad, first, overflow[0], pe], ti.f64)


def residuals(world):
    return {g.name: g.residual(world) for g in world.active_groups()}


def add_energy(world, stats):
    """stats["elastic_energy"]: the groups' stored elastic energy (each constraint group's
    "elastic_energy" residual), and stats["energy"] = kinetic + gravity's potential +
    elastic + the spin energy of what the particles' kinetic energy leaves out (a group's
    "spin_energy": rod segments' rotation) [J]; in a force-driven scene also
    stats["field_energy"], its springs' and conservative fields' potential, counted in
    the energy too. Needs the residuals."""
    res = stats["residuals"].values()
    elastic = sum(r.get("elastic_energy", 0.0) for r in res)
    spin = sum(r.get("spin_energy", 0.0) for r in res)
    stats["elastic_energy"] = float(elastic)
    stats["energy"] = stats["kinetic_energy"] + stats["potential_energy"] + float(elastic) + \
        float(spin)
    integrator = world.solver_impl.integrator
    if integrator is not None:
        stats["field_energy"] = integrator.stored_energy()
        stats["energy"] += stats["field_energy"]
    return stats


def frame_stats(world, wall):
    ps, grid = world.particles, world.grid
    overflow = grid.cut_counts if grid is not None else world._no_cut_counts
    ke, vmax, bad, first, over, pe = _reduce(ps.x, ps.v, ps.inv_mass, overflow,
                                             world.gravity_vec, ps.serial)
    if bad:         # with NaN particles there is no true energy or top speed: say so
        ke = vmax = pe = float("nan")
    stats = dict(frame=world.frame, time=world.time, wall=wall, particles=ps.count,
                 kinetic_energy=float(ke), potential_energy=float(pe), max_speed=float(vmax),
                 nan_count=int(bad), residuals=None)
    if grid is not None:        # particles whose list was cut short, and the slots each has
        stats["neighbor_overflow"] = int(over)
        stats["neighbor_slots"] = grid.max_neighbors
    return stats, int(first)


def add_work(world, stats):
    """stats["driver_work"]: the work [J] the scene's drivers have done on it since frame 0
    (the groups' Constraint.work: wind, emitters, throws), or None when a driver cannot
    measure its own; "work_unmeasured" then names those drivers."""
    total, unmeasured = 0.0, []
    for g in world.groups:
        w = g.work(world)
        if w is None:
            unmeasured.append(g.name)
        else:
            total += float(w)
    integrator = world.solver_impl.integrator   # force fields with no potential do work too
    if integrator is not None:
        total += integrator.field_work()
    stats["driver_work"] = None if unmeasured else total
    if unmeasured:
        stats["work_unmeasured"] = unmeasured


def net_energy(stats):
    """The energy [J] the drivers did not bring in: stats["energy"] less stats["driver_work"]
    (the raw total where their work is not measured)."""
    return stats["energy"] - (stats["driver_work"] or 0.0)


def watch_energy(scene):
    """After every frame, in world.notes: "energy_gain", the largest rise of the energy the
    drivers did not bring in (stats["energy"] less stats["driver_work"]) above its lowest
    value since the first frame, and "energy_released", how far it has fallen below the
    first frame's [J]; "work_unmeasured" names the drivers whose work is not known, if any
    (then the raw total is watched). For the demos' checks (assert_no_energy_gain);
    benchmarks/energy_audit.py measures every demo the same way. Counted from the first
    frame, not from the built state: a start whose particles overlap (granular's jittered
    column) is pushed apart in the first frame, and that kick is not counted (the energy
    audit's "in frame 1" column shows it). It reads the stats (all residuals) after every
    frame, so it runs only while world.checking is true."""
    def watch(world):
        if not world.checking:      # no check will read it (World.checking)
            return
        stats, n = world.stats(), world.notes
        work = stats["driver_work"]
        if work is None:
            n["work_unmeasured"] = stats["work_unmeasured"]
        e = net_energy(stats)
        if not math.isfinite(e):
            return
        if "energy_first" not in n:
            n.update(energy_first=e, energy_low=e, energy_gain=0.0)
        n["energy_low"] = min(n["energy_low"], e)
        n["energy_gain"] = max(n["energy_gain"], e - n["energy_low"])
        n["energy_released"] = n["energy_first"] - n["energy_low"]
        n["driver_work"] = work
    scene.on_frame(watch)


def assert_no_energy_gain(world, share=0.01, slack=1e-3):
    """A scene's check (with watch_energy): its energy, less the work its drivers did on it,
    may not rise by more than `share` of what it has released plus `slack` [J]."""
    n = world.notes
    if "energy_gain" not in n:
        return
    assert "work_unmeasured" not in n, \
        f"the energy balance cannot be checked: {', '.join(n['work_unmeasured'])} do work " \
        f"that is not measured"
    allowed = share * n["energy_released"] + slack
    work = f" beyond the drivers' {n['driver_work']:.3g} J" if n.get("driver_work") else ""
    assert n["energy_gain"] <= allowed, \
        f"the energy rose by {n['energy_gain']:.3g} J from nowhere{work} (allowed " \
        f"{allowed:.3g} J: {share:.0%} of the {n['energy_released']:.3g} J released)"


def json_safe(stats):
    """The stats with every NaN or infinite number as None (null: strict JSON, which has no
    NaN), and how many were replaced under "null_count" when any were."""
    count = [0]

    def clean(v):
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if isinstance(v, float) and not math.isfinite(v):
            count[0] += 1
            return None
        return v
    out = clean(stats)
    if count[0]:
        out["null_count"] = count[0]
    return out


class StatsWriter:
    """Writes one JSON object per frame (JSON Lines), flushed so a crash keeps what ran."""

    def __init__(self, path):
        self.file = open(path, "w")

    def write(self, stats):
        self.file.write(json.dumps(json_safe(stats), allow_nan=False) + "\n")
        self.file.flush()

    def close(self):
        self.file.close()

"""Building cloth and balloons into a Scene: particles at the mesh vertices plus constraint
groups (stretch, shear, bending, volume, tearing). Used by Scene.add_cloth / add_cloth_mesh /
add_balloon; nothing here runs during a step.

Particle spacing rule: a cloth that collides with itself or with other particles through the
shared contacts needs every mesh edge under about 2.8r: longer ones open gaps (a quad of side s
lets a particle of radius r through once s / sqrt(2) > 2r). Shorter edges are fine: a cloth's
own particles closer than 3r at rest never meet through contacts (particles.REST_FILTER).
At demo speeds a particle must also move less than about r per substep (v h < r).
"""
import numpy as np

from . import geometry
from .constraints.cloth import (AMBIENT, BENDING_MODELS, Tearing, Tethers, TriangleShear,
                                VolumeConstraint, ramp)
from .constraints.chain import ChainConstraints
from .constraints.distance import DistanceConstraints
from .particles import REST_FILTER

MAX_EDGE_RATIO = 2.8    # longest self-colliding edge / r before particles slip through
# Woven cloth resists stretch along its threads far more than shear: soft diagonal springs
# [m/N] let it shear into the doubly curved shapes of draping.
DIAGONAL_SHEAR_COMPLIANCE = 0.02


def _check_mesh(mesh, closed, what):
    if not isinstance(mesh, geometry.TriangleMesh):
        raise ValueError(f"{what}: expected a TriangleMesh (see unified.geometry), got "
                         f"{type(mesh).__name__}")
    return mesh.validate(closed=closed, what=what)


def _pins(pinned, rest, what):
    if pinned is None:
        return None
    if callable(pinned):
        mask = np.asarray(pinned(rest.copy()), dtype=bool).reshape(-1)
        if mask.shape != (len(rest),):
            raise ValueError(f"{what}: pinned(positions) must return one bool per vertex")
        return np.nonzero(mask)[0]
    ids = np.atleast_1d(np.asarray(pinned))
    if ids.size and (not np.issubdtype(ids.dtype, np.integer) or ids.min() < 0
                     or ids.max() >= len(rest)):
        raise ValueError(f"{what}: pinned must be vertex ids in [0, {len(rest)}) or a function "
                         f"of the rest positions")
    return ids.astype(int)


def _edge_ids(pairs, edges):
    """Index into `edges` of each vertex pair, -1 where the pair is not a stretch edge (a
    grid's diagonals): how tears reach triangles (rendering) and hinges (bending)."""
    key = {tuple(e): k for k, e in enumerate(np.sort(edges, axis=1).tolist())}
    return np.array([key.get(tuple(sorted(p)), -1) for p in np.asarray(pairs).tolist()],
                    dtype=np.int64)


def _hops_from(pins, edges, n):
    """Edge hops from the nearest pinned vertex (BFS); unreachable vertices get n."""
    hops = np.full(n, n, dtype=np.int64)
    if pins is None or not len(pins):
        return hops
    nbrs = [[] for _ in range(n)]
    for a, b in edges.tolist():
        nbrs[a].append(b)
        nbrs[b].append(a)
    frontier = list(pins)
    hops[frontier] = 0
    while frontier:
        nxt = []
        for a in frontier:
            for b in nbrs[a]:
                if hops[b] == n:
                    hops[b] = hops[a] + 1
                    nxt.append(b)
        frontier = nxt
    return hops


def _distance_group(pairs, x, start, compliance, name, prefix, walk=None):
    """Distance constraints over vertex pairs of x, as particle ids start + vertex; with a
    walk (order, runs, batches), chains solved directly (constraints/chain.py)."""
    rest = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
    if walk is None:
        group = DistanceConstraints(pairs + start, rest[:, None], compliance, name)
    else:
        group = ChainConstraints(pairs + start, rest[:, None], compliance, name, walk=walk)
    group.residual_key, group.mean_key = f"max_{prefix}", f"mean_{prefix}"
    return group


def _grid_lines(mesh, edges):
    """A grid cloth's warp and weft edges as a chain walk (constraints/chain.py): every line
    of the grid is solved directly in each pass, the warp lines together, then the weft
    lines (a line relaxation: Gauss-Seidel sweeps carry a pin's support one edge per pass,
    so a 128 x 128 cloth at 5 x 1 stretched 140% at its pins and then blew up)."""
    nu, nv = mesh.grid_shape
    index = {(int(a), int(b)): k for k, (a, b) in enumerate(np.sort(edges, axis=1))}
    ids = np.arange(nu * nv).reshape(nu, nv)
    order, runs = [], [0]
    for lines in (ids, ids.T):          # warp lines (along v), then weft lines (along u)
        for line in lines:
            order += [index[(min(a, b), max(a, b))] for a, b in zip(line[:-1], line[1:])]
            runs.append(len(order))
    return np.asarray(order), np.asarray(runs), [0, nu, nu + nv]


def add_cloth_mesh(scene, mesh, density=0.2, mass=None, stretch_compliance=0.0,
                   shear="triangle", shear_compliance=None, bending="dihedral",
                   bend_compliance=1000.0, pinned=None, tethers=True, self_collide=True,
                   tear_strain=None,
                   velocity=(0.0, 0.0, 0.0), name="cloth", color=None, closed=False,
                   show_particles=False, kind="cloth", extra_groups=None, on_tear=None,
                   tear_spread=1.0):
    """See Scene.add_cloth_mesh. extra_groups(handle) -> groups solved after the cloth's own
    and before its tearing check (a balloon's volume); on_tear(world) runs at the first tear,
    after which edges tear at tear_spread x tear_strain."""
    what = f"cloth {name!r}"
    mesh = _check_mesh(mesh, closed, what)
    x = mesh.vertices
    # A grid with diagonal shear stretches along its warp and weft only: its diagonals
    # are shear springs, so the cloth can shear and drape over curved shapes.
    grid_shear = shear == "diagonal" and mesh.grid_shape is not None
    edges = geometry.grid_structural_edges(mesh) if grid_shear else mesh.edges()
    if mass is not None:
        if not np.isfinite(mass) or mass <= 0:
            raise ValueError(f"{what}: mass={mass!r} must be > 0")
        weights = mesh.vertex_areas()
        masses = float(mass) * weights / weights.sum()
    else:
        if not np.isfinite(density) or density <= 0:
            raise ValueError(f"{what}: density={density!r} [kg/m^2] must be > 0")
        masses = density * mesh.vertex_areas()
    if bending is not None and bending not in BENDING_MODELS:
        raise ValueError(f"{what}: bending={bending!r}: expected one of "
                         f"{', '.join(BENDING_MODELS)} or None")
    if shear not in ("triangle", "diagonal", None):
        raise ValueError(f"{what}: shear={shear!r}: expected 'triangle', 'diagonal' or None")
    if shear == "diagonal" and mesh.grid_shape is None:
        raise ValueError(f"{what}: shear='diagonal' needs a grid cloth (add_cloth); use "
                         f"shear='triangle' for a mesh")
    if shear_compliance is None:
        shear_compliance = DIAGONAL_SHEAR_COMPLIANCE if shear == "diagonal" else 0.0
    if tear_strain is not None and (not np.isfinite(tear_strain) or tear_strain <= 0):
        raise ValueError(f"{what}: tear_strain={tear_strain!r} must be > 0 (a strain, e.g. 0.3)")

    pins = _pins(pinned, x, what)
    # Gauss-Seidel sweeps the constraints in the order given: from the pins outward, one
    # sweep carries the pins' support across the whole cloth.
    hops = _hops_from(pins, edges, len(x))
    edges = edges[np.argsort(np.minimum(hops[edges[:, 0]], hops[edges[:, 1]]), kind="stable")]
    handle = scene.add_particles(x, velocities=velocity, mass=masses, fixed=pins, name=name,
                                 self_collide=self_collide, color=color, kind=kind,
                                 phase_flags=REST_FILTER)
    s = handle.start
    name = handle.name
    stretch = _distance_group(edges, x, s, stretch_compliance, f"{name}.stretch", "strain",
                              _grid_lines(mesh, edges) if grid_shear else None)
    groups = [stretch]
    shear_group = None
    if shear == "diagonal":
        shear_group = _distance_group(geometry.grid_diagonals(mesh), x, s, shear_compliance,
                                      f"{name}.shear", "shear_strain")
    elif shear == "triangle":
        shear_group = TriangleShear(mesh.triangles + s, TriangleShear.rest_params(
            x, mesh.triangles), shear_compliance, f"{name}.shear")
    if shear_group is not None:
        groups.append(shear_group)
    bend_group, hinge_edges = None, None
    if bending is not None:
        hinges = mesh.hinges()
        hinge_edges = _edge_ids(hinges[:, :2], edges)
        if len(hinges):
            model = BENDING_MODELS[bending]
            bend_group = model(hinges + s, model.rest_params(x, hinges), bend_compliance,
                               f"{name}.bend")
            groups.append(bend_group)
    if tethers and tear_strain is None and pins is not None and len(pins):
        free = np.setdiff1d(np.arange(len(x)), pins)
        d = np.linalg.norm(x[free, None, :] - x[None, pins, :], axis=2)
        anchor = pins[np.argmin(d, axis=1)]
        groups.insert(0, Tethers(np.stack([free, anchor], 1) + s, d.min(axis=1)[:, None],
                                 0.0, f"{name}.tethers"))
    t = mesh.triangles
    handle.triangles, handle.mesh, handle.stretch = t + s, mesh, stretch
    handle.triangle_edges = _edge_ids(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]),
                                      edges).reshape(3, -1).T
    handle.show_particles = show_particles
    if extra_groups is not None:
        groups += list(extra_groups(handle))
    if tear_strain is not None:         # last: it checks the strain everything else leaves
        torn_by = [stretch] + ([shear_group] if shear == "diagonal" else [])
        handle.tearing = Tearing(torn_by, tear_strain, bend_group, hinge_edges, on_tear,
                                 tear_spread, name=f"{name}.tearing", limp=closed)
        groups.append(handle.tearing)
    for g in groups:
        scene.add_constraint(g)
    handle.constraints += groups
    return handle


def add_cloth(scene, size=(1.0, 1.0), resolution=None, origin=(0.0, 0.0, 0.0), plane="xz",
              shear="diagonal", **kw):
    """A rectangular grid cloth; resolution defaults to vertices 2r apart."""
    size = np.asarray(size, dtype=float).reshape(2)
    if not np.all(np.isfinite(size)) or np.any(size <= 0):
        raise ValueError(f"size={size.tolist()}: both sides must be > 0")
    if resolution is None:
        resolution = tuple(int(round(s / (2 * scene.radius))) + 1 for s in size)
    res = np.atleast_1d(np.asarray(resolution))
    res = np.repeat(res, 2) if res.size == 1 else res
    if res.size != 2 or not np.issubdtype(res.dtype, np.integer) or np.any(res < 2):
        raise ValueError(f"resolution={resolution!r}: expected two integers >= 2")
    if isinstance(plane, str) and plane not in geometry.PLANES:
        raise ValueError(f"plane={plane!r}: expected one of {', '.join(geometry.PLANES)} or two "
                         f"axis vectors")
    mesh = geometry.grid(size, res, origin, plane)
    spacing = float((size / (res - 1)).max())
    if kw.get("self_collide", True) and spacing > MAX_EDGE_RATIO * scene.radius:
        raise ValueError(f"cloth resolution {res.tolist()} spaces particles {spacing:.4g} m apart, "
                         f"more than {MAX_EDGE_RATIO} r: particles would slip through it; raise "
                         f"the resolution or the scene radius")
    return add_cloth_mesh(scene, mesh, shear=shear, **kw)


def add_balloon(scene, mesh=None, center=(0.0, 1.0, 0.0), radius=0.25, subdivisions=3,
                pressure=1.0, volume_compliance=0.0, self_collide=False, burst_spread=0.5,
                name="balloon", kind="balloon", pressure_model="target_volume",
                ambient_pressure=AMBIENT, **kw):
    """A closed cloth filled with gas (constraints/cloth.py, VolumeConstraint).
    pressure_model "target_volume" (the default): the volume is held at pressure(t) x V_rest;
    "ideal_gas": pressure(t) is the gas's overpressure [Pa] at the rest volume and the skin
    stretches until its tension balances the gas (a stiff skin inflates less). With
    tear_strain it bursts at the first tear: the gas is let out, the membrane is released
    and rips on wherever its strain exceeds burst_spread x tear_strain."""
    if mesh is None:
        if not np.isfinite(radius) or radius <= 0:
            raise ValueError(f"balloon radius={radius!r} must be > 0")
        mesh = geometry.icosphere(subdivisions, radius, center)
    if pressure_model not in VolumeConstraint.MODELS:
        raise ValueError(f"pressure_model={pressure_model!r}: expected one of "
                         f"{', '.join(VolumeConstraint.MODELS)}")
    gas = pressure_model == "ideal_gas"
    if not np.isfinite(ambient_pressure) or ambient_pressure <= 0:
        raise ValueError(f"ambient_pressure={ambient_pressure!r}: must be > 0 [Pa]")
    if not callable(pressure) and (not np.isfinite(pressure) or pressure < 0 and not gas or
                                   gas and pressure <= -ambient_pressure):
        what = "> -ambient_pressure (an overpressure in Pa)" if gas else \
            ">= 0 (a ratio to the rest volume)"
        raise ValueError(f"pressure={pressure!r}: must be {what} or a function of time")
    kw.setdefault("bend_compliance", 10.0)

    def skin(stretch):
        return stretch.indices, stretch.params[:, 0], stretch.compliance

    def volume_group(handle):
        handle.volume = VolumeConstraint(handle.triangles, handle.start, handle.count,
                                         mesh.volume(), pressure, volume_compliance,
                                         f"{handle.name}.volume", pressure_model,
                                         float(ambient_pressure), skin(handle.stretch))
        return [handle.volume]

    def burst(world):
        handle.volume.enabled = False
        handle.volume.burst_time = world.time

    handle = add_cloth_mesh(scene, mesh, closed=True, self_collide=self_collide, name=name,
                            kind=kind, extra_groups=volume_group, on_tear=burst,
                            tear_spread=burst_spread, **kw)
    return handle


__all__ = ["add_cloth", "add_cloth_mesh", "add_balloon", "ramp"]

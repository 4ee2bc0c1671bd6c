"""Scene: the host-side builder. Collect particles, colliders and constraint groups in numpy,
then `build()` allocates everything once, sized to what the scene holds, and returns a World.
"""
from dataclasses import dataclass, field

import numpy as np

from . import build_cloth, build_fluid, build_rigid, build_rod, geometry, mpm, runtime
from .constraints.base import Constraint
from .constraints.colliders import BOX, PLANE, SPHERE
from .constraints.chain import ChainConstraints, path_walk
from .constraints.distance import DistanceConstraints
from .fields import ForceField
from .forces import Aerodynamics
from .integrators import INTEGRATORS, Springs, check_integrator
from .checks import count, positive, vec3
from .particles import GRAIN, SELF_COLLIDE

SOLVERS = ("jacobi", "gauss-seidel", "cg")

PALETTE = [(0.90, 0.62, 0.20), (0.25, 0.55, 0.85), (0.80, 0.30, 0.30), (0.35, 0.70, 0.40),
           (0.60, 0.45, 0.80), (0.85, 0.80, 0.35), (0.30, 0.75, 0.75), (0.75, 0.50, 0.60)]


@dataclass
class Handle:
    """What an add_* call made: its particles are world.positions()[start:start + count]."""

    name: str
    start: int
    count: int
    kind: str = "particles"
    color: tuple = (0.5, 0.5, 0.5)
    colors: np.ndarray = None           # (count, 3) per-particle colours, drawn instead
    label: str = None                   # drawn in the image's legend, in the body's colour
    constraints: list = field(default_factory=list)
    # Cloth and balloons (unified/build_cloth.py) fill these in:
    triangles: np.ndarray = None        # (m, 3) particle ids of the surface
    show_particles: bool = True         # meshes draw as surfaces unless this is True
    mesh: object = None                 # the TriangleMesh it was made from (rest shape)
    stretch: object = None              # its stretch group
    triangle_edges: np.ndarray = None   # (m, 3) each triangle's stretch edges (-1: none)
    tearing: object = None              # its Tearing group, if it can tear
    volume: object = None               # a balloon's VolumeConstraint
    # Fluids (unified/build_fluid.py) fill these in:
    fluid: object = None                # the scene's FluidDensity group
    color_by: str = None                # "speed", "density" or None: how the renderer colours it
    emitter: object = None              # its FluidEmitter; only emitter.emitted particles are out
    draw_radius: float = None           # [m] drawn particle radius (default the scene's r)
    # Rigid bodies (unified/build_rigid.py) fill these in:
    rigid: object = None                # the scene's ShapeMatching group
    rigid_body: int = None              # this body's index in it
    rigid_mesh: object = None           # its surface in the body frame (about its centre)
    rigid_flat: bool = False            # draw with flat faces (boxes) instead of smooth
    rod: object = None                  # a Cosserat rod's CosseratRods group
    # The material point phase (unified/mpm.py) fills these in:
    mpm: object = None                  # the scene's MaterialPoints group
    material: object = None             # its unified.NeoHookean / HerschelBulkley

    @property
    def released(self):
        """How many of its particles are out: all but those its emitter holds back yet."""
        return self.emitter.emitted if self.emitter else self.count

    def intact_triangles(self):
        """(m,) bool: the surface's triangles none of whose stretch edges has torn."""
        if self.tearing is None or not self.tearing.torn:
            return np.ones(len(self.triangles), dtype=bool)
        ok = np.append(self.stretch.active_mask(), True)    # index -1: not a stretch edge
        return ok[self.triangle_edges].all(axis=1)

    @property
    def indices(self):
        return np.arange(self.start, self.start + self.count)

    @property
    def slice(self):
        return slice(self.start, self.start + self.count)


def _material(friction, static_friction, restitution):
    friction = positive(friction, "friction", allow_zero=True)
    static = friction if static_friction is None else positive(
        static_friction, "static_friction", allow_zero=True)
    restitution = positive(restitution, "restitution", allow_zero=True)
    if restitution > 1:
        raise ValueError(f"restitution={restitution!r}: must be in [0, 1]")
    return dict(friction=friction, static_friction=static, restitution=restitution)


class Scene:
    """A simulation description. Units: SI (m, kg, s), y up.

    dt: frame time [s]; substeps: substeps per frame, or "auto" (each frame as many as keep
    the fastest particle within its radius per substep and an explicit integrator stable on
    the springs, at least 2: World.frame_substeps); iterations: solver passes per substep
    (default 2, or 4 in a scene with fluid: Jacobi density needs them to keep the compression
    of a still tank under 1 %);
    radius: particle radius r [m] (rest spacing 2r); gravity [m/s^2]; solver: "jacobi",
    "gauss-seidel" or "cg" (how scalar constraint groups are solved; contacts are always
    Jacobi); sor: over-relaxation factor omega of the Jacobi averaging, in (0, 2);
    damping: velocity damping [1/s]; friction / static_friction: particle-particle
    coefficients; particle_collisions: False leaves particle contacts (and the grid) out;
    stabilization_iterations: start-of-substep contact passes that remove overlaps without
    adding velocity; mass_scaling: contact mass ratio e^s per particle diameter of height,
    which lets piles stand with few iterations (0 turns it off; between grains, rigid bodies
    and rods only, and not in zero gravity); max_depenetration_speed [m/s]: how fast
    overlap already present at a substep's start may be pushed apart (between grains, half
    as fast: the contacts leave them a slop, constraints/contact.py);
    check_nan: a frame that produces NaN or Inf raises SimulationError.
    integrator: None (the position-based loop) or the name of a force integrator for a
    force-driven scene (integrators.py: "forward_euler", "symplectic_euler", "verlet",
    "rk4", "backward_euler", "newmark"), whose particles move under add_force fields and
    add_springs springs; newton_iterations: Newton steps per substep of the implicit ones.
    """

    def __init__(self, dt=1 / 60, substeps=4, iterations=None, radius=0.02,
                 gravity=(0.0, -9.81, 0.0), solver="gauss-seidel", sor=1.0, damping=0.0,
                 friction=0.3, static_friction=None, particle_collisions=True,
                 stabilization_iterations=2, mass_scaling=1.0, max_depenetration_speed=0.1,
                 check_nan=True, seed=None, integrator=None, newton_iterations=1,
                 name="scene"):
        # iterations: 2 by default, 4 once the scene has fluid (build_fluid.FLUID_ITERATIONS)
        self.iterations_given = iterations is not None
        iterations = 2 if iterations is None else iterations
        self.dt, self.substeps, self.iterations, self.radius = dt, substeps, iterations, radius
        self.gravity, self.solver, self.sor, self.damping = gravity, solver, sor, damping
        self.friction, self.static_friction = friction, static_friction
        self.particle_collisions = particle_collisions
        self.stabilization_iterations = stabilization_iterations
        self.mass_scaling = mass_scaling
        self.max_depenetration_speed = max_depenetration_speed
        self.check_nan, self.name = check_nan, name
        self.integrator, self.newton_iterations = integrator, newton_iterations
        self.force_fields, self.springs = [], []
        self.frame_observers = []
        self.rng = np.random.default_rng(runtime.seed() if seed is None else seed)
        self._validate_settings()
        self._x, self._v, self._inv_mass, self._phase = [], [], [], []
        self.count = 0
        self.handles = {}
        self.colliders = []
        self.groups = []
        self._fluid = None          # the FluidDensity group all fluid shares (build_fluid.py)
        self._rigid = None          # the ShapeMatching group all bodies share (build_rigid.py)
        self._rods = None           # the CosseratRods group all Cosserat rods share (build_rod.py)
        self._mpm = None            # the MaterialPoints group all MPM particles share (mpm.py)
        self._rod_drivers = None    # the RodDrivers group of the rods' turned ends
        self._sounds = None         # the RodSounds group of the sounding rods (sound.py)
        self.listener = None        # where the sound is heard (set_listener)

    def _validate_settings(self):
        self.dt = positive(self.dt, "dt")
        if not (isinstance(self.substeps, str) and self.substeps == "auto"):
            try:
                self.substeps = count(self.substeps, "substeps")
            except ValueError:
                raise ValueError(f"substeps={self.substeps!r}: expected an integer >= 1 or "
                                 f"'auto'") from None
        self.iterations = count(self.iterations, "iterations")
        self.radius = positive(self.radius, "radius")
        self.gravity = vec3(self.gravity, "gravity")
        if self.solver not in SOLVERS:
            raise ValueError(f"solver={self.solver!r}: expected one of {', '.join(SOLVERS)}")
        self.sor = positive(self.sor, "sor")
        if self.sor >= 2:
            raise ValueError(f"sor={self.sor!r}: the relaxation factor must be in (0, 2)")
        self.damping = positive(self.damping, "damping", allow_zero=True)
        self.contact_material = _material(self.friction, self.static_friction, 0.0)
        self.stabilization_iterations = count(self.stabilization_iterations,
                                               "stabilization_iterations", minimum=0)
        self.mass_scaling = positive(self.mass_scaling, "mass_scaling", allow_zero=True)
        self.max_depenetration_speed = positive(self.max_depenetration_speed,
                                                 "max_depenetration_speed")
        if self.integrator is not None:
            check_integrator(self.integrator)
        self.newton_iterations = count(self.newton_iterations, "newton_iterations")

    # ---------------------------------------------------------------- particles
    def add_particles(self, positions, velocities=None, mass=None, density=1000.0, name=None,
                      fixed=None, self_collide=True, color=None, kind="particles",
                      phase_flags=0):
        """Add particles at `positions` (n, 3) [m] with `velocities` (n, 3) [m/s].

        mass [kg]: scalar or (n,); default density [kg/m^3] times the particle's cube (2r)^3.
        fixed: indices (into these n) to pin in place (infinite mass).
        self_collide: False turns contacts between particles of this group off.
        """
        x = np.asarray(positions, dtype=float)
        if x.ndim != 2 or x.shape[1] != 3 or len(x) == 0:
            raise ValueError(f"positions: expected an array of shape (n, 3) with n >= 1, "
                             f"got shape {x.shape}")
        if not np.all(np.isfinite(x)):
            bad = np.argwhere(~np.isfinite(x))[0][0]
            raise ValueError(f"positions: row {bad} is not finite ({x[bad].tolist()})")
        n = len(x)
        v = np.zeros_like(x) if velocities is None else np.asarray(velocities, dtype=float)
        v = np.broadcast_to(v, x.shape).copy() if v.shape in ((3,), x.shape) else v
        if v.shape != x.shape or not np.all(np.isfinite(v)):
            raise ValueError(f"velocities: expected finite values of shape {x.shape} or (3,)")
        if mass is None:
            mass = positive(density, "density") * (2 * self.radius) ** 3
        m = np.asarray(mass, dtype=float)
        if m.ndim > 1 or m.size not in (1, n):
            raise ValueError(f"mass: expected a number or one per particle ({n} particles), "
                             f"got shape {m.shape}")
        m = np.broadcast_to(m.reshape(-1) if m.ndim else m, (n,)).copy()
        if not np.all(np.isfinite(m)) or np.any(m <= 0):
            raise ValueError(f"mass: must be finite and > 0 (got {m[~(np.isfinite(m) & (m > 0))][0]})")
        inv_mass = 1.0 / m
        if fixed is not None:
            fixed = np.atleast_1d(np.asarray(fixed))
            if fixed.dtype == bool:
                fixed = np.nonzero(fixed)[0]
            if fixed.size and (fixed.min() < 0 or fixed.max() >= n):
                raise ValueError(f"fixed: index {fixed[(fixed < 0) | (fixed >= n)][0]} out of "
                                 f"range [0, {n})")
            inv_mass[fixed.astype(int)] = 0.0
        name = self._unique(name or kind)
        gid = len(self.handles)
        flags = (SELF_COLLIDE if self_collide else 0) | phase_flags | \
            (GRAIN if kind == "particles" else 0)
        handle = Handle(name, self.count, n, kind, tuple(color or PALETTE[gid % len(PALETTE)]))
        self._x.append(x)
        self._v.append(v)
        self._inv_mass.append(inv_mass)
        self._phase.append(np.full(n, gid | flags, dtype=np.int64))
        self.count += n
        self.handles[name] = handle
        return handle

    def positions(self, handle):
        """The start positions (count, 3) [m] of a body added to this scene (its Handle or
        name): e.g. to give its particles colours by where they start (Handle.colors)."""
        h = self.handles[handle] if isinstance(handle, str) else handle
        x = np.concatenate(self._x)
        return x[h.start:h.start + h.count].copy()

    def add_particle_block(self, lower, upper, spacing=None, jitter=0.0, velocity=(0, 0, 0),
                           **kw):
        """Fill the box [lower, upper] [m] with particles on a grid of `spacing` (default 2r).

        jitter: random offset per particle, as a fraction of the spacing, in [0, 0.5).
        Other keywords as for add_particles.
        """
        lower, upper = vec3(lower, "lower"), vec3(upper, "upper")
        spacing = 2 * self.radius if spacing is None else positive(spacing, "spacing")
        jitter = positive(jitter, "jitter", allow_zero=True)
        if jitter >= 0.5:
            raise ValueError(f"jitter={jitter!r}: must be in [0, 0.5)")
        grid = geometry.block_lattice(lower, upper, spacing)
        if jitter:
            grid += self.rng.uniform(-jitter, jitter, grid.shape) * spacing
        return self.add_particles(grid, velocities=vec3(velocity, "velocity"), **kw)

    # ---------------------------------------------------------------- constraints
    def add_constraint(self, group):
        """Add a constraint group (any Constraint subclass, built-in or the user's own)."""
        if not isinstance(group, Constraint):
            raise ValueError(f"add_constraint: expected a Constraint, got {type(group).__name__}")
        indices = getattr(group, "indices", None)
        if indices is not None and np.size(indices):
            bad = indices[(indices < 0) | (indices >= self.count)]
            if bad.size:
                raise ValueError(f"{group.name}: particle index {bad[0]} out of range "
                                 f"[0, {self.count})")
        group.name = self._unique(group.name, taken=[g.name for g in self.groups])
        self.groups.append(group)
        return group

    def add_distance_constraints(self, pairs, rest=None, compliance=0.0, name="distance",
                                 drawn=False):
        """Keep each pair (i, j) of particle ids at `rest` [m] (default: the current distance).

        compliance [m/N]: 0 is inextensible. Pairs that form chains (no particle in more than
        two pairs, no loops) are solved directly, a whole chain per pass. drawn: draw each
        pair as a line (strings, links a viewer should see).
        """
        pairs = np.asarray(pairs)
        if pairs.ndim != 2 or pairs.shape[1] != 2 or not np.issubdtype(pairs.dtype, np.integer):
            raise ValueError(f"pairs: expected integer pairs of shape (m, 2), got {pairs.shape}")
        bad = pairs[(pairs < 0) | (pairs >= self.count)]
        if bad.size:
            raise ValueError(f"pairs: particle index {bad[0]} out of range [0, {self.count})")
        if np.any(pairs[:, 0] == pairs[:, 1]):
            raise ValueError(f"pairs: a pair joins particle {pairs[pairs[:, 0] == pairs[:, 1]][0, 0]}"
                             f" to itself")
        if rest is None:
            x = np.concatenate(self._x)
            rest = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
        rest = np.broadcast_to(np.asarray(rest, dtype=float), (len(pairs),))
        if not np.all(np.isfinite(rest)) or np.any(rest < 0):
            raise ValueError("rest: lengths must be finite and >= 0")
        # Pairs that form chains are solved directly (constraints/chain.py): exact per pass.
        walk = path_walk(pairs)
        if walk is None:
            group = DistanceConstraints(pairs, rest[:, None], compliance, name)
        else:
            group = ChainConstraints(pairs, rest[:, None], compliance, name, walk=walk)
        group.drawn = bool(drawn)
        return self.add_constraint(group)

    def add_chain(self, start, end, links=None, compliance=0.0, fixed="first", name="chain",
                  **kw):
        """A chain of particles from `start` to `end` [m] joined by distance constraints.

        links: number of particles (default: spaced 2r apart, touching); fixed: "first",
        "both", "none" or a list of particle indices in the chain.
        """
        start, end = vec3(start, "start"), vec3(end, "end")
        length = float(np.linalg.norm(end - start))
        if length < 2 * self.radius:
            raise ValueError(f"chain from {start.tolist()} to {end.tolist()} is shorter than "
                             f"one link (2r = {2 * self.radius})")
        n = int(round(length / (2 * self.radius))) + 1 if links is None else count(
            links, "links", minimum=2)
        pins = {"first": [0], "both": [0, n - 1], "none": []}.get(fixed, fixed)
        if isinstance(fixed, str) and fixed not in ("first", "both", "none"):
            raise ValueError(f"fixed={fixed!r}: expected 'first', 'both', 'none' or indices")
        pts = start + np.linspace(0.0, 1.0, n)[:, None] * (end - start)
        handle = self.add_particles(pts, fixed=pins, name=name, kind="chain", **kw)
        pairs = handle.start + np.stack([np.arange(n - 1), np.arange(1, n)], axis=1)
        # Solved directly along the chain (constraints/chain.py): links stay inextensible.
        rest = np.linalg.norm(pts[1:] - pts[:-1], axis=1)[:, None]
        handle.constraints.append(self.add_constraint(ChainConstraints(
            pairs, rest, compliance, f"{handle.name}.links")))
        return handle

    # ---------------------------------------------------------------- cloth and balloons
    def add_cloth(self, size=(1.0, 1.0), resolution=None, origin=(0.0, 0.0, 0.0), plane="xz",
                  **kw):
        """A rectangular cloth of `size` [m] spanning `plane` ("xz" lies flat, "xy" hangs like
        a flag, or two axis vectors) from its corner `origin`; `resolution` vertices per side
        (default: 2r apart). shear: "diagonal" (default) or "triangle". Other keywords as for
        add_cloth_mesh. Returns a Handle with .triangles and its constraint groups."""
        return build_cloth.add_cloth(self, size, resolution, origin, plane, **kw)

    def add_cloth_mesh(self, mesh, **kw):
        """Cloth on any triangle mesh (unified.geometry.TriangleMesh, e.g. load_obj(path)).

        density [kg/m^2] or mass [kg] (spread by vertex area); stretch_compliance [m/N];
        shear: "triangle" (strain-based) or None, shear_compliance [1/N]; bending:
        "dihedral" (Mueller et al. 2007), "isometric" (Bender et al. 2014) or None,
        bend_compliance; pinned: vertex ids or a function of the rest positions returning a
        bool per vertex; self_collide; tear_strain: edges stretched beyond this strain are
        removed during the run; velocity; name; color; show_particles.
        """
        return build_cloth.add_cloth_mesh(self, mesh, **kw)

    def add_balloon(self, mesh=None, center=(0.0, 1.0, 0.0), radius=0.25, subdivisions=3,
                    pressure=1.0, **kw):
        """A closed membrane (an icosphere of `radius` [m], or a closed `mesh`) filled with gas.
        pressure_model "target_volume" (the default): it holds pressure x its rest volume
        (Macklin et al. 2014, sec. 8.1), pressure a ratio or a function of time [s] such as
        unified.ramp(1.0, 1.5, 2.0), whatever the skin; "ideal_gas": pressure is the gas's
        overpressure [Pa] at the rest volume (p V = n R T, isothermal, against
        ambient_pressure, 101325 Pa by default), and the skin stretches until its tension
        balances it, so a stiffer skin inflates less. volume_compliance [m^3/N] (target
        volume only); tear_strain makes it burst. Other keywords as for add_cloth_mesh."""
        return build_cloth.add_balloon(self, mesh, center, radius, subdivisions, pressure, **kw)

    def add_aerodynamics(self, handle, wind=(0.0, 0.0, 0.0), drag=1.0, lift=0.5,
                         air_density=1.2):
        """Wind, drag and lift on the triangles of a cloth or balloon `handle` (forces.py):
        wind [m/s] a 3-vector or a function of time; drag, lift: coefficients."""
        if not isinstance(handle, Handle) or handle.triangles is None:
            raise ValueError(f"add_aerodynamics: {getattr(handle, 'name', handle)!r} has no "
                             f"triangles (use a cloth or balloon handle)")
        group = self.add_constraint(Aerodynamics(handle.triangles, wind, drag, lift,
                                                 air_density, f"{handle.name}.air"))
        handle.constraints.append(group)
        return group

    # ---------------------------------------------------------------- fluids
    def add_fluid_block(self, lower, upper, spacing=None, rest_density=1000.0, **kw):
        """Fill the box [lower, upper] [m] with fluid on a lattice of `spacing` (default 2r),
        rest_density [kg/m^3]. Options (shared by all fluid of a scene; build_fluid.py has the
        defaults): smoothing (kernel radius h in spacings), relaxation, solid_weight,
        artificial_pressure (k, n, dq), viscosity (XSPH c), vorticity (epsilon),
        cohesion, surface_tension; also velocity, jitter, inside (a function of the lattice
        positions (n, 3) returning which to keep, e.g. a ball), name, color, color_by
        ("speed", "density" or None), draw_scale (drawn radius in half spacings; about 1.5
        gives a smoother, blobby look). Returns a Handle (kind "fluid")."""
        return build_fluid.add_fluid_block(self, lower, upper, spacing,
                                           rest_density=rest_density, **kw)

    def add_fluid_emitter(self, position, direction=(0.0, -1.0, 0.0), speed=1.0, rate=None,
                          until=1.0, **kw):
        """A nozzle at `position` [m] releasing fluid along `direction` at `speed` [m/s]:
        a disc of `radius` [m] (default 2 spacings) of particles, `rate` particles/s (default
        a continuous stream), from `start` to `until` [s]. Fluid options as for
        add_fluid_block. Its particles exist from the start, parked until released."""
        return build_fluid.add_fluid_emitter(self, position, direction, speed, rate=rate,
                                             until=until, **kw)

    # ---------------------------------------------------------------- material points
    def add_mpm_block(self, lower, upper, material, density=1000.0, **kw):
        """Fill the box [lower, upper] [m] with a continuum of `material`
        (unified.NeoHookean, an elastic jelly; unified.HerschelBulkley, a foam, cream, paste
        or, with yield_stress 0, a viscous liquid) of `density` [kg/m^3], on a lattice of
        `spacing` (default 2r; all MPM of a scene shares it and one grid of 2 spacings).
        Options: velocity [m/s], angular_velocity [rad/s] (about the block's centre),
        inside (a function of the lattice positions (n, 3) returning which to keep), name,
        color. Advanced by MLS-MPM each substep (unified/constraints/material_point.py);
        it meets cloth, rigid bodies, rods, grains and fluid through the particle contacts
        and the colliders through its grid. Returns a Handle (kind "mpm")."""
        return mpm.add_mpm_block(self, lower, upper, material, density, **kw)

    def add_mpm_stream(self, position, material, direction=(0.0, -1.0, 0.0), speed=0.5,
                       **kw):
        """A nozzle at `position` [m] extruding `material` along `direction` at `speed`
        [m/s] (a piston: shaving cream, paint, honey): a disc of `radius` (default 2
        spacings), from `start` to `until` [s]; density, spacing, name, color as for
        add_mpm_block. Its particles exist from the start, riding up the nozzle."""
        return mpm.add_mpm_stream(self, position, material, direction, speed, **kw)

    # ---------------------------------------------------------------- rigid bodies
    def add_rigid(self, shape, position, rotation=None, density=None, mass=None, velocity=None,
                  angular_velocity=None, name=None, color=None):
        """A rigid body: `shape` (u.Box(size), u.Sphere(radius), u.Capsule(radius, length) or
        a closed TriangleMesh) filled with particles 2r apart, its centre of mass at
        `position` [m], turned by `rotation` (a quaternion (w, x, y, z) or a 3x3 matrix);
        density [kg/m^3] (default 1000) or mass [kg]; velocity [m/s], angular_velocity
        [rad/s]. Returns a Handle (kind "rigid"); World.rigid_transforms() gives its pose."""
        return build_rigid.add_rigid(self, shape, position, rotation, density, mass,
                                     velocity, angular_velocity, name, color)

    def set_rigid_sleeping(self, speed):
        """Freeze rigid bodies slower than `speed` [m/s] for 30 substeps until something
        pushes them (0, the default, turns sleeping off)."""
        build_rigid.rigid_group(self).sleep_speed = positive(speed, "speed", allow_zero=True)

    # ---------------------------------------------------------------- rods
    def add_rod(self, points, radius=0.01, density=1000.0, stretch_shear_compliance=0.0,
                bend_twist_compliance=1e-2, rest_shape="initial", fixed=None, clamp="none",
                **kw):
        """A rod through `points` (n >= 2, (n, 3) [m]; see unified.straight_rod and
        unified.helix): `radius` [m] and `density` [kg/m^3] for its mass and inertia;
        compliances per unit length 1 / (E A) [1/N] and 1 / (E I) [1/(N m^2)], or
        young_modulus / shear_modulus [Pa]; rest_shape "initial" or "straight"; fixed:
        particle ids to pin; clamp: "none", "first", "last" or "both" (pins the end particle
        and holds the rod's direction there); twist_end: a function of time giving the turn
        [rad] of the last end's clamp about the rod's axis; mode: "cosserat" (solved directly,
        a whole rod per pass: constraints/rod_direct.py) or "rope" (distance and bending
        springs only, no orientations); velocity [m/s] of all its particles; rotary_inertia:
        carry the segments' spin between substeps (the default, the paper's dynamics; False
        makes the orientations quasi-static, a drag that grows as steps shrink, see
        unified/constraints/rod.py); self_collide, name, color; sound: a unified.RodSound
        (its material, cross-section and damping) to hear the rod at the listener
        (set_listener; world.audio, unified/sound.py)."""
        return build_rod.add_rod(self, points, radius, density, stretch_shear_compliance,
                                 bend_twist_compliance, rest_shape, fixed, clamp, **kw)

    def add_sound(self, handle, sound, clamped=()):
        """Hear `handle` (a rod) with `sound` (unified.RodSound): add_rod(sound=...) calls
        this (clamped: the rod's clamped particles, counted from its first). All sounding
        rods share one RodSounds group; world.audio is their signal."""
        from .sound import RodSounds
        if self._sounds is None:
            self._sounds = self.add_constraint(RodSounds())
        self._sounds.add(handle, sound, clamped)

    def set_listener(self, position):
        """Where the sound is heard [m] (default: 2 m in front of the scene's centre, +z)."""
        self.listener = vec3(position, "listener")

    def on_frame(self, observer):
        """Call observer(world) after every frame (after its stats): for measuring what a
        run does as it goes, e.g. a splash's highest crown. It may keep what it measures in
        world.notes, a dict that starts empty; it must not move particles."""
        if not callable(observer):
            raise ValueError(f"on_frame({observer!r}): expected a function of the world")
        self.frame_observers.append(observer)

    # ---------------------------------------------------------------- forces
    def add_force(self, field):
        """A force field (unified.fields: Gravity, Wind, Drag, Vortex, Attractor, Turbulence,
        or a ForceField of your own) acting on every particle of a force-driven scene."""
        self._needs_integrator("add_force")
        if not isinstance(field, ForceField):
            raise ValueError(f"add_force: expected a ForceField, got {type(field).__name__}")
        self.force_fields.append(field)
        return field

    def add_springs(self, pairs, stiffness, damping=0.0, rest=None):
        """Damped springs between particle `pairs` (m, 2) of a force-driven scene: stiffness
        k [N/m], damping c [N s/m] (scalars or one per spring), rest lengths [m] (default:
        the current distances). f_i = (k (l - L) + c (v_j - v_i).n) n."""
        self._needs_integrator("add_springs")
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        if len(pairs) == 0 or pairs.min() < 0 or pairs.max() >= self.count:
            raise ValueError(f"springs: particle ids must lie in [0, {self.count})")
        if np.any(pairs[:, 0] == pairs[:, 1]):
            raise ValueError("springs: a spring joins a particle to itself")
        x = np.concatenate(self._x) if self._x else np.zeros((0, 3))
        if rest is None:
            rest = np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1)
        for what, value in (("stiffness", stiffness), ("damping", damping), ("rest", rest)):
            value = np.asarray(value, dtype=float)
            if not np.all(np.isfinite(value)) or np.any(value < 0):
                raise ValueError(f"springs: {what} must be finite and >= 0")
        springs = Springs(pairs, stiffness, damping, rest)
        self.springs.append(springs)
        return springs

    def _needs_integrator(self, what):
        if self.integrator is None:
            raise ValueError(f"{what}: forces move particles only in a force-driven scene; "
                             f"make it with Scene(integrator=...), one of "
                             f"{', '.join(INTEGRATORS)}")

    # ---------------------------------------------------------------- colliders
    def add_plane(self, point=(0, 0, 0), normal=(0, 1, 0), friction=0.5, static_friction=None,
                  restitution=0.0):
        """A static half-space: particles stay on the side `normal` points to."""
        point, normal = vec3(point, "point"), vec3(normal, "normal")
        length = np.linalg.norm(normal)
        if length < 1e-12:
            raise ValueError(f"normal={normal.tolist()}: must not be zero")
        return self._collider(PLANE, point, normal / length, 0.0,
                              _material(friction, static_friction, restitution))

    def add_box_container(self, lower, upper, friction=0.5, static_friction=None,
                          restitution=0.0, open_top=True):
        """A static box [lower, upper] [m] that keeps inside the particles that are inside."""
        lower, upper = vec3(lower, "lower"), vec3(upper, "upper")
        if np.any(upper - lower <= 2 * self.radius):
            raise ValueError(f"box container lower={lower.tolist()} upper={upper.tolist()}: "
                             f"each side must be longer than one particle (2r)")
        return self._collider(BOX, lower, upper, 1.0 if open_top else 0.0,
                              _material(friction, static_friction, restitution))

    def add_sphere_collider(self, center, radius, friction=0.5, static_friction=None,
                            restitution=0.0):
        """A static solid sphere [m]; particles stay outside it."""
        center = vec3(center, "center")
        return self._collider(SPHERE, center, np.zeros(3), positive(radius, "radius"),
                              _material(friction, static_friction, restitution))

    def _collider(self, kind, a, b, s, material):
        shape = dict(kind=kind, a=a, b=b, s=s, **material)
        self.colliders.append(shape)
        return shape

    # ---------------------------------------------------------------- build
    def _unique(self, name, taken=None):
        taken = self.handles if taken is None else taken
        base, k = name, 1
        while name in taken:
            k += 1
            name = f"{base}{k}"
        return name

    def bounds(self):
        """Axis-aligned bounds [m] of the particles and the bounded colliders."""
        pts = [np.concatenate(self._x)] if self._x else []
        for c in self.colliders:
            if c["kind"] == BOX:
                pts.append(np.stack([c["a"], c["b"]]))
            elif c["kind"] == SPHERE:
                pts.append(np.stack([c["a"] - c["s"], c["a"] + c["s"]]))
        pts = np.concatenate(pts) if pts else np.zeros((1, 3))
        return pts.min(axis=0), pts.max(axis=0)

    def build(self):
        """Check the scene, allocate its arrays and return a World."""
        self._validate_settings()
        if self.count == 0:
            raise ValueError("scene has no particles: add some before build()")
        from .world import World
        return World(self)

    def arrays(self):
        return (np.concatenate(self._x), np.concatenate(self._v),
                np.concatenate(self._inv_mass), np.concatenate(self._phase))

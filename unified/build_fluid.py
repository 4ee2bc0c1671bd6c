"""Building fluids into a Scene: blocks and emitters of particles flagged FLUID, and the one
FluidDensity group that all of a scene's fluid shares. Used by Scene.add_fluid_block /
add_fluid_emitter; nothing here runs during a step.

Defaults (documented in the README): spacing 2r, rest density 1000 kg/m^3, kernel radius
h = 2 spacings (about 33 neighbours at rest), relaxation 0.01, artificial pressure (k, n, dq)
= (0.1, 4, 0.2), XSPH viscosity 0.02, no vorticity confinement, no cohesion or surface
tension (the fluid_drop demo turns them on).
"""
import numpy as np

from .checks import positive, vec3
from .constraints.fluid import FluidDensity
from .emitter import FluidEmitter, disc_points
from .geometry import block_lattice
from .particles import FLUID

DEFAULTS = dict(rest_density=1000.0, smoothing=2.0, relaxation=0.01, solid_weight=1.0,
                artificial_pressure=(0.1, 4, 0.2), viscosity=0.02, vorticity=0.0,
                cohesion=0.0, surface_tension=0.0)
MAX_EMITTED = 5_000_000
FLUID_ITERATIONS = 4    # a scene's default iterations once it has fluid (see Scene)


def _options(scene, spacing, options):
    unknown = set(options) - set(DEFAULTS)
    if unknown:
        raise ValueError(f"unknown fluid option(s) {sorted(unknown)}; expected some of "
                         f"{sorted(DEFAULTS)}")
    spacing = 2 * scene.radius if spacing is None else positive(spacing, "spacing")
    opts = dict(DEFAULTS, **options)
    opts["rest_density"] = positive(opts["rest_density"], "rest_density")
    opts["smoothing"] = positive(opts["smoothing"], "smoothing")
    if opts["smoothing"] < 1.5:
        raise ValueError(f"smoothing={opts['smoothing']!r}: the kernel radius must span at "
                         f"least 1.5 spacings, or the density estimate has no neighbours")
    for key in ("relaxation", "solid_weight", "viscosity", "vorticity", "cohesion",
                "surface_tension"):
        opts[key] = positive(opts[key], key, allow_zero=True)
    if opts["viscosity"] > 1:
        raise ValueError(f"viscosity={opts['viscosity']!r}: XSPH c must be in [0, 1]")
    ap = opts["artificial_pressure"]
    try:
        k, n, dq = (float(v) for v in ap)
    except (TypeError, ValueError):
        raise ValueError(f"artificial_pressure={ap!r}: expected (k, n, dq)") from None
    if k < 0 or n <= 0 or not 0 < dq < 1:
        raise ValueError(f"artificial_pressure={ap!r}: need k >= 0, n > 0, 0 < dq < 1")
    opts["artificial_pressure"] = (k, n, dq)
    return spacing, opts


def fluid_group(scene, spacing, options):
    """The scene's FluidDensity group, made on first use; later fluids must agree with it."""
    group = getattr(scene, "_fluid", None)
    if group is not None and spacing is None:
        spacing = group.spacing
    spacing, opts = _options(scene, spacing, options)
    if group is None:
        group = FluidDensity(spacing, **opts)
        scene._fluid = scene.add_constraint(group)
        if not scene.iterations_given:
            scene.iterations = FLUID_ITERATIONS
        return group, spacing
    given = dict({k: opts[k] for k in options}, spacing=spacing)
    for key, value in given.items():
        if group.options[key] != value:
            raise ValueError(f"{key}={value!r}: all fluid in a scene shares one set of fluid "
                             f"options; the first fluid has {key}={group.options[key]!r}")
    return group, spacing


def add_fluid_block(scene, lower, upper, spacing=None, velocity=(0.0, 0.0, 0.0), jitter=0.0,
                    inside=None, name=None, color=None, color_by="speed", draw_scale=1.0,
                    **options):
    lower, upper = vec3(lower, "lower"), vec3(upper, "upper")
    group, spacing = fluid_group(scene, spacing, options)
    pts = block_lattice(lower, upper, spacing, "fluid block", inside)
    jitter = positive(jitter, "jitter", allow_zero=True)
    if jitter >= 0.5:
        raise ValueError(f"jitter={jitter!r}: must be in [0, 0.5)")
    if jitter:
        pts += scene.rng.uniform(-jitter, jitter, pts.shape) * spacing
    handle = scene.add_particles(pts, velocities=vec3(velocity, "velocity"),
                                 mass=group.rest_density * spacing ** 3, name=name or "fluid",
                                 self_collide=False, color=color or (0.2, 0.45, 0.85),
                                 kind="fluid", phase_flags=FLUID)
    return _fluid_handle(handle, group, color_by, draw_scale)


def _fluid_handle(handle, group, color_by, draw_scale):
    """draw_scale: drawn radius in half spacings; about 1.5 merges the particles into a
    smoother, blobby surface."""
    if color_by not in ("speed", "density", None):
        raise ValueError(f"color_by={color_by!r}: expected 'speed', 'density' or None")
    handle.fluid, handle.color_by = group, color_by
    handle.draw_radius = 0.5 * group.spacing * positive(draw_scale, "draw_scale")
    handle.constraints.append(group)
    return handle


def add_fluid_emitter(scene, position, direction=(0.0, -1.0, 0.0), speed=1.0, radius=None,
                      rate=None, until=1.0, start=0.0, spacing=None, name=None, color=None,
                      color_by="speed", draw_scale=1.0, **options):
    position, direction = vec3(position, "position"), vec3(direction, "direction")
    if np.linalg.norm(direction) < 1e-12:
        raise ValueError(f"direction={direction.tolist()}: must not be zero")
    speed = positive(speed, "speed")
    group, spacing = fluid_group(scene, spacing, options)
    radius = 2 * spacing if radius is None else positive(radius, "radius")
    disc = disc_points(position, direction, radius, spacing)
    start = positive(start, "start", allow_zero=True)
    until = positive(until, "until")
    if until <= start:
        raise ValueError(f"until={until!r}: must be later than start={start!r}")
    rate = len(disc) * speed / spacing if rate is None else positive(rate, "rate")
    interval = len(disc) / rate
    layers = int(np.floor((until - start) / interval + 1e-9)) + 1
    if layers * len(disc) > MAX_EMITTED:
        raise ValueError(f"emitter would release {layers * len(disc)} particles (> "
                         f"{MAX_EMITTED}); lower rate or until")
    mass = group.rest_density * spacing ** 3
    pts = np.repeat(position[None], layers * len(disc), axis=0)   # parked at build
    handle = scene.add_particles(pts, mass=mass, name=name or "emitter", self_collide=False,
                                 color=color or (0.2, 0.45, 0.85), kind="fluid",
                                 phase_flags=FLUID)
    emitter = FluidEmitter(handle.start, disc, position, direction, speed, interval, start,
                           layers, mass)
    emitter.name = f"{handle.name}.emitter"
    handle.emitter = scene.add_constraint(emitter)
    handle.constraints.append(emitter)
    return _fluid_handle(handle, group, color_by, draw_scale)

"""Building the material point phase into a Scene: blocks and streams of particles flagged
MPM, and the one MaterialPoints group (constraints/material_point.py) all of them share.
Used by Scene.add_mpm_block / add_mpm_stream; nothing here runs during a step.

Particles sit on a lattice of `spacing` (default 2r), two per grid cell along each axis
(the grid's dx is 2 spacings), each of mass density * spacing^3.
"""
import numpy as np

from .checks import positive, vec3
from .constraints.material_point import MaterialPoints
from .emitter import disc_points
from .geometry import block_lattice
from .materials import check_material
from .particles import MPM

MAX_STREAMED = 2_000_000


def mpm_group(scene, spacing):
    """The scene's MaterialPoints group, made on first use; later MPM must share its spacing."""
    group = getattr(scene, "_mpm", None)
    if group is None:
        spacing = 2 * scene.radius if spacing is None else positive(spacing, "spacing")
        group = scene._mpm = scene.add_constraint(MaterialPoints(spacing))
    elif spacing is not None and abs(positive(spacing, "spacing") - group.spacing) > 1e-12:
        raise ValueError(f"spacing={spacing!r}: all MPM particles of a scene share one grid; "
                         f"the first MPM block has spacing {group.spacing!r}")
    return group


def _handle(scene, group, pts, material, density, velocities, name, color, release=None,
            spin=(0.0, 0.0, 0.0)):
    handle = scene.add_particles(pts, velocities=velocities,
                                 mass=density * group.spacing ** 3, name=name or "mpm",
                                 self_collide=False, color=color or (0.93, 0.9, 0.82),
                                 kind="mpm", phase_flags=MPM)
    group.add(handle.start, handle.count, material, density, release, spin)
    handle.mpm, handle.material = group, material
    handle.draw_radius = 0.6 * group.spacing     # a little overlap: it reads as one body
    handle.constraints.append(group)
    return handle


def add_mpm_block(scene, lower, upper, material, density=1000.0, spacing=None,
                  velocity=(0.0, 0.0, 0.0), angular_velocity=(0.0, 0.0, 0.0), inside=None,
                  name=None, color=None):
    material = check_material(material)
    density = positive(density, "density")
    lower, upper = vec3(lower, "lower"), vec3(upper, "upper")
    group = mpm_group(scene, spacing)
    pts = block_lattice(lower, upper, group.spacing, "mpm block", inside)
    omega = vec3(angular_velocity, "angular_velocity")
    vel = vec3(velocity, "velocity") + np.cross(omega, pts - pts.mean(axis=0))
    return _handle(scene, group, pts, material, density, vel, name, color, spin=omega)


class Stream:
    """What a handle's `emitter` is for an MPM stream: `emitted`, the particles out so far
    (the renderer and the exporters draw and write only those), and its `nozzle`."""

    def __init__(self, group, release_times, nozzle):
        self.group, self.release_times = group, np.asarray(release_times)
        self.nozzle = nozzle        # (outlet, direction, radius): the renderer draws it

    @property
    def emitted(self):
        return int(np.searchsorted(self.release_times, self.group.time() + 1e-9,
                                   side="right"))


def add_mpm_stream(scene, position, material, direction=(0.0, -1.0, 0.0), speed=0.5,
                   radius=None, start=0.0, until=1.0, density=1000.0, spacing=None,
                   name=None, color=None):
    """Material squeezed from a nozzle: a disc of `radius` at `position` extrudes it along
    `direction` at `speed` from `start` to `until` [s], as a piston would. The particles
    exist from the start, riding up the nozzle until their turn comes."""
    material = check_material(material)
    density = positive(density, "density")
    position, direction = vec3(position, "position"), vec3(direction, "direction")
    if np.linalg.norm(direction) < 1e-12:
        raise ValueError(f"direction={direction.tolist()}: must not be zero")
    direction = direction / np.linalg.norm(direction)
    speed = positive(speed, "speed")
    start = positive(start, "start", allow_zero=True)
    until = positive(until, "until")
    if until <= start:
        raise ValueError(f"until={until!r}: must be later than start={start!r}")
    group = mpm_group(scene, spacing)
    s = group.spacing
    radius = 2 * s if radius is None else positive(radius, "radius")
    disc = disc_points(position, direction, radius, s)
    layers = int(np.floor((until - start) * speed / s + 1e-9)) + 1
    if layers * len(disc) > MAX_STREAMED:      # (a bound: the last layer is cut at until)
        raise ValueError(f"stream would release {layers * len(disc)} particles (> "
                         f"{MAX_STREAMED}); lower speed, radius or until")
    # Layer k leaves the nozzle at start + k s / speed; until then it rides upstream of it.
    # Each point of the disc leaves a fraction of a layer's time after the one before it
    # (golden-ratio steps), so the material does not leave in flat layers: those stay flat
    # in the flow and, where a thread stretches, part into rings its surface shows as beads.
    stagger = (np.arange(len(disc)) * 0.618034) % 1.0
    times = (start + (np.arange(layers)[:, None] + stagger[None]) * s / speed).reshape(-1)
    outlets = np.tile(disc, (layers, 1))
    keep = np.nonzero(times <= until + 1e-9)[0]
    order = keep[np.argsort(times[keep], kind="stable")]   # released in id order
    times, outlets = times[order], outlets[order]
    vel = speed * direction
    pts = outlets - vel * times[:, None]
    release = np.concatenate([times[:, None], outlets, np.broadcast_to(vel, outlets.shape)],
                             axis=1)
    handle = _handle(scene, group, pts, material, density, vel, name or "stream", color,
                     release)
    handle.emitter = Stream(group, times, (position, direction, radius))
    return handle

"""Honey poured from a nozzle 12 cm above a plate: the viscous thread buckles where it
lands and coils, laying loops on a growing mound (liquid rope coiling: Ribe 2004, Proc. R.
Soc. A 460, "Coiling of viscous jets"; Ribe, Habibi & Bonn 2012, Annu. Rev. Fluid Mech. 44);
a material point phase: a Newtonian liquid (Herschel-Bulkley with no yield stress).

A viscous thread falling onto a plate cannot pile straight down: compressed along its
length it buckles, and the buckled end turns round the axis, as honey does on toast. The
check asserts that the thread's end (the material just above the mound) stands off the
axis (a straight thread lands on it) and turns round it more than twice (world.notes,
measured each frame by _watch). At this resolution the thread thins under gravity to
about two grid cells across, the least MPM holds a thread with; the nozzle holds on to it
(constraints/material_point.py, NOZZLE), and the stream leaves in staggered, not flat,
layers (mpm.add_mpm_stream), which the thread would keep as beads."""
import numpy as np

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "honey"
description = "a thread of honey coiling as it lands on a plate (viscous liquid, MPM)"
frames = 240
camera = dict(position=(0.15, 0.13, 0.21), lookat=(0.0, 0.065, 0.0))   # the nozzle in view
NOZZLE = 0.008          # [m] the nozzle's radius


def build(radius=0.00125, viscosity=50.0, height=0.12, speed=0.1, substeps=1, **settings):
    """A nozzle of NOZZLE radius `height` m above the plate extrudes honey (1400 kg/m^3,
    `viscosity` Pa s: a thick honey) at `speed` m/s; its elastic moduli (far below a real
    liquid's bulk modulus) keep the explicit step near 25 substeps a frame."""
    scene = u.Scene(name=name, radius=radius, substeps=substeps, **settings)
    scene.add_plane(friction=0.8)
    honey = u.HerschelBulkley(yield_stress=0.0, consistency=viscosity, power=1.0, bulk=1e4,
                              shear=2e3)
    scene.add_mpm_stream((0.0, height, 0.0), honey, speed=speed, radius=NOZZLE, until=4.0,
                         density=1400.0, name="honey", color=(0.86, 0.56, 0.12))
    scene.on_frame(_watch)
    watch_energy(scene)      # the nozzle's work counted (check)
    return scene


def _watch(world):
    """Where the thread's end is: the released honey in a band one to three nozzle radii
    above the mound's top (the mound: the released honey below the 80th percentile height
    of what is within 3 cm of the plate). Keeps its distance from the axis and its
    azimuth each frame."""
    h = world.bodies["honey"]
    out = h.emitter.emitted
    x = world.positions("honey")[:out]
    low = x[x[:, 1] < 0.03]
    if len(low) < 50:
        return
    top = np.percentile(low[:, 1], 95)
    band = x[(x[:, 1] > top + NOZZLE) & (x[:, 1] < top + 3 * NOZZLE)]
    if len(band) < 5:
        return
    c = band[:, [0, 2]].mean(axis=0)
    notes = world.notes
    notes.setdefault("offset", []).append(float(np.hypot(*c)))
    notes.setdefault("azimuth", []).append(float(np.arctan2(c[1], c[0])))


def turns(notes):
    """The most turns the thread's end made round the axis in one direction at a stretch
    (a coil may reverse, as real honey's does now and then; at the defaults it turned 7.0
    times one way, on one machine, since the stream leaves in staggered, not flat, layers:
    flat ones had it net 0.97 turns after going 1.63 round one way), counting
    only frames where it stands off the axis by more than half the nozzle's radius (near the
    axis the azimuth is noise)."""
    off, az = np.array(notes.get("offset", [])), np.array(notes.get("azimuth", []))
    keep = off > 0.5 * NOZZLE
    if keep.sum() < 3:
        return 0.0
    angle = np.unwrap(az[keep])
    rise = angle - np.minimum.accumulate(angle)         # since the lowest angle so far
    fall = np.maximum.accumulate(angle) - angle
    return float(max(rise.max(), fall.max()) / (2 * np.pi))


def check(world):
    x = world.positions("honey")
    assert np.all(np.isfinite(x)), "NaN in the honey"
    assert x[:, 1].min() > -1e-3, "honey below the plate"
    assert_no_energy_gain(world)
    if world.time > 3.0:
        off = np.array(world.notes.get("offset", [0.0]))
        assert np.median(off) > 0.25 * NOZZLE, \
            f"the thread lands on the axis ({np.median(off) * 1000:.1f} mm off): it does not buckle"
        assert turns(world.notes) > 2.0, \
            f"the thread's end turned {turns(world.notes):.2f} times round the axis: no coil"

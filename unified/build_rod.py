"""Building rods into a Scene: Cosserat rods (a particle chain plus an orientation per
segment, constraints/rod.py) and cheap ropes (distance and bending springs, no orientations).
Used by Scene.add_rod; nothing here runs during a step.

Materials: `radius` [m] and `density` [kg/m^3] give each segment's mass and inertia. Stiffness
is either given as compliances per unit length, stretch_shear_compliance = 1 / (E A) [1/N]
and bend_twist_compliance = 1 / (E I) [1/(N m^2)] (twist gets 1 / (G J) with G = E / 3,
J = 2 I), or through young_modulus E and shear_modulus G [Pa], with A = pi r^2,
I = pi r^4 / 4, J = pi r^4 / 2; the constraints divide them by the segment length (XPBD).

Spacing rule: the particles are the polyline's points; rods collide through the shared
particle contacts with the scene's particle radius r, so keep segments about 2r long
(straight_rod and helix do by default): longer segments leave gaps another rod can slip
through at speed, shorter ones put neighbours inside each other. As everywhere, a particle
should move less than about r per substep. Checked in the rod_pile demo (40 rods falling up
to 2.7 m at 12 substeps): particles of different rods never came closer than 1.4 r (sampled
every 10 frames), and its check asserts more than r at the end.
"""
import numpy as np

from .checks import positive, vec3
from .constraints.chain import ChainConstraints
from .constraints.distance import DistanceConstraints
from .constraints.rod import (P_C, P_COUNT, P_L, P_OM, S_C, S_COUNT, S_FIX, S_L, S_Q, S_QP,
                              S_WI, CosseratRods, RodDrivers)
from . import quaternion
from .particles import ROD


def straight_rod(start, end, segments=None, spacing=None):
    """Points from `start` to `end` [m]: `segments` segments, or spaced about `spacing`."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    length = np.linalg.norm(end - start)
    if segments is None:
        if spacing is None or spacing <= 0:
            raise ValueError("straight_rod: give segments or a positive spacing")
        segments = max(1, int(round(length / spacing)))
    return start + np.linspace(0, 1, int(segments) + 1)[:, None] * (end - start)


def helix(center=(0, 0, 0), radius=0.1, pitch=0.05, turns=3.0, spacing=0.02, axis="y"):
    """Points on a helix about the y axis through `center`: `turns` turns of `radius` [m],
    rising `pitch` [m] per turn, about `spacing` [m] apart along the curve."""
    per_turn = np.hypot(2 * np.pi * radius, pitch)
    n = max(2, int(round(turns * per_turn / spacing)))
    t = np.linspace(0, 2 * np.pi * turns, n + 1)
    pts = np.stack([radius * np.cos(t), pitch * t / (2 * np.pi), radius * np.sin(t)], axis=1)
    return np.asarray(center, float) + pts


def _check_points(points, what):
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
        raise ValueError(f"{what}: expected at least two points of shape (n, 3), got "
                         f"{np.shape(points)}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{what}: point {np.argwhere(~np.isfinite(p))[0][0]} is not finite")
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    if np.any(seg < 1e-9):
        k = int(np.argmin(seg))
        raise ValueError(f"{what}: points {k} and {k + 1} coincide (a zero-length segment)")
    return p, seg


def frames(points):
    """An orientation per segment: d3 along the segment, d1 parallel-transported (no twist)."""
    t = np.diff(points, axis=0)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    d1 = np.cross(t[0], [1.0, 0.0, 0.0] if abs(t[0][0]) < 0.9 else [0.0, 1.0, 0.0])
    d1 /= np.linalg.norm(d1)
    quats = []
    for k in range(len(t)):
        if k:
            axis = np.cross(t[k - 1], t[k])
            s, c = np.linalg.norm(axis), np.dot(t[k - 1], t[k])
            if s > 1e-12:       # rotate d1 by the turn from t[k-1] to t[k]
                axis /= s
                ang = np.arctan2(s, c)
                d1 = (d1 * np.cos(ang) + np.cross(axis, d1) * np.sin(ang)
                      + axis * np.dot(axis, d1) * (1 - np.cos(ang)))
            d1 -= np.dot(d1, t[k]) * t[k]
            d1 /= np.linalg.norm(d1)
        quats.append(quaternion.from_rotation(np.column_stack([d1, np.cross(t[k], d1), t[k]])))
    return np.array(quats)


def _compliances(radius, stretch_shear, bend_twist, young, shear):
    area, inertia = np.pi * radius ** 2, np.pi * radius ** 4 / 4
    if young is not None:
        E = float(young)
        G = E / 3 if shear is None else float(shear)
        if E <= 0 or G <= 0:
            raise ValueError(f"young_modulus={young!r}, shear_modulus={shear!r}: must be > 0")
        return (1 / (G * area), 1 / (E * area)), (1 / (E * inertia), 1 / (E * inertia),
                                                  1 / (G * 2 * inertia))
    ss, bt = float(stretch_shear), float(bend_twist)
    if ss < 0 or bt < 0 or not np.isfinite(ss) or not np.isfinite(bt):
        raise ValueError("compliances must be finite and >= 0")
    # Given 1 / (E A) and 1 / (E I): shear and twist with G = E / 3, J = 2 I.
    return (3 * ss, ss), (bt, bt, 1.5 * bt)


def add_rod(scene, points, radius=0.01, density=1000.0, stretch_shear_compliance=0.0,
            bend_twist_compliance=1e-2, rest_shape="initial", fixed=None, clamp="none",
            young_modulus=None, shear_modulus=None, mode="cosserat", twist_end=None,
            self_collide=True, velocity=None, rotary_inertia=True, name="rod", color=None,
            sound=None):
    pts, seg_len = _check_points(points, name)
    from .sound import RodSound
    if sound is not None and not isinstance(sound, RodSound):
        raise ValueError(f"sound={sound!r}: expected a unified.RodSound(...) or None")
    radius = positive(radius, "radius")
    density = positive(density, "density")
    if rest_shape not in ("initial", "straight"):
        raise ValueError(f"rest_shape={rest_shape!r}: expected 'initial' or 'straight'")
    if mode not in ("cosserat", "rope"):
        raise ValueError(f"mode={mode!r}: expected 'cosserat' or 'rope'")
    ends = {"none": [], "first": [0], "last": [len(pts) - 1], "both": [0, len(pts) - 1]}
    if clamp not in ends:
        raise ValueError(f"clamp={clamp!r}: expected 'none', 'first', 'last' or 'both'")
    pins = sorted(set(ends[clamp]) | set(np.atleast_1d(fixed).astype(int).tolist()
                                         if fixed is not None else []))
    seg_mass = density * np.pi * radius ** 2 * seg_len
    mass = np.zeros(len(pts))
    mass[:-1] += seg_mass / 2
    mass[1:] += seg_mass / 2
    velocities = None if velocity is None else np.tile(vec3(velocity, "velocity"),
                                                       (len(pts), 1))
    handle = scene.add_particles(pts, velocities, mass=mass, fixed=pins or None, name=name,
                                 kind="rod", self_collide=self_collide, color=color,
                                 phase_flags=ROD)
    ids = handle.indices
    handle.draw_radius = radius
    if sound is not None:
        scene.add_sound(handle, sound, ends[clamp])
    shear_c, bend_c = _compliances(radius, stretch_shear_compliance, bend_twist_compliance,
                                   young_modulus, shear_modulus)
    if mode == "rope":
        pairs = np.stack([ids[:-1], ids[1:]], axis=1)
        handle.constraints.append(scene.add_constraint(ChainConstraints(    # solved directly
            pairs, seg_len[:, None], shear_c[1], f"{name}.stretch")))
        if len(pts) > 2:
            skip = np.stack([ids[:-2], ids[2:]], axis=1)
            rest = np.linalg.norm(pts[2:] - pts[:-2], axis=1) if rest_shape == "initial" \
                else seg_len[:-1] + seg_len[1:]
            # A skip spring's length change for a bend angle t is about l t^2 / 4: a soft
            # spring stands in for E I (an approximation; ropes are cheap, not accurate).
            handle.constraints.append(scene.add_constraint(DistanceConstraints(
                skip, rest[:, None], bend_c[0] * 100.0, f"{name}.bend")))
        return handle
    quats = frames(pts)
    inertia_perp = seg_mass * (3 * radius ** 2 + seg_len ** 2) / 12
    inertia_axis = seg_mass * radius ** 2 / 2
    rows = np.zeros((len(seg_len), S_COUNT))
    rows[:, S_L] = seg_len
    rows[:, S_Q:S_Q + 4] = rows[:, S_QP:S_QP + 4] = quats
    rows[:, S_WI] = rows[:, S_WI + 1] = 1 / inertia_perp
    rows[:, S_WI + 2] = 1 / inertia_axis
    rows[:, S_C], rows[:, S_C + 1] = shear_c
    pair_rows = np.zeros((len(seg_len) - 1, P_COUNT))
    lb = 0.5 * (seg_len[:-1] + seg_len[1:])
    pair_rows[:, P_L] = lb
    pair_rows[:, P_C:P_C + 3] = bend_c
    if rest_shape == "initial":
        rel = quaternion.multiply(quaternion.conjugate(quats[:-1]), quats[1:])
        rel *= np.where(rel[:, :1] < 0, -1.0, 1.0)     # the rest rotation with Re >= 0
        pair_rows[:, P_OM:P_OM + 3] = 2 / lb[:, None] * rel[:, 1:]
    seg_ids = np.stack([ids[:-1], ids[1:]], axis=1)
    # Clamped or driven ends get a clamp frame (constraints/rod.py): a fixed row of length 0
    # in the end segment's initial frame, joined to it by a pair of half its length.
    def frame(k):
        row = np.zeros(S_COUNT)
        row[S_Q:S_Q + 4] = row[S_QP:S_QP + 4] = quats[k]
        row[S_FIX] = 1.0
        joint = np.zeros(P_COUNT)
        joint[P_L] = 0.5 * seg_len[k]
        joint[P_C:P_C + 3] = bend_c
        return row, joint
    if 0 in ends[clamp]:
        row, joint = frame(0)
        rows, pair_rows = np.vstack([row, rows]), np.vstack([joint, pair_rows])
        seg_ids = np.vstack([[ids[0], ids[0]], seg_ids])
    if len(pts) - 1 in ends[clamp] or twist_end is not None:
        row, joint = frame(-1)
        rows, pair_rows = np.vstack([rows, row]), np.vstack([pair_rows, joint])
        seg_ids = np.vstack([seg_ids, [ids[-1], ids[-1]]])
    group = scene._rods
    if group is None:
        group = scene._rods = scene.add_constraint(CosseratRods(bool(rotary_inertia)))
    elif group.rotary_inertia != bool(rotary_inertia):
        raise ValueError(f"rotary_inertia={rotary_inertia!r}: all Cosserat rods of a scene "
                         f"share one group; an earlier rod has {group.rotary_inertia}")
    s0 = len(group.seg_rows)
    group.add_rod(name, seg_ids, rows, pair_rows)
    if twist_end is not None:
        if not callable(twist_end):
            raise ValueError("twist_end: expected a function of time [s] returning an angle")
        q0, axis = quats[-1], np.diff(pts, axis=0)[-1] / seg_len[-1]

        def drive(t, q0=q0, axis=axis):
            return quaternion.multiply(quaternion.about(axis, float(twist_end(t))), q0)
        if scene._rod_drivers is None:
            scene._rod_drivers = scene.add_constraint(RodDrivers(group))
        scene._rod_drivers.drivers.append((s0 + len(rows) - 1, drive))     # the end frame
    handle.rod = group
    handle.constraints.append(group)
    return handle

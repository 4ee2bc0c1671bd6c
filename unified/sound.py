"""Rods with sound: modal synthesis of each rod's vibration, radiated to a listener.

The model (after the modal sound of van den Doel & Pai 1998 and O'Brien et al. 2002, with the
rod as an Euler-Bernoulli / Saint-Venant frame as in Przemieniecki 1968):
- Modes, once at build: each sounding rod's rest polyline becomes a 3D frame of beam
  elements (nodes at its particles; stretch, bending in two planes and twist, from the
  sound material's E, G, density and cross-section, a solid rod or a tube); K phi = w^2 M phi
  (consistent mass) is solved with numpy; pinned particles are held in place, a clamp's
  end from turning too,
  the rigid-body modes and those outside the audible band are dropped. Mass-normalised
  modes: phi^T M phi = 1.
- Excitation, every substep: the rod's change of linear and angular momentum (its particles'
  velocities, gravity taken out) is the impulse and angular impulse the rest of the scene
  applied to it: its own constraints only move momentum inside it. That wrench becomes a
  force at the point of the rod's centre line that gives its torque (split between the two
  nearest particles). A slowly varying part (a string's pull, the floor under a rod at rest;
  an exponential average over AVERAGE seconds) is placed on its own, so a strike is placed
  where it lands. The force is held over the substep: a steady force bends, it does not ring.
  A strike lasts the sound's contact_time: each mode takes the sudden part weighted by the
  spectrum of a half-sine pulse that long (Hertzian impacts, Goldsmith 1960), so a soft
  striker rings the low modes and hardly the high ones.
- Synthesis: each mode q'' + 2 zeta w q' + w^2 q = phi . f (Rayleigh damping,
  zeta = alpha / (2 w) + beta w / 2: a decay rate of alpha / 2 + beta w^2 / 2 [1/s]),
  integrated exactly over each audio sample at 44.1 kHz (the force is constant in a substep).
- Radiation: each particle's share of the rod radiates as a compact dipole (a cylinder of
  radius a and length l pushing the air: twice its displaced mass), the far-field pressure
  p = rho_air a^2 l (r . da/dt) / (2 c r) at the listener [Pa] (1/r attenuation, cos theta
  directivity; only the motion across the rod: sliding along it pushes no air, so its
  stretch modes stay nearly silent), times 1 / sqrt(1 + (ka)^2) per mode (k = w / c: above
  ka = 1 the rod is no longer compact, and its efficiency stops growing with frequency),
  delayed by the rod's distance at rest / c. The modes move and turn with the rod (its
  best-fit rotation from rest, each frame), and the weights glide across each frame.
Left out: the air's damping and radiation load on the modes, sound between rods (no
scattering or occlusion), nonlinear vibration, the contact's true force history (a strike
is at least one substep long in the simulation; its shape is the half-sine above), forces
that cancel within a substep (a rod held by a clamp or a pin and pressed elsewhere: the
wrench sees their sum, so a plucked clamped rod is nearly silent; strikes on held rods
are heard where the clamp's reaction is slower than the strike), and the sound of
anything but rods.
"""
import numpy as np
import taichi as ti

from .constraints.base import Constraint
from .launch import kernel

AUDIO_RATE = 44100
AIR_DENSITY = 1.2           # [kg/m^3]
SPEED_OF_SOUND = 343.0      # [m/s]
AVERAGE = 0.02              # [s] the time scale of the slowly varying part of the wrench


class RodSound:
    """The sound of a rod: `scene.add_rod(..., sound=u.RodSound(...))`.

    young_modulus [Pa], density [kg/m^3] and poisson (0.33) of the sound's material (they
    may differ from the simulated rod's, which is often softer to keep the step cheap);
    radius [m] its outer radius (default: the rod's), wall [m] a tube's wall thickness
    (None: a solid rod); damping (alpha [1/s], beta [s]) of Rayleigh damping, each mode
    decaying at alpha / 2 + beta w^2 / 2 [1/s]; modes: the most modes kept (the lowest);
    band (low, high) [Hz] the frequencies kept; contact_time [s] how long a strike on it
    lasts (metal on metal about 0.1 ms, a wooden or rubber striker 0.5 to 2 ms): the
    longer, the less its upper modes ring."""

    def __init__(self, young_modulus=69e9, density=2700.0, radius=None, wall=None,
                 poisson=0.33, damping=(1.0, 2e-8), modes=24, band=(20.0, 16000.0),
                 contact_time=2e-4):
        from .checks import positive
        self.young_modulus = positive(young_modulus, "young_modulus")
        self.density = positive(density, "density")
        self.radius = None if radius is None else positive(radius, "radius")
        self.wall = None if wall is None else positive(wall, "wall")
        if self.wall is not None and self.radius is not None and self.wall >= self.radius:
            raise ValueError(f"wall={wall!r}: must be thinner than the radius {radius!r}")
        if not 0 <= float(poisson) < 0.5:
            raise ValueError(f"poisson={poisson!r}: expected a value in [0, 0.5)")
        self.poisson = float(poisson)
        alpha, beta = (float(v) for v in damping)
        if alpha < 0 or beta < 0 or not np.isfinite(alpha + beta):
            raise ValueError(f"damping={damping!r}: expected (alpha, beta) >= 0")
        self.damping = (alpha, beta)
        if isinstance(modes, bool) or not isinstance(modes, int) or modes < 1:
            raise ValueError(f"modes={modes!r}: expected an integer >= 1")
        self.modes = modes
        lo, hi = (float(v) for v in band)
        if not 0 <= lo < hi:
            raise ValueError(f"band={band!r}: expected (low, high) with 0 <= low < high [Hz]")
        self.band = (lo, hi)
        self.contact_time = positive(contact_time, "contact_time", allow_zero=True)

    def section(self, rod_radius):
        """(outer radius, area, second moment I, torsion constant J) [m, m^2, m^4, m^4]."""
        ro = self.radius or rod_radius
        ri = max(ro - self.wall, 0.0) if self.wall else 0.0
        area = np.pi * (ro ** 2 - ri ** 2)
        inertia = np.pi * (ro ** 4 - ri ** 4) / 4
        return ro, area, inertia, 2 * inertia


def _element(length, E, G, A, I, J, rho):
    """Stiffness and consistent mass (12 x 12) of a 3D beam element in its own frame
    (x along it): DOFs per node u, v, w, theta_x, theta_y, theta_z."""
    L = length
    k = np.zeros((12, 12))
    m = np.zeros((12, 12))
    ea, gj = E * A / L, G * J / L
    for a, b in ((0, 6), (3, 9)):
        s = ea if a == 0 else gj
        k[a, a] = k[b, b] = s
        k[a, b] = k[b, a] = -s
    # bending in the x-y plane (v, theta_z) and the x-z plane (w, -theta_y)
    c = E * I / L ** 3
    bend = c * np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                         [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
    mb = rho * A * L / 420 * np.array([[156, 22 * L, 54, -13 * L],
                                       [22 * L, 4 * L * L, 13 * L, -3 * L * L],
                                       [54, 13 * L, 156, -22 * L],
                                       [-13 * L, -3 * L * L, -22 * L, 4 * L * L]])
    for dofs, sign in (([1, 5, 7, 11], 1.0), ([2, 4, 8, 10], -1.0)):
        flip = np.diag([1.0, sign, 1.0, sign])
        k[np.ix_(dofs, dofs)] = flip @ bend @ flip
        m[np.ix_(dofs, dofs)] = flip @ mb @ flip
    mass = rho * A * L
    for a, b in ((0, 6),):
        m[a, a] = m[b, b] = mass / 3
        m[a, b] = m[b, a] = mass / 6
    polar = rho * J * L       # torsional inertia (J = polar moment for a round section)
    m[3, 3] = m[9, 9] = polar / 3
    m[3, 9] = m[9, 3] = polar / 6
    return k, m


def _frame_of(d):
    """A rotation whose first row is the unit vector d (the element's local x)."""
    x = d / np.linalg.norm(d)
    ref = np.array([0.0, 1.0, 0.0]) if abs(x[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    y = np.cross(ref, x)
    y /= np.linalg.norm(y)
    return np.array([x, y, np.cross(x, y)])


def rod_modes(points, sound, rod_radius, pinned=(), clamped=()):
    """Frequencies [Hz] (K,) and mass-normalised translational mode shapes (K, n, 3) of the
    rod whose rest centre line is `points` (n, 3): held in place at the particle ids
    `pinned` (free to turn), and also held from turning at `clamped`."""
    pts = np.asarray(points, float)
    n = len(pts)
    E, rho = sound.young_modulus, sound.density
    G = E / (2 * (1 + sound.poisson))
    _, A, I, J = sound.section(rod_radius)
    K = np.zeros((6 * n, 6 * n))
    M = np.zeros((6 * n, 6 * n))
    for e in range(n - 1):
        d = pts[e + 1] - pts[e]
        ke, me = _element(np.linalg.norm(d), E, G, A, I, J, rho)
        R = _frame_of(d)
        T = np.kron(np.eye(4), R)           # global -> local for the 12 DOFs
        idx = np.r_[6 * e:6 * e + 12]
        K[np.ix_(idx, idx)] += T.T @ ke @ T
        M[np.ix_(idx, idx)] += T.T @ me @ T
    free = np.ones(6 * n, bool)
    for c in pinned:
        free[6 * c:6 * c + 3] = False
    for c in clamped:
        free[6 * c:6 * c + 6] = False
    Kf, Mf = K[np.ix_(free, free)], M[np.ix_(free, free)]
    L = np.linalg.cholesky(Mf)
    Li = np.linalg.inv(L)
    w2, y = np.linalg.eigh(Li @ Kf @ Li.T)
    phi = Li.T @ y                          # phi^T M phi = 1
    freq = np.sqrt(np.maximum(w2, 0)) / (2 * np.pi)
    lo, hi = sound.band
    keep = np.nonzero((freq > max(lo, 1.0)) & (freq < hi))[0][:sound.modes]
    full = np.zeros((6 * n, len(keep)))
    full[free] = phi[:, keep]
    shapes = full.reshape(n, 6, -1)[:, :3, :].transpose(2, 0, 1)    # (K, n, 3)
    return freq[keep], shapes


def _best_rotations(rest, now, w):
    """The rotations (R, 3, 3) that best map rest offsets to current ones (Kabsch), for a
    stack of R point sets (R, n, 3) with weights (R, n)."""
    H = np.einsum("rn,rni,rnj->rij", w, rest, now)
    U, _, Vt = np.linalg.svd(H)
    V, Ut = np.swapaxes(Vt, 1, 2), np.swapaxes(U, 1, 2)
    D = np.ones((len(H), 3))
    D[:, 2] = np.sign(np.linalg.det(V @ Ut))
    return V @ (D[:, :, None] * Ut)


class _Rod:
    """One sounding rod's modes, decay rates and radiation weights."""

    def __init__(self, handle, sound, rest, mass, pinned, clamped):
        self.handle, self.sound = handle, sound
        self.rest, self.mass = rest, mass
        self.freq, self.shapes = rod_modes(rest, sound, handle.draw_radius, pinned, clamped)
        self.w = 2 * np.pi * self.freq
        alpha, beta = sound.damping
        self.sigma = alpha / 2 + beta * self.w ** 2 / 2          # decay rates [1/s]
        ro = sound.section(handle.draw_radius)[0]
        seg = np.linalg.norm(np.diff(rest, axis=0), axis=1)
        share = np.zeros(len(rest))
        share[:-1] += seg / 2
        share[1:] += seg / 2
        # p = rho_air a^2 l (r . jerk) / (2 c r): the dipole weight of each particle; once
        # ka > 1 the rod is no longer a compact source and its efficiency stops growing
        # with frequency: 1 / sqrt(1 + (ka)^2) per mode
        self.dipole = AIR_DENSITY * ro ** 2 * share / (2 * SPEED_OF_SOUND)
        self.efficiency = 1 / np.sqrt(1 + (self.w * ro / SPEED_OF_SOUND) ** 2)
        # a strike lasts contact_time: a half-sine pulse, whose spectrum (relative to its
        # impulse) weights each mode's share of the sudden force
        fT = self.freq * sound.contact_time
        with np.errstate(divide="ignore", invalid="ignore"):
            pulse = np.abs(np.cos(np.pi * fT) / (1 - (2 * fT) ** 2))
        self.contact = np.where(np.abs(2 * fT - 1) < 1e-9, np.pi / 4, pulse)


class RodAudio:
    """All sounding rods of a World, and the pressure signal at the listener (world.audio).

    Every substep a recorded kernel copies the rods' positions and velocities into a history
    (RodSounds); after each frame add_frame() turns the frame's history into samples.
    pressure() is the signal so far [Pa] at AUDIO_RATE, sample s at simulated time s / rate
    from the world's start (or its reset). The rods are held side by side, padded to the
    longest (R rods, N particles, K modes each): a frame is a few batched array operations."""

    def __init__(self, world, specs, listener):
        self.listener = np.asarray(listener, float)
        inv = world.particles.inv_mass.to_numpy()
        x0, v0 = world.particles.positions(), world.particles.velocities()
        self.rods = []
        for handle, sound, clamped in specs:
            ids = handle.indices
            mass = np.where(inv[ids] > 0, 1 / np.maximum(inv[ids], 1e-30), 0.0)
            pinned = np.nonzero(inv[ids] == 0)[0]
            self.rods.append(_Rod(handle, sound, x0[ids], mass, pinned, clamped))
        R = len(self.rods)
        N = max(r.handle.count for r in self.rods)
        K = max(max(len(r.w) for r in self.rods), 1)
        counts = [r.handle.count for r in self.rods]
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)
        # where each padded slot reads the history (a pad repeats its rod's last particle)
        self.slot = np.array([[starts[k] + min(i, counts[k] - 1) for i in range(N)]
                              for k in range(R)])
        real = np.array([[i < counts[k] for i in range(N)] for k in range(R)])
        self.mass = np.zeros((R, N))
        self.rest = np.zeros((R, N, 3))
        self.dipole = np.zeros((R, N))
        self.shapes = np.zeros((R, K, N, 3))
        self.w = np.full((R, K), 2 * np.pi * 1000.0)     # pads: silent modes (no force,
        self.sigma = np.ones((R, K))                      # no gain)
        self.efficiency = np.zeros((R, K))
        self.contact = np.zeros((R, K))
        for k, r in enumerate(self.rods):
            n, m = counts[k], len(r.w)
            self.mass[k, :n] = r.mass
            self.rest[k] = r.rest[np.minimum(np.arange(N), n - 1)]
            self.dipole[k, :n] = r.dipole
            self.shapes[k, :m, :n] = r.shapes
            self.w[k, :m], self.sigma[k, :m] = r.w, r.sigma
            self.efficiency[k, :m] = r.efficiency
            self.contact[k, :m] = r.contact
        self.mass *= real
        self._shapes_t = self.shapes.reshape(R, K, -1).transpose(0, 2, 1).copy()   # (R, 3N, K)
        total = np.maximum(self.mass.sum(1), 1e-30)
        self.rest_c = np.einsum("rn,rni->ri", self.mass, self.rest) / total[:, None]
        t = np.gradient(self.rest, axis=1)          # the centre line's direction at rest
        self.tangent = t / np.maximum(np.linalg.norm(t, axis=-1, keepdims=True), 1e-12)
        self.wd = np.sqrt(np.maximum(self.w ** 2 - self.sigma ** 2, 1e-12))
        self.lam = -self.sigma + 1j * self.wd
        self.q = np.zeros((R, K))
        self.qd = np.zeros((R, K))
        self.slow = None                    # the wrenches' slow part (R, 6)
        self._gain = None                   # the last frame's gains (R, K)
        # each rod's delay [samples]: its distance at rest / c (a delay that followed the
        # rod would jump a sample now and then, and click)
        self.delays = np.round(np.linalg.norm(self.listener - self.rest_c, axis=-1) /
                               SPEED_OF_SOUND * AUDIO_RATE).astype(int)
        self.v_last = v0[np.concatenate([r.handle.indices for r in self.rods])]
        self.t = 0.0                        # simulated time of the audio so far [s]
        self._chunks = []
        self._future = np.zeros(0)          # samples from the next one on (delayed parts)
        self.rate = AUDIO_RATE

    def modes(self):
        """{rod name: frequencies [Hz]} of the modes kept."""
        return {r.handle.name: r.freq.copy() for r in self.rods}

    def add_frame(self, x, v, h, gravity):
        """A frame of S substeps of length h: x, v (S, n, 3) the rods' particles (in the
        order of the rods) at the end of each substep. Appends the samples whose times
        fall in the frame."""
        S = len(x)
        if S == 0:
            return
        dv = v - np.concatenate([self.v_last[None], v[:-1]]) - np.asarray(gravity) * h
        self.v_last = v[-1]
        xs, dvs = x[:, self.slot], dv[:, self.slot]                    # (S, R, N, 3)
        m = self.mass[None, :, :, None]
        total = np.maximum(self.mass.sum(1), 1e-30)[None, :, None]
        c = (m * xs).sum(2) / total                                     # (S, R, 3)
        dp = m * dvs
        arm = xs - c[:, :, None]
        F = dp.sum(2) / h                                               # (S, R, 3)
        tau = _cross(arm, dp).sum(2) / h
        sF, sT = self._slow_part(F, tau, h)
        # the forces: slow and sudden parts placed apart, stacked along the substeps
        f = _place(np.concatenate([arm, arm]), np.concatenate([sF, F - sF]),
                   np.concatenate([sT, tau - sT]))                      # (2S, R, N, 3)
        Rot, gain = self._listen(xs[-1], c[-1])
        local = np.einsum("srnj,rji->rsni", f, Rot).reshape(len(Rot), 2 * S, -1)  # at rest
        Q = np.matmul(local, self._shapes_t).transpose(1, 0, 2)      # modal forces (2S, R, K)
        Q = Q[:S] + self.contact * Q[S:]        # the sudden part shaped by the contact time
        jerk, times = self._oscillate(Q, h, S)                          # (R, K, M)
        # the gains glide from the last frame's to this one's (a step would click)
        M = len(times)
        last = self._gain if self._gain is not None else gain
        glide = (np.arange(1, M + 1) / max(M, 1))[None, None]
        signals = np.einsum("rkm,rkm->rm", last[..., None] + (gain - last)[..., None] * glide,
                            jerk)
        self._gain = gain
        delays = self.delays
        need = int(delays.max()) + M
        if len(self._future) < need:
            self._future = np.pad(self._future, (0, need - len(self._future)))
        for k, d in enumerate(delays):
            self._future[d:d + M] += signals[k]
        self._chunks.append(self._future[:M].copy())
        self._future = self._future[M:]
        self.t += S * h

    def _slow_part(self, F, tau, h):
        """The slowly varying part of the wrenches (S, R, 3): an exponential average over
        AVERAGE s, y_j = y_j-1 + a (x_j - y_j-1), for all substeps at once."""
        S = len(F)
        a = min(h / AVERAGE, 1.0)
        x = np.concatenate([F, tau], axis=-1)                     # (S, R, 6)
        if self.slow is None:
            self.slow = x[0].copy()
        j = np.arange(S)
        W = np.tril(a * (1 - a) ** np.maximum(j[:, None] - j[None, :], 0))
        y = np.einsum("ji,irc->jrc", W, x) + ((1 - a) ** (j + 1))[:, None, None] * self.slow
        self.slow = y[-1]
        return y[..., :3], y[..., 3:]

    def _listen(self, x, c):
        """The rods' rotations from rest (R, 3, 3) and their modes' gains at the listener
        (R, K), at positions x (R, N, 3), centres c (R, 3)."""
        Rot = _best_rotations(self.rest - self.rest_c[:, None], x - c[:, None], self.mass)
        to = self.listener - x
        dist = np.maximum(np.linalg.norm(to, axis=-1), 0.05)
        weight = to / dist[..., None] * (self.dipole / dist)[..., None]   # (R, N, 3)
        local = np.einsum("rij,rni->rnj", Rot, weight)       # the weights in the rest frame
        # only motion across the rod pushes the air: sliding along it does not
        local -= (local * self.tangent).sum(-1, keepdims=True) * self.tangent
        gain = self.efficiency * np.einsum("rknj,rnj->rk", self.shapes, local)
        return Rot, gain

    def _oscillate(self, Q, h, S):
        """Every mode under a force constant in each substep (Q: (S, R, K)), integrated
        exactly: the modal jerk at the frame's sample times (R, K, M), and the times.

        Per substep j, u = q - Q / w^2 = Re(A_j e^(lam tau)) with lam = -sigma + i w_d and
        A_j = u0 - i (u0' + sigma u0) / w_d; the jerk is Re(lam^3 A_j e^(lam tau))."""
        t0 = self.t
        first = int(np.ceil(t0 * self.rate - 1e-9))
        last = int(np.ceil((t0 + S * h) * self.rate - 1e-9))
        times = np.arange(first, last) / self.rate - t0
        j, E = self._phasors(times, h, S)
        step = np.exp(self.lam * h)
        w2 = self.w ** 2
        A = np.empty((S,) + self.w.shape, complex)
        q, qd = self.q, self.qd
        for k in range(S):
            qs = Q[k] / w2
            u0 = q - qs
            A[k] = u0 - 1j * (qd + self.sigma * u0) / self.wd
            z = A[k] * step
            q, qd = qs + z.real, (self.lam * z).real
        self.q, self.qd = q, qd
        # single precision for the one big product: 16-bit audio needs no more
        jerk = (np.moveaxis(A.astype(np.complex64)[j], 0, -1) * E).real
        return jerk, times

    def _phasors(self, times, h, S):
        """Each sample's substep j (M,) and lam^3 e^(lam tau) (R, K, M), tau its time into
        that substep: the same every frame of a run (cached)."""
        j = np.minimum((times / h).astype(int), S - 1)
        tau = times - j * h
        key = (h, S, len(times), round(float(tau[0]) * self.rate * 1e6) if len(times) else 0)
        if getattr(self, "_cache", (None,))[0] != key:
            self._cache = (key, ((self.lam ** 3)[..., None] *
                                 np.exp(self.lam[..., None] * tau)).astype(np.complex64))
        return j, self._cache[1]

    def pressure(self, start=0.0):
        """The signal at the listener so far [Pa], float64, from time `start` [s] on."""
        p = np.concatenate(self._chunks) if self._chunks else np.zeros(0)
        if len(self._chunks) > 1:
            self._chunks = [p]
        return p[int(round(start * self.rate)):]


def _cross(a, b):
    """a x b over the last axis (numpy's cross is slow for small arrays)."""
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _place(arm, F, tau):
    """Forces F (..., 3) [N] at the points of each polyline (arm: (..., n, 3) offsets from
    its centre) whose lever arms best give torques tau (..., 3), each split between its
    segment's two ends: (..., n, 3) forces."""
    shape = arm.shape
    arm = arm.reshape(-1, shape[-2], 3)
    F, tau = F.reshape(-1, 3), tau.reshape(-1, 3)
    a, b = arm[:, :-1], arm[:, 1:]
    Fn = F[:, None]
    base = tau[:, None] - _cross(a, Fn)                  # left for s in [0, 1] along a -> b
    along = _cross(b - a, Fn)
    s = np.clip((base * along).sum(-1) / np.maximum((along * along).sum(-1), 1e-30), 0, 1)
    miss = ((base - s[..., None] * along) ** 2).sum(-1)
    rows = np.arange(len(F))
    k = np.argmin(miss, axis=1)
    sk = s[rows, k][:, None]
    out = np.zeros_like(arm)
    out[rows, k] = (1 - sk) * F
    out[rows, k + 1] += sk * F
    return out.reshape(shape)


@kernel
def _record(x: ti.types.ndarray(), v: ti.types.ndarray(), ids: ti.types.ndarray(),
            history: ti.types.ndarray(), row: ti.types.ndarray()):
    """history[row] = the rods' positions and velocities; row += 1 (up to the capacity).
    One thread: a few hundred copies cost less than waking the thread pool."""
    r = row[0]
    ti.loop_config(serialize=True)
    for k in range(ids.shape[0]):
        if r < history.shape[0]:
            i = ids[k]
            for c in ti.static(range(3)):
                history[r, k, c] = x[i][c]
                history[r, k, 3 + c] = v[i][c]
    row[0] = ti.min(r + 1, history.shape[0])


class RodSounds(Constraint):
    """The group that listens. Each substep one recorded kernel copies the sounding rods'
    particles into a history (so the substeps stay compiled, and nothing is read back
    then); after each frame (a frame observer) the history becomes the frame's samples."""

    name = "sound"
    captured = True

    def __init__(self):
        self.specs = []

    def add(self, handle, sound, clamped=()):
        """clamped: the rod's particle ids (from 0) whose turning is held (its clamps)."""
        self.specs.append((handle, sound, tuple(clamped)))

    def attach(self, world):
        from . import runtime
        ids = np.concatenate([h.indices for h, _, _ in self.specs])
        self.ids = ti.ndarray(ti.i32, len(ids))
        self.ids.from_numpy(ids.astype(np.int32))
        rows = max(world.MAX_SUBSTEPS, 4 * world.least_substeps())     # a frame's substeps
        self.history = ti.ndarray(runtime.real(), (rows, len(ids), 6))
        self.row = ti.ndarray(ti.i32, 1)
        world.observers.insert(0, self._after_frame)
        self.reset(world)

    def reset(self, world):
        listener = world.listener
        if listener is None:            # in front of the scene, 2 m out along +z
            lo, hi = world.bounds
            listener = 0.5 * (lo + hi) + np.array([0.0, 0.0, 2.0])
        world.audio = self.audio = RodAudio(world, self.specs, listener)
        self.row.fill(0)

    def end_substep(self, world, h):
        ps = world.particles
        _record(ps.x, ps.v, self.ids, self.history, self.row)

    def _after_frame(self, world):
        rows = int(self.row.to_numpy()[0])          # the frame's substeps
        if rows >= self.history.shape[0]:
            raise ValueError(f"sound: a frame of more than {rows} substeps; build the scene "
                             f"with the substeps it runs")
        hist = self.history.to_numpy()[:rows]
        self.row.fill(0)
        self.audio.add_frame(hist[..., :3], hist[..., 3:], world.dt / max(rows, 1),
                             world.gravity)

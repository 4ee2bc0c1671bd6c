"""Rods with sound (unified/sound.py): pitches against Euler-Bernoulli, decay against the
damping set, loudness against strike speed and distance, sound in sync with the strike."""
import numpy as np
import pytest

import unified as u
from unified import audio, demos

from conftest import run_cli

L, RO, WALL, E, RHO = 0.5, 0.0127, 0.0015, 69e9, 2700.0     # an aluminium chime tube


def _tube_speed():
    """sqrt(E I / (rho A)) [m^2/s] of the tube."""
    ri = RO - WALL
    area, inertia = np.pi * (RO ** 2 - ri ** 2), np.pi * (RO ** 4 - ri ** 4) / 4
    return np.sqrt(E * inertia / (RHO * area))


def _euler_bernoulli(beta_l):
    return beta_l ** 2 / (2 * np.pi * L ** 2) * _tube_speed()


def strike(speed=2.0, listener=(1.0, 0.75, 0.0), clamp="none", damping=(2.0, 0.0),
           frames=60, at=0.9):
    """A tube hanging in zero gravity (free-free, or clamped at its top) struck at height
    `at` by a 20 g ball at `speed` [m/s]: (world, pressure [Pa], the ball's handle)."""
    sound = u.RodSound(young_modulus=E, density=RHO, radius=RO, wall=WALL, damping=damping)
    scene = u.Scene(gravity=(0, 0, 0), radius=0.0125, substeps=20, iterations=2)
    points = u.straight_rod((0, 1, 0), (0, 1 - L, 0), segments=20)
    scene.add_rod(points, radius=RO, density=RHO * (1 - ((RO - WALL) / RO) ** 2),
                  young_modulus=1e9, clamp=clamp, sound=sound, name="tube")
    gap = 0.05          # the ball starts 5 cm from contact
    ball = scene.add_particles([[2 * 0.0125 + gap, at, 0.0]], velocities=[[-speed, 0, 0]],
                               mass=[0.02], name="ball")
    scene.set_listener(listener)
    world = scene.build()
    world.step(frames)
    return world, world.audio.pressure(), ball


def _peak_near(p, f, window=0.05):
    """The frequency of the spectrum's highest bin within f (1 +- window), and how far that
    bin stands above the spectrum's median."""
    spectrum = np.abs(np.fft.rfft(p * np.hanning(len(p))))
    freqs = np.fft.rfftfreq(len(p), 1 / audio_rate())
    near = (freqs > f * (1 - window)) & (freqs < f * (1 + window))
    k = np.argmax(np.where(near, spectrum, 0))
    return freqs[k], spectrum[k] / np.median(spectrum)


def audio_rate():
    from unified.sound import AUDIO_RATE
    return AUDIO_RATE


@pytest.mark.parametrize("clamp, roots", [("none", (4.730, 7.853)), ("first", (1.875, 4.694))])
def test_a_struck_tube_rings_at_its_euler_bernoulli_frequencies(clamp, roots):
    """Free-free (a chime) f_n = (beta_n L)^2 / (2 pi L^2) sqrt(E I / (rho A)) with
    beta L = 4.730, 7.853; clamped-free 1.875, 4.694: the spectrum peaks within 2% of each
    (measured: within 0.1%; the frame of 20 beam elements is that close)."""
    world, p, _ = strike(clamp=clamp, frames=60)
    assert np.abs(p).max() > 1e-4, "the strike made no sound"
    for beta_l in roots:
        f = _euler_bernoulli(beta_l)
        peak, prominence = _peak_near(p, f)
        assert abs(peak - f) / f < 0.02, (beta_l, peak, f)
        assert prominence > 30, (beta_l, prominence)        # a tone, not noise
    modes = world.audio.modes()["tube"]
    assert abs(modes[0] - _euler_bernoulli(roots[0])) / _euler_bernoulli(roots[0]) < 0.005


def test_a_mode_decays_at_the_damping_rate_set():
    """Rayleigh damping (alpha, 0): every mode's envelope decays as exp(-alpha t / 2).
    Measured on the first mode (a short-time spectrum at f1) over a second of ringing
    (measured 3.05 / s for 3.0)."""
    alpha = 6.0
    # struck at its middle (no spin), heard from 10 m along the strike: the tube drifts
    # off at 0.4 m/s, which from 1 m would add 0.4 / m to the decay rate as the 1 / r falls
    _, p, _ = strike(damping=(alpha, 0.0), frames=90, at=0.75, listener=(10.0, 0.75, 0.0))
    rate, f1 = audio_rate(), _euler_bernoulli(4.730)
    window = 4096
    starts = np.arange(int(0.2 * rate), len(p) - window, window // 2)
    t = (starts + window / 2) / rate
    k = int(round(f1 * window / rate))
    amps = [np.abs(np.fft.rfft(p[s:s + window] * np.hanning(window)))[k - 2:k + 3].max()
            for s in starts]
    slope = np.polyfit(t, np.log(amps), 1)[0]
    assert abs(-slope - alpha / 2) / (alpha / 2) < 0.10, (slope, alpha / 2)


def test_harder_strikes_are_louder_and_distance_halves_the_pressure():
    """A linear model: RMS grows about linearly with the impact speed; a listener twice as
    far (in the same direction) hears about half the pressure (1 / r)."""
    rms = [np.sqrt(np.mean(strike(speed=s, frames=40)[1] ** 2)) for s in (1.0, 2.0)]
    assert 1.6 < rms[1] / rms[0] < 2.4, rms
    near = strike(listener=(2.0, 0.75, 0.0), frames=40)[1]
    far = strike(listener=(4.0, 0.75, 0.0), frames=40)[1]
    ratio = np.abs(far).max() / np.abs(near).max()
    assert 0.45 < ratio < 0.55, ratio


def test_the_sound_of_a_strike_starts_within_a_frame_of_the_impact():
    world, p, ball = strike(frames=20)
    dt, rate = world.dt, audio_rate()
    # replay the ball to find the frame of the impact (its velocity turns)
    world2, _, ball2 = strike(frames=0)
    impact = None
    for f in range(20):
        world2.step()
        if world2.velocities("ball")[0, 0] > -1.0:
            impact = world2.time - dt / 2              # within this frame
            break
    assert impact is not None
    onset = np.argmax(np.abs(p) > 0.05 * np.abs(p).max()) / rate
    assert abs(onset - impact) < dt, (onset, impact)


def test_chimes_mp4_has_video_and_sound_of_the_same_length(tmp_path):
    video, wav = tmp_path / "chimes.mp4", tmp_path / "chimes.wav"
    r = run_cli("run", "chimes", "--headless", "--frames", 30, "--res", "160x96", "--video",
                video, "--audio", wav, "--check", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lengths = audio.durations(video)
    assert set(lengths) == {"video", "audio"}, lengths
    assert abs(lengths["video"] - 0.5) < 0.02 and abs(lengths["audio"] - 0.5) < 0.03, lengths
    samples, rate = audio.read_wav(wav)
    assert rate == 44100 and abs(len(samples) / rate - 0.5) < 1e-3
    r = run_cli("run", "chimes", "--headless", "--frames", 5, "--res", "160x96", "--video",
                tmp_path / "quiet.mp4", "--no-audio", cwd=tmp_path)
    assert r.returncode == 0 and set(audio.durations(tmp_path / "quiet.mp4")) == {"video"}
    r = run_cli("run", "chain", "--no-render", "--frames", 1, "--audio", tmp_path / "x.wav")
    assert r.returncode == 2 and "has no sound" in r.stderr


@pytest.mark.slow
def test_the_chimes_ring_over_their_default_run():
    """The whole default run (6 s): the gusts throw the clapper from tube to tube and the
    demo's check hears it (peak pressure above 1 mPa at the listener; a clapper the wind
    only pressed against one tube peaked at 0.2 mPa), and most seconds after the first
    bring a strike."""
    module = demos.find("chimes")
    world = module.build().build()
    world.step(module.frames)
    module.check(world)
    p = np.abs(world.audio.pressure())
    rate = world.audio.rate
    peaks = [p[int(s * rate):int((s + 1) * rate)].max() for s in range(1, 6)]
    assert sum(peak > 3e-4 for peak in peaks) >= 4, peaks

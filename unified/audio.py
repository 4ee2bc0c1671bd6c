"""Sound out: a WAV file with the standard library, and an audio track muxed into an MP4
with the ffmpeg that imageio-ffmpeg ships (no new dependency)."""
import subprocess
import wave
from pathlib import Path

import numpy as np

FULL_SCALE = 0.9        # a track's loudest sample, as a fraction of 16-bit full scale
QUIETEST = 1e-3         # [Pa] a quieter track is not amplified further (no hiss blown up)


def to_pcm(pressure, scale=None):
    """int16 samples of a pressure signal [Pa]: loudest sample at FULL_SCALE (or `scale`
    [1/Pa] given), silence stays silence. Returns (samples, scale)."""
    p = np.nan_to_num(np.asarray(pressure, float))
    if scale is None:
        scale = FULL_SCALE / max(float(np.abs(p).max(initial=0.0)), QUIETEST)
    return np.clip(np.round(p * scale * 32767), -32767, 32767).astype(np.int16), scale


def write_wav(path, pressure, rate):
    """Mono 16-bit WAV of `pressure` [Pa] at `rate` [Hz], normalised (to_pcm). Returns the
    scale [1/Pa] used, so a reader can get pascals back."""
    pcm, scale = to_pcm(pressure)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(int(rate))
        w.writeframes(pcm.tobytes())
    return scale


def read_wav(path):
    """(samples float in [-1, 1], rate) of a mono 16-bit WAV."""
    with wave.open(str(path), "rb") as w:
        data = np.frombuffer(w.readframes(w.getnframes()), np.int16)
        return data.astype(float) / 32767, w.getframerate()


def mux(video, wav, out=None):
    """Put `wav` into the MP4 `video` as an AAC track (the video stream copied, not
    re-encoded), replacing `video` unless `out` is given; the longer stream is cut to the
    shorter. Raises RuntimeError with ffmpeg's last line if it fails."""
    import imageio_ffmpeg
    video = Path(video)
    target = Path(out) if out else video.with_name(video.stem + ".muxing.mp4")
    cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-loglevel", "error", "-i", str(video),
           "-i", str(wav), "-map", "0:v:0", "-map", "1:a:0", "-c:v", "copy", "-c:a", "aac",
           "-b:a", "160k", "-shortest", "-movflags", "+faststart", str(target)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        target.unlink(missing_ok=True)
        raise RuntimeError(f"could not add the sound to {video}: "
                           f"{lines[-1] if lines else 'ffmpeg failed'}")
    if not out:
        target.replace(video)
    return Path(out) if out else video


def durations(path):
    """{'video': seconds, 'audio': seconds} of each stream a media file has, measured by
    decoding it: the video's frames counted, the audio's samples."""
    import imageio_ffmpeg
    found = {}
    try:
        frames, secs = imageio_ffmpeg.count_frames_and_secs(str(path))
        if frames:
            found["video"] = float(secs)
    except (RuntimeError, OSError):
        pass
    proc = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(path),
                           "-map", "0:a:0", "-f", "s16le", "-ac", "1", "-ar", "44100", "-"],
                          capture_output=True)
    if proc.returncode == 0 and proc.stdout:
        found["audio"] = len(proc.stdout) / 2 / 44100
    return found

"""Frames to PNG files, MP4 or GIF through imageio, safe on interruption.

MP4 is written as fragmented MP4 (moov atom first, one fragment per keyframe), so a capture
cut short, even by a kill, leaves a playable file of the frames done; on Ctrl-C or an
exception the writer is closed normally. GIF frames are kept and written on close.
"""
import contextlib
import os
import signal
import threading
from pathlib import Path

import numpy as np

VIDEO_EXTS = (".mp4", ".gif")


def check_output(out_dir=None, video=None):
    """Raise ValueError naming the path if a capture could not be written there."""
    if out_dir is not None:
        p = Path(out_dir)
        try:
            p.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise ValueError(f"--out {out_dir}: cannot create folder ({e.strerror})") from None
        if not os.access(p, os.W_OK):
            raise ValueError(f"--out {out_dir}: folder is not writable")
    if video is not None:
        v = Path(video)
        if v.is_dir():
            raise ValueError(f"--video {video}: is a folder; give a file name (.mp4 or .gif)")
        if v.suffix.lower() not in VIDEO_EXTS:
            raise ValueError(f"--video {video}: the file must end in .mp4 or .gif")
        parent = v.parent if str(v.parent) else Path(".")
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise ValueError(f"--video {video}: cannot create folder ({e.strerror})") from None
        if not os.access(parent, os.W_OK) or (v.exists() and not os.access(v, os.W_OK)):
            raise ValueError(f"--video {video}: not writable")


@contextlib.contextmanager
def deferred_interrupts():
    """Ctrl-C (SIGINT) and SIGTERM that arrive inside the block take effect at its end, as
    KeyboardInterrupt: a frame is never half piped to ffmpeg (an interrupt there made
    imageio kill ffmpeg and leave an unplayable file), and the stats line goes with it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got = []
    signals = (signal.SIGINT, signal.SIGTERM)
    previous = {sig: signal.signal(sig, lambda sig, frame: got.append(sig)) for sig in signals}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if got:
        raise KeyboardInterrupt


class FrameSink:
    """Writes each frame to out_dir/frame_00000.png ... and/or a video file."""

    def __init__(self, out_dir=None, video=None, fps=30):
        check_output(out_dir, video)
        self.out_dir = Path(out_dir) if out_dir else None
        self.video, self.fps, self.count = video, fps, 0
        self._writer, self._gif = None, None
        if video and video.lower().endswith(".gif"):
            self._gif = []
        elif video:
            import imageio.v2 as iio2
            # A keyframe every half second, each starting a fragment, and every packet flushed
            # to the disk: a capture killed outright (ffmpeg too) keeps all but its last
            # second or so (the encoder's lookahead) playable.
            self._writer = iio2.get_writer(
                video, fps=fps, codec="libx264", quality=7, macro_block_size=2,
                pixelformat="yuv420p",
                output_params=["-movflags", "frag_keyframe+empty_moov+default_base_moof",
                               "-g", str(max(1, fps // 2)), "-flush_packets", "1"],
                ffmpeg_log_level="error")

    def write(self, image):
        import imageio.v3 as iio
        if self.out_dir is not None:
            iio.imwrite(self.out_dir / f"frame_{self.count:05d}.png", image)
        if self._writer is not None:
            self._writer.append_data(image)
        if self._gif is not None:
            self._gif.append(image)
        self.count += 1

    def close(self):
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        if self._gif:
            import imageio.v3 as iio
            iio.imwrite(self.video, np.stack(self._gif), duration=1000.0 / self.fps, loop=0)
            self._gif = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

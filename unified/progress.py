"""Progress of captures, batches, sweeps and the report, on stderr.

On a terminal: a rich progress bar (rich comes with Taichi) with the count, the rate,
elapsed time and ETA, and notes printed above it. Elsewhere (logs, CI, a pipe): a plain line
every 10%, `frames 12/100 [###......] 4.1 frames/s ETA 21s`, and notes as lines. Either way
close() ends with a summary, `frames: 100 in 24.3 s (4.1 frames/s)`.
"""
import sys
import time


class Progress:
    def __init__(self, total, label="frames", stream=None, width=28):
        self.total, self.label, self.width = max(int(total), 1), label, width
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.t0, self.done, self._last_decile = time.perf_counter(), 0, -1
        self._rich = None
        if self.tty:
            self._rich = _rich_bar(self.stream, label, self.total)

    def _rate(self):
        elapsed = time.perf_counter() - self.t0
        return elapsed, (self.done / elapsed if elapsed > 0 else 0.0)

    def update(self, done):
        self.done = done
        elapsed, rate = self._rate()
        if self._rich is not None:
            bar, task = self._rich
            bar.update(task, completed=done, rate=f"{rate:.1f} {self.label}/s")
            return
        eta = (self.total - done) / rate if rate > 0 else float("inf")
        filled = int(self.width * done / self.total)
        line = (f"{self.label} {done}/{self.total} [{'#' * filled}{'.' * (self.width - filled)}]"
                f" {rate:.1f} {self.label}/s ETA {eta:.0f}s" if eta != float("inf") else
                f"{self.label} {done}/{self.total}")
        if self.tty:
            self.stream.write("\r" + line)
            self.stream.flush()
        elif done * 10 // self.total != self._last_decile:
            self._last_decile = done * 10 // self.total
            self.stream.write(line + "\n")
            self.stream.flush()

    def note(self, text):
        """A line of its own, above the bar on a terminal."""
        if self._rich is not None:
            self._rich[0].console.print(text, markup=False, highlight=False)
        else:
            self.stream.write(text + "\n")
            self.stream.flush()

    def close(self):
        """Stop the bar and print the summary line (once)."""
        if self.t0 is None:
            return
        elapsed, rate = self._rate()
        self.t0 = None
        if self._rich is not None:
            self._rich[0].stop()
        elif self.tty:
            self.stream.write("\n")
        self.stream.write(f"{self.label}: {self.done} in {elapsed:.1f} s "
                          f"({rate:.1f} {self.label}/s)\n")
        self.stream.flush()


def _rich_bar(stream, label, total):
    try:
        from rich.console import Console
        from rich.progress import (BarColumn, MofNCompleteColumn, Progress as RichProgress,
                                   TextColumn, TimeElapsedColumn, TimeRemainingColumn)
    except ImportError:
        return None
    bar = RichProgress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                       TextColumn("{task.fields[rate]}"), TimeElapsedColumn(),
                       TextColumn("ETA"), TimeRemainingColumn(),
                       console=Console(file=stream, force_terminal=True),
                       redirect_stdout=False, redirect_stderr=False)
    task = bar.add_task(label, total=total, rate="")
    bar.start()
    return bar, task

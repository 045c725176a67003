"""The progress bar of the long-running commands (sim, sweep, run, play), on stderr."""

from __future__ import annotations

import sys
import time


def progress_printer(total_s, stream=sys.stderr, label="sim"):
    """A ``show(t_s, wall_s)`` callback that draws ``label [####----] t/total s  r x real time``:
    redrawn in place on a terminal, else one line at most every 10 s (and at the end)."""
    tty = stream.isatty()
    last = [0.0]

    def show(t_s, wall_s):
        now = time.monotonic()
        if not tty and t_s < total_s and now - last[0] < 10.0:
            return
        last[0] = now
        frac = min(max(t_s / total_s, 0.0), 1.0) if total_s > 0 else 1.0
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        rtf = t_s / wall_s if wall_s > 0 else 0.0
        end = "\n" if (t_s >= total_s or not tty) else ""
        stream.write(f"\r{label} [{bar}] {t_s:6.1f}/{total_s:.0f} s  {rtf:5.1f}x real time{end}")
        stream.flush()

    return show

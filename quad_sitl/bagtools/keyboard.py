"""Pause/resume for ``quad-sitl play``: the space bar toggles when stdin is a terminal.

:class:`PauseControl` holds the paused flag; :meth:`PauseControl.start` puts a terminal stdin in
cbreak mode (no echo, one key at a time; restored by :meth:`close`) and reads keys on a daemon
thread. Without a terminal (a pipe, a test, a service) there is no keyboard: ``start_paused``
then stays paused until :meth:`toggle` (or Ctrl-C / SIGTERM through ``stop``).
"""

from __future__ import annotations

import os
import sys
import threading
import time


class PauseControl:
    """A paused flag that the space bar (or :meth:`toggle`) flips.

    Args:
        paused: start paused.
        stop: a threading.Event that ends any wait (the player's stop signal).
        stdin: the input stream (default sys.stdin).
        out: where "paused"/"resumed" is said (default sys.stdout).
    """

    def __init__(self, paused=False, stop=None, stdin=None, out=None):
        self._resumed = threading.Event()
        if not paused:
            self._resumed.set()
        self._stop = stop or threading.Event()
        self._stdin = stdin if stdin is not None else sys.stdin
        self._out = out or sys.stdout
        self._saved = None
        self._thread = None
        try:
            self.interactive = bool(self._stdin.isatty())
        except (AttributeError, ValueError):
            self.interactive = False

    @property
    def paused(self) -> bool:
        return not self._resumed.is_set()

    def toggle(self) -> None:
        if self._resumed.is_set():
            self._resumed.clear()
            print("quad-sitl play: paused (space: resume)", file=self._out, flush=True)
        else:
            self._resumed.set()
            print("quad-sitl play: resumed", file=self._out, flush=True)

    def wait_resumed(self) -> float:
        """Block while paused (or until stop); return the seconds spent waiting."""
        t0 = time.monotonic()
        while not self._resumed.is_set() and not self._stop.is_set():
            self._resumed.wait(0.05)
        return time.monotonic() - t0

    def start(self) -> None:
        """Read the keyboard if stdin is a terminal (otherwise nothing)."""
        if not self.interactive:
            return
        try:
            import termios
            import tty

            fd = self._stdin.fileno()
            self._saved = termios.tcgetattr(fd)
            tty.setcbreak(fd)
        except Exception:  # noqa: BLE001 - no terminal control here: no keyboard toggle
            self.interactive = False
            return
        self._thread = threading.Thread(target=self._read_keys, args=(fd,), daemon=True)
        self._thread.start()

    def _read_keys(self, fd) -> None:
        import select

        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([fd], [], [], 0.1)
                if not ready:
                    continue
                key = os.read(fd, 1)
            except (OSError, ValueError):  # the terminal went away
                return
            if not key:
                return
            if key == b" ":
                self.toggle()

    def close(self) -> None:
        """Restore the terminal."""
        if self._saved is not None:
            import termios

            try:
                termios.tcsetattr(self._stdin.fileno(), termios.TCSADRAIN, self._saved)
            except Exception:  # noqa: BLE001 - terminal gone
                pass
            self._saved = None

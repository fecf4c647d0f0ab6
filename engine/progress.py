"""A progress line on stderr: one updating line on a terminal, a line every few seconds otherwise."""

from __future__ import annotations

import sys
import time


class Progress:
    """`update(done, extra)` while a step runs, `finish(extra)` at its end; silent when `enabled` is False.

    On a terminal the line is rewritten in place (carriage return); in a log file (not a
    tty) a new line is written at most every `every` seconds, so logs stay short.
    """

    def __init__(self, label: str, total: int, enabled: bool = True, stream=None, every: float = 2.0):
        self.label, self.total = label, max(1, int(total))
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every = 0.2 if self.tty else every
        self.started = time.monotonic()
        self._last = 0.0
        self.shown = False     # a line was written (finish(quiet_if_unshown=True) says nothing otherwise)

    def _line(self, done: int, extra: str) -> str:
        elapsed = time.monotonic() - self.started
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - done) / rate if rate > 0 else 0.0
        return (f"{self.label}: {done}/{self.total} ({100 * done / self.total:.0f}%) {rate:.1f}/s "
                f"{elapsed:.0f}s elapsed, ~{eta:.0f}s left{'; ' + extra if extra else ''}")

    def update(self, done: int, extra: str = "") -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self._last < self.every and done < self.total:
            return
        self._last = now
        self.shown = True
        if self.tty:
            self.stream.write("\r\033[K" + self._line(done, extra))
        else:
            self.stream.write(self._line(done, extra) + "\n")
        self.stream.flush()

    def clear(self) -> None:
        """Erase the terminal line before something else is written there; the next update redraws it."""
        if self.enabled and self.tty and self.shown:
            self.stream.write("\r\033[K")
            self.stream.flush()
            self._last = 0.0

    def finish(self, extra: str = "", quiet_if_unshown: bool = False) -> float:
        """End the line; returns the seconds the step took. `quiet_if_unshown`: no line when none was shown."""
        elapsed = time.monotonic() - self.started
        if self.enabled and (self.shown or not quiet_if_unshown):
            text = f"{self.label}: done in {elapsed:.1f}s{'; ' + extra if extra else ''}"
            self.stream.write(("\r\033[K" if self.tty else "") + text + "\n")
            self.stream.flush()
        return elapsed

"""The progress line of `facegraph run`: frames the sources have emitted of the frames they will emit.

Shown only when every source knows its length (`Source.total()`: a video, images, a counted
sine); a camera or a network source has none. Uses engine/progress.py's Progress: on a terminal
one line rewritten in place, in a log a line every `every` seconds.
"""

from __future__ import annotations

import logging
import sys
import time

from facegraph.engine.node import Source
from facegraph.engine.progress import Progress


class RunProgress:
    """`tick()` from the runtime's wait loop, `finish(exit_code)` after it; also a logging filter that
    erases the terminal line before a log record is written over it."""

    def __init__(self, runners, stream=None, every: float = 5.0):
        self.stats = [r.stats for r in runners if isinstance(r.node, Source)]
        totals = [r.node.total() for r in runners if isinstance(r.node, Source)]
        self.active = bool(totals) and all(t is not None for t in totals)
        # in a log this class spaces the lines (Progress's own throttle would skip one now and then)
        self.progress = Progress("frames", sum(totals) if self.active else 1, enabled=self.active,
                                 stream=stream or sys.stderr, every=0.0)
        self.done = -1
        self.every = every
        self.next_line = self.progress.started + every   # in a log: no line before `every` s, not even at 100 %

    def tick(self) -> None:
        if not self.active:
            return
        done = sum(s.packets_out for s in self.stats)   # read from another thread: an int, never torn
        if done == self.done:
            return
        if not self.progress.tty:
            now = time.monotonic()
            if now < self.next_line:
                return
            self.next_line = now + self.every
        self.done = done
        self.progress.update(min(done, self.progress.total))

    def finish(self, exit_code: int) -> None:
        if not self.active:
            return
        if exit_code == 0:
            seconds = time.monotonic() - self.progress.started
            done = sum(s.packets_out for s in self.stats)
            fps = f", {done / seconds:.1f} fps" if seconds > 0 else ""
            self.progress.finish(f"{done} frames{fps}", quiet_if_unshown=True)
        else:
            self.progress.clear()

    def filter(self, _record: logging.LogRecord) -> bool:
        self.progress.clear()
        return True

"""Timers a node sets with `ctx.after` / `ctx.every`, run by the runtime on the node's own thread.

A timer's function runs between two batches of the node's inputs, on the thread that runs
`process()`, so it may emit and touch the node's state without locks (as Holoscan's periodic
and message-or-timeout conditions). Semantics a node author relies on:

- `after(delay, fn)` calls `fn()` once, `delay` seconds from now; it still fires after the
  node's inputs have ended (the node stays open for it) unless the graph is stopped.
- `every(period, fn)` calls `fn()` at start + k * period (missed ticks are skipped, never
  bunched); it stops when the node's inputs end.
- `Timer.cancel()` before it fires means it never fires.

`Timers` takes a clock, so a unit test can drive a node's timers with `run_due(now)` at any
time it likes, without sleeping.
"""

from __future__ import annotations

import heapq
import itertools
import math
import threading
import time
from collections.abc import Callable


class Timer:
    """One scheduled call; `cancel()` stops it for good."""

    __slots__ = ("due", "period", "fn", "cancelled")

    def __init__(self, due: float, period: float | None, fn: Callable[[], object]):
        self.due, self.period, self.fn, self.cancelled = due, period, fn, False

    def cancel(self) -> None:
        self.cancelled = True


class Timers:
    """The pending timers of one node, ordered by due time."""

    def __init__(self, clock: Callable[[], float] = time.monotonic, label: str = "node"):
        self.clock = clock
        self.label = label            # "node 'id' (type)" in error messages
        self.owner: threading.Thread | None = None   # set by the runtime: the node's thread
        self.refuse: str | None = None                # set by the runtime for sources (see runtime)
        self._heap: list[tuple[float, int, Timer]] = []
        self._order = itertools.count()

    def __bool__(self) -> bool:
        return bool(self._heap)

    def after(self, delay: float, fn: Callable[[], object]) -> Timer:
        """Call `fn()` once after `delay` seconds (see the module docstring)."""
        return self._add(self._seconds("ctx.after delay", delay, zero_ok=True), None, fn)

    def every(self, period: float, fn: Callable[[], object]) -> Timer:
        """Call `fn()` every `period` seconds until cancelled or the node's inputs end."""
        period = self._seconds("ctx.every period", period, zero_ok=False)
        return self._add(period, period, fn)

    def _seconds(self, what: str, value: float, zero_ok: bool) -> float:
        if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0 or (value == 0 and not zero_ok):
            bound = ">= 0" if zero_ok else "> 0"
            raise ValueError(f"{self.label}: {what}: expected a finite number of seconds {bound}, found {value!r}")
        return float(value)

    def _add(self, delay: float, period: float | None, fn: Callable[[], object]) -> Timer:
        if self.refuse is not None:
            raise RuntimeError(f"{self.label}: {self.refuse}")
        owner = self.owner
        if owner is not None and owner.is_alive() and threading.current_thread() is not owner:
            raise RuntimeError(f"{self.label}: a timer set from thread '{threading.current_thread().name}'; "
                               "timers belong to the node's own thread (open, process or a timer)")
        if not callable(fn):
            raise TypeError(f"{self.label}: a timer needs a function, found {type(fn).__name__}")
        timer = Timer(self.clock() + delay, period, fn)
        heapq.heappush(self._heap, (timer.due, next(self._order), timer))
        return timer

    def next_due(self) -> float | None:
        """The clock time of the next live timer, or None when none is pending."""
        heap = self._heap
        while heap and heap[0][2].cancelled:
            heapq.heappop(heap)
        return heap[0][0] if heap else None

    def run_due(self, now: float | None = None) -> None:
        """Call every timer due at `now` (default: the clock) in due order; exceptions propagate.

        A periodic timer is rescheduled before its function runs, so an error in one call
        does not end it.
        """
        now = self.clock() if now is None else now
        heap = self._heap
        while heap and heap[0][0] <= now:
            _, _, timer = heapq.heappop(heap)
            if timer.cancelled:
                continue
            if timer.period is not None:
                due = timer.due + timer.period
                if due <= now:   # the thread was busy: skip the missed ticks instead of bunching them
                    due += math.floor((now - due) / timer.period + 1) * timer.period
                timer.due = due
                heapq.heappush(heap, (due, next(self._order), timer))
            else:
                timer.cancelled = True   # fired: a later cancel() is harmless
            timer.fn()

    def drop_periodic(self) -> None:
        """Forget the `every` timers (the node's inputs ended); `after` ones stay."""
        self._heap = [entry for entry in self._heap if entry[2].period is None and not entry[2].cancelled]
        heapq.heapify(self._heap)


class Pacer:
    """A source's frame clock: `wait(n)` sleeps (stoppably) until frame n is due, start + n / fps.

    The start is the first call; fps 0 never waits. Returns False once the graph is stopping.
    """

    def __init__(self, sleep: Callable[[float], bool], fps: float, clock: Callable[[], float] = time.monotonic):
        self.sleep, self.clock = sleep, clock
        self.period = 1.0 / fps if fps > 0 else 0.0
        self.start: float | None = None

    def wait(self, n: int) -> bool:
        if not self.period:
            return True
        if self.start is None:
            self.start = self.clock() - n * self.period
        delay = self.start + n * self.period - self.clock()
        return delay <= 0 or self.sleep(delay)

    def due(self, n: int) -> float | None:
        """When frame n was due (start + n / fps, after `wait(n)`): its capture time on the frame clock,
        so a take's times are whole frames apart however late the thread woke; None without a pace."""
        if not self.period or self.start is None:
            return None
        return self.start + n * self.period

"""A one-value mailbox from the graph thread to a sender thread: the newest value wins.

Sinks that talk to something slower than the graph (a browser, VTube Studio) hand each value
to a helper thread through this slot: `put` never blocks and replaces a value not yet taken,
`take` waits for one and paces the sender to at most one value per interval. The graph thread
wakes the sender only when it waits for a value, not while it paces, so a fast graph costs one
lock per packet and no context switch.
"""

from __future__ import annotations

import threading
import time
from typing import Any


class LatestSlot:
    """`lock` also guards counters the caller keeps beside the slot (it is re-entrant)."""

    IDLE_WAIT = 0.25   # s: how often a waiting sender looks at the stop flag without a notify

    def __init__(self) -> None:
        self.lock = threading.Condition()
        self._value: Any = None
        self._waiting = False   # the sender waits for a value (not pacing): a put must wake it
        self._stopped = False

    def put(self, value: Any) -> bool:
        """Store `value` for the sender; True when it replaced one the sender had not taken."""
        with self.lock:
            replaced = self._value is not None
            self._value = value
            if self._waiting:
                self.lock.notify()
            return replaced

    def take(self, not_before: float, drain: bool = False) -> Any:
        """The newest value once one is there and monotonic time is past `not_before`; None once
        stopped (with `drain`, a value still waiting at stop is returned first)."""
        with self.lock:
            while True:
                now = time.monotonic()
                if self._stopped and not (drain and self._value is not None):
                    return None
                if self._value is not None and (now >= not_before or self._stopped):
                    value, self._value = self._value, None
                    return value
                self._waiting = self._value is None
                self.lock.wait(max(0.001, not_before - now) if self._value is not None else self.IDLE_WAIT)

    def discard(self) -> bool:
        """Drop a value not yet taken; True when there was one."""
        with self.lock:
            had, self._value = self._value is not None, None
            return had

    def stop(self) -> None:
        """Wake the sender for good: `take` returns None (after the last value, with `drain`)."""
        with self.lock:
            self._stopped = True
            self.lock.notify_all()

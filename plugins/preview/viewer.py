"""One browser tab of the preview: a bounded outgoing queue the graph side never waits on."""

from __future__ import annotations

import threading
from collections import deque


class Viewer:
    """Messages for one connection; `offer` drops the oldest item when the queue is full (counted).

    An item is a list of WebSocket messages sent back to back (a frame's JSON header and its
    JPEG), so a drop never splits them. `take` blocks the viewer's own sender thread only.
    """

    def __init__(self, capacity: int):
        self.queue: deque[list] = deque()
        self.capacity = capacity
        self.cond = threading.Condition()
        self.dropped = 0
        self.sent = 0
        self.malformed = 0
        self.closed = False
        self.sending = False   # set by the sender thread around each send

    def offer(self, item: list) -> None:
        with self.cond:
            if self.closed:
                return
            if len(self.queue) >= self.capacity:
                self.queue.popleft()
                self.dropped += 1
            self.queue.append(item)
            self.cond.notify()

    def has_room(self) -> bool:
        return len(self.queue) < self.capacity and not self.closed

    def count_drop(self) -> None:
        """An item this viewer would have lost anyway (its queue is full): counted, never built."""
        with self.cond:
            self.dropped += 1

    def take(self, timeout: float) -> list | None:
        """The oldest item, or None after `timeout` seconds or once closed."""
        with self.cond:
            if not self.queue and not self.closed:
                self.cond.wait(timeout)
            if self.closed or not self.queue:
                return None
            return self.queue.popleft()

    def close(self) -> None:
        with self.cond:
            self.closed = True
            self.queue.clear()
            self.cond.notify_all()

"""Bounded edges between nodes, and each node's inbox that joins its inputs by seq.

All edges into one node share that node's lock, so the node can wait for "any input
changed" on a single condition. Policies: `block` (back-pressure, lose nothing) and
`latest` (drop the oldest when full). Every drop is counted on the edge.
"""

from __future__ import annotations

import threading
import time
from collections import deque

from facegraph.engine.packet import Packet

LATEST = "latest"
BLOCK = "block"
DEFAULT_CAPACITY = {LATEST: 1, BLOCK: 256}
# A `latest` input of a node that joins several: the frame that came straight from the camera must
# still be queued when the slow branch's landmarks of that frame arrive (one packet would already be
# the next frame's, and the set could never be joined). Four frames of lag: 133 ms at 30 fps.
JOIN_CAPACITY = 4


def edge_queue(mode: str, wire_policy: str | None, wire_capacity: int | None, port_policy: str | None,
               port_capacity: int | None, block_capacity: int | None, joins: bool = False) -> tuple[str, int]:
    """The (policy, capacity) of one input's queue: the one place that decides it (docs/graphs.md).

    Each comes from the first that sets it: the graph file's wire (`{from, policy, capacity}`),
    then the input port's declaration (`Input(policy=, capacity=)`), then the defaults: policy
    `latest` in a live graph and `block` offline; capacity 1 for `latest` (4 when the node
    `joins` several inputs by seq), and for `block` the upstream port type's `block_capacity`
    (Frame: 16, so queued video stays within tens of MB) or 256.
    """
    policy = wire_policy or port_policy or (LATEST if mode == "live" else BLOCK)
    default = DEFAULT_CAPACITY[policy]
    if policy == BLOCK and block_capacity:
        default = block_capacity
    if policy == LATEST and joins:
        default = JOIN_CAPACITY
    return policy, wire_capacity or port_capacity or default


class Edge:
    """A bounded queue feeding input `port` of one node."""

    __slots__ = ("inbox", "port", "policy", "capacity", "queue", "ended", "dropped", "not_full", "side",
                 "latest_value")

    def __init__(self, inbox: "Inbox", port: str, policy: str, capacity: int, side: bool = False):
        self.inbox = inbox
        self.port = port
        self.policy = policy
        self.capacity = capacity
        self.queue: deque[Packet] = deque()
        self.ended = False
        self.dropped = 0
        self.side = side
        self.latest_value: Packet | None = None
        self.not_full = threading.Condition(inbox.lock)

    def put(self, packet: Packet) -> None:
        """Enqueue one packet (see put_many)."""
        self.put_many((packet,))

    def put_many(self, packets: list[Packet] | tuple[Packet, ...]) -> None:
        """Enqueue in order; blocks while full under `block`, drops the oldest under `latest`.

        Taking a whole batch under one lock is what keeps per-packet cost low when a
        fast producer runs ahead of its consumer.
        """
        inbox = self.inbox
        with inbox.lock:
            if inbox.closed:
                self.dropped += len(packets)
                return
            if self.side:
                self.latest_value = packets[-1]
                return
            queue, capacity = self.queue, self.capacity
            if self.policy == LATEST:
                queue.extend(packets)
                overflow = len(queue) - capacity
                for _ in range(overflow):
                    queue.popleft()
                if overflow > 0:
                    self.dropped += overflow
            else:
                done, total = 0, len(packets)
                while done < total:
                    while len(queue) >= capacity and not inbox.closed:
                        if inbox.waiting:
                            inbox.not_empty.notify()
                        self.not_full.wait()
                    if inbox.closed:
                        self.dropped += total - done
                        return
                    room = capacity - len(queue)
                    queue.extend(packets[done:done + room])
                    done += room
            if inbox.waiting:
                inbox.not_empty.notify()

    def finish(self) -> None:
        """The producer has ended: no more packets will come."""
        with self.inbox.lock:
            self.ended = True
            self.inbox.not_empty.notify()


class Inbox:
    """The inputs of one node; `next_set` returns {port: Packet} joined by seq, or None at the end."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.not_empty = threading.Condition(self.lock)
        self.edges: list[Edge] = []
        self.joined: list[Edge] = []
        self.sides: list[Edge] = []
        self.closed = False
        self.waiting = False
        self.unjoined = 0

    def add_edge(self, port: str, policy: str, capacity: int, side: bool = False) -> Edge:
        edge = Edge(self, port, policy, capacity, side)
        self.edges.append(edge)
        (self.sides if side else self.joined).append(edge)
        return edge

    def next_sets(self, limit: int = 256, timeout: float | None = None) -> list[dict[str, Packet]] | None:
        """Block until at least one joined set is ready; return up to `limit` of them in order.

        None once an input has ended (or the inbox was closed) and nothing is left to join;
        [] when `timeout` seconds passed first (the node's next timer is due).
        """
        deadline = None if timeout is None else time.monotonic() + timeout
        with self.lock:
            while True:
                if self.closed:
                    return None
                if len(self.joined) == 1 and not self.sides:
                    edge = self.joined[0]
                    queue = edge.queue
                    if queue:
                        port = edge.port
                        popleft = queue.popleft
                        batch = [{port: popleft()} for _ in range(min(limit, len(queue)))]
                        edge.not_full.notify()
                        return batch
                    if edge.ended:
                        self._close_locked()
                        return None
                    result = None
                else:
                    result = self._take()
                if result is not None:
                    return [result]
                if self.closed:
                    return None
                if deadline is not None:
                    timeout = deadline - time.monotonic()
                    if timeout <= 0:
                        return []
                self.waiting = True
                self.not_empty.wait(timeout)
                self.waiting = False

    def _take(self) -> dict[str, Packet] | None:
        joined = self.joined
        for edge in joined:
            if not edge.queue:
                if edge.ended:
                    self._close_locked()
                return None
        if len(joined) == 1:
            edge = joined[0]
            packet = edge.queue.popleft()
            edge.not_full.notify()
            result = {edge.port: packet}
        else:
            if all(edge.policy == LATEST for edge in joined):
                # live: the newest set every input has reached wins; older ones are stale (as one packet
                # of a `latest` queue would be), so a burst behind a slow branch never adds delay
                target = min(edge.queue[-1].seq for edge in joined)
                for edge in joined:
                    while len(edge.queue) > 1 and edge.queue[0].seq < target:
                        edge.queue.popleft()
                        edge.not_full.notify()
                        self.unjoined += 1
            newest = max(edge.queue[0].seq for edge in joined)
            stale = [edge for edge in joined if edge.queue[0].seq < newest]
            if stale:  # heads that can never be joined: drop them and look again
                for edge in stale:
                    edge.queue.popleft()
                    edge.not_full.notify()
                    self.unjoined += 1
                return self._take()
            result = {}
            for edge in joined:
                result[edge.port] = edge.queue.popleft()
                edge.not_full.notify()
        for edge in self.sides:
            if edge.latest_value is not None:
                result[edge.port] = edge.latest_value
        return result

    def _close_locked(self) -> None:
        self.closed = True
        for edge in self.edges:
            edge.dropped += len(edge.queue)
            edge.queue.clear()
            edge.not_full.notify_all()
        self.not_empty.notify_all()

    def close(self) -> None:
        """Stop accepting packets: queued ones are counted as dropped, blocked producers released."""
        with self.lock:
            self._close_locked()

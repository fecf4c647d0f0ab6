"""Run statistics: per-node counters and latency percentiles, as a table or JSON."""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np


class LatencyRecorder:
    """Keeps the most recent `capacity` samples (seconds) for percentiles; counts all.

    The ring is one float64 array allocated up front (128 KB), so a graph that runs for a day
    uses the same memory as one that ran for a minute (a list of Python floats grew with every
    sample up to its capacity: RSS rose 0.15 MB/s in a soak). Percentiles and the maximum
    describe the last `capacity` samples.
    """

    __slots__ = ("_samples", "_capacity", "_next", "count")

    def __init__(self, capacity: int = 16_384):
        self._samples = np.zeros(capacity, np.float64)
        self._capacity = capacity
        self._next = 0
        self.count = 0

    def add(self, seconds: float) -> None:
        self._samples[self._next] = seconds
        self._next = (self._next + 1) % self._capacity
        self.count += 1

    def samples(self) -> np.ndarray:
        """The kept samples (seconds), at most `capacity` of the most recent, in no particular order."""
        return self._samples[:min(self.count, self._capacity)].copy()

    def recent(self, n: int) -> np.ndarray:
        """The newest min(n, kept) samples (seconds), oldest first: a window's percentiles (benchmarks/soak.py)."""
        n = min(n, self.count, self._capacity)
        return np.roll(self._samples, -self._next)[self._capacity - n:] if n else np.zeros(0)

    def summary_ms(self) -> dict[str, float] | None:
        """p50/p95/max in milliseconds, or None before any sample."""
        if not self.count:
            return None
        a = self.samples() * 1000.0
        p50, p95 = np.percentile(a, [50, 95])
        return {"p50": round(float(p50), 4), "p95": round(float(p95), 4), "max": round(float(a.max()), 4)}


@dataclass
class NodeStats:
    """Counters of one node; only its own thread writes them (drops come from its inputs)."""

    node_id: str
    type_name: str
    packets_in: int = 0
    packets_out: int = 0
    errors: int = 0
    unjoined: int = 0
    processing: LatencyRecorder = field(default_factory=LatencyRecorder)
    end_to_end: LatencyRecorder | None = None
    input_drops: dict[str, int] = field(default_factory=dict)

    @property
    def dropped(self) -> int:
        return self.unjoined + sum(self.input_drops.values())

    def to_dict(self) -> dict:
        data = {
            "type": self.type_name,
            "in": self.packets_in,
            "out": self.packets_out,
            "dropped": self.dropped,
            "dropped_by_input": dict(self.input_drops),
            "unjoined": self.unjoined,
            "errors": self.errors,
            "latency_ms": self.processing.summary_ms(),
        }
        if self.end_to_end is not None:
            data["end_to_end_ms"] = self.end_to_end.summary_ms()
        return data


@dataclass
class GraphStats:
    """All node stats of one run plus its wall time."""

    nodes: dict[str, NodeStats]
    seconds: float = 0.0

    def to_dict(self) -> dict:
        return {"seconds": round(self.seconds, 4), "nodes": {k: v.to_dict() for k, v in self.nodes.items()}}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    def table(self) -> str:
        """A table for `facegraph run --stats`, one row per node; every column is as wide as its
        widest cell plus a gap, so long ids or large numbers never run into the next column.

        e2e (end to end, sinks only) counts packets stamped with a capture time; '-' when none was.
        """
        head = ("node", "type", "in", "out", "drop", "err", "p50 ms", "p95 ms", "max ms", "e2e p50", "e2e p95")
        rows = [head]
        for s in self.nodes.values():
            lat = s.processing.summary_ms() or {}
            e2e = (s.end_to_end.summary_ms() if s.end_to_end else None) or {}
            rows.append((s.node_id, s.type_name, str(s.packets_in), str(s.packets_out), str(s.dropped),
                         str(s.errors), _ms(lat.get("p50")), _ms(lat.get("p95")), _ms(lat.get("max")),
                         _ms(e2e.get("p50")), _ms(e2e.get("p95"))))
        widths = [max(len(row[i]) for row in rows) for i in range(len(head))]

        def line(row) -> str:
            text = [f"{cell:<{w}}" if i < 2 else f"{cell:>{w}}" for i, (cell, w) in enumerate(zip(row, widths))]
            return "  ".join(text).rstrip()

        out = [line(head), "-" * len(line(head))] + [line(row) for row in rows[1:]]
        out.append(f"wall time {self.seconds:.3f} s")
        return "\n".join(out)


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"

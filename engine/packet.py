"""Packet: an immutable value stamped with the frame it came from."""

from __future__ import annotations

from typing import Any, NamedTuple


class Packet(NamedTuple):
    """A value plus `seq` (source frame number), `t` (monotonic s), `source` id, `captured` flag.

    `captured` says `t` is a capture time on this machine's clock (a camera frame, a paced
    source); a media or animation clock (an offline video, animate.peak) leaves it False and
    end-to-end latency skips the packet. Derived packets keep seq/t/source/captured of the frame
    they came from. A NamedTuple: immutable and cheap to make, which matters at tens of
    thousands of packets per second.
    """

    value: Any
    seq: int
    t: float
    source: str
    captured: bool = False

    def derive(self, value: Any) -> "Packet":
        """A new packet carrying `value`, stamped like this one."""
        return Packet(value, self.seq, self.t, self.source, self.captured)

"""filter.hold: what the avatar does when tracking is lost, and how it comes back.

Two ways tracking can be lost:

1. Packets keep coming but carry no face (an Expression with no faces, or Weights a mapper
   marked `face=False`). Each such packet is answered, stamped like it, by the held or eased
   value at that packet's time `t`.
2. Packets stop arriving (camera unplugged, tracker stalled). `process()` only runs when a
   packet arrives, so the node sets a `ctx.every(1 / silence_fps)` watchdog timer (live mode
   only; the runtime runs it on the node's thread between packets): when nothing has arrived
   for `silence_ms` of monotonic time, it emits synthetic packets stamped `seq` = last seq + k
   and `t` = the last packet's `t` plus the time elapsed since it arrived, i.e. the stream's
   own clock carried forward. Once the value has eased to
   neutral one last packet is sent and the watchdog goes quiet until packets return.
   Offline graphs never invent frames: a slow offline stage is not a lost face.

All timing is in packet time: hold for `hold_ms` after the last good packet, then ease to
neutral (all zeros, head facing the camera) over `ease_ms`; when a face returns, blend from
what was shown to the live values over `return_ms` instead of snapping. `HoldState` is the
timing logic alone, testable with any timestamps.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from facegraph.engine import Field, Schema
from facegraph.values.weights import Weights

from facegraph.plugins.filters.channels import ChannelFilter, has_face
from facegraph.values.easing import EASINGS, blend_values, ease, scale_value


class HoldState:
    """Hold / ease / return timing for one stream, driven by packet time (seconds)."""

    def __init__(self, hold: float, ease_time: float, return_time: float, curve: str = "smoothstep",
                 ease_pose: bool = True):
        self.hold, self.ease_time, self.return_time = hold, ease_time, return_time
        self.curve, self.ease_pose = curve, ease_pose
        self.held = None        # the last value shown while the face was there
        self.t_good = 0.0       # packet time of the last packet with a face
        self.lost = False       # showing held/eased values now
        self.shown = None       # the last value output
        self.return_from = None  # what was shown when the face came back
        self.t_return = 0.0
        self.t_last = float("-inf")

    def face(self, value, t: float):
        """A packet with a face at `t`: the live value, blended in if tracking just came back."""
        t = max(t, self.t_last)
        self.t_last = t
        if self.lost:
            self.lost = False
            self.return_from, self.t_return = self.shown, t
        out = value
        if self.return_from is not None:
            s = (t - self.t_return) / self.return_time if self.return_time > 0 else 1.0
            if s >= 1.0:
                self.return_from = None
            else:
                out = blend_values(self.return_from, value, ease(s, self.curve))
        self.held = self.shown = out
        self.t_good = t
        return out

    def amount(self, t: float) -> float:
        """How much of the held value remains at `t` (1 while holding, 0 once at neutral)."""
        since = t - self.t_good
        if since <= self.hold:
            return 1.0
        if self.ease_time <= 0:
            return 0.0
        return 1.0 - ease((since - self.hold) / self.ease_time, self.curve)

    def no_face(self, t: float):
        """The value to show at `t` while the face is missing, or None before any face was seen."""
        if self.held is None:
            return None
        t = max(t, self.t_last)
        self.t_last = t
        self.lost = True
        self.return_from = None
        amount = self.amount(t)
        phase = "held" if amount >= 1.0 else ("eased" if amount <= 0.0 else "easing")
        self.shown = scale_value(self.held, amount, self.ease_pose, {"tracking": phase})
        return self.shown

    def at_neutral(self, t: float) -> bool:
        return self.held is None or self.amount(t) <= 0.0


class HoldFilter(ChannelFilter):
    """Tracking loss: holds the last good values, eases to neutral, blends back in when the face returns.

    Holds for `hold_ms`, eases over `ease_ms`, returns over `return_ms`; loss is a no-face
    packet or (live mode) no packet at all for `silence_ms`.

    Output during loss is a normal Weights/Expression (Weights `face=True`, `meta.tracking`
    = held/easing/eased) so every sink shows it. Before any face was seen, no-face packets
    pass through unchanged. See the module docstring for how silence is detected.
    """

    type_name = "filter.hold"
    chainable = True   # cheap, never blocks: may run on the thread of the node before it
    config_schema = Schema(
        hold_ms=Field(float, 500.0, "keep the last good values this long after the face is lost", min=0),
        ease_ms=Field(float, 500.0, "then ease to neutral over this long", min=0),
        return_ms=Field(float, 250.0, "when the face returns, blend back in over this long", min=0),
        curve=Field(str, "smoothstep", "easing curve of ease and return", choices=EASINGS),
        pose=Field(bool, True, "ease an Expression's head pose toward facing the camera too"),
        silence_ms=Field(float, 250.0, "live mode: no packet for this long = tracking lost; 0 = off", min=0),
        silence_fps=Field(float, 30.0, "rate of the packets sent while the input is silent", min=1, max=1000),
    )

    clock: Callable[[], float] = staticmethod(time.monotonic)  # arrival clock; tests replace it

    def open(self, ctx) -> None:
        super().open(ctx)
        c = self.config
        self.state = HoldState(c.hold_ms / 1000, c.ease_ms / 1000, c.return_ms / 1000, c.curve, c.pose)
        self.last = None          # (seq, t, arrival time) of the last packet
        self.silent_seq = 0       # synthetic packets sent in the current silence
        self.watchdog = None
        if ctx.mode == "live" and c.silence_ms > 0:
            self.watchdog = ctx.every(1.0 / c.silence_fps, self._watch)

    def process(self, packets):
        packet = packets["in"]
        value = self.sanitize(packet)
        self.last = (packet.seq, packet.t, self.clock())
        self.silent_seq = 0
        if has_face(value):
            return self.state.face(value, packet.t)
        out = self.state.no_face(packet.t)
        return value if out is None else out

    def check_silence(self, now: float):
        """The (seq, t, value) to emit at arrival-clock time `now`, or None (called by the watchdog)."""
        if self.last is None:
            return None
        seq, t, arrived = self.last
        elapsed = now - arrived
        if elapsed < self.config.silence_ms / 1000:
            return None
        t_now = t + elapsed
        if self.silent_seq and self.state.at_neutral(self.state.t_last):
            return None  # already showed neutral once in this silence
        value = self.state.no_face(t_now)
        if value is None:
            return None
        self.silent_seq += 1
        return seq + self.silent_seq, t_now, value

    def _watch(self) -> None:
        found = self.check_silence(self.clock())
        if found is not None:
            seq, t, value = found
            self.emit("out", value, seq, t)


def is_held(value) -> bool:
    """True when `value` came from filter.hold while tracking was lost."""
    meta = value.meta if isinstance(value, Weights) else (value.faces[0].meta if value.faces else {})
    return meta.get("tracking") in ("held", "easing", "eased")
